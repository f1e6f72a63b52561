#include "vvc/grid/environment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "environment_physics.h"
#include "q_sensitivity.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/sparse_lu.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid {
namespace {

using core::InputError;

// Sensitivity of the Newton unknowns to each device's reactive injection at
// the nominal operating point (see Environment::Impl::Predict).
struct QSensitivity {
  Eigen::MatrixXd dx_dq;     // unknowns x devices, per unit of injected Q
  std::vector<int> ang_pos;  // Newton unknown of each bus's angle, -1 if none
  std::vector<int> mag_pos;  // Newton unknown of each bus's magnitude, -1 if none
};

// Builds the sensitivity from the Jacobian of the nominal case (nominal
// loads, the initial set-points, IB-ERs at p_mw of the network). Returns null
// when that case does not converge or the Jacobian is singular: the
// environment then simply warm-starts from the previous solution.
std::shared_ptr<const QSensitivity> BuildQSensitivity(const Network& net, const std::vector<double>& action,
                                                      const PowerFlowOptions& options) {
  Network nominal = net;
  for (int d = 0; d < nominal.DeviceCount(); ++d) nominal.devices[d].q_mvar = action[d];
  PowerFlow pf(nominal, options);
  const PowerFlowResult& r = pf.Solve();
  if (!r.converged()) return nullptr;
  auto out = std::make_shared<QSensitivity>();
  const detail::UnknownIndex index = detail::IndexUnknowns(net);
  out->ang_pos = index.ang_pos;
  out->mag_pos = index.mag_pos;
  SparseLu lu;
  if (!detail::SolveQSensitivity(pf, lu, index, r.vm_pu, r.va_rad, out->dx_dq)) return nullptr;
  return out;
}

// The sensitivity of each topology the scenario has ([k + 1] for topology k;
// [0], the network's own, without a topology). Shared by clones.
struct Sensitivities {
  std::vector<std::shared_ptr<const QSensitivity>> of;
};

std::shared_ptr<const Sensitivities> BuildSensitivities(const Network& net, const Scenario& scenario,
                                                        const std::vector<double>& action,
                                                        const PowerFlowOptions& options) {
  auto out = std::make_shared<Sensitivities>();
  out->of.resize(static_cast<size_t>(scenario.NumTopologies()) + 1);
  if (!scenario.HasTopology()) {
    out->of[0] = BuildQSensitivity(net, action, options);
    return out;
  }
  for (int k = 0; k < scenario.NumTopologies(); ++k)
    out->of[static_cast<size_t>(k) + 1] = BuildQSensitivity(WithTopology(net, scenario, k), action, options);
  return out;
}

}  // namespace

// Clips each device's set-point into [lo, hi].
void ClipToBounds(const std::vector<double>& lo, const std::vector<double>& hi, const double* in,
                  double* out) {
  for (size_t i = 0; i < lo.size(); ++i) out[i] = std::clamp(in[i], lo[i], hi[i]);
}

PowerFlowOptions EnvironmentOptions::DefaultPowerFlowOptions() { return PowerFlowOptions::Stepping(); }

void EnvironmentOptions::Validate() const {
  if (!(cv >= 0.0) || !std::isfinite(cv))
    throw InputError("environment cv must be >= 0, got " + std::to_string(cv));
  if (!(violation_tolerance_pu >= 0.0 && violation_tolerance_pu < 0.01)) {
    throw InputError("environment violation_tolerance_pu must be in [0, 0.01), got " +
                     std::to_string(violation_tolerance_pu));
  }
  if (!(v_min_pu > 0.0 && v_min_pu < v_max_pu) || !std::isfinite(v_max_pu)) {
    throw InputError("environment needs 0 < v_min_pu < v_max_pu, got " + std::to_string(v_min_pu) + ", " +
                     std::to_string(v_max_pu));
  }
  if (!(state_power_scale_mva > 0.0) || !std::isfinite(state_power_scale_mva)) {
    throw InputError("environment state_power_scale_mva must be > 0, got " +
                     std::to_string(state_power_scale_mva));
  }
  if (episode_steps < 1) {
    throw InputError("environment episode_steps must be >= 1, got " + std::to_string(episode_steps));
  }
  if (!(failure_violation_pu_per_bus >= 0.0) || !std::isfinite(failure_violation_pu_per_bus)) {
    throw InputError("environment failure_violation_pu_per_bus must be >= 0, got " +
                     std::to_string(failure_violation_pu_per_bus));
  }
  for (double v : initial_action_mvar) {
    if (!std::isfinite(v)) throw InputError("environment initial_action_mvar holds a non-finite value");
  }
  power_flow.Validate();
  LayerOptions().Validate();
}

SafetyLayerOptions EnvironmentOptions::LayerOptions() const {
  SafetyLayerOptions o;
  o.v_min_pu = v_min_pu;
  o.v_max_pu = v_max_pu;
  o.tolerance_pu = violation_tolerance_pu;
  o.margin_pu = safety_margin_pu;
  o.max_linearisations = safety_max_linearisations;
  o.power_flow = power_flow;
  o.power_flow.compute_branch_flows = false;
  return o;
}

namespace detail {
namespace {

// The balanced power flow behind the environment.
class BalancedPhysics final : public EnvironmentPhysics {
 public:
  BalancedPhysics(std::shared_ptr<const Network> network, std::shared_ptr<const Scenario> sc,
                  const EnvironmentOptions& opts, const std::vector<double>& initial_action,
                  std::shared_ptr<const Sensitivities> shared_sensitivities)
      : net_(std::move(network)),
        scenario_(std::move(sc)),
        options_(opts),
        pf_(*net_, options_.power_flow),
        eval_pf_(*net_, options_.power_flow) {
    const Network& net = *net_;
    n_ = net.BusCount();
    m_ = net.DeviceCount();
    slack_ = net.SlackBus();
    base_mva_ = net.base_mva;
    load_p_pu_.resize(n_);
    load_q_pu_.resize(n_);
    fixed_p_pu_.assign(n_, 0.0);
    fixed_q_pu_.assign(n_, 0.0);
    for (int i = 0; i < n_; ++i) {
      load_p_pu_[i] = net.buses[i].pd_mw / base_mva_;
      load_q_pu_[i] = net.buses[i].qd_mvar / base_mva_;
    }
    for (const Generator& g : net.generators) {
      if (!g.in_service || net.buses[g.bus].type == BusType::kSlack) continue;
      fixed_p_pu_[g.bus] += g.pg_mw / base_mva_;
      fixed_q_pu_[g.bus] += g.qg_mvar / base_mva_;
    }
    int k = 0;
    for (const Device& d : net.devices) {
      device_bus_.push_back(d.bus);
      device_iber_.push_back(d.kind == DeviceKind::kIber ? k++ : -1);
    }
    p_spec_.resize(n_);
    q_spec_.resize(n_);
    eval_p_spec_.resize(n_);
    eval_q_spec_.resize(n_);
    good_vm_.resize(n_);
    for (int i = 0; i < n_; ++i) good_vm_[i] = net.buses[i].type == BusType::kPQ ? 1.0 : net.buses[i].vm_pu;
    state_vm_.resize(n_);
    state_va_.resize(n_);
    state_action_ = initial_action;
    predicted_.vm_pu.resize(n_);
    predicted_.va_rad.resize(n_);
    sensitivities_ = shared_sensitivities
                         ? std::move(shared_sensitivities)
                         : BuildSensitivities(net, *scenario_, initial_action, options_.power_flow);
    sensitivity_ = sensitivities_->of[0].get();
    if (options_.safety_projection) {
      layer_ = std::make_unique<SafetyLayer>(net, options_.LayerOptions());
      layer_p_.resize(n_);
      layer_q_.resize(n_);
      zero_action_.assign(m_, 0.0);
      safe_action_.assign(m_, 0.0);
    }
  }

  std::unique_ptr<EnvironmentPhysics> Clone() const override {
    auto copy = std::make_unique<BalancedPhysics>(net_, scenario_, options_, state_action_, sensitivities_);
    copy->UseTopology(topology_);
    copy->good_vm_ = good_vm_;
    copy->good_slack_p_mw_ = good_slack_p_mw_;
    copy->good_slack_q_mvar_ = good_slack_q_mvar_;
    copy->good_vmin_ = good_vmin_;
    copy->good_vmax_ = good_vmax_;
    copy->state_vm_ = state_vm_;
    copy->state_va_ = state_va_;
    copy->state_action_ = state_action_;
    copy->state_solution_valid_ = state_solution_valid_;
    copy->pf_.SetWarmStart(pf_.GetWarmStart());
    copy->eval_pf_.SetWarmStart(eval_pf_.GetWarmStart());
    return copy;
  }

  int Positions() const override { return n_; }

  // Rebuilds the power flows and the safety layer on step `step`'s topology
  // when it is another one (at most once a day: the only allocation of a
  // Step then). The warm starts carry over: the voltages of a neighbouring
  // topology are a good start.
  void UseTopologyOf(int step) override { UseTopology(scenario_->TopologyOf(step)); }

  bool HasLayer() const override { return layer_ != nullptr; }

  // Passes the clipped action `a` (m values, MVAr) through the safety layer
  // at step `step`'s loads, in place; says what it did in `info`. The layer's
  // first power flow starts where the reward solve would (Predict), so its
  // answer depends only on what a checkpoint holds.
  void Shield(int step, double* a, StepInfo& info) override {
    const auto begin = std::chrono::steady_clock::now();
    Specify(step, zero_action_.data(), layer_p_, layer_q_);
    PowerFlow::WarmStart none;
    layer_->SetOperatingPoint(layer_p_, layer_q_, PredictStart(a) ? predicted_ : none);
    const SafetyReport report = layer_->Project(a, safe_action_.data());
    std::copy(safe_action_.begin(), safe_action_.end(), a);
    info.safety_status = report.status;
    info.correction_mvar = report.correction_mvar;
    info.proposal_violation_pu =
        report.proposal_converged ? report.proposal_violation_pu : options_.failure_violation_pu_per_bus * n_;
    info.safety_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  }

  SolveOutcome SolveTrajectory(int step, const double* a, bool predict) override {
    Specify(step, a, p_spec_, q_spec_);
    if (predict) Predict(pf_, a);
    const PowerFlowResult& r = pf_.Solve(p_spec_, q_spec_);
    last_ = &r;
    if (r.converged()) RememberGood(r);
    return OutcomeOf(r);
  }

  SolveOutcome SolveEvaluation(int step, const double* a) override {
    Specify(step, a, eval_p_spec_, eval_q_spec_);
    Predict(eval_pf_, a);
    return OutcomeOf(eval_pf_.Solve(eval_p_spec_, eval_q_spec_));
  }

  void TakeAsState(const double* a, double* s) override {
    const PowerFlowResult& r = *last_;
    RememberStateSolution(r, a);
    if (r.converged()) {
      for (int i = 0; i < n_; ++i) {
        s[i] = r.p_mw[i];
        s[n_ + i] = r.q_mvar[i];
        s[2 * n_ + i] = r.vm_pu[i];
      }
      return;
    }
    for (int i = 0; i < n_; ++i) {
      s[i] = p_spec_[i] * base_mva_;
      s[n_ + i] = q_spec_[i] * base_mva_;
      s[2 * n_ + i] = good_vm_[i];
    }
    s[slack_] = good_slack_p_mw_;
    s[n_ + slack_] = good_slack_q_mvar_;
  }

  void Save(core::RecordWriter& w) const override {
    w.Array(good_vm_.data(), static_cast<size_t>(good_vm_.size()));
    w.F64(good_slack_p_mw_);
    w.F64(good_slack_q_mvar_);
    w.F64(good_vmin_);
    w.F64(good_vmax_);
    for (const PowerFlow* pf : {&pf_, &eval_pf_}) {
      const PowerFlow::WarmStart ws = pf->GetWarmStart();
      w.Bool(ws.valid);
      w.Array(ws.vm_pu.data(), static_cast<size_t>(ws.vm_pu.size()));
      w.Array(ws.va_rad.data(), static_cast<size_t>(ws.va_rad.size()));
    }
  }

  void Load(core::RecordReader& r) override {
    Eigen::VectorXd good_vm = ReadVector(r);
    if (good_vm.size() != n_) r.Fail("vectors of the wrong size");
    good_vm_ = std::move(good_vm);
    good_slack_p_mw_ = r.F64();
    good_slack_q_mvar_ = r.F64();
    good_vmin_ = r.F64();
    good_vmax_ = r.F64();
    for (PowerFlow* pf : {&pf_, &eval_pf_}) {
      PowerFlow::WarmStart ws;
      ws.valid = r.Bool();
      ws.vm_pu = ReadVector(r);
      ws.va_rad = ReadVector(r);
      pf->SetWarmStart(ws);
    }
  }

  // The trajectory's power flow last solved the current state (when that
  // converged): its warm start is the state solution the predictor moves from.
  void AfterLoad(PowerFlowStatus state_status, const std::vector<double>& action) override {
    const PowerFlow::WarmStart ws = pf_.GetWarmStart();
    state_solution_valid_ = state_status == PowerFlowStatus::kConverged && ws.valid;
    if (state_solution_valid_) {
      state_vm_ = ws.vm_pu;
      state_va_ = ws.va_rad;
    }
    state_action_ = action;
  }

 private:
  static Eigen::VectorXd ReadVector(core::RecordReader& r) {
    const std::vector<double> v = r.Vector<double>();
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }

  void UseTopology(int k) {
    if (k == topology_) return;
    const Network topo = WithTopology(*net_, *scenario_, k);
    const PowerFlow::WarmStart start = pf_.GetWarmStart(), eval_start = eval_pf_.GetWarmStart();
    pf_ = PowerFlow(topo, options_.power_flow);
    eval_pf_ = PowerFlow(topo, options_.power_flow);
    pf_.SetWarmStart(start);
    eval_pf_.SetWarmStart(eval_start);
    if (layer_) layer_ = std::make_unique<SafetyLayer>(topo, options_.LayerOptions());
    sensitivity_ = sensitivities_->of[static_cast<size_t>(k) + 1].get();
    topology_ = k;
  }

  SolveOutcome OutcomeOf(const PowerFlowResult& r) const {
    SolveOutcome o;
    o.status = r.status;
    o.iterations = r.iterations;
    if (!r.converged()) {
      o.vmin_pu = good_vmin_;
      o.vmax_pu = good_vmax_;
      return o;
    }
    o.loss_mw = r.loss_mw;
    o.vm_pu = r.vm_pu.data();
    o.vmin_pu = r.vmin_pu;
    o.vmax_pu = r.vmax_pu;
    return o;
  }

  // Starts `target` (the trajectory's or the evaluation's power flow) for a
  // solve of the current step's loads with set-points `a`: from the last
  // state solution (same loads, set-points state_action) moved by the
  // first-order change dx = (dx/dq) (a - state_action) / base. A good start
  // saves about one Newton iteration on a large change of set-points.
  // Without a converged state solution or a sensitivity, `target` keeps its
  // own warm start.
  void Predict(PowerFlow& target, const double* a) {
    if (PredictStart(a)) target.SetWarmStart(predicted_);
  }

  // The start Predict hands on, in `predicted_`; false when there is none.
  bool PredictStart(const double* a) {
    if (!sensitivity_ || !state_solution_valid_) return false;
    predicted_.vm_pu = state_vm_;
    predicted_.va_rad = state_va_;
    const QSensitivity& q = *sensitivity_;
    for (int d = 0; d < m_; ++d) {
      const double dq = (a[d] - state_action_[d]) / base_mva_;
      if (dq == 0.0) continue;
      const double* col = q.dx_dq.col(d).data();
      for (int i = 0; i < n_; ++i) {
        if (q.ang_pos[i] >= 0) predicted_.va_rad[i] += col[q.ang_pos[i]] * dq;
        if (q.mag_pos[i] >= 0) predicted_.vm_pu[i] += col[q.mag_pos[i]] * dq;
      }
    }
    predicted_.valid = true;
    return true;
  }

  // Records the solve behind the current state (for Predict).
  void RememberStateSolution(const PowerFlowResult& r, const double* a) {
    state_solution_valid_ = r.converged();
    if (state_solution_valid_) {
      state_vm_ = r.vm_pu;
      state_va_ = r.va_rad;
    }
    std::copy(a, a + m_, state_action_.begin());
  }

  // Specified injections of step `step` with device set-points `a`.
  void Specify(int step, const double* a, Eigen::VectorXd& p, Eigen::VectorXd& q) const {
    const Scenario& sc = *scenario_;
    const double* mult = &sc.load_multiplier[static_cast<size_t>(step) * sc.num_buses];
    for (int i = 0; i < n_; ++i) {
      p[i] = fixed_p_pu_[i] - load_p_pu_[i] * mult[i];
      q[i] = fixed_q_pu_[i] - load_q_pu_[i] * mult[i];
    }
    const double* iber_p =
        sc.num_ibers > 0 ? &sc.iber_p_mw[static_cast<size_t>(step) * sc.num_ibers] : nullptr;
    for (int d = 0; d < m_; ++d) {
      const int bus = device_bus_[d];
      if (device_iber_[d] >= 0) p[bus] += iber_p[device_iber_[d]] / base_mva_;
      q[bus] += a[d] / base_mva_;
    }
  }

  void RememberGood(const PowerFlowResult& r) {
    good_vm_ = r.vm_pu;
    good_slack_p_mw_ = r.p_mw[slack_];
    good_slack_q_mvar_ = r.q_mvar[slack_];
    good_vmin_ = r.vmin_pu;
    good_vmax_ = r.vmax_pu;
  }

  std::shared_ptr<const Network> net_;
  std::shared_ptr<const Scenario> scenario_;
  EnvironmentOptions options_;
  PowerFlow pf_;                           // the trajectory (reward and state solves)
  PowerFlow eval_pf_;                      // Evaluate only
  const PowerFlowResult* last_ = nullptr;  // pf_'s last solve (TakeAsState)
  int n_ = 0, m_ = 0, slack_ = 0;
  double base_mva_ = 1.0;
  std::vector<double> load_p_pu_, load_q_pu_;    // nominal loads, pu
  std::vector<double> fixed_p_pu_, fixed_q_pu_;  // non-slack generators, pu
  std::vector<int> device_bus_;
  std::vector<int> device_iber_;  // IB-ER column of device d, -1 for an SVC
  // The topology the power flows and the layer are built on (-1: the
  // network's own; always the current step's).
  int topology_ = -1;
  Eigen::VectorXd p_spec_, q_spec_;
  Eigen::VectorXd eval_p_spec_, eval_q_spec_;
  Eigen::VectorXd good_vm_;  // last converged voltages
  double good_slack_p_mw_ = 0.0, good_slack_q_mvar_ = 0.0;
  double good_vmin_ = 1.0, good_vmax_ = 1.0;
  // Warm-start predictor: the solution of the last state solve, its set-points.
  std::shared_ptr<const Sensitivities> sensitivities_;
  const QSensitivity* sensitivity_ = nullptr;  // the current topology's (null: none)
  Eigen::VectorXd state_vm_, state_va_;
  std::vector<double> state_action_;
  bool state_solution_valid_ = false;
  PowerFlow::WarmStart predicted_;  // preallocated start handed to SetWarmStart
  // The safety layer (null without safety_projection) and its scratch.
  std::unique_ptr<SafetyLayer> layer_;
  Eigen::VectorXd layer_p_, layer_q_;
  std::vector<double> zero_action_, safe_action_;
};

}  // namespace
}  // namespace detail

struct Environment::Impl {
  std::shared_ptr<const Network> net;
  std::shared_ptr<const Scenario> scenario;
  EnvironmentOptions options;
  std::vector<double> action_lo, action_hi;  // device bounds, MVAr
  int n = 0, m = 0;
  std::vector<double> qc_scale;  // normalisation of Qc
  std::vector<double> initial_action;
  // The branches the state reports (topology_in_state).
  std::vector<int> reported_branches;
  std::unique_ptr<detail::EnvironmentPhysics> physics;

  // Dynamic state.
  int t = 0;
  int episode_step = 0;
  bool scenario_ended = false;  // the last step of the scenario was taken
  std::vector<double> action;
  std::vector<double> state;
  PowerFlowStatus state_status = PowerFlowStatus::kConverged;
  std::vector<double> scratch_action;

  // Everything but the physics (Environment's constructor and Clone give it).
  Impl(std::shared_ptr<const Network> network, std::shared_ptr<const Scenario> sc,
       const EnvironmentOptions& opts)
      : net(std::move(network)), scenario(std::move(sc)), options(opts) {
    options.Validate();
    options.power_flow.compute_branch_flows = false;
    if (!scenario) throw InputError("environment: no scenario");
    ValidateScenario(*scenario, *net, "environment scenario");
    n = net->BusCount();
    m = net->DeviceCount();
    if (m == 0) throw InputError("environment: network '" + net->name + "' has no controllable devices");
    for (const Device& d : net->devices) {
      if (!std::isfinite(d.q_min_mvar) || !std::isfinite(d.q_max_mvar) || d.q_min_mvar > d.q_max_mvar) {
        throw InputError("environment: device " + std::to_string(action_lo.size()) + " has bounds [" +
                         std::to_string(d.q_min_mvar) + ", " + std::to_string(d.q_max_mvar) + "] MVAr");
      }
      action_lo.push_back(d.q_min_mvar);
      action_hi.push_back(d.q_max_mvar);
      const double s = std::max(std::fabs(d.q_min_mvar), std::fabs(d.q_max_mvar));
      qc_scale.push_back(s > 0.0 ? s : 1.0);
    }
    if (!options.initial_action_mvar.empty() && static_cast<int>(options.initial_action_mvar.size()) != m) {
      throw InputError("environment initial_action_mvar has " +
                       std::to_string(options.initial_action_mvar.size()) + " values, the network has " +
                       std::to_string(m) + " devices");
    }
    initial_action.assign(m, 0.0);
    if (!options.initial_action_mvar.empty()) initial_action = options.initial_action_mvar;
    ClipToBounds(action_lo, action_hi, initial_action.data(), initial_action.data());
    action = initial_action;
    scratch_action.assign(m, 0.0);
    if (options.topology_in_state) reported_branches = SwitchedBranches(*net, *scenario);
    state.assign(3 * n + m + reported_branches.size(), 0.0);
  }

  void MakePhysics() {
    if (net->IsThreePhase()) {
      physics = detail::MakeMultiphasePhysics(net, scenario, options, initial_action);
    } else {
      physics = std::make_unique<detail::BalancedPhysics>(net, scenario, options, initial_action, nullptr);
    }
  }

  // The state after a trajectory solve with set-points `a`: P, Q, V from
  // the physics, then Qc, the reported branches, the normalisation.
  void FillState(const double* a) {
    double* s = state.data();
    physics->TakeAsState(a, s);
    for (int d = 0; d < m; ++d) s[3 * n + d] = a[d];
    const int topology = scenario->TopologyOf(t);
    for (size_t j = 0; j < reported_branches.size(); ++j) {
      s[3 * n + m + j] =
          topology < 0 || scenario->BranchInService(topology, reported_branches[j]) ? 1.0 : 0.0;
    }
    if (options.normalize_state) {
      const double inv = 1.0 / options.state_power_scale_mva;
      for (int i = 0; i < 2 * n; ++i) s[i] *= inv;
      for (int i = 0; i < n; ++i) s[2 * n + i] = (s[2 * n + i] - 1.0) / 0.05;
      for (int d = 0; d < m; ++d) s[3 * n + d] /= qc_scale[d];
    }
  }

  // Step's reward after the layer (see the header): the proposal's own
  // violation is charged when the layer moved it.
  static bool Moved(SafetyStatus s) {
    return s != SafetyStatus::kSafe && s != SafetyStatus::kPowerFlowFailed;
  }

  // Reward and info of a solve at step `step`; `shield` holds what the
  // safety layer did before it.
  StepInfo Outcome(const detail::SolveOutcome& r, int step, const StepInfo& shield) const {
    StepInfo info = shield;
    info.step = step;
    info.pf_status = r.status;
    info.pf_iterations = r.iterations;
    info.vmin_pu = r.vmin_pu;
    info.vmax_pu = r.vmax_pu;
    const bool layer = physics->HasLayer();
    if (r.status != PowerFlowStatus::kConverged) {
      info.violation_pu = options.failure_violation_pu_per_bus * n;
      info.violated = true;
      info.loss_mw = 0.0;
      info.reward = -options.cv * info.violation_pu;
      if (!layer) info.proposal_violation_pu = info.violation_pu;
      return info;
    }
    double violation = 0.0;
    bool violated = false;
    for (int i = 0; i < n; ++i) {
      const double v = r.vm_pu[i];
      const double over = std::max(v - options.v_max_pu, 0.0) + std::max(options.v_min_pu - v, 0.0);
      violation += over;
      violated = violated || over > options.violation_tolerance_pu;
    }
    info.loss_mw = r.loss_mw;
    info.violation_pu = violation;
    info.violated = violated;
    info.reward = -r.loss_mw - options.cv * violation;
    if (!layer) info.proposal_violation_pu = violation;
    return info;
  }

  void SolveState() {
    physics->UseTopologyOf(t);
    state_status = physics->SolveTrajectory(t, action.data(), /*predict=*/false).status;
    FillState(action.data());
  }

  void Reset(int start_step) {
    if (start_step < 0 || start_step >= scenario->num_steps) {
      throw InputError("environment Reset: step " + std::to_string(start_step) +
                       " is outside the scenario [0, " + std::to_string(scenario->num_steps) + ")");
    }
    t = start_step;
    episode_step = 0;
    scenario_ended = false;
    action = initial_action;
    SolveState();
  }

  void CheckFinite(const double* a_in) const {
    for (int d = 0; d < m; ++d) {
      if (!std::isfinite(a_in[d]))
        throw InputError("environment: non-finite action for device " + std::to_string(d));
    }
  }

  StepInfo Step(const double* a_in) {
    CheckFinite(a_in);
    if (scenario_ended) {
      throw InputError("environment: the scenario ended at step " + std::to_string(t) + "; call Reset");
    }
    ClipToBounds(action_lo, action_hi, a_in, action.data());
    StepInfo shield;
    if (physics->HasLayer()) physics->Shield(t, action.data(), shield);
    // Reward: step t's loads with the new action.
    const detail::SolveOutcome r = physics->SolveTrajectory(t, action.data(), /*predict=*/true);
    StepInfo info = Outcome(r, t, shield);
    if (Moved(info.safety_status)) info.reward -= options.cv * info.proposal_violation_pu;
    if (episode_step >= options.episode_steps) episode_step = 0;  // continuing past an episode's end
    ++episode_step;
    info.done = episode_step >= options.episode_steps;
    if (t + 1 < scenario->num_steps) {
      ++t;
      SolveState();
      info.next_pf_status = state_status;
    } else {
      state_status = r.status;
      FillState(action.data());
      info.next_pf_status = r.status;
      info.done = true;
      scenario_ended = true;
    }
    return info;
  }

  StepInfo Evaluate(const double* a_in) {
    CheckFinite(a_in);
    ClipToBounds(action_lo, action_hi, a_in, scratch_action.data());
    StepInfo shield;
    if (physics->HasLayer()) physics->Shield(t, scratch_action.data(), shield);
    return Outcome(physics->SolveEvaluation(t, scratch_action.data()), t, shield);
  }
};

Environment::Environment(const Network& network, std::shared_ptr<const Scenario> scenario,
                         const EnvironmentOptions& options)
    : impl_(std::make_unique<Impl>(std::make_shared<const Network>(network), std::move(scenario), options)) {
  impl_->MakePhysics();
  impl_->Reset(0);
}

Environment::Environment(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Environment::~Environment() = default;
Environment::Environment(Environment&&) noexcept = default;
Environment& Environment::operator=(Environment&&) noexcept = default;

Environment Environment::Clone() const {
  const Impl& a = *impl_;
  auto copy = std::make_unique<Impl>(a.net, a.scenario, a.options);
  copy->physics = a.physics->Clone();
  copy->t = a.t;
  copy->episode_step = a.episode_step;
  copy->scenario_ended = a.scenario_ended;
  copy->action = a.action;
  copy->state = a.state;
  copy->state_status = a.state_status;
  return Environment(std::move(copy));
}

Environment Environment::WithOptions(const EnvironmentOptions& options) const {
  return Environment(*impl_->net, impl_->scenario, options);
}

int Environment::BusCount() const { return impl_->n; }
int Environment::ActionDim() const { return impl_->m; }
int Environment::StateDim() const { return static_cast<int>(impl_->state.size()); }

std::vector<std::string> Environment::StateNames() const {
  std::vector<std::string> names;
  const int n = impl_->n, m = impl_->m;
  const ThreePhaseFeeder* feeder = impl_->net->three_phase.get();
  for (const char* prefix : {"p_mw", "q_mvar", "vm_pu"}) {
    for (int i = 0; i < n; ++i) {
      const std::string at = feeder ? feeder->position_names[static_cast<size_t>(i)] : std::to_string(i);
      names.push_back(std::string(prefix) + "[" + at + "]");
    }
  }
  for (int d = 0; d < m; ++d) names.push_back("qc_mvar[" + std::to_string(d) + "]");
  for (const int l : impl_->reported_branches) names.push_back("closed[" + std::to_string(l) + "]");
  return names;
}

const std::vector<double>& Environment::action_low_mvar() const { return impl_->action_lo; }
const std::vector<double>& Environment::action_high_mvar() const { return impl_->action_hi; }
void Environment::Reset(int start_step) { impl_->Reset(start_step); }
int Environment::step() const { return impl_->t; }
int Environment::episode_step() const { return impl_->episode_step; }
const std::vector<double>& Environment::state() const { return impl_->state; }
const std::vector<double>& Environment::applied_action() const { return impl_->action; }
PowerFlowStatus Environment::state_status() const { return impl_->state_status; }

StepInfo Environment::Step(const double* action_mvar) { return impl_->Step(action_mvar); }
StepInfo Environment::Evaluate(const double* action_mvar) { return impl_->Evaluate(action_mvar); }

const Network& Environment::network() const { return *impl_->net; }
const Scenario& Environment::scenario() const { return *impl_->scenario; }
std::shared_ptr<const Scenario> Environment::shared_scenario() const { return impl_->scenario; }
const EnvironmentOptions& Environment::options() const { return impl_->options; }

std::string Environment::SaveState() const {
  const Impl& a = *impl_;
  core::RecordWriter w;
  w.I32(a.n);
  w.I32(a.m);
  w.I32(a.t);
  w.I32(a.episode_step);
  w.Bool(a.scenario_ended);
  w.I32(static_cast<std::int32_t>(a.state_status));
  w.Vector(a.action);
  w.Vector(a.state);
  a.physics->Save(w);
  return w.Take();
}

void Environment::LoadState(const std::string& bytes) {
  Impl& a = *impl_;
  core::RecordReader r(bytes, "environment state");
  if (r.I32() != a.n || r.I32() != a.m) r.Fail("saved for another network");
  const int t = r.I32();
  if (t < 0 || t >= a.scenario->num_steps) r.Fail("a step outside the scenario");
  a.t = t;
  a.physics->UseTopologyOf(t);
  a.episode_step = r.I32();
  a.scenario_ended = r.Bool();
  a.state_status = static_cast<PowerFlowStatus>(r.I32());
  std::vector<double> action = r.Vector<double>(), state = r.Vector<double>();
  if (static_cast<int>(action.size()) != a.m || state.size() != a.state.size())
    r.Fail("vectors of the wrong size");
  a.action = std::move(action);
  a.state = std::move(state);
  a.physics->Load(r);
  r.ExpectEnd();
  a.physics->AfterLoad(a.state_status, a.action);
}

}  // namespace vvc::grid
