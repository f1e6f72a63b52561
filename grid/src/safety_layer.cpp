#include "vvc/grid/safety_layer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "q_sensitivity.h"
#include "vvc/core/error.h"
#include "vvc/grid/dense_qp.h"
#include "vvc/grid/sparse_lu.h"

namespace vvc::grid {
namespace {

using core::InputError;

constexpr double kInf = std::numeric_limits<double>::infinity();
// The weight of the distance when the relaxed QP minimises the slack first.
constexpr double kDistanceWeightWhenRelaxed = 1e-8;
// Rounds of rows joining a linearised projection (SolveBand), at most.
constexpr int kMaxRowRounds = 50;

}  // namespace

PowerFlowOptions SafetyLayerOptions::DefaultPowerFlowOptions() { return PowerFlowOptions::Stepping(); }

void SafetyLayerOptions::Validate() const {
  if (!(v_min_pu > 0.0 && v_min_pu < v_max_pu) || !std::isfinite(v_max_pu)) {
    throw InputError("safety layer needs 0 < v_min_pu < v_max_pu, got " + std::to_string(v_min_pu) + ", " +
                     std::to_string(v_max_pu));
  }
  if (!(margin_pu >= 0.0 && 2.0 * margin_pu < v_max_pu - v_min_pu)) {
    throw InputError("safety margin_pu must be >= 0 and leave a band, got " + std::to_string(margin_pu));
  }
  if (!(tolerance_pu >= 0.0 && tolerance_pu < 0.01)) {
    throw InputError("safety tolerance_pu must be in [0, 0.01), got " + std::to_string(tolerance_pu));
  }
  if (max_linearisations < 1 || max_linearisations > 100) {
    throw InputError("safety max_linearisations must be in [1, 100], got " +
                     std::to_string(max_linearisations));
  }
  power_flow.Validate();
}

const char* ToString(SafetyStatus status) {
  switch (status) {
    case SafetyStatus::kSafe:
      return "safe";
    case SafetyStatus::kCorrected:
      return "corrected";
    case SafetyStatus::kInfeasible:
      return "infeasible";
    case SafetyStatus::kUnresolved:
      return "unresolved";
    case SafetyStatus::kPowerFlowFailed:
      return "power flow failed";
  }
  return "?";
}

struct SafetyLayer::Impl {
  Network net;
  SafetyLayerOptions options;
  PowerFlow pf;
  std::unique_ptr<SparseLu> lu;  // fresh in each Project: KLU's pivots then depend on that call only
  detail::UnknownIndex index;
  int n = 0, m = 0;
  double base_mva = 1.0;
  Eigen::VectorXd lo, hi, weight;  // bounds (MVAr), 1 / h_d^2
  std::vector<int> device_bus;

  bool has_point = false;
  Eigen::VectorXd p_pu, q_base_pu, q_spec;
  PowerFlow::WarmStart start;
  Eigen::MatrixXd dx_dq;
  std::vector<int> pq_buses;  // the buses whose voltage the devices move
  Eigen::MatrixXd band_s;     // dV/dQ of those buses, pu per MVAr (Linearise)
  Eigen::VectorXd band_offset;

  // A solved action.
  struct Solved {
    bool converged = false;
    Eigen::VectorXd action, vm, va;
    double violation = 0.0, excursion = 0.0, vmin = 0.0, vmax = 0.0;
  };

  Impl(const Network& network, const SafetyLayerOptions& opts)
      : net(network), options(opts), pf(network, WithoutBranchFlows(opts.power_flow)) {
    options.Validate();
    n = net.BusCount();
    m = net.DeviceCount();
    if (m == 0) throw InputError("safety layer: network '" + net.name + "' has no controllable devices");
    base_mva = net.base_mva;
    index = detail::IndexUnknowns(net);
    for (int i = 0; i < n; ++i) {
      if (index.mag_pos[i] >= 0) pq_buses.push_back(i);
    }
    lo.resize(m);
    hi.resize(m);
    weight.resize(m);
    for (int d = 0; d < m; ++d) {
      const Device& dev = net.devices[d];
      if (!std::isfinite(dev.q_min_mvar) || !std::isfinite(dev.q_max_mvar) ||
          dev.q_min_mvar > dev.q_max_mvar) {
        throw InputError("safety layer: device " + std::to_string(d) + " has bounds [" +
                         std::to_string(dev.q_min_mvar) + ", " + std::to_string(dev.q_max_mvar) + "] MVAr");
      }
      lo[d] = dev.q_min_mvar;
      hi[d] = dev.q_max_mvar;
      const double half = 0.5 * (hi[d] - lo[d]);
      weight[d] = half > 0.0 ? 1.0 / (half * half) : 1.0;  // a fixed device is held by its bounds
      device_bus.push_back(dev.bus);
    }
    p_pu.setZero(n);
    q_base_pu.setZero(n);
    q_spec.setZero(n);
  }

  static PowerFlowOptions WithoutBranchFlows(PowerFlowOptions o) {
    o.compute_branch_flows = false;
    return o;
  }

  Solved Solve(const Eigen::VectorXd& a) {
    q_spec = q_base_pu;
    for (int d = 0; d < m; ++d) q_spec[device_bus[d]] += a[d] / base_mva;
    const PowerFlowResult& r = pf.Solve(p_pu, q_spec);
    Solved s;
    s.action = a;
    s.converged = r.converged();
    if (!s.converged) return s;
    s.vm = r.vm_pu;
    s.va = r.va_rad;
    s.vmin = r.vmin_pu;
    s.vmax = r.vmax_pu;
    for (int i = 0; i < n; ++i) {
      const double out = std::max({r.vm_pu[i] - options.v_max_pu, options.v_min_pu - r.vm_pu[i], 0.0});
      s.violation += out;
      s.excursion = std::max(s.excursion, out);
    }
    return s;
  }

  bool InBand(const Solved& s) const { return s.converged && s.excursion <= options.tolerance_pu; }

  // The band linearised at `at`: V_k = offset_k + S_k . a over the PQ buses
  // (S in pu per MVAr), narrowed by the margin.
  void Linearise(const Solved& at, bool new_sensitivity) {
    if (new_sensitivity) {
      band_s.resize(static_cast<Eigen::Index>(pq_buses.size()), m);
      for (size_t k = 0; k < pq_buses.size(); ++k) {
        const int row = index.mag_pos[pq_buses[k]];
        for (int d = 0; d < m; ++d) band_s(static_cast<Eigen::Index>(k), d) = dx_dq(row, d) / base_mva;
      }
    }
    band_offset.resize(static_cast<Eigen::Index>(pq_buses.size()));
    for (size_t k = 0; k < pq_buses.size(); ++k)
      band_offset[static_cast<Eigen::Index>(k)] = at.vm[pq_buses[k]];
    band_offset.noalias() -= band_s * at.action;
  }

  // The nearest action to `proposal` (within the bounds) in the linearised
  // band; `relaxed`: with a common slack t (the last variable) on every
  // voltage row, t first. Rows join lazily: those the current answer breaks,
  // from the proposal on, until it breaks none (a feeder's deepest buses
  // bind, most others follow: a handful of rounds over a fraction of them).
  QpStatus SolveBand(const Eigen::VectorXd& proposal, bool relaxed, Eigen::VectorXd& x) {
    const int cols = relaxed ? m + 1 : m;
    const double upper = options.v_max_pu - options.margin_pu, lower = options.v_min_pu + options.margin_pu;
    DiagonalQp qp;
    qp.hessian_diag.resize(cols);
    qp.gradient.resize(cols);
    qp.lower.resize(cols);
    qp.upper.resize(cols);
    const double w = relaxed ? kDistanceWeightWhenRelaxed : 1.0;
    qp.hessian_diag.head(m) = w * weight;
    qp.gradient.head(m) = -(w * weight.array() * proposal.array()).matrix();
    qp.lower.head(m) = lo;
    qp.upper.head(m) = hi;
    if (relaxed) {
      qp.hessian_diag[m] = 1.0;
      qp.gradient[m] = 0.0;
      qp.lower[m] = 0.0;
      qp.upper[m] = kInf;
    }
    std::vector<std::pair<int, bool>> chosen;  // (PQ bus k, its upper limit?)
    std::vector<char> has_upper(pq_buses.size(), 0), has_lower(pq_buses.size(), 0);
    x = Eigen::VectorXd::Zero(cols);
    x.head(m) = proposal;
    Eigen::VectorXd v(band_offset.size());
    constexpr double kRowTolerance = 1e-10;
    for (int round = 0; round <= kMaxRowRounds; ++round) {
      v.noalias() = band_s * x.head(m);
      v += band_offset;
      const double t = relaxed ? x[m] : 0.0;
      const size_t before = chosen.size();
      for (size_t k = 0; k < pq_buses.size(); ++k) {
        if (!has_upper[k] && v[static_cast<Eigen::Index>(k)] - t > upper + kRowTolerance) {
          has_upper[k] = 1;
          chosen.emplace_back(static_cast<int>(k), true);
        }
        if (!has_lower[k] && v[static_cast<Eigen::Index>(k)] + t < lower - kRowTolerance) {
          has_lower[k] = 1;
          chosen.emplace_back(static_cast<int>(k), false);
        }
      }
      if (chosen.size() == before && round > 0) return QpStatus::kOptimal;
      // The rows: upper -s.a (+ t) >= offset - upper; lower s.a (+ t) >= lower - offset.
      qp.rows.resize(static_cast<Eigen::Index>(chosen.size()), cols);
      qp.rhs.resize(static_cast<Eigen::Index>(chosen.size()));
      for (size_t r = 0; r < chosen.size(); ++r) {
        const auto [k, is_upper] = chosen[r];
        const Eigen::Index row = static_cast<Eigen::Index>(r);
        const double sign = is_upper ? -1.0 : 1.0;
        qp.rows.row(row).head(m) = sign * band_s.row(k);
        if (relaxed) qp.rows(row, m) = 1.0;
        qp.rhs[row] = is_upper ? band_offset[k] - upper : lower - band_offset[k];
      }
      const QpResult res = SolveDiagonalQp(qp);
      if (res.status != QpStatus::kOptimal) return res.status;
      x = res.x;
    }
    return QpStatus::kIterationLimit;
  }

  // The nearest action to `proposal` in the band linearised at `at`; when
  // there is none, the least violating. False on numerical trouble.
  bool Linearised(const Solved& at, bool new_sensitivity, const Eigen::VectorXd& proposal,
                  Eigen::VectorXd& next, bool& infeasible) {
    Linearise(at, new_sensitivity);
    Eigen::VectorXd x;
    QpStatus status = SolveBand(proposal, /*relaxed=*/false, x);
    infeasible = status == QpStatus::kInfeasible;
    if (infeasible) status = SolveBand(proposal, /*relaxed=*/true, x);
    if (status != QpStatus::kOptimal) return false;
    next = x.head(m).cwiseMax(lo).cwiseMin(hi);
    return true;
  }

  SafetyReport Project(const double* proposed, double* safe) {
    if (!has_point) throw InputError("safety layer: Project before an operating point was set");
    Eigen::VectorXd proposal(m);
    for (int d = 0; d < m; ++d) {
      if (!std::isfinite(proposed[d])) {
        throw InputError("safety layer: non-finite proposal for device " + std::to_string(d));
      }
      proposal[d] = std::clamp(proposed[d], lo[d], hi[d]);
    }
    SafetyReport report;
    auto finish = [&](const Solved& s, SafetyStatus status) {
      report.status = status;
      for (int d = 0; d < m; ++d) safe[d] = s.action[d];
      report.correction_mvar = (s.action - proposal).norm();
      if (s.converged) {
        report.violation_pu = s.violation;
        report.excursion_pu = s.excursion;
        report.vmin_pu = s.vmin;
        report.vmax_pu = s.vmax;
      }
      return report;
    };

    if (start.valid) {
      pf.SetWarmStart(start);
    } else {
      pf.ResetToFlatStart();
    }
    lu = std::make_unique<SparseLu>();
    Solved at = Solve(proposal);
    ++report.power_flows;
    report.proposal_converged = at.converged;
    report.proposal_violation_pu = at.violation;
    if (InBand(at)) return finish(at, SafetyStatus::kSafe);
    if (!at.converged) {
      // Linearise where the devices are idle instead.
      at = Solve(Eigen::VectorXd::Zero(m).cwiseMax(lo).cwiseMin(hi));
      ++report.power_flows;
      if (!at.converged) {
        Solved none;
        none.action = proposal;
        return finish(none, SafetyStatus::kPowerFlowFailed);
      }
    }
    Solved best = at;
    bool infeasible = false;
    for (int k = 0; k < options.max_linearisations; ++k) {
      // The sensitivity at the first point only: later rounds move the
      // linearisation's voltages to the true ones of the last answer and
      // keep S (a chord step; the corrections left are second order).
      if (!detail::SolveQSensitivity(pf, *lu, index, at.vm, at.va, dx_dq)) break;
      Eigen::VectorXd next;
      ++report.linearisations;
      if (!Linearised(at, /*new_sensitivity=*/true, proposal, next, infeasible)) break;
      Solved tried = Solve(next);
      ++report.power_flows;
      if (!tried.converged) break;
      if (InBand(tried)) return finish(tried, SafetyStatus::kCorrected);
      if (tried.excursion < best.excursion) best = tried;
      at = std::move(tried);
    }
    return finish(best, infeasible ? SafetyStatus::kInfeasible : SafetyStatus::kUnresolved);
  }
};

SafetyLayer::SafetyLayer(const Network& network, const SafetyLayerOptions& options)
    : impl_(std::make_unique<Impl>(network, options)) {}
SafetyLayer::~SafetyLayer() = default;
SafetyLayer::SafetyLayer(SafetyLayer&&) noexcept = default;
SafetyLayer& SafetyLayer::operator=(SafetyLayer&&) noexcept = default;

void SafetyLayer::SetMeasuredOperatingPoint(const std::vector<double>& p_mw,
                                            const std::vector<double>& q_mvar,
                                            const std::vector<double>& applied_mvar) {
  Impl& s = *impl_;
  if (static_cast<int>(p_mw.size()) != s.n || static_cast<int>(q_mvar.size()) != s.n ||
      static_cast<int>(applied_mvar.size()) != s.m) {
    throw InputError("safety layer: the operating point needs " + std::to_string(s.n) +
                     " bus injections and " + std::to_string(s.m) + " applied set-points, got " +
                     std::to_string(p_mw.size()) + ", " + std::to_string(q_mvar.size()) + " and " +
                     std::to_string(applied_mvar.size()));
  }
  Eigen::VectorXd p(s.n), q(s.n);
  for (int i = 0; i < s.n; ++i) {
    p[i] = p_mw[i] / s.base_mva;
    q[i] = q_mvar[i] / s.base_mva;
  }
  for (int d = 0; d < s.m; ++d) q[s.device_bus[d]] -= applied_mvar[d] / s.base_mva;
  SetOperatingPoint(p, q);
}

void SafetyLayer::SetOperatingPoint(const Eigen::VectorXd& p_pu, const Eigen::VectorXd& q_pu_without_devices,
                                    const PowerFlow::WarmStart& start) {
  Impl& s = *impl_;
  if (p_pu.size() != s.n || q_pu_without_devices.size() != s.n) {
    throw InputError("safety layer: the operating point needs " + std::to_string(s.n) + " bus injections");
  }
  if (!p_pu.allFinite() || !q_pu_without_devices.allFinite()) {
    throw InputError("safety layer: non-finite operating point");
  }
  s.p_pu = p_pu;
  s.q_base_pu = q_pu_without_devices;
  s.start.valid = start.valid && start.vm_pu.size() == s.n && start.va_rad.size() == s.n;
  if (s.start.valid) {
    s.start.vm_pu = start.vm_pu;
    s.start.va_rad = start.va_rad;
  }
  s.has_point = true;
}

SafetyReport SafetyLayer::Project(const double* proposed_mvar, double* safe_mvar) {
  return impl_->Project(proposed_mvar, safe_mvar);
}

int SafetyLayer::ActionDim() const { return impl_->m; }
const SafetyLayerOptions& SafetyLayer::options() const { return impl_->options; }

}  // namespace vvc::grid
