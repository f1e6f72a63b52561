#include "vvc/grid/powerflow.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "vvc/core/error.h"
#include "vvc/grid/sparse_lu.h"

namespace vvc::grid {

const char* ToString(PowerFlowStatus status) {
  switch (status) {
    case PowerFlowStatus::kConverged:
      return "converged";
    case PowerFlowStatus::kMaxIterations:
      return "max_iterations";
    case PowerFlowStatus::kSingular:
      return "singular";
    case PowerFlowStatus::kNonFinite:
      return "non_finite";
    case PowerFlowStatus::kDiverged:
      return "diverged";
  }
  return "unknown";
}

PowerFlowOptions PowerFlowOptions::Stepping() {
  PowerFlowOptions o;
  o.tolerance_pu = 1e-8;
  o.warm_start = true;
  o.compute_branch_flows = false;
  return o;
}

void PowerFlowOptions::Validate() const {
  using core::InputError;
  if (!(tolerance_pu > 0.0)) throw InputError("power flow tolerance_pu must be > 0");
  if (max_iterations < 1) throw InputError("power flow max_iterations must be >= 1");
  if (!(divergence_mismatch_pu > tolerance_pu)) {
    throw InputError("power flow divergence_mismatch_pu must exceed tolerance_pu");
  }
  if (!(divergence_vm_pu > 1.0)) throw InputError("power flow divergence_vm_pu must be > 1");
}

BusInjections SpecifiedInjections(const Network& network) {
  const int n = network.BusCount();
  BusInjections inj{Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
  for (int i = 0; i < n; ++i) {
    inj.p_pu[i] = -network.buses[i].pd_mw;
    inj.q_pu[i] = -network.buses[i].qd_mvar;
  }
  for (const Generator& g : network.generators) {
    if (!g.in_service || network.buses[g.bus].type == BusType::kSlack) continue;
    inj.p_pu[g.bus] += g.pg_mw;
    inj.q_pu[g.bus] += g.qg_mvar;
  }
  for (const Device& d : network.devices) {
    inj.p_pu[d.bus] += d.p_mw;
    inj.q_pu[d.bus] += d.q_mvar;
  }
  inj.p_pu /= network.base_mva;
  inj.q_pu /= network.base_mva;
  return inj;
}

struct PowerFlow::Impl {
  Network net;
  Admittance adm;
  PowerFlowOptions options;
  int n = 0;
  int slack = 0;
  std::vector<int> ang_pos;  // Newton column of a bus's angle (-1 for slack)
  std::vector<int> mag_pos;  // Newton column of a bus's magnitude, offset by n_ang (-1 if fixed)
  int n_ang = 0;
  int n_unknown = 0;
  std::vector<int> newton_bus;  // bus of each Newton row (P rows then Q rows)
  Eigen::VectorXd vm_set;       // slack / PV set-points, 1.0 for PQ buses
  double va_slack = 0.0;

  // Ybus in CSC form, real and imaginary parts split for the hot loops
  // (std::complex multiplication without -ffast-math goes through NaN-safe
  // library calls).
  std::vector<int> y_col, y_row;
  std::vector<double> y_g, y_b;
  int y_nnz = 0;
  std::vector<int> y_col_of;  // column of each nonzero

  // Jacobian pattern (CSC) and, per Ybus nonzero, where its four partial
  // derivatives (dP/dth, dP/dV, dQ/dth, dQ/dV) go in the value array.
  std::vector<int> j_col, j_row;
  std::vector<std::array<int, 4>> j_pos;
  std::vector<double> j_val;
  SparseLu lu;

  // Work arrays: state (vm, va), complex voltage v = vr + j vi, current
  // i = ir + j ii, power s = sr + j si (all per bus, pu).
  Eigen::VectorXd vm, va;
  std::vector<double> vr, vi, ir, ii, sr, si, inv_vm;
  Eigen::VectorXd f;
  bool have_start = false;
  PowerFlowResult result;

  void Build() {
    options.Validate();
    ValidateNetwork(net, "power flow network '" + net.name + "'");
    n = net.BusCount();
    slack = net.SlackBus();
    adm = BuildAdmittance(net);
    y_nnz = static_cast<int>(adm.ybus.nonZeros());
    y_col.assign(adm.ybus.outerIndexPtr(), adm.ybus.outerIndexPtr() + n + 1);
    y_row.assign(adm.ybus.innerIndexPtr(), adm.ybus.innerIndexPtr() + y_nnz);
    y_g.resize(y_nnz);
    y_b.resize(y_nnz);
    for (int e = 0; e < y_nnz; ++e) {
      y_g[e] = adm.ybus.valuePtr()[e].real();
      y_b[e] = adm.ybus.valuePtr()[e].imag();
    }
    y_col_of.assign(y_nnz, 0);
    for (int k = 0; k < n; ++k) {
      for (int e = y_col[k]; e < y_col[k + 1]; ++e) y_col_of[e] = k;
    }

    vm_set = Eigen::VectorXd::Ones(n);
    ang_pos.assign(n, -1);
    mag_pos.assign(n, -1);
    n_ang = 0;
    for (int i = 0; i < n; ++i) {
      const BusType t = net.buses[i].type;
      if (t == BusType::kSlack || t == BusType::kPV) vm_set[i] = net.buses[i].vm_pu;
      if (t == BusType::kPV || t == BusType::kPQ) ang_pos[i] = n_ang++;
    }
    int n_mag = 0;
    for (int i = 0; i < n; ++i) {
      if (net.buses[i].type == BusType::kPQ) mag_pos[i] = n_ang + n_mag++;
    }
    n_unknown = n_ang + n_mag;
    va_slack = net.buses[slack].va_deg * M_PI / 180.0;
    newton_bus.assign(n_unknown, 0);
    for (int i = 0; i < n; ++i) {
      if (ang_pos[i] >= 0) newton_bus[ang_pos[i]] = i;
      if (mag_pos[i] >= 0) newton_bus[mag_pos[i]] = i;
    }

    // Jacobian pattern: each Ybus nonzero (i, k) contributes up to four entries.
    struct Entry {
      int col, row, nz, kind;
    };
    std::vector<Entry> entries;
    entries.reserve(4 * y_nnz);
    for (int e = 0; e < y_nnz; ++e) {
      const int i = y_row[e], k = y_col_of[e];
      const int rows[2] = {ang_pos[i], mag_pos[i]};  // P row, Q row
      const int cols[2] = {ang_pos[k], mag_pos[k]};  // angle col, magnitude col
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 2; ++c) {
          if (rows[r] >= 0 && cols[c] >= 0) entries.push_back({cols[c], rows[r], e, 2 * r + c});
        }
      }
    }
    std::sort(entries.begin(), entries.end(),
              [](const Entry& a, const Entry& b) { return a.col != b.col ? a.col < b.col : a.row < b.row; });
    j_col.assign(n_unknown + 1, 0);
    j_row.resize(entries.size());
    j_val.assign(entries.size(), 0.0);
    j_pos.assign(y_nnz, {-1, -1, -1, -1});
    for (size_t p = 0; p < entries.size(); ++p) {
      j_col[entries[p].col + 1]++;
      j_row[p] = entries[p].row;
      j_pos[entries[p].nz][entries[p].kind] = static_cast<int>(p);
    }
    for (int c = 0; c < n_unknown; ++c) j_col[c + 1] += j_col[c];
    if (n_unknown > 0 && lu.Analyze(n_unknown, j_col, j_row) != LuStatus::kOk) {
      throw core::InputError("power flow: KLU could not analyse the Jacobian of '" + net.name + "'");
    }

    vm.resize(n);
    va.resize(n);
    for (auto* w : {&vr, &vi, &ir, &ii, &sr, &si, &inv_vm}) w->assign(n, 0.0);
    f.resize(n_unknown);
    result.branch_flows.assign(net.branches.size(), BranchFlow{});
    FlatStart();
  }

  void FlatStart() {
    vm = vm_set;
    va.setConstant(va_slack);
    have_start = false;
  }

  // v = vm e^{j va}, s = v conj(Ybus v).
  void ComputeInjections() {
    for (int i = 0; i < n; ++i) {
      double sin_a, cos_a;
      sincos(va[i], &sin_a, &cos_a);
      vr[i] = vm[i] * cos_a;
      vi[i] = vm[i] * sin_a;
      inv_vm[i] = 1.0 / vm[i];
      ir[i] = 0.0;
      ii[i] = 0.0;
    }
    for (int k = 0; k < n; ++k) {
      const double vkr = vr[k], vki = vi[k];
      for (int e = y_col[k]; e < y_col[k + 1]; ++e) {
        const int i = y_row[e];
        ir[i] += y_g[e] * vkr - y_b[e] * vki;
        ii[i] += y_g[e] * vki + y_b[e] * vkr;
      }
    }
    for (int i = 0; i < n; ++i) {
      sr[i] = vr[i] * ir[i] + vi[i] * ii[i];
      si[i] = vi[i] * ir[i] - vr[i] * ii[i];
    }
  }

  double ComputeMismatch(const Eigen::VectorXd& p_spec, const Eigen::VectorXd& q_spec) {
    double worst = 0.0;
    for (int r = 0; r < n_unknown; ++r) {
      const int i = newton_bus[r];
      const double value = r < n_ang ? sr[i] - p_spec[i] : si[i] - q_spec[i];
      f[r] = value;
      worst = std::max(worst, std::fabs(value));
      if (!std::isfinite(value)) return value;
    }
    return worst;
  }

  // Fills j_val from v and s (ComputeInjections must have run). With
  // a = V_i conj(Y_ik V_k):
  //   i != k: dS_i/dth_k = -j a,        dS_i/dVm_k = a / Vm_k
  //   i == k: dS_i/dth_i = j (S_i - a), dS_i/dVm_i = (S_i + a) / Vm_i
  void FillJacobian() {
    for (int e = 0; e < y_nnz; ++e) {
      const int i = y_row[e], k = y_col_of[e];
      const double wr = y_g[e] * vr[k] - y_b[e] * vi[k];  // w = Y_ik V_k
      const double wi = y_g[e] * vi[k] + y_b[e] * vr[k];
      const double ar = vr[i] * wr + vi[i] * wi;  // a = V_i conj(w)
      const double ai = vi[i] * wr - vr[i] * wi;
      double ang_r, ang_i, mag_r, mag_i;
      if (i != k) {
        ang_r = ai;
        ang_i = -ar;
        mag_r = ar * inv_vm[k];
        mag_i = ai * inv_vm[k];
      } else {
        ang_r = -(si[i] - ai);
        ang_i = sr[i] - ar;
        mag_r = (sr[i] + ar) * inv_vm[i];
        mag_i = (si[i] + ai) * inv_vm[i];
      }
      const std::array<int, 4>& pos = j_pos[e];
      if (pos[0] >= 0) j_val[pos[0]] = ang_r;
      if (pos[1] >= 0) j_val[pos[1]] = mag_r;
      if (pos[2] >= 0) j_val[pos[2]] = ang_i;
      if (pos[3] >= 0) j_val[pos[3]] = mag_i;
    }
  }

  void Finish(PowerFlowStatus status, int iterations, double mismatch) {
    result.status = status;
    result.iterations = iterations;
    result.max_mismatch_pu = mismatch;
    result.vm_pu = vm;
    result.va_rad = va;
    result.p_mw = Eigen::Map<const Eigen::VectorXd>(sr.data(), n) * net.base_mva;
    result.q_mvar = Eigen::Map<const Eigen::VectorXd>(si.data(), n) * net.base_mva;
    double loss = result.p_mw.sum();
    for (int i = 0; i < n; ++i) loss -= net.buses[i].gs_mw * vm[i] * vm[i];  // shunts are load
    result.loss_mw = loss;
    result.vmin_pu = vm.minCoeff();
    result.vmax_pu = vm.maxCoeff();
    if (options.compute_branch_flows) {
      for (BranchFlow& bf : result.branch_flows) bf = BranchFlow{};
      for (const BranchAdmittance& y : adm.branches) {
        const Complex vf(vr[y.from], vi[y.from]), vt(vr[y.to], vi[y.to]);
        const Complex sf = vf * std::conj(y.yff * vf + y.yft * vt) * net.base_mva;
        const Complex st = vt * std::conj(y.ytf * vf + y.ytt * vt) * net.base_mva;
        BranchFlow& bf = result.branch_flows[y.branch];
        bf = {sf.real(), sf.imag(), st.real(), st.imag(), sf.real() + st.real()};
      }
    }
    have_start = status == PowerFlowStatus::kConverged;
  }

  const PowerFlowResult& Solve(const Eigen::VectorXd& p_spec, const Eigen::VectorXd& q_spec) {
    if (p_spec.size() != n || q_spec.size() != n) {
      throw core::InputError("power flow: injection vectors must have one entry per bus (" +
                             std::to_string(n) + ")");
    }
    if (!options.warm_start || !have_start) FlatStart();
    for (int i = 0; i < n; ++i) {
      if (mag_pos[i] < 0) vm[i] = vm_set[i];
    }
    va[slack] = va_slack;
    if (!p_spec.allFinite() || !q_spec.allFinite()) {
      ComputeInjections();
      Finish(PowerFlowStatus::kNonFinite, 0, HUGE_VAL);
      return result;
    }
    for (int iter = 0;; ++iter) {
      ComputeInjections();
      const double mismatch = ComputeMismatch(p_spec, q_spec);
      if (!std::isfinite(mismatch)) {
        Finish(PowerFlowStatus::kNonFinite, iter, mismatch);
        break;
      }
      if (mismatch < options.tolerance_pu) {
        Finish(PowerFlowStatus::kConverged, iter, mismatch);
        break;
      }
      if (mismatch > options.divergence_mismatch_pu) {
        Finish(PowerFlowStatus::kDiverged, iter, mismatch);
        break;
      }
      if (iter >= options.max_iterations) {
        Finish(PowerFlowStatus::kMaxIterations, iter, mismatch);
        break;
      }
      FillJacobian();
      if (lu.Factor(j_val.data()) != LuStatus::kOk) {
        Finish(PowerFlowStatus::kSingular, iter, mismatch);
        break;
      }
      f = -f;
      if (lu.Solve(f.data()) != LuStatus::kOk) {
        Finish(PowerFlowStatus::kSingular, iter, mismatch);
        break;
      }
      bool out_of_range = false;
      for (int i = 0; i < n; ++i) {
        if (ang_pos[i] >= 0) va[i] += f[ang_pos[i]];
        if (mag_pos[i] >= 0) {
          vm[i] += f[mag_pos[i]];
          if (!(vm[i] > 0.0 && vm[i] < options.divergence_vm_pu)) out_of_range = true;
        }
      }
      if (out_of_range) {
        ComputeInjections();
        Finish(PowerFlowStatus::kDiverged, iter + 1, ComputeMismatch(p_spec, q_spec));
        break;
      }
    }
    return result;
  }
};

PowerFlow::PowerFlow(const Network& network, const PowerFlowOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->net = network;
  impl_->options = options;
  impl_->Build();
}

PowerFlow::~PowerFlow() = default;
PowerFlow::PowerFlow(PowerFlow&&) noexcept = default;
PowerFlow& PowerFlow::operator=(PowerFlow&&) noexcept = default;

const PowerFlowResult& PowerFlow::Solve() {
  const BusInjections inj = SpecifiedInjections(impl_->net);
  return impl_->Solve(inj.p_pu, inj.q_pu);
}

const PowerFlowResult& PowerFlow::Solve(const Eigen::VectorXd& p_spec_pu, const Eigen::VectorXd& q_spec_pu) {
  return impl_->Solve(p_spec_pu, q_spec_pu);
}

void PowerFlow::ResetToFlatStart() { impl_->FlatStart(); }

PowerFlow::WarmStart PowerFlow::GetWarmStart() const {
  WarmStart w;
  w.valid = impl_->have_start;
  if (w.valid) {
    w.vm_pu = impl_->vm;
    w.va_rad = impl_->va;
  }
  return w;
}

void PowerFlow::SetWarmStart(const WarmStart& start) {
  if (!start.valid) {
    impl_->FlatStart();
    return;
  }
  if (start.vm_pu.size() != impl_->n || start.va_rad.size() != impl_->n) {
    throw core::InputError("power flow warm start must have one voltage per bus (" +
                           std::to_string(impl_->n) + ")");
  }
  impl_->vm = start.vm_pu;
  impl_->va = start.va_rad;
  impl_->have_start = true;
}

Eigen::VectorXd PowerFlow::Mismatch(const Eigen::VectorXd& vm_pu, const Eigen::VectorXd& va_rad,
                                    const Eigen::VectorXd& p_spec_pu, const Eigen::VectorXd& q_spec_pu) {
  Impl& m = *impl_;
  m.vm = vm_pu;
  m.va = va_rad;
  m.ComputeInjections();
  m.ComputeMismatch(p_spec_pu, q_spec_pu);
  m.have_start = false;
  return m.f;
}

Eigen::MatrixXd PowerFlow::DenseJacobian(const Eigen::VectorXd& vm_pu, const Eigen::VectorXd& va_rad) {
  const SparseMatrix j = SparseJacobian(vm_pu, va_rad);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(j.n, j.n);
  for (int c = 0; c < j.n; ++c) {
    for (int p = j.col_ptr[c]; p < j.col_ptr[c + 1]; ++p) dense(j.row_idx[p], c) = j.values[p];
  }
  return dense;
}

PowerFlow::SparseMatrix PowerFlow::SparseJacobian(const Eigen::VectorXd& vm_pu,
                                                  const Eigen::VectorXd& va_rad) {
  Impl& m = *impl_;
  m.vm = vm_pu;
  m.va = va_rad;
  m.ComputeInjections();
  m.FillJacobian();
  m.have_start = false;
  return SparseMatrix{m.n_unknown, m.j_col, m.j_row, m.j_val};
}

int PowerFlow::UnknownCount() const { return impl_->n_unknown; }
const Network& PowerFlow::network() const { return impl_->net; }
const Admittance& PowerFlow::admittance() const { return impl_->adm; }
const PowerFlowOptions& PowerFlow::options() const { return impl_->options; }

}  // namespace vvc::grid
