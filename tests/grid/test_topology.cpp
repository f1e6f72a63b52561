// Topology that changes during a scenario (grid/topology.h): the generated
// topologies against an independent radiality check (union-find), the
// schedule against the case file edited by hand, the change probability
// against its binomial law, and the environment and the local controllers
// against a power flow built on each day's network from outside.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <set>
#include <string>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/local_control.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/topology.h"

namespace vvc::grid {
namespace {

// Radial by union-find: n - 1 in-service branches and no branch joining two
// buses already connected (written apart from grid::IsRadial).
bool RadialByUnionFind(const Network& net) {
  std::vector<int> parent(net.BusCount());
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  int closed = 0;
  for (const Branch& br : net.branches) {
    if (!br.in_service) continue;
    ++closed;
    const int a = root(br.from), b = root(br.to);
    if (a == b) return false;
    parent[a] = b;
  }
  return closed == net.BusCount() - 1;
}

Scenario DaysOf(const Network& net, int days, std::uint64_t seed = 0) {
  ScenarioOptions o;
  o.num_days = days;
  o.seed = seed;
  return BuiltinScenario(net, o);
}

std::string ErrorOf(const Network& net, const TopologyOptions& o, int days = 4) {
  Scenario s = DaysOf(net, days);
  try {
    AttachTopology(net, o, s);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

std::vector<int> Changed(const Network& a, const Network& b) {
  std::vector<int> out;
  for (size_t l = 0; l < a.branches.size(); ++l) {
    if (a.branches[l].in_service != b.branches[l].in_service) out.push_back(static_cast<int>(l));
  }
  return out;
}

TEST(Topology, RandomBranchExchangesKeepEveryDayRadialAndFollowTheirSeed) {
  for (const char* feeder : {"ieee33", "ieee118"}) {
    const Network net = BuiltinFeeder(feeder);
    ASSERT_TRUE(RadialByUnionFind(net)) << feeder;
    for (const int exchanges : {1, 3}) {
      TopologyOptions o;
      o.mode = TopologyMode::kRandom;
      o.exchanges = exchanges;
      o.seed = 7;
      Scenario s = DaysOf(net, 60);
      AttachTopology(net, o, s);
      ValidateScenario(s, net, "test");
      ASSERT_TRUE(s.HasTopology());
      ASSERT_EQ(s.step_topology.size(), static_cast<size_t>(s.num_steps));
      std::set<int> distinct;
      for (int d = 0; d < s.NumDays(); ++d) {
        const int k = s.TopologyOf(d * kStepsPerDay);
        for (int j = 1; j < kStepsPerDay; ++j) ASSERT_EQ(s.TopologyOf(d * kStepsPerDay + j), k);  // a day's
        distinct.insert(k);
        const Network day = WithTopology(net, s, k);
        EXPECT_TRUE(RadialByUnionFind(day)) << feeder << " day " << d;
        EXPECT_TRUE(IsRadial(day));
        const std::vector<int> changed = Changed(net, day);
        // One exchange: a tie closed, a line opened. More: in sequence, a
        // later one may undo an earlier.
        EXPECT_LE(changed.size(), static_cast<size_t>(2 * exchanges));
        if (exchanges == 1) {
          ASSERT_EQ(changed.size(), 2u);
          EXPECT_NE(net.branches[changed[0]].in_service, net.branches[changed[1]].in_service);
        }
      }
      EXPECT_GT(distinct.size(), 10u) << feeder;  // 60 days of independent draws
      EXPECT_EQ(static_cast<int>(distinct.size()), s.NumTopologies());
      // The same seed, the same days; a longer scenario begins with the same
      // days; another seed, other days.
      Scenario again = DaysOf(net, 60), longer = DaysOf(net, 90), other = DaysOf(net, 60);
      AttachTopology(net, o, again);
      AttachTopology(net, o, longer);
      o.seed = 8;
      AttachTopology(net, o, other);
      int differ = 0;
      for (int d = 0; d < 60; ++d) {
        const int t = d * kStepsPerDay;
        const std::vector<int> a = Changed(net, WithTopology(net, s, s.TopologyOf(t)));
        EXPECT_EQ(a, Changed(net, WithTopology(net, again, again.TopologyOf(t))));
        EXPECT_EQ(a, Changed(net, WithTopology(net, longer, longer.TopologyOf(t))));
        differ += a != Changed(net, WithTopology(net, other, other.TopologyOf(t)));
      }
      EXPECT_GT(differ, 30);
    }
  }
}

TEST(Topology, TheChangeProbabilityIsThatOfEachDay) {
  const Network net = BuiltinFeeder("ieee33");
  TopologyOptions o;
  o.mode = TopologyMode::kRandom;
  o.change_probability = 0.3;
  Scenario s = DaysOf(net, 400);
  AttachTopology(net, o, s);
  int changed = 0;
  for (int d = 0; d < 400; ++d)
    changed += !Changed(net, WithTopology(net, s, s.TopologyOf(d * kStepsPerDay))).empty();
  // Binomial(400, 0.3): mean 120, sd 9.2; 4 sd either way.
  EXPECT_NEAR(changed, 120, 4 * std::sqrt(400 * 0.3 * 0.7));
  o.change_probability = 0.0;
  AttachTopology(net, o, s);
  EXPECT_EQ(s.NumTopologies(), 1);
  EXPECT_TRUE(SwitchedBranches(net, s).empty());
}

TEST(Topology, SwitchableLinesAreTheOnlyOnesThatChange) {
  const Network net = BuiltinFeeder("ieee33");
  TopologyOptions o;
  o.mode = TopologyMode::kRandom;
  o.exchanges = 2;
  // Tie 32 (buses 8-21 in 1-based numbers) and the lines of its loop near it.
  o.switchable_lines = {32, 33, 7, 8, 9, 19, 20};
  Scenario s = DaysOf(net, 40);
  AttachTopology(net, o, s);
  const std::vector<int> switched = SwitchedBranches(net, s);
  ASSERT_FALSE(switched.empty());
  for (const int l : switched) {
    EXPECT_NE(std::find(o.switchable_lines.begin(), o.switchable_lines.end(), l), o.switchable_lines.end())
        << l;
  }
  for (int k = 0; k < s.NumTopologies(); ++k) EXPECT_TRUE(RadialByUnionFind(WithTopology(net, s, k)));
  // No open switchable line closes a loop with another switchable one.
  o.switchable_lines = {32};
  EXPECT_NE(ErrorOf(net, o).find("no open switchable branch"), std::string::npos) << ErrorOf(net, o);
}

TEST(Topology, AScheduleSwitchesItsLinesFromItsDays) {
  const Network net = BuiltinFeeder("ieee33");
  TopologyOptions o;
  o.mode = TopologyMode::kSchedule;
  // Day 2: tie 34 (buses 12-22) closed and line 9 (buses 10-11, on the loop
  // the tie closes) opened; day 5: back to the case file's.
  o.schedule = {{2, {34, 9}}, {5, {}}};
  Scenario s = DaysOf(net, 7);
  AttachTopology(net, o, s);
  ValidateScenario(s, net, "test");
  EXPECT_EQ(SwitchedBranches(net, s), (std::vector<int>{9, 34}));
  for (int d = 0; d < 7; ++d) {
    const Network day = WithTopology(net, s, s.TopologyOf(d * kStepsPerDay + 50));
    const std::vector<int> expected = d >= 2 && d < 5 ? std::vector<int>{9, 34} : std::vector<int>{};
    EXPECT_EQ(Changed(net, day), expected) << "day " << d;
  }
  Network step = net;
  ApplyScenarioStep(net, s, 3 * kStepsPerDay, step);
  EXPECT_FALSE(step.branches[9].in_service);
  EXPECT_TRUE(step.branches[34].in_service);

  // Opening a line that feeds buses: an error naming them (bus 2 first).
  o.schedule = {{1, {0}}};
  EXPECT_NE(ErrorOf(net, o).find("2, 3"), std::string::npos) << ErrorOf(net, o);
  // A closed tie alone makes a loop: an error, unless meshed is allowed.
  o.schedule = {{1, {34}}};
  EXPECT_NE(ErrorOf(net, o).find("loop"), std::string::npos) << ErrorOf(net, o);
  o.allow_meshed = true;
  EXPECT_EQ(ErrorOf(net, o), "");
  // Bad options, named by key.
  o.schedule = {{3, {34}}, {3, {}}};
  EXPECT_NE(ErrorOf(net, o).find("days must increase"), std::string::npos);
  o.schedule = {{1, {99}}};
  EXPECT_NE(ErrorOf(net, o).find("branch 99"), std::string::npos);
  o.schedule.clear();
  EXPECT_NE(ErrorOf(net, o).find("topology.schedule"), std::string::npos);
  TopologyOptions bad;
  bad.mode = TopologyMode::kRandom;
  bad.change_probability = 1.5;
  EXPECT_NE(ErrorOf(net, bad).find("topology.change_probability"), std::string::npos);
  EXPECT_THROW(ParseTopologyMode("daily"), core::InputError);
  // Random on a meshed network is refused.
  Network meshed = net;
  meshed.branches[34].in_service = true;
  TopologyOptions random;
  random.mode = TopologyMode::kRandom;
  EXPECT_NE(ErrorOf(meshed, random).find("radial"), std::string::npos);
}

// The environment's reward and state at a step of a switched day are those
// of a power flow built from outside on that day's network.
TEST(Topology, TheEnvironmentSolvesEachStepOnItsDaysNetwork) {
  const Network net = BuiltinFeeder("ieee33");
  TopologyOptions o;
  o.mode = TopologyMode::kSchedule;
  o.schedule = {{1, {34, 9}}};
  auto s = std::make_shared<Scenario>(DaysOf(net, 3, 4));
  AttachTopology(net, o, *s);
  Environment env(net, s);
  EXPECT_EQ(env.StateDim(), 3 * net.BusCount() + net.DeviceCount() + 2);
  EXPECT_EQ(env.StateNames().back(), "closed[34]");
  const std::vector<double> action = {0.3, -0.2, 0.5, 1.0};
  PowerFlowOptions po;
  po.tolerance_pu = 1e-10;
  for (const int t : {40, kStepsPerDay + 40}) {
    env.Reset(t);
    EXPECT_EQ(env.state()[3 * net.BusCount() + net.DeviceCount()], t < kStepsPerDay ? 1.0 : 0.0);  // line 9
    EXPECT_EQ(env.state()[3 * net.BusCount() + net.DeviceCount() + 1],
              t < kStepsPerDay ? 0.0 : 1.0);  // tie 34
    const StepInfo info = env.Evaluate(action.data());
    Network step = net;
    ApplyScenarioStep(net, *s, t, step);
    for (int d = 0; d < step.DeviceCount(); ++d) step.devices[d].q_mvar = action[d];
    PowerFlow pf(step, po);
    const PowerFlowResult& r = pf.Solve();
    ASSERT_TRUE(r.converged());
    EXPECT_NEAR(info.loss_mw, r.loss_mw, 1e-7) << t;
    EXPECT_NEAR(info.vmin_pu, r.vmin_pu, 1e-8) << t;
  }
  // The switched day's loss is not the case file's (the oracle can fail).
  Network step = net;
  ApplyScenarioStep(net, *s, kStepsPerDay + 40, step);
  Network unswitched = step;
  for (size_t l = 0; l < net.branches.size(); ++l)
    unswitched.branches[l].in_service = net.branches[l].in_service;
  EXPECT_GT(std::fabs(PowerFlow(step).Solve().loss_mw - PowerFlow(unswitched).Solve().loss_mw), 1e-4);

  // Across the day's change, a clone and a saved state continue bit for bit.
  env.Reset(kStepsPerDay - 3);
  Environment clone = env.Clone();
  const std::string saved = env.SaveState();
  Environment loaded(net, s);
  loaded.LoadState(saved);
  for (int i = 0; i < 6; ++i) {
    const StepInfo a = env.Step(action.data()), b = clone.Step(action.data()), c = loaded.Step(action.data());
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.reward, c.reward);
    EXPECT_EQ(env.state(), clone.state());
    EXPECT_EQ(env.state(), loaded.state());
  }
  // The safety layer works on the day's network too: a proposal that takes
  // the switched day out of band is moved into it, as an outside power flow
  // of the applied action on that day's network confirms.
  EnvironmentOptions safe;
  safe.safety_projection = true;
  safe.v_max_pu = 1.0;  // tight: every proposal injecting much Q is moved
  Environment guarded(net, s, safe);
  guarded.Reset(kStepsPerDay + 40);
  const std::vector<double> high = {2.0, 2.0, 2.0, 2.0};
  const StepInfo moved = guarded.Evaluate(high.data());
  ASSERT_NE(moved.safety_status, SafetyStatus::kSafe);
  EXPECT_FALSE(moved.violated);
  guarded.Step(high.data());
  Network day = net;
  ApplyScenarioStep(net, *s, kStepsPerDay + 40, day);
  for (int d = 0; d < day.DeviceCount(); ++d) day.devices[d].q_mvar = guarded.applied_action()[d];
  PowerFlow outside(day, po);
  const PowerFlowResult& checked = outside.Solve();
  ASSERT_TRUE(checked.converged());
  EXPECT_LE(checked.vmax_pu, safe.v_max_pu + 1e-6);

  EnvironmentOptions hidden;
  hidden.topology_in_state = false;
  EXPECT_EQ(Environment(net, s, hidden).StateDim(), 3 * net.BusCount() + net.DeviceCount());
}

TEST(Topology, LocalControllersFollowTheDaysNetwork) {
  const Network net = BuiltinFeeder("ieee33");
  TopologyOptions o;
  o.mode = TopologyMode::kSchedule;
  o.schedule = {{1, {34, 9}}};
  Scenario s = DaysOf(net, 2, 3);
  AttachTopology(net, o, s);
  LocalControlOptions lo;
  const LocalControlActions all = SolveLocalControl(net, s, lo);
  const int t = kStepsPerDay + 60;
  Network step = net;
  ApplyScenarioStep(net, s, t, step);
  LocalController own(step, lo);
  const LocalControlResult& r = own.Solve(step);
  ASSERT_TRUE(r.converged());
  for (int d = 0; d < net.DeviceCount(); ++d)
    EXPECT_NEAR(all.q_mvar[t * net.DeviceCount() + d], r.q_mvar[d], 1e-5);
  // A controller of another topology refuses the step.
  LocalController wrong(net, lo);
  EXPECT_THROW(wrong.Solve(step), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
