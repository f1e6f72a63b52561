// The environment's physics on a three-phase feeder (grid/three_phase.h):
// the multiphase power flow, every phase node a position of the state.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "environment_physics.h"
#include "vvc/core/error.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid::detail {
namespace {

using core::InputError;

class MultiphasePhysics final : public EnvironmentPhysics {
 public:
  MultiphasePhysics(std::shared_ptr<const Network> network, std::shared_ptr<const Scenario> scenario,
                    const EnvironmentOptions& options)
      : net_(std::move(network)),
        feeder_(net_->three_phase),
        scenario_(std::move(scenario)),
        pf_options_(PowerFlowOptions(*feeder_, options)),
        pf_(feeder_->network, pf_options_),
        eval_pf_(feeder_->network, pf_options_) {
    if (options.safety_projection) {
      throw InputError("environment: the safety layer (safety.mode projection) needs a balanced feeder; '" +
                       net_->name + "' is a three-phase one");
    }
    // The balanced power flow's settings mean a P/Q mismatch and its
    // iteration limit; the multiphase one tests a relative current mismatch
    // with its own limits (grid/multiphase.h). Silently ignoring a setting a
    // user changed would be worse than refusing it.
    const grid::PowerFlowOptions balanced = EnvironmentOptions::DefaultPowerFlowOptions();
    if (options.power_flow.tolerance_pu != balanced.tolerance_pu ||
        options.power_flow.max_iterations != balanced.max_iterations) {
      char tolerance[32];
      std::snprintf(tolerance, sizeof tolerance, "%g", pf_options_.tolerance_amps);
      throw InputError(
          "environment: env.pf_tolerance_pu and env.pf_max_iterations set the balanced power flow; '" +
          net_->name +
          "' is a three-phase feeder, whose power flow keeps its own (a relative "
          "current mismatch of " +
          std::string(tolerance) + ", " + std::to_string(pf_options_.max_iterations) +
          " iterations): leave them at their defaults");
    }
    if (scenario_->HasTopology()) {
      throw InputError("environment: topology changes need a balanced feeder; '" + net_->name +
                       "' is a three-phase one");
    }
    n_ = net_->BusCount();
    m_ = net_->DeviceCount();
    std::vector<int> position_of(static_cast<size_t>(pf_.NodeCount()), -1);
    for (int i = 0; i < n_; ++i) position_of[static_cast<size_t>(feeder_->position_node[i])] = i;
    source_position_.assign(3, -1);
    for (int p = 0; p < 3; ++p) {
      const int node = pf_.SourceNodes()[static_cast<size_t>(p)];
      if (node >= 0) source_position_[p] = position_of[static_cast<size_t>(node)];
    }
    // Each connection: a load's share scaled by its node's multiplier, or a
    // device's share of its P and set-point.
    std::vector<int> device_connections(static_cast<size_t>(m_), 0);
    for (const MultiphasePowerFlow::ConnectionInfo& c : pf_.Connections()) {
      Link link;
      link.position = position_of[static_cast<size_t>(c.node)];
      link.device = c.load >= feeder_->first_device_load ? c.load - feeder_->first_device_load : -1;
      link.kw = c.kw;
      link.kvar = c.kvar;
      if (link.device >= 0) ++device_connections[static_cast<size_t>(link.device)];
      links_.push_back(link);
    }
    int k = 0;
    for (const Device& d : net_->devices) device_iber_.push_back(d.kind == DeviceKind::kIber ? k++ : -1);
    for (Link& l : links_) {
      if (l.device >= 0) l.share = 1.0 / device_connections[static_cast<size_t>(l.device)];
    }
    for (Buffers* b : {&trajectory_, &evaluation_}) {
      b->kw.assign(links_.size(), 0.0);
      b->kvar.assign(links_.size(), 0.0);
      b->vm.assign(static_cast<size_t>(n_), 0.0);
    }
    good_vm_.assign(static_cast<size_t>(n_), 1.0);
    drawn_kw_.assign(links_.size(), 0.0);
    drawn_kvar_.assign(links_.size(), 0.0);
    good_source_kw_.assign(3, 0.0);
    good_source_kvar_.assign(3, 0.0);
  }

  std::unique_ptr<EnvironmentPhysics> Clone() const override {
    auto copy = std::make_unique<MultiphasePhysics>(*this);
    return copy;
  }

  MultiphasePhysics(const MultiphasePhysics& o)
      : net_(o.net_),
        feeder_(o.feeder_),
        scenario_(o.scenario_),
        pf_options_(o.pf_options_),
        pf_(feeder_->network, pf_options_),
        eval_pf_(feeder_->network, pf_options_),
        n_(o.n_),
        m_(o.m_),
        links_(o.links_),
        device_iber_(o.device_iber_),
        source_position_(o.source_position_),
        trajectory_(o.trajectory_),
        evaluation_(o.evaluation_),
        drawn_kw_(o.drawn_kw_),
        drawn_kvar_(o.drawn_kvar_),
        good_vm_(o.good_vm_),
        good_source_kw_(o.good_source_kw_),
        good_source_kvar_(o.good_source_kvar_),
        good_vmin_(o.good_vmin_),
        good_vmax_(o.good_vmax_) {
    pf_.SetWarmStart(o.pf_.GetWarmStart());
    eval_pf_.SetWarmStart(o.eval_pf_.GetWarmStart());
  }

  int Positions() const override { return n_; }
  void UseTopologyOf(int) override {}
  bool HasLayer() const override { return false; }
  void Shield(int, double*, StepInfo&) override {}

  SolveOutcome SolveTrajectory(int step, const double* a, bool) override {
    const MultiphaseResult& r = SolveOn(pf_, step, a, trajectory_);
    last_ = &r;
    if (r.converged()) {
      good_vm_ = trajectory_.vm;
      for (int p = 0; p < 3; ++p) {
        good_source_kw_[p] = r.source_phase_kw[p];
        good_source_kvar_[p] = r.source_phase_kvar[p];
      }
      good_vmin_ = trajectory_.vmin;
      good_vmax_ = trajectory_.vmax;
    }
    return OutcomeOf(r, trajectory_);
  }

  SolveOutcome SolveEvaluation(int step, const double* a) override {
    return OutcomeOf(SolveOn(eval_pf_, step, a, evaluation_), evaluation_);
  }

  // P and Q of a position: what its connections inject (loads negative,
  // devices' output positive; at the solved voltages, the specified values
  // after a failed solve), plus the source's phase power at its nodes.
  void TakeAsState(const double*, double* s) override {
    const bool ok = last_ != nullptr && last_->converged();
    if (ok) pf_.DrawnPowers(drawn_kw_.data(), drawn_kvar_.data());
    const std::vector<double>& kw = ok ? drawn_kw_ : trajectory_.kw;
    const std::vector<double>& kvar = ok ? drawn_kvar_ : trajectory_.kvar;
    std::fill(s, s + 2 * n_, 0.0);
    for (size_t c = 0; c < links_.size(); ++c) {
      const int pos = links_[c].position;
      if (pos < 0) continue;
      s[pos] -= kw[c] / 1e3;
      s[n_ + pos] -= kvar[c] / 1e3;
    }
    for (int p = 0; p < 3; ++p) {
      const int pos = source_position_[p];
      if (pos < 0) continue;
      s[pos] += (ok ? last_->source_phase_kw[p] : good_source_kw_[p]) / 1e3;
      s[n_ + pos] += (ok ? last_->source_phase_kvar[p] : good_source_kvar_[p]) / 1e3;
    }
    const std::vector<double>& v = ok ? trajectory_.vm : good_vm_;
    std::copy(v.begin(), v.end(), s + 2 * n_);
  }

  void Save(core::RecordWriter& w) const override {
    w.Vector(good_vm_);
    w.Vector(good_source_kw_);
    w.Vector(good_source_kvar_);
    w.F64(good_vmin_);
    w.F64(good_vmax_);
    for (const MultiphasePowerFlow* pf : {&pf_, &eval_pf_}) {
      const MultiphasePowerFlow::WarmStart ws = pf->GetWarmStart();
      w.Bool(ws.valid);
      std::vector<double> parts;
      for (Eigen::Index i = 0; i < ws.x_pu.size(); ++i) {
        parts.push_back(ws.x_pu[i].real());
        parts.push_back(ws.x_pu[i].imag());
      }
      w.Vector(parts);
    }
  }

  void Load(core::RecordReader& r) override {
    std::vector<double> good_vm = r.Vector<double>(), skw = r.Vector<double>(), skvar = r.Vector<double>();
    if (static_cast<int>(good_vm.size()) != n_ || skw.size() != 3 || skvar.size() != 3)
      r.Fail("vectors of the wrong size");
    good_vm_ = std::move(good_vm);
    good_source_kw_ = std::move(skw);
    good_source_kvar_ = std::move(skvar);
    good_vmin_ = r.F64();
    good_vmax_ = r.F64();
    for (MultiphasePowerFlow* pf : {&pf_, &eval_pf_}) {
      MultiphasePowerFlow::WarmStart ws;
      ws.valid = r.Bool();
      const std::vector<double> parts = r.Vector<double>();
      if (ws.valid) {
        if (parts.size() != 2 * static_cast<size_t>(pf->NodeCount()))
          r.Fail("a warm start of the wrong size");
        ws.x_pu.resize(pf->NodeCount());
        for (int i = 0; i < pf->NodeCount(); ++i) ws.x_pu[i] = Complex(parts[2 * i], parts[2 * i + 1]);
      }
      pf->SetWarmStart(ws);
    }
  }

  void AfterLoad(PowerFlowStatus, const std::vector<double>&) override { last_ = nullptr; }

 private:
  struct Link {
    int position = -1;            // the state position of its node (-1: a neutral)
    int device = -1;              // the device it belongs to, -1 for a load
    double kw = 0.0, kvar = 0.0;  // a load's nominal share
    double share = 1.0;           // a device's share of its P and Q
  };

  // The feeder's own settings (taps fixed); the environment's warm-start choice.
  static MultiphasePowerFlowOptions PowerFlowOptions(const ThreePhaseFeeder& feeder,
                                                     const EnvironmentOptions& o) {
    MultiphasePowerFlowOptions p = feeder.power_flow;
    p.warm_start = o.power_flow.warm_start;
    return p;
  }

  // A solve's inputs and the positions' voltages it gave.
  struct Buffers {
    std::vector<double> kw, kvar;  // per connection
    std::vector<double> vm;        // per position, when converged
    double vmin = 1.0, vmax = 1.0;
  };

  // Solves step `step` with set-points `a` (MVAr) on `pf`, with `b`'s
  // buffers: its vm, vmin and vmax get the positions' voltages when it converged.
  const MultiphaseResult& SolveOn(MultiphasePowerFlow& pf, int step, const double* a, Buffers& b) {
    const Scenario& sc = *scenario_;
    const double* mult = &sc.load_multiplier[static_cast<size_t>(step) * sc.num_buses];
    const double* iber_p =
        sc.num_ibers > 0 ? &sc.iber_p_mw[static_cast<size_t>(step) * sc.num_ibers] : nullptr;
    for (size_t c = 0; c < links_.size(); ++c) {
      const Link& l = links_[c];
      if (l.device < 0) {
        const double k = l.position >= 0 ? mult[l.position] : 1.0;
        b.kw[c] = l.kw * k;
        b.kvar[c] = l.kvar * k;
      } else {
        const int iber = device_iber_[static_cast<size_t>(l.device)];
        b.kw[c] = iber >= 0 ? -iber_p[iber] * 1e3 * l.share : 0.0;
        b.kvar[c] = -a[l.device] * 1e3 * l.share;
      }
    }
    pf.SetConnectionPowers(b.kw.data(), b.kvar.data());
    const MultiphaseResult& r = pf.Solve();
    if (r.converged()) {
      b.vmin = HUGE_VAL;
      b.vmax = -HUGE_VAL;
      for (int i = 0; i < n_; ++i) {
        const double v = r.node_vm_pu[static_cast<size_t>(feeder_->position_node[i])];
        b.vm[i] = v;
        b.vmin = std::min(b.vmin, v);
        b.vmax = std::max(b.vmax, v);
      }
    }
    return r;
  }

  SolveOutcome OutcomeOf(const MultiphaseResult& r, const Buffers& b) const {
    SolveOutcome o;
    o.status = r.status;
    o.iterations = r.iterations;
    if (!r.converged()) {
      o.vmin_pu = good_vmin_;
      o.vmax_pu = good_vmax_;
      return o;
    }
    o.loss_mw = r.loss_kw / 1e3;
    o.vm_pu = b.vm.data();
    o.vmin_pu = b.vmin;
    o.vmax_pu = b.vmax;
    return o;
  }

  std::shared_ptr<const Network> net_;
  std::shared_ptr<const ThreePhaseFeeder> feeder_;
  std::shared_ptr<const Scenario> scenario_;
  MultiphasePowerFlowOptions pf_options_;
  MultiphasePowerFlow pf_;                  // the trajectory (reward and state solves)
  MultiphasePowerFlow eval_pf_;             // Evaluate only
  const MultiphaseResult* last_ = nullptr;  // pf_'s last solve
  int n_ = 0, m_ = 0;
  std::vector<Link> links_;                    // one per power-flow connection
  std::vector<int> device_iber_;               // IB-ER column of device d, -1 for an SVC
  std::vector<int> source_position_;           // the source's three nodes' positions
  Buffers trajectory_, evaluation_;            // the two power flows' last inputs and voltages
  std::vector<double> drawn_kw_, drawn_kvar_;  // TakeAsState's scratch
  std::vector<double> good_vm_;                // of the last converged trajectory solve
  std::vector<double> good_source_kw_, good_source_kvar_;
  double good_vmin_ = 1.0, good_vmax_ = 1.0;
};

}  // namespace

std::unique_ptr<EnvironmentPhysics> MakeMultiphasePhysics(std::shared_ptr<const Network> network,
                                                          std::shared_ptr<const Scenario> scenario,
                                                          const EnvironmentOptions& options,
                                                          const std::vector<double>&) {
  return std::make_unique<MultiphasePhysics>(std::move(network), std::move(scenario), options);
}

}  // namespace vvc::grid::detail
