#include "vvc/opf/loss_min_opf.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>

#include "vvc/core/error.h"
#include "vvc/grid/admittance.h"

namespace vvc::opf {
namespace {

using grid::BusType;

double Clamp(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

}  // namespace

LossMinOpf::LossMinOpf(const grid::Network& network, const OpfOptions& options)
    : network_(network), options_(options) {
  options_.Validate();
  grid::ValidateNetwork(network_, "OPF network '" + network_.name + "'");
  Build();
  FillInjections(network_);
}

bool LossMinOpf::SameStructure(const grid::Network& net) const {
  const grid::Network& a = network_;
  if (net.BusCount() != a.BusCount() || net.branches.size() != a.branches.size() ||
      net.generators.size() != a.generators.size() || net.DeviceCount() != a.DeviceCount() ||
      net.base_mva != a.base_mva) {
    return false;
  }
  for (int i = 0; i < a.BusCount(); ++i) {
    const grid::Bus &x = a.buses[i], &y = net.buses[i];
    if (x.type != y.type || x.gs_mw != y.gs_mw || x.bs_mvar != y.bs_mvar) return false;
    if (x.type == BusType::kSlack && (x.vm_pu != y.vm_pu || x.va_deg != y.va_deg)) return false;
  }
  for (size_t k = 0; k < a.branches.size(); ++k) {
    const grid::Branch &x = a.branches[k], &y = net.branches[k];
    if (x.from != y.from || x.to != y.to || x.r_pu != y.r_pu || x.x_pu != y.x_pu || x.b_pu != y.b_pu ||
        x.tap != y.tap || x.shift_deg != y.shift_deg || x.in_service != y.in_service) {
      return false;
    }
  }
  for (size_t g = 0; g < a.generators.size(); ++g) {
    if (a.generators[g].bus != net.generators[g].bus ||
        a.generators[g].in_service != net.generators[g].in_service) {
      return false;
    }
  }
  for (int d = 0; d < a.DeviceCount(); ++d) {
    const grid::Device &x = a.devices[d], &y = net.devices[d];
    if (x.kind != y.kind || x.bus != y.bus || x.q_min_mvar != y.q_min_mvar || x.q_max_mvar != y.q_max_mvar) {
      return false;
    }
  }
  return true;
}

void LossMinOpf::UpdateInjections(const grid::Network& network) {
  if (!SameStructure(network)) {
    throw core::InputError("OPF: network '" + network.name +
                           "' does not have the structure the formulation was built for ('" + network_.name +
                           "')");
  }
  grid::CopyOperatingPoint(network, network_);
  FillInjections(network_);
}

void LossMinOpf::FillInjections(const grid::Network& net) {
  p_fixed_.assign(n_, 0.0);
  q_fixed_.assign(n_, 0.0);
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(net.buses[i].pd_mw) || !std::isfinite(net.buses[i].qd_mvar)) {
      throw core::InputError("OPF: bus " + std::to_string(net.buses[i].number) + " has a non-finite load");
    }
    p_fixed_[i] = -net.buses[i].pd_mw;
    q_fixed_[i] = -net.buses[i].qd_mvar;
  }
  for (const grid::Generator& g : net.generators) {
    if (!g.in_service || g.bus == slack_) continue;
    p_fixed_[g.bus] += g.pg_mw;
    q_fixed_[g.bus] += g.qg_mvar;
  }
  for (const grid::Device& d : net.devices) {
    if (!std::isfinite(d.p_mw)) throw core::InputError("OPF: a device has a non-finite active power");
    p_fixed_[d.bus] += d.p_mw;
  }
  p_fixed_sum_ = 0.0;
  for (int i = 0; i < n_; ++i) {
    p_fixed_[i] /= base_mva_;
    q_fixed_[i] /= base_mva_;
    p_fixed_sum_ += p_fixed_[i];
  }
}

void LossMinOpf::Build() {
  const grid::Network& net = network_;
  n_ = net.BusCount();
  slack_ = net.SlackBus();
  num_devices_ = net.DeviceCount();
  base_mva_ = net.base_mva;
  const bool soft = options_.mode == VoltageMode::kSoft;

  vm_fixed_.assign(n_, 1.0);
  va_fixed_.assign(n_, 0.0);
  va_index_.assign(n_, -1);
  vm_index_.assign(n_, -1);
  over_index_.assign(n_, -1);
  under_index_.assign(n_, -1);
  std::vector<int> free_buses;
  for (int i = 0; i < n_; ++i) {
    const grid::Bus& b = net.buses[i];
    vm_fixed_[i] = b.vm_pu;
    va_fixed_[i] = b.va_deg * M_PI / 180.0;
    if (b.type == BusType::kIsolated) {
      throw core::InputError("OPF network '" + net.name + "': isolated bus " + std::to_string(b.number) +
                             " is not supported; remove it from the case");
    }
    if (b.type == BusType::kPQ || b.type == BusType::kPV) free_buses.push_back(i);
  }
  const int nf = static_cast<int>(free_buses.size());
  for (int j = 0; j < nf; ++j) {
    va_index_[free_buses[j]] = j;
    vm_index_[free_buses[j]] = nf + j;
  }
  q_index0_ = 2 * nf;
  pg_index_ = q_index0_ + num_devices_;
  num_vars_ = pg_index_ + 2;
  if (soft) {
    for (int j = 0; j < nf; ++j) {
      over_index_[free_buses[j]] = num_vars_ + j;
      under_index_[free_buses[j]] = num_vars_ + nf + j;
    }
    num_vars_ += 2 * nf;
  }
  num_cons_ = 2 * n_ + (soft ? 2 * nf : 0);

  // Bounds.
  x_lower_.assign(num_vars_, -kInfinity);
  x_upper_.assign(num_vars_, kInfinity);
  for (int i : free_buses) {
    x_lower_[vm_index_[i]] = soft ? kSoftVmMinPu : options_.vmin_pu;
    x_upper_[vm_index_[i]] = soft ? kSoftVmMaxPu : options_.vmax_pu;
    if (soft) {
      x_lower_[over_index_[i]] = 0.0;
      x_lower_[under_index_[i]] = 0.0;
    }
  }
  for (int d = 0; d < num_devices_; ++d) {
    x_lower_[q_index0_ + d] = net.devices[d].q_min_mvar / base_mva_;
    x_upper_[q_index0_ + d] = net.devices[d].q_max_mvar / base_mva_;
  }
  g_lower_.assign(num_cons_, 0.0);
  g_upper_.assign(num_cons_, 0.0);
  // Ybus entries of the active rows, row by row.
  const grid::Admittance adm = grid::BuildAdmittance(net);
  const Eigen::SparseMatrix<grid::Complex, Eigen::RowMajor> yr = adm.ybus;
  y_.clear();
  std::vector<int> diag_entry(n_, -1);
  for (int i = 0; i < n_; ++i) {
    for (Eigen::SparseMatrix<grid::Complex, Eigen::RowMajor>::InnerIterator it(yr, i); it; ++it) {
      const int k = static_cast<int>(it.col());
      YEntry e;
      e.i = i;
      e.k = k;
      e.g = it.value().real();
      e.b = it.value().imag();
      if (k == i) diag_entry[i] = static_cast<int>(y_.size());
      y_.push_back(e);
    }
  }

  // Jacobian: nonlinear entries of the balance rows first, then the linear ones.
  jac_row_.clear();
  jac_col_.clear();
  jac_const_.clear();
  auto add_jac = [&](int row, int col, double value) {
    jac_row_.push_back(row);
    jac_col_.push_back(col);
    jac_const_.push_back(value);
    return static_cast<int>(jac_row_.size()) - 1;
  };
  for (YEntry& e : y_) {
    if (va_index_[e.k] >= 0) e.jp_va = add_jac(PRow(e.i), va_index_[e.k], 0.0);
    if (vm_index_[e.k] >= 0) e.jp_vm = add_jac(PRow(e.i), vm_index_[e.k], 0.0);
    if (va_index_[e.k] >= 0) e.jq_va = add_jac(QRow(e.i), va_index_[e.k], 0.0);
    if (vm_index_[e.k] >= 0) e.jq_vm = add_jac(QRow(e.i), vm_index_[e.k], 0.0);
  }
  for (int d = 0; d < num_devices_; ++d) add_jac(QRow(net.devices[d].bus), q_index0_ + d, -1.0);
  add_jac(PRow(slack_), pg_index_, -1.0);
  add_jac(QRow(slack_), pg_index_ + 1, -1.0);
  if (soft) {
    for (int j = 0; j < nf; ++j) {
      const int i = free_buses[j];
      const int over_row = 2 * n_ + j, under_row = 2 * n_ + nf + j;
      add_jac(over_row, vm_index_[i], 1.0);
      add_jac(over_row, over_index_[i], -1.0);
      add_jac(under_row, vm_index_[i], 1.0);
      add_jac(under_row, under_index_[i], 1.0);
      g_lower_[over_row] = -kInfinity;
      g_upper_[over_row] = options_.vmax_pu;
      g_lower_[under_row] = options_.vmin_pu;
      g_upper_[under_row] = kInfinity;
    }
  }

  // Hessian of the balance rows (the rest is linear): lower triangle, unique.
  std::map<std::pair<int, int>, int> hpos;
  hess_row_.clear();
  hess_col_.clear();
  auto hess = [&](int a, int b) {
    if (a < 0 || b < 0) return -1;
    const std::pair<int, int> key(std::max(a, b), std::min(a, b));
    auto it = hpos.find(key);
    if (it != hpos.end()) return it->second;
    const int pos = static_cast<int>(hess_row_.size());
    hess_row_.push_back(key.first);
    hess_col_.push_back(key.second);
    hpos.emplace(key, pos);
    return pos;
  };
  for (YEntry& e : y_) {
    const int ti = va_index_[e.i], tk = va_index_[e.k], vi = vm_index_[e.i], vk = vm_index_[e.k];
    if (e.i == e.k) {
      e.h[0] = hess(vi, vi);
      continue;
    }
    e.h[0] = hess(ti, ti);
    e.h[1] = hess(tk, tk);
    e.h[2] = hess(ti, tk);
    e.h[3] = hess(ti, vi);
    e.h[4] = hess(ti, vk);
    e.h[5] = hess(tk, vi);
    e.h[6] = hess(tk, vk);
    e.h[7] = hess(vi, vk);
  }
  // Off-diagonal entries also feed the diagonal positions of their row.
  diag_entry_ = std::move(diag_entry);
  for (int i = 0; i < n_; ++i) {
    if (diag_entry_[i] < 0)
      throw core::InputError("OPF: Ybus has no diagonal entry for bus " + std::to_string(i));
  }
}

void LossMinOpf::BusVoltages(const double* x, double* vm, double* va) const {
  for (int i = 0; i < n_; ++i) {
    vm[i] = vm_index_[i] >= 0 ? x[vm_index_[i]] : vm_fixed_[i];
    va[i] = va_index_[i] >= 0 ? x[va_index_[i]] : va_fixed_[i];
  }
}

std::vector<double> LossMinOpf::StartingPoint() const {
  std::vector<double> x(num_vars_, 0.0);
  const double vm0 = vm_fixed_[slack_], va0 = va_fixed_[slack_];
  for (int i = 0; i < n_; ++i) {
    if (va_index_[i] >= 0) x[va_index_[i]] = va0;
    if (vm_index_[i] >= 0) x[vm_index_[i]] = Clamp(vm0, x_lower_[vm_index_[i]], x_upper_[vm_index_[i]]);
  }
  double q_sum = 0.0;
  for (int d = 0; d < num_devices_; ++d) {
    const int j = q_index0_ + d;
    x[j] = Clamp(network_.devices[d].q_mvar / base_mva_, x_lower_[j], x_upper_[j]);
    q_sum += x[j];
  }
  double q_fixed_sum = 0.0;
  for (double q : q_fixed_) q_fixed_sum += q;
  x[pg_index_] = -p_fixed_sum_;
  x[pg_index_ + 1] = -q_fixed_sum - q_sum;
  return x;
}

std::vector<double> LossMinOpf::PerturbedPoint(std::uint64_t seed) const {
  std::vector<double> x = StartingPoint();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < n_; ++i) {
    if (va_index_[i] >= 0) x[va_index_[i]] += 0.05 * u(rng);
    if (vm_index_[i] >= 0) x[vm_index_[i]] = 1.0 + 0.04 * u(rng);
  }
  return x;
}

double LossMinOpf::Objective(const double* x) const {
  double f = base_mva_ * (x[pg_index_] + p_fixed_sum_);
  if (options_.mode == VoltageMode::kSoft) {
    double s = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (over_index_[i] >= 0) s += x[over_index_[i]] + x[under_index_[i]];
    }
    f += options_.cv * s;
  }
  return f;
}

void LossMinOpf::Gradient(const double* x, double* grad) const {
  std::fill(grad, grad + num_vars_, 0.0);
  grad[pg_index_] = base_mva_;
  if (options_.mode == VoltageMode::kSoft) {
    for (int i = 0; i < n_; ++i) {
      if (over_index_[i] < 0) continue;
      grad[over_index_[i]] = options_.cv;
      grad[under_index_[i]] = options_.cv;
    }
  }
}

void LossMinOpf::Constraints(const double* x, double* g) const {
  std::vector<double> vm(n_), va(n_);
  BusVoltages(x, vm.data(), va.data());
  std::fill(g, g + num_cons_, 0.0);
  for (const YEntry& e : y_) {
    if (e.i == e.k) {
      const double v2 = vm[e.i] * vm[e.i];
      g[PRow(e.i)] += e.g * v2;
      g[QRow(e.i)] -= e.b * v2;
      continue;
    }
    const double th = va[e.i] - va[e.k];
    const double c = std::cos(th), s = std::sin(th);
    const double vv = vm[e.i] * vm[e.k];
    g[PRow(e.i)] += vv * (e.g * c + e.b * s);
    g[QRow(e.i)] += vv * (e.g * s - e.b * c);
  }
  for (int i = 0; i < n_; ++i) {
    g[PRow(i)] -= p_fixed_[i];
    g[QRow(i)] -= q_fixed_[i];
  }
  for (int d = 0; d < num_devices_; ++d) g[QRow(network_.devices[d].bus)] -= x[q_index0_ + d];
  g[PRow(slack_)] -= x[pg_index_];
  g[QRow(slack_)] -= x[pg_index_ + 1];
  if (options_.mode == VoltageMode::kSoft) {
    int j = 0;
    const int nf = (num_cons_ - 2 * n_) / 2;
    for (int i = 0; i < n_; ++i) {
      if (over_index_[i] < 0) continue;
      g[2 * n_ + j] = x[vm_index_[i]] - x[over_index_[i]];
      g[2 * n_ + nf + j] = x[vm_index_[i]] + x[under_index_[i]];
      ++j;
    }
  }
}

void LossMinOpf::JacobianValues(const double* x, double* values) const {
  std::vector<double> vm(n_), va(n_);
  BusVoltages(x, vm.data(), va.data());
  const int nnz = NumJacobianNonzeros();
  for (int e = 0; e < nnz; ++e) values[e] = jac_const_[e];
  auto add = [values](int pos, double v) {
    if (pos >= 0) values[pos] += v;
  };
  for (const YEntry& e : y_) {
    if (e.i == e.k) {
      add(e.jp_vm, 2.0 * e.g * vm[e.i]);
      add(e.jq_vm, -2.0 * e.b * vm[e.i]);
      continue;
    }
    const YEntry& d = y_[diag_entry_[e.i]];
    const double th = va[e.i] - va[e.k];
    const double c = std::cos(th), s = std::sin(th);
    const double a = e.g * c + e.b * s, bb = e.g * s - e.b * c;
    const double vv = vm[e.i] * vm[e.k];
    add(e.jp_va, vv * bb);
    add(d.jp_va, -vv * bb);
    add(e.jp_vm, vm[e.i] * a);
    add(d.jp_vm, vm[e.k] * a);
    add(e.jq_va, -vv * a);
    add(d.jq_va, vv * a);
    add(e.jq_vm, vm[e.i] * bb);
    add(d.jq_vm, vm[e.k] * bb);
  }
}

void LossMinOpf::HessianValues(const double* x, double obj_factor, const double* lambda,
                               double* values) const {
  // The objective is linear: obj_factor does not enter.
  std::vector<double> vm(n_), va(n_);
  BusVoltages(x, vm.data(), va.data());
  std::fill(values, values + NumHessianNonzeros(), 0.0);
  auto add = [values](int pos, double v) {
    if (pos >= 0) values[pos] += v;
  };
  for (const YEntry& e : y_) {
    const double lp = lambda[PRow(e.i)], lq = lambda[QRow(e.i)];
    if (e.i == e.k) {
      add(e.h[0], 2.0 * (lp * e.g - lq * e.b));
      continue;
    }
    const double th = va[e.i] - va[e.k];
    const double c = std::cos(th), s = std::sin(th);
    const double a = e.g * c + e.b * s, bb = e.g * s - e.b * c;
    const double vv = vm[e.i] * vm[e.k];
    const double w0 = lp * a + lq * bb;   // weighted h
    const double w1 = -lp * bb + lq * a;  // weighted h'
    add(e.h[0], -vv * w0);
    add(e.h[1], -vv * w0);
    add(e.h[2], vv * w0);
    add(e.h[3], vm[e.k] * w1);
    add(e.h[4], vm[e.i] * w1);
    add(e.h[5], -vm[e.k] * w1);
    add(e.h[6], -vm[e.i] * w1);
    add(e.h[7], w0);
  }
}

void LossMinOpf::Voltages(const double* x, Eigen::VectorXd& vm_pu, Eigen::VectorXd& va_rad) const {
  vm_pu.resize(n_);
  va_rad.resize(n_);
  BusVoltages(x, vm_pu.data(), va_rad.data());
}

std::vector<double> LossMinOpf::DeviceQMvar(const double* x) const {
  std::vector<double> q(num_devices_);
  for (int d = 0; d < num_devices_; ++d) q[d] = x[q_index0_ + d] * base_mva_;
  return q;
}

double LossMinOpf::LossMw(const double* x) const {
  std::vector<double> vm(n_), va(n_);
  BusVoltages(x, vm.data(), va.data());
  double p = 0.0;
  for (const YEntry& e : y_) {
    if (e.i == e.k) {
      p += e.g * vm[e.i] * vm[e.i];
      continue;
    }
    const double th = va[e.i] - va[e.k];
    p += vm[e.i] * vm[e.k] * (e.g * std::cos(th) + e.b * std::sin(th));
  }
  double loss = p * base_mva_;
  for (int i = 0; i < n_; ++i) {
    loss -= network_.buses[i].gs_mw * vm[i] * vm[i];
  }
  return loss;
}

double LossMinOpf::ViolationPu(const double* x) const {
  double v = 0.0;
  for (int i = 0; i < n_; ++i) {
    const double vm = vm_index_[i] >= 0 ? x[vm_index_[i]] : vm_fixed_[i];
    v += std::max(vm - options_.vmax_pu, 0.0) + std::max(options_.vmin_pu - vm, 0.0);
  }
  return v;
}

void LossMinOpf::Describe(const double* x, OpfSummary& summary) const {
  Voltages(x, summary.vm_pu, summary.va_rad);
  summary.q_mvar = DeviceQMvar(x);
  summary.objective = Objective(x);
  summary.loss_mw = LossMw(x);
  summary.violation_pu = ViolationPu(x);
  summary.vmin_pu = summary.vm_pu.minCoeff();
  summary.vmax_pu = summary.vm_pu.maxCoeff();
  summary.slack_p_mw = x[pg_index_] * base_mva_;
  summary.slack_q_mvar = x[pg_index_ + 1] * base_mva_;
}

}  // namespace vvc::opf
