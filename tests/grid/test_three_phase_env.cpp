// The Volt-Var environment on three-phase feeders (grid/three_phase.h):
// the Network view, the default device placement, and the environment's
// reward and state against a hand-built multiphase network solved by a
// fresh power flow (every load split into one single-phase load per
// connection, so each phase takes its own multiplier without the
// environment's connection powers), the energy balance of the state, clones
// and saved states bit for bit, and what a three-phase feeder refuses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "alloc_counter.h"
#include "vvc/core/error.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/local_control.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid {
namespace {

constexpr double kSqrt3 = 1.7320508075688772;

std::shared_ptr<const Scenario> NoisyDays(const Network& net, int days) {
  ScenarioOptions o;
  o.num_days = days;
  o.seed = 5;
  return std::make_shared<const Scenario>(BuiltinScenario(net, o));
}

EnvironmentOptions Raw() {
  EnvironmentOptions o;
  o.normalize_state = false;
  return o;
}

// The oracle: the script's circuit with the taps its own control reaches at
// the tap load level, every load split into single-phase loads (one per
// connection, its node's multiplier applied to its kW and kvar), and each
// device a constant-power load of -P, -Q.
struct HandFeeder {
  MultiphaseNetwork net;
};

HandFeeder HandBuild(const OpenDssCircuit& circuit, const Network& view, const Scenario& s, int t,
                     const std::vector<double>& q_mvar) {
  HandFeeder h;
  h.net = circuit.network;
  // The taps: the script's control with every load at the tap load level.
  MultiphasePowerFlow control(circuit.network, circuit.PowerFlowOptions());
  control.SetLoadMultipliers(std::vector<double>(circuit.network.loads.size(), DefaultTapLoadLevel()));
  const MultiphaseResult nominal = control.Solve();
  EXPECT_EQ(nominal.taps, view.three_phase->taps);
  for (size_t g = 0; g < h.net.regulators.size(); ++g) {
    const MpRegulator& r = h.net.regulators[g];
    h.net.transformers[r.transformer].windings[r.winding].tap = nominal.taps[g];
  }
  h.net.regulators.clear();
  // Multiplier of a node by its name (the view's positions are named).
  const auto multiplier = [&](int bus, int conductor) {
    const std::string name = h.net.bus_names[bus] + "." + std::to_string(conductor);
    const std::vector<std::string>& names = view.three_phase->position_names;
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i] == name) return s.LoadMultiplier(t, static_cast<int>(i));
    }
    return 1.0;
  };
  std::vector<MpLoad> split;
  for (const MpLoad& l : circuit.network.loads) {
    const std::vector<int>& cs = l.terminal.conductors;
    const int links = l.delta && l.phases == 1 ? 1 : l.phases;
    for (int p = 0; p < links; ++p) {
      MpLoad one = l;
      one.phases = 1;
      if (l.delta) {
        const int a = cs[p], b = l.phases == 1 ? cs[1] : cs[(p + 1) % l.phases];
        one.terminal.conductors = {a, b};
        one.kv = l.kv;
      } else {
        const int neutral = static_cast<int>(cs.size()) > l.phases ? cs[l.phases] : 0;
        one.terminal.conductors = {cs[p], neutral};
        one.kv = l.phases == 1 ? l.kv : l.kv / kSqrt3;
      }
      const double k = multiplier(l.terminal.bus, one.terminal.conductors[0]);
      one.kw = l.kw / links * k;
      one.kvar = l.kvar / links * k;
      split.push_back(one);
    }
  }
  h.net.loads = split;
  int iber = 0;
  const ThreePhaseFeeder& f = *view.three_phase;
  for (int d = 0; d < view.DeviceCount(); ++d) {
    MpLoad dev = f.network.loads[f.first_device_load + d];
    const Device& v = view.devices[d];
    dev.kw = v.kind == DeviceKind::kIber ? -s.IberP(t, iber++) * 1e3 : 0.0;
    dev.kvar = -q_mvar[d] * 1e3;
    h.net.loads.push_back(dev);
  }
  return h;
}

TEST(ThreePhase, TheViewHasEveryPhaseNodeAndTheScriptsLoad) {
  const OpenDssCircuit circuit = BuiltinOpenDss("ieee13");
  const Network view = ThreePhaseNetwork(circuit, {}, "ieee13");
  ASSERT_TRUE(view.IsThreePhase());
  // Phase nodes: every (bus, conductor 1..3) some element touches, counted here from the script.
  std::set<std::pair<int, int>> nodes;
  const auto add = [&](const Terminal& t) {
    for (int c : t.conductors) {
      if (c >= 1 && c <= 3) nodes.insert({t.bus, c});
    }
  };
  const MultiphaseNetwork& n = circuit.network;
  add(n.source.terminal);
  for (const MpLine& l : n.lines) {
    if (!l.in_service) continue;
    add(l.from);
    add(l.to);
  }
  for (const MpTransformer& t : n.transformers) {
    for (const MpWinding& w : t.windings) add(w.terminal);
  }
  for (const MpLoad& l : n.loads) add(l.terminal);
  for (const MpCapacitor& c : n.capacitors) add(c.terminal);
  EXPECT_EQ(view.BusCount(), static_cast<int>(nodes.size()));
  double kw = 0.0, kvar = 0.0;
  for (const MpLoad& l : n.loads) {
    kw += l.kw;
    kvar += l.kvar;
  }
  EXPECT_NEAR(view.TotalLoadMw(), kw / 1e3, 1e-12);
  EXPECT_NEAR(view.TotalLoadMvar(), kvar / 1e3, 1e-12);
  // The default placement on IEEE 13: 2 IB-ERs and an SVC on three-phase
  // buses at the primary voltage, at least 3 hops apart.
  const ThreePhasePlacement p = DefaultThreePhasePlacement(circuit);
  ASSERT_EQ(p.iber_buses.size(), 2u);
  ASSERT_EQ(p.svc_buses.size(), 1u);
  EXPECT_EQ(view.DeviceCount(), 3);
  for (const Device& d : view.devices) {
    const std::string& name = view.three_phase->position_names[d.bus];
    EXPECT_EQ(name.substr(name.size() - 2), ".1") << name;
    EXPECT_NEAR(view.buses[d.bus].base_kv, 4.16, 1e-9) << name;
  }
}

TEST(ThreePhase, DefaultPlacementOnIeee123HasFourIbersAndTwoSvcs) {
  const ThreePhasePlacement p = DefaultThreePhasePlacement(BuiltinOpenDss("ieee123"));
  EXPECT_EQ(p.iber_buses.size(), 4u);
  EXPECT_EQ(p.svc_buses.size(), 2u);
}

TEST(ThreePhase, RewardAndStateAreTheHandBuiltFeedersPowerFlow) {
  for (const bool per_phase : {false, true}) {
    SCOPED_TRACE(per_phase ? "per-phase devices" : "balanced devices");
    const OpenDssCircuit circuit = BuiltinOpenDss("ieee13");
    ThreePhaseOptions devices;
    devices.iber_buses = {"675", "652"};  // three-phase and single-phase (phase a)
    devices.svc_buses = {"634"};          // the 480 V secondary
    devices.per_phase = per_phase;
    devices.ratings.iber_p_max_mw = 0.6;
    devices.ratings.iber_q_max_mvar = 0.5;
    devices.ratings.svc_q_max_mvar = 0.3;
    const Network view = ThreePhaseNetwork(circuit, devices, "ieee13");
    EXPECT_EQ(view.DeviceCount(), per_phase ? 3 + 1 + 3 : 3);
    const auto scenario = NoisyDays(view, 1);
    EnvironmentOptions o = Raw();
    o.power_flow.warm_start = false;
    Environment env(view, scenario, o);
    const int n = env.BusCount(), m = env.ActionDim();
    EXPECT_EQ(env.StateDim(), 3 * n + m);
    // Loads differ between the phases of one bus (per-phase noise).
    EXPECT_NE(scenario->LoadMultiplier(40, 0), scenario->LoadMultiplier(40, 1));
    env.Reset(40);
    std::vector<double> q(m);
    for (int d = 0; d < m; ++d)
      q[d] =
          env.action_low_mvar()[d] + (0.2 + 0.1 * d) * (env.action_high_mvar()[d] - env.action_low_mvar()[d]);
    const StepInfo info = env.Step(q.data());
    ASSERT_TRUE(info.pf_ok());
    // The oracle at step 40 with q.
    const HandFeeder h = HandBuild(circuit, view, *scenario, 40, env.applied_action());
    MultiphasePowerFlowOptions po;
    po.tolerance_amps = 1e-10;
    MultiphasePowerFlow pf(h.net, po);
    const MultiphaseResult& r = pf.Solve();
    ASSERT_TRUE(r.converged());
    EXPECT_NEAR(info.loss_mw, r.loss_kw / 1e3, 1e-8);
    double violation = 0.0, vmin = 9.0, vmax = 0.0;
    for (size_t k = 0; k < r.node_names.size(); ++k) {
      const std::string& name = r.node_names[k];
      const char c = name.back();
      if (c < '1' || c > '3') continue;
      const double v = r.node_vm_pu[k];
      violation += std::max(v - o.v_max_pu, 0.0) + std::max(o.v_min_pu - v, 0.0);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    EXPECT_NEAR(info.violation_pu, violation, 1e-8);
    EXPECT_NEAR(info.vmin_pu, vmin, 1e-9);
    EXPECT_NEAR(info.vmax_pu, vmax, 1e-9);
    EXPECT_NEAR(info.reward, -r.loss_kw / 1e3 - o.cv * violation, 1e-7);
    // The next state (step 41, q still applied): its P sum to the loss (the
    // source's power minus what the loads draw plus what the devices give).
    const HandFeeder next = HandBuild(circuit, view, *scenario, 41, env.applied_action());
    MultiphasePowerFlow pf_next(next.net, po);
    const MultiphaseResult& rn = pf_next.Solve();
    ASSERT_TRUE(rn.converged());
    const std::vector<double>& s = env.state();
    double p_sum = 0.0;
    for (int i = 0; i < n; ++i) p_sum += s[i];
    EXPECT_NEAR(p_sum, rn.loss_kw / 1e3, 1e-8);
    for (int i = 0; i < n; ++i) {
      const std::string& name = view.three_phase->position_names[i];
      for (size_t k = 0; k < rn.node_names.size(); ++k) {
        if (rn.node_names[k] == name) {
          EXPECT_NEAR(s[2 * n + i], rn.node_vm_pu[k], 1e-9) << name;
        }
      }
    }
    for (int d = 0; d < m; ++d) EXPECT_EQ(s[3 * n + d], env.applied_action()[d]);
  }
}

// The local controllers on a three-phase feeder: at each step the solved
// set-points are the law at the voltages they give, in the hand-built
// feeder's own power flow (a device's voltage: the mean of its conductors'
// phase-to-ground magnitudes), within the devices' limits.
TEST(ThreePhase, LocalControlEquilibriaHoldInTheHandBuiltFeeder) {
  const OpenDssCircuit circuit = BuiltinOpenDss("ieee13");
  for (const bool per_phase : {false, true}) {
    ThreePhaseOptions devices;
    devices.iber_buses = {"675", "652"};
    devices.svc_buses = {"634"};
    devices.per_phase = per_phase;
    devices.ratings.iber_p_max_mw = 0.6;
    devices.ratings.iber_q_max_mvar = 0.5;
    devices.ratings.svc_q_max_mvar = 0.3;
    const Network view = ThreePhaseNetwork(circuit, devices, "ieee13");
    const auto scenario = NoisyDays(view, 1);
    const ThreePhaseFeeder& f = *view.three_phase;
    for (const LocalControlKind kind : {LocalControlKind::kVoltVar, LocalControlKind::kDroop}) {
      SCOPED_TRACE(std::string(ToString(kind)) + (per_phase ? ", per phase" : ""));
      LocalControlOptions o;
      o.kind = kind;
      o.volt_var_v_pu = {0.94, 0.99, 1.0, 1.05};  // a narrow dead band: this feeder sits near 1 pu
      const LocalControlActions a = SolveLocalControl(view, *scenario, o);
      ASSERT_EQ(a.num_steps, scenario->num_steps);
      EXPECT_EQ(a.failed_steps, 0);
      const int m = view.DeviceCount();
      double largest = 0.0;
      for (const int t : {0, 37, 95}) {
        const std::vector<double> q(a.q_mvar.begin() + t * m, a.q_mvar.begin() + (t + 1) * m);
        const HandFeeder h = HandBuild(circuit, view, *scenario, t, q);
        MultiphasePowerFlowOptions po;
        po.tolerance_amps = 1e-10;
        MultiphasePowerFlow pf(h.net, po);
        const MultiphaseResult& r = pf.Solve();
        ASSERT_TRUE(r.converged());
        for (int d = 0; d < m; ++d) {
          const Device& dev = view.devices[d];
          const Terminal& term = f.network.loads[f.first_device_load + d].terminal;
          double sum = 0.0;
          int count = 0;
          for (const int c : term.conductors) {
            const std::string name = h.net.bus_names[term.bus] + "." + std::to_string(c);
            for (size_t k = 0; k < r.node_names.size(); ++k) {
              if (r.node_names[k] == name) {
                sum += r.node_vm_pu[k];
                ++count;
              }
            }
          }
          ASSERT_GT(count, 0);
          const double v = sum / count;
          EXPECT_NEAR(q[d], LocalControlTarget(o, dev, v), 1e-5) << "step " << t << ", device " << d;
          EXPECT_GE(q[d], dev.q_min_mvar);
          EXPECT_LE(q[d], dev.q_max_mvar);
          largest = std::max(largest, std::abs(q[d]));
        }
      }
      EXPECT_GT(largest, 1e-3);  // the law acts on this feeder
      const LocalControlActions again = SolveLocalControl(view, *scenario, o);
      EXPECT_EQ(again.q_mvar, a.q_mvar);
    }
  }
  EXPECT_THROW(LocalController(ThreePhaseNetwork(circuit, {}, "ieee13"), LocalControlOptions{}),
               core::InputError);
}

// A step's physics does not depend on where its power flow started: the same
// action solved after different actions (each solve warm-starts from the
// last) gives the same loss and voltages, to the loss's rounding. The
// regulators' and switches' large admittances make the convergence test a
// relative one; with 1e-8 (the default until 2026-12-18) this test's
// procedure (a copy of it with the feeder's tolerance set) measured
// 1.9e-5 MW and 9.2e-7 pu, which counted MBO's actions, at the band's edge,
// as violating it by 1.1e-6 to 1.9e-6 pu (REPRODUCTION 7.2); 1e-10: 9.7e-9 MW
// and 6.6e-10 pu.
TEST(ThreePhase, AnActionsOutcomeDoesNotDependOnTheWarmStart) {
  const OpenDssCircuit circuit = BuiltinOpenDss("ieee123");
  ThreePhaseOptions devices;
  devices.ratings = DefaultThreePhaseRatings(circuit, 4);
  const Network view = ThreePhaseNetwork(circuit, devices, "ieee123");
  Environment env(view, NoisyDays(view, 1), Raw());
  env.Reset(40);
  const int m = env.ActionDim();
  std::vector<double> a(m), other(m);
  double worst_loss = 0.0, worst_v = 0.0;
  for (int k = 0; k < 20; ++k) {
    for (int d = 0; d < m; ++d) {
      const double lo = env.action_low_mvar()[d], hi = env.action_high_mvar()[d];
      a[d] = lo + (0.5 + 0.5 * std::sin(1.7 * k + 2.3 * d)) * (hi - lo);
      other[d] = k % 2 == 0 ? 0.0 : lo + hi - a[d];
    }
    const StepInfo first = env.Evaluate(a.data());
    env.Evaluate(other.data());
    const StepInfo second = env.Evaluate(a.data());
    ASSERT_TRUE(first.pf_ok() && second.pf_ok());
    worst_loss = std::max(worst_loss, std::fabs(first.loss_mw - second.loss_mw));
    worst_v = std::max(
        {worst_v, std::fabs(first.vmax_pu - second.vmax_pu), std::fabs(first.vmin_pu - second.vmin_pu)});
  }
  RecordProperty("worst_loss_mw", std::to_string(worst_loss));
  EXPECT_LT(worst_loss, 1e-7);
  EXPECT_LT(worst_v, 1e-8);
}

TEST(ThreePhase, ClonesAndSavedStatesContinueBitForBit) {
  const Network view = ThreePhaseNetwork(BuiltinOpenDss("ieee13"), {}, "ieee13");
  const auto scenario = NoisyDays(view, 2);
  Environment env(view, scenario, EnvironmentOptions{});
  env.Reset(90);
  std::vector<double> q(env.ActionDim());
  const auto action = [&](int k) {
    for (int d = 0; d < env.ActionDim(); ++d)
      q[d] = env.action_low_mvar()[d] +
             (0.5 + 0.4 * std::sin(1.3 * k + d)) * (env.action_high_mvar()[d] - env.action_low_mvar()[d]);
    return q.data();
  };
  for (int k = 0; k < 3; ++k) env.Step(action(k));
  Environment clone = env.Clone();
  const std::string saved = env.SaveState();
  Environment loaded(view, scenario, EnvironmentOptions{});
  loaded.LoadState(saved);
  for (int k = 3; k < 10; ++k) {
    const StepInfo a = env.Step(action(k));
    const StepInfo b = clone.Step(action(k));
    const StepInfo c = loaded.Step(action(k));
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.reward, c.reward);
    EXPECT_EQ(env.state(), clone.state());
    EXPECT_EQ(env.state(), loaded.state());
    EXPECT_EQ(a.done, c.done);
  }
  // Evaluate changes nothing Step sees.
  Environment probe = env.Clone();
  probe.Evaluate(action(20));
  EXPECT_EQ(probe.Step(action(21)).reward, env.Step(action(21)).reward);
}

TEST(ThreePhase, WhatNeedsABalancedFeederSaysSo) {
  const Network view = ThreePhaseNetwork(BuiltinOpenDss("ieee13"), {}, "ieee13");
  try {
    PowerFlow pf(view);
    FAIL() << "a balanced power flow on a three-phase view";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("three-phase"), std::string::npos) << e.what();
  }
  EnvironmentOptions o;
  o.safety_projection = true;
  EXPECT_THROW(Environment(view, NoisyDays(view, 1), o), core::InputError);
  // The balanced power flow's settings are refused, not silently ignored.
  for (int which = 0; which < 2; ++which) {
    EnvironmentOptions pf;
    if (which == 0) pf.power_flow.tolerance_pu = 1e-9;
    if (which == 1) pf.power_flow.max_iterations = 50;
    try {
      Environment env(view, NoisyDays(view, 1), pf);
      FAIL() << "a balanced power flow setting accepted on a three-phase feeder";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("env.pf_tolerance_pu"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("1e-10"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(Environment(view, NoisyDays(view, 1), EnvironmentOptions{}));
  ThreePhaseOptions bad;
  bad.iber_buses = {"675", "675"};
  EXPECT_THROW(ThreePhaseNetwork(BuiltinOpenDss("ieee13"), bad, "ieee13"), core::InputError);
  bad.iber_buses = {"no_such_bus"};
  EXPECT_THROW(ThreePhaseNetwork(BuiltinOpenDss("ieee13"), bad, "ieee13"), core::InputError);
  bad.iber_buses = {"sourcebus"};
  EXPECT_THROW(ThreePhaseNetwork(BuiltinOpenDss("ieee13"), bad, "ieee13"), core::InputError);
}

}  // namespace
}  // namespace vvc::grid

namespace vvc::grid {
namespace {

// On a three-wire feeder (IEEE 37: every load delta) the devices connect
// delta, across conductor pairs: each per-phase device is one pair, and the
// environment solves (a wye injection to ground there would meet no ground
// reference but the transformers' anti-float).
TEST(ThreePhase, DevicesOnAThreeWireFeederConnectInDelta) {
  ThreePhaseOptions o;
  o.per_phase = true;
  const Network view = ThreePhaseNetwork(BuiltinOpenDss("ieee37"), o, "ieee37");
  const ThreePhaseFeeder& f = *view.three_phase;
  ASSERT_GT(view.DeviceCount(), 0);
  for (size_t k = f.first_device_load; k < f.network.loads.size(); ++k) {
    const MpLoad& d = f.network.loads[k];
    EXPECT_TRUE(d.delta) << d.name;
    EXPECT_EQ(d.terminal.conductors.size(), 2u) << d.name;
    EXPECT_EQ(d.phases, 1) << d.name;
  }
  Environment env(view, NoisyDays(view, 1), EnvironmentOptions{});
  std::vector<double> q(env.ActionDim());
  for (int k = 0; k < 20; ++k) {
    for (int d = 0; d < env.ActionDim(); ++d)
      q[d] =
          env.action_low_mvar()[d] + 0.05 * (k % 20) * (env.action_high_mvar()[d] - env.action_low_mvar()[d]);
    EXPECT_TRUE(env.Step(q.data()).pf_ok()) << "step " << k;
  }
}

}  // namespace
}  // namespace vvc::grid

namespace vvc::grid {
namespace {

// After the first solves, steps and evaluations on a three-phase feeder
// allocate nothing (the multiphase Newton keeps its scratch), as on a
// balanced one.
TEST(ThreePhase, StepsAllocateNothingAfterWarmUp) {
  const Network view = ThreePhaseNetwork(BuiltinOpenDss("ieee123"), {}, "ieee123");
  Environment env(view, NoisyDays(view, 1), EnvironmentOptions{});
  std::vector<double> q(env.ActionDim());
  const auto action = [&](int k) {
    for (int d = 0; d < env.ActionDim(); ++d)
      q[d] = env.action_low_mvar()[d] +
             (0.5 + 0.4 * std::sin(0.7 * k + d)) * (env.action_high_mvar()[d] - env.action_low_mvar()[d]);
    return q.data();
  };
  for (int k = 0; k < 3; ++k) {
    env.Evaluate(action(k));
    env.Step(action(k));
  }
  const long before = test::AllocationCount();
  for (int k = 3; k < 40; ++k) {
    env.Evaluate(action(k));
    env.Step(action(k));
  }
  EXPECT_EQ(test::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace vvc::grid
