#include "vvc/grid/local_control.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "environment_physics.h"
#include "q_sensitivity.h"
#include "vvc/core/error.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/sparse_lu.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid {
namespace {

using core::InputError;

// The device's rating for q of this sign (MVAr, >= 0).
double Rating(const Device& d, double q_pu) {
  return q_pu >= 0.0 ? std::max(d.q_max_mvar, 0.0) : std::max(-d.q_min_mvar, 0.0);
}

// The law in per unit of the rating, and its slope (pu per pu of voltage).
double LawPu(const LocalControlOptions& o, double v, double* slope) {
  double q = 0.0, s = 0.0;
  if (o.kind == LocalControlKind::kDroop) {
    q = o.droop_gain * (o.droop_v_ref_pu - v);
    s = -o.droop_gain;
    if (q > 1.0 || q < -1.0) {
      q = std::clamp(q, -1.0, 1.0);
      s = 0.0;
    }
  } else {
    const auto& vv = o.volt_var_v_pu;
    const auto& qq = o.volt_var_q_pu;
    if (v <= vv[0]) {
      q = qq[0];
    } else if (v >= vv[3]) {
      q = qq[3];
    } else {
      int i = 0;
      while (v > vv[i + 1]) ++i;
      const double width = vv[i + 1] - vv[i];
      s = width > 0.0 ? (qq[i + 1] - qq[i]) / width : 0.0;
      q = qq[i] + s * (v - vv[i]);
    }
  }
  if (slope) *slope = s;
  return q;
}

}  // namespace

const char* ToString(LocalControlKind kind) {
  return kind == LocalControlKind::kVoltVar ? "volt_var" : "droop";
}

const char* ToString(LocalControlStatus status) {
  switch (status) {
    case LocalControlStatus::kConverged:
      return "converged";
    case LocalControlStatus::kNotConverged:
      return "not converged";
    case LocalControlStatus::kPowerFlowFailed:
      return "power flow failed";
  }
  return "?";
}

void LocalControlOptions::Validate() const {
  const auto& v = volt_var_v_pu;
  const auto& q = volt_var_q_pu;
  for (int i = 0; i < 4; ++i) {
    if (!(v[i] > 0.5 && v[i] < 1.5))
      throw InputError("local control: volt_var_v_pu must lie in (0.5, 1.5) pu");
    if (!(q[i] >= -1.0 && q[i] <= 1.0))
      throw InputError("local control: volt_var_q_pu must lie in [-1, 1] (per unit of the device's rating)");
  }
  if (!(v[0] < v[1] && v[1] <= v[2] && v[2] < v[3]))
    throw InputError("local control: volt_var_v_pu must be V1 < V2 <= V3 < V4 (IEEE 1547-2018)");
  if (!(q[0] >= q[1] && q[1] >= q[2] && q[2] >= q[3]))
    throw InputError(
        "local control: volt_var_q_pu must not increase with the voltage (Q1 >= Q2 >= Q3 >= Q4)");
  if (!(droop_v_ref_pu > 0.5 && droop_v_ref_pu < 1.5))
    throw InputError("local control: droop_v_ref_pu must lie in (0.5, 1.5) pu");
  if (!(droop_gain > 0.0 && droop_gain <= 1000.0))
    throw InputError("local control: droop_gain must be in (0, 1000] pu of the rating per pu of voltage");
  if (!(tolerance_mvar > 0.0 && std::isfinite(tolerance_mvar)))
    throw InputError("local control: tolerance_mvar must be a positive number");
  if (max_iterations < 1 || max_iterations > 1000)
    throw InputError("local control: max_iterations must be in [1, 1000]");
  power_flow.Validate();
}

double LocalControlTarget(const LocalControlOptions& o, const Device& d, double v_pu, double* slope) {
  double s_pu = 0.0;
  const double q_pu = LawPu(o, v_pu, &s_pu);
  const double rating = Rating(d, q_pu);
  const double q = q_pu * rating;
  if (q <= d.q_min_mvar || q >= d.q_max_mvar) {
    if (slope) *slope = 0.0;
    return std::clamp(q, d.q_min_mvar, d.q_max_mvar);
  }
  if (slope) *slope = s_pu * rating;
  return q;
}

namespace {

// The law's equilibrium from `q` by Newton's method on h(q) = q - f(v(q)),
// within the devices' limits, both controllers' loop:
//  - evaluate(q, h, slope): one power flow at q, h and the law's slopes
//    there; false when the power flow fails;
//  - jacobian(q, slope, jac): I - diag(slope) dv/dq at the last evaluation;
//    false when it fails.
// A step that does not reduce |h| is halved (down to 1e-6 of it); `stale`
// is set when one was, or when a full step cut |h| less than tenfold (a
// jacobian that keeps dv/dq from step to step takes it afresh then). Sets
// result's status, q_mvar, residual_mvar and iterations.
template <class Evaluate, class Jacobian>
void NewtonEquilibrium(const std::vector<Device>& devices, const LocalControlOptions& options,
                       std::vector<double> q, Evaluate evaluate, Jacobian jacobian, bool& stale,
                       LocalControlResult& result) {
  const int m = static_cast<int>(devices.size());
  const auto clamp = [&](int d, double x) {
    return std::clamp(x, devices[d].q_min_mvar, devices[d].q_max_mvar);
  };
  for (int d = 0; d < m; ++d) q[d] = clamp(d, q[d]);
  Eigen::VectorXd h(m), slope(m), last_h(m);
  std::vector<double> last_q = q;
  Eigen::VectorXd step_mvar = Eigen::VectorXd::Zero(m);
  Eigen::MatrixXd jac;
  double shrink = 1.0;
  bool have_last = false;
  result.q_mvar = q;
  for (int evaluations = 0; evaluations < 4 * options.max_iterations; ++evaluations) {
    result.q_mvar = q;
    if (!evaluate(q, h, slope)) {
      result.status = LocalControlStatus::kPowerFlowFailed;
      return;
    }
    const double residual = h.cwiseAbs().maxCoeff();
    if (residual <= options.tolerance_mvar) {
      result.status = LocalControlStatus::kConverged;
      result.residual_mvar = residual;
      return;
    }
    if (have_last && h.norm() >= last_h.norm() && shrink > 1e-6) {
      shrink *= 0.5;
      stale = true;
      for (int d = 0; d < m; ++d) q[d] = clamp(d, last_q[d] + shrink * step_mvar[d]);
      continue;
    }
    if (have_last && shrink == 1.0 && h.norm() > 0.1 * last_h.norm()) stale = true;
    if (result.iterations >= options.max_iterations) break;
    if (!jacobian(q, slope, jac)) {
      result.status = LocalControlStatus::kPowerFlowFailed;
      return;
    }
    step_mvar = jac.partialPivLu().solve(-h);
    last_q = q;
    last_h = h;
    have_last = true;
    shrink = 1.0;
    ++result.iterations;
    for (int d = 0; d < m; ++d) q[d] = clamp(d, q[d] + step_mvar[d]);
  }
  result.status = LocalControlStatus::kNotConverged;
  result.residual_mvar = h.cwiseAbs().maxCoeff();
  result.q_mvar = q;
}

}  // namespace

struct LocalController::Impl {
  LocalControlOptions options;
  PowerFlow pf;
  SparseLu lu;
  detail::UnknownIndex index;
  Eigen::MatrixXd dx_dq;
  LocalControlResult result;
  std::vector<double> start;  // the last converged equilibrium (empty: none)

  Impl(const Network& network, const LocalControlOptions& o)
      : options(o), pf(network, o.power_flow), index(detail::IndexUnknowns(network)) {}

  const Network& net() const { return pf.network(); }

  // h(q) = q - f(v(q)) after one power flow at q (kept in *solved); false
  // when it fails.
  bool Evaluate(const Eigen::VectorXd& p_spec, const Eigen::VectorXd& q_base, const std::vector<double>& q,
                Eigen::VectorXd& h, Eigen::VectorXd& slope, const PowerFlowResult** solved) {
    const Network& n = net();
    const PowerFlowResult& r = pf.Solve(p_spec, QSpec(q_base, q));
    *solved = &r;
    ++result.power_flows;
    if (!r.converged()) return false;
    for (int d = 0; d < n.DeviceCount(); ++d) {
      const double v = r.vm_pu[n.devices[d].bus];
      result.v_pu[d] = v;
      h[d] = q[d] - LocalControlTarget(options, n.devices[d], v, &slope[d]);
    }
    return true;
  }

  const LocalControlResult& Solve(const Network& step) {
    const Network& n = net();
    const int m = n.DeviceCount();
    if (step.BusCount() != n.BusCount() || step.DeviceCount() != m) {
      throw InputError("local control: the step's network has " + std::to_string(step.BusCount()) +
                       " buses and " + std::to_string(step.DeviceCount()) + " devices, the controller's " +
                       std::to_string(n.BusCount()) + " and " + std::to_string(m));
    }
    for (size_t l = 0; l < step.branches.size() && l < n.branches.size(); ++l) {
      if (step.branches[l].in_service != n.branches[l].in_service) {
        throw InputError(
            "local control: branch " + std::to_string(l) + " is " +
            (step.branches[l].in_service ? "in service" : "open") +
            " in the step's network and not in the controller's (build a controller per topology)");
      }
    }
    result = LocalControlResult{};
    result.v_pu.assign(m, 0.0);
    // The injections without the devices' reactive power.
    Network no_q = step;
    for (Device& d : no_q.devices) d.q_mvar = 0.0;
    const BusInjections inj = SpecifiedInjections(no_q);
    const PowerFlowResult* solved = nullptr;
    const auto evaluate = [&](const std::vector<double>& q, Eigen::VectorXd& h, Eigen::VectorXd& slope) {
      return Evaluate(inj.p_pu, inj.q_pu, q, h, slope, &solved);
    };
    // dv/dq from the Jacobian at the power flow just solved.
    const auto jacobian = [&](const std::vector<double>&, const Eigen::VectorXd& slope,
                              Eigen::MatrixXd& jac) {
      if (!detail::SolveQSensitivity(pf, lu, index, solved->vm_pu, solved->va_rad, dx_dq)) return false;
      jac = Eigen::MatrixXd::Identity(m, m);
      for (int d = 0; d < m; ++d) {
        const int row = index.mag_pos[n.devices[d].bus];
        if (row < 0) continue;
        for (int e = 0; e < m; ++e) jac(d, e) -= slope[d] * dx_dq(row, e) / n.base_mva;
      }
      return true;
    };
    bool stale = false;  // dv/dq is taken afresh at every step here
    NewtonEquilibrium(n.devices, options,
                      start.size() == static_cast<size_t>(m) ? start : std::vector<double>(m, 0.0), evaluate,
                      jacobian, stale, result);
    if (result.status == LocalControlStatus::kConverged) start = result.q_mvar;
    if (result.status == LocalControlStatus::kPowerFlowFailed) pf.ResetToFlatStart();
    return result;
  }

  Eigen::VectorXd QSpec(const Eigen::VectorXd& q_base, const std::vector<double>& q) const {
    Eigen::VectorXd q_spec = q_base;
    for (int d = 0; d < net().DeviceCount(); ++d) q_spec[net().devices[d].bus] += q[d] / net().base_mva;
    return q_spec;
  }
};

// The equilibria on a three-phase feeder (Network::IsThreePhase), on the
// environment's own multiphase power flow (its evaluation solve, taps
// fixed). A device's voltage is the mean of its conductors' phase-to-ground
// magnitudes (pu), the positions the environment's voltage limits watch.
// dv/dq comes from finite differences (one power flow per device) and is
// kept from solve to solve while a full Newton step still cuts the residual
// tenfold (a chord method: the sensitivity changes little from one
// 15-minute step to the next); otherwise it is taken afresh.
class MultiphaseLocalControl {
 public:
  MultiphaseLocalControl(const Network& network, const Scenario& scenario, const LocalControlOptions& options)
      : net_(network), options_(options) {
    // The physics shares the network and the scenario for this object's
    // lifetime only (no copies: a scenario holds every step's loads).
    physics_ =
        detail::MakeMultiphasePhysics(std::shared_ptr<const Network>(&net_, [](const Network*) {}),
                                      std::shared_ptr<const Scenario>(&scenario, [](const Scenario*) {}),
                                      EnvironmentOptions{}, std::vector<double>(net_.DeviceCount(), 0.0));
    const ThreePhaseFeeder& f = *net_.three_phase;
    const MultiphasePowerFlow pf(f.network, f.power_flow);
    std::map<std::pair<int, int>, int> position_of;  // (bus, conductor) -> position
    for (size_t i = 0; i < f.position_node.size(); ++i) {
      const int k = f.position_node[i];
      position_of[{pf.NodeBus(k), pf.NodeConductor(k)}] = static_cast<int>(i);
    }
    const int m = net_.DeviceCount();
    positions_.resize(m);
    for (int d = 0; d < m; ++d) {
      const Terminal& t = f.network.loads[static_cast<size_t>(f.first_device_load + d)].terminal;
      for (const int c : t.conductors) {
        const auto it = position_of.find({t.bus, c});
        if (it != position_of.end()) positions_[d].push_back(it->second);
      }
      if (positions_[d].empty()) {
        throw InputError("local control: device " + std::to_string(d) + " has no phase node on feeder '" +
                         net_.name + "'");
      }
    }
    v_.assign(m, 0.0);
  }

  LocalControlResult Solve(int step) {
    const int m = net_.DeviceCount();
    LocalControlResult result;
    result.v_pu.assign(m, 0.0);
    const auto evaluate = [&](const std::vector<double>& q, Eigen::VectorXd& h, Eigen::VectorXd& slope) {
      if (!Voltages(step, q, v_, result)) return false;
      for (int d = 0; d < m; ++d)
        h[d] = q[d] - LocalControlTarget(options_, net_.devices[d], v_[d], &slope[d]);
      result.v_pu = v_;
      return true;
    };
    const auto jacobian = [&](const std::vector<double>& q, const Eigen::VectorXd& slope,
                              Eigen::MatrixXd& jac) {
      if (stale_ && !Sensitivity(step, q, result)) return false;
      jac = Eigen::MatrixXd::Identity(m, m);
      for (int d = 0; d < m; ++d) jac.row(d) -= slope[d] * dv_dq_.row(d);
      return true;
    };
    NewtonEquilibrium(net_.devices, options_, start_.empty() ? std::vector<double>(m, 0.0) : start_, evaluate,
                      jacobian, stale_, result);
    if (result.status == LocalControlStatus::kConverged) start_ = result.q_mvar;
    if (result.status == LocalControlStatus::kPowerFlowFailed) stale_ = true;
    return result;
  }

 private:
  // The devices' voltages at `step`'s loads with set-points q; false when
  // the power flow fails.
  bool Voltages(int step, const std::vector<double>& q, std::vector<double>& v, LocalControlResult& result) {
    const detail::SolveOutcome o = physics_->SolveEvaluation(step, q.data());
    ++result.power_flows;
    if (o.status != PowerFlowStatus::kConverged || o.vm_pu == nullptr) return false;
    for (size_t d = 0; d < positions_.size(); ++d) {
      double sum = 0.0;
      for (const int i : positions_[d]) sum += o.vm_pu[i];
      v[d] = sum / static_cast<double>(positions_[d].size());
    }
    return true;
  }

  // dv/dq at q by forward differences (v_ holds v(q)), each device moved by
  // a thousandth of its range, inwards at its bounds.
  bool Sensitivity(int step, const std::vector<double>& q, LocalControlResult& result) {
    const int m = net_.DeviceCount();
    dv_dq_.resize(m, m);
    std::vector<double> moved = q, v(m);
    for (int e = 0; e < m; ++e) {
      const Device& dev = net_.devices[e];
      double delta = 1e-3 * std::max(dev.q_max_mvar - dev.q_min_mvar, 1e-3);
      if (q[e] + delta > dev.q_max_mvar) delta = -delta;
      moved[e] = q[e] + delta;
      const bool ok = Voltages(step, moved, v, result);
      moved[e] = q[e];
      if (!ok) return false;
      for (int d = 0; d < m; ++d) dv_dq_(d, e) = (v[d] - v_[d]) / delta;
    }
    stale_ = false;
    return true;
  }

  const Network& net_;
  LocalControlOptions options_;
  std::unique_ptr<detail::EnvironmentPhysics> physics_;
  std::vector<std::vector<int>> positions_;  // each device's phase nodes' positions
  std::vector<double> start_;                // the last equilibrium (empty: none)
  std::vector<double> v_;                    // at the current iterate
  Eigen::MatrixXd dv_dq_;                    // pu per MVAr
  bool stale_ = true;                        // dv_dq_ must be taken afresh for the next Newton step
};

LocalController::LocalController(const Network& network, const LocalControlOptions& options) {
  if (network.IsThreePhase()) {
    throw InputError(
        "local control: a LocalController solves a balanced network's operating points; on the "
        "three-phase feeder '" +
        network.name + "' use SolveLocalControl");
  }
  options.Validate();
  ValidateNetwork(network, "local control network '" + network.name + "'");
  impl_ = std::make_unique<Impl>(network, options);
}
LocalController::~LocalController() = default;
LocalController::LocalController(LocalController&&) noexcept = default;
LocalController& LocalController::operator=(LocalController&&) noexcept = default;

const LocalControlResult& LocalController::Solve(const Network& step) { return impl_->Solve(step); }

LocalControlActions SolveLocalControl(const Network& network, const Scenario& scenario,
                                      const LocalControlOptions& options) {
  if (network.IsThreePhase()) {
    options.Validate();
    MultiphaseLocalControl controller(network, scenario, options);
    LocalControlActions a;
    a.num_steps = scenario.num_steps;
    a.num_devices = network.DeviceCount();
    a.q_mvar.reserve(static_cast<size_t>(a.num_steps) * a.num_devices);
    a.status.reserve(a.num_steps);
    for (int t = 0; t < scenario.num_steps; ++t) {
      const LocalControlResult r = controller.Solve(t);
      a.q_mvar.insert(a.q_mvar.end(), r.q_mvar.begin(), r.q_mvar.end());
      a.status.push_back(r.status);
      a.failed_steps += r.converged() ? 0 : 1;
      a.power_flows += r.power_flows;
    }
    return a;
  }
  int topology = scenario.TopologyOf(0);
  LocalController controller(WithTopology(network, scenario, topology), options);
  LocalControlActions a;
  a.num_steps = scenario.num_steps;
  a.num_devices = network.DeviceCount();
  a.q_mvar.reserve(static_cast<size_t>(a.num_steps) * a.num_devices);
  a.status.reserve(a.num_steps);
  Network step = network;
  for (int t = 0; t < scenario.num_steps; ++t) {
    ApplyScenarioStep(network, scenario, t, step);
    if (scenario.TopologyOf(t) != topology) {  // a controller of the day's topology
      topology = scenario.TopologyOf(t);
      controller = LocalController(step, options);
    }
    const LocalControlResult& r = controller.Solve(step);
    a.q_mvar.insert(a.q_mvar.end(), r.q_mvar.begin(), r.q_mvar.end());
    a.status.push_back(r.status);
    a.failed_steps += r.converged() ? 0 : 1;
    a.power_flows += r.power_flows;
  }
  return a;
}

}  // namespace vvc::grid
