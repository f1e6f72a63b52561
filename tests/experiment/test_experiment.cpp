// Experiments through the library alone (experiment/experiment.h): a run's
// days and summary, a stop and LoadState continuing bit for bit, the cache
// plan's exact keys.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/experiment/build.h"
#include "vvc/experiment/experiment.h"
#include "vvc/grid/builtin.h"

namespace vvc::experiment {
namespace {

const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";

// Two training days of a small SAC on the 33-bus feeder.
ExperimentOptions Small(agents::Method method = agents::Method::kSac) {
  ExperimentOptions o;
  o.scenario.train_days = 2;
  o.scenario.test_days = 1;
  o.training.method = method;
  o.training.sac.actor_hidden = o.training.sac.critic_hidden = {16, 16};
  o.training.td3.actor_hidden = o.training.td3.critic_hidden = {16, 16};
  o.training.initial_random_steps = 48;
  o.training.updates_per_step = 1;
  o.training.buffer_size = 1000;
  o.reference.cache_dir = kCache;
  o.baselines = false;
  return o;
}

bool SameDays(const std::vector<Day>& a, const std::vector<Day>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    std::vector<std::pair<const char*, double Day::*>> columns = DayColumns();
    for (const auto& c : SafetyDayColumns()) columns.push_back(c);
    for (const auto& [name, field] : columns) {
      const double x = a[i].*field, y = b[i].*field;
      if (!(x == y || (std::isnan(x) && std::isnan(y)))) return false;
    }
  }
  return true;
}

// The days of a run of `o` stopped after 120 rounds (mid-day), saved, and
// continued to the end by a second Experiment from that state.
std::vector<Day> StoppedAndResumed(const ExperimentOptions& o) {
  Experiment first(o);
  int rounds = 0;
  if (first.Run(nullptr, [&rounds] { return ++rounds > 120; }).status != ExperimentStatus::kStopped) {
    ADD_FAILURE() << "the first run did not stop";
    return {};
  }
  core::RecordWriter w;
  first.SaveState(w);
  Experiment second(o);
  second.LoadState(w.bytes(), first.days());
  const ExperimentSummary resumed = second.Run();
  EXPECT_EQ(resumed.status, ExperimentStatus::kDone);
  return resumed.days;
}

TEST(Experiment, ARunRecordsItsDaysAndSummary) {
  Experiment e(Small());
  const ExperimentSummary s = e.Run();
  EXPECT_EQ(s.status, ExperimentStatus::kDone);
  EXPECT_EQ(s.counters.steps, 2 * 96);
  ASSERT_EQ(s.days.size(), 2u);
  EXPECT_EQ(s.final.days, 2);
  EXPECT_DOUBLE_EQ(s.final.test_reward, (s.days[0].test_reward + s.days[1].test_reward) / 2);
  EXPECT_TRUE(std::isnan(s.final.gap_closed_percent));  // no baselines
}

TEST(Experiment, AStopAndLoadStateContinueBitForBit) {
  Experiment whole(Small());
  const ExperimentSummary reference = whole.Run();

  Experiment first(Small());
  int rounds = 0;
  const ExperimentSummary stopped = first.Run(nullptr, [&rounds] { return ++rounds > 120; });
  ASSERT_EQ(stopped.status, ExperimentStatus::kStopped);
  core::RecordWriter w;
  first.SaveState(w);
  Experiment second(Small());
  second.LoadState(w.bytes(), first.days());
  const ExperimentSummary resumed = second.Run();
  ASSERT_EQ(resumed.status, ExperimentStatus::kDone);
  EXPECT_TRUE(SameDays(resumed.days, reference.days));
}

// With the safety layer (safety.mode: projection): no training or testing
// step leaves the band, the days carry the layer's columns (and only then),
// the layer moved some of the random warm-up's actions, and a stop and
// LoadState still continue bit for bit (the layer's sums are in the state).
TEST(Experiment, WithTheSafetyLayerNoStepLeavesTheBandAndAStopContinuesBitForBit) {
  ExperimentOptions o = Small();
  o.env.safety_projection = true;
  Experiment whole(o);
  const ExperimentSummary reference = whole.Run();
  ASSERT_EQ(reference.status, ExperimentStatus::kDone);
  double moved = 0;
  for (const Day& d : reference.days) {
    EXPECT_EQ(d.violation_rate, 0.0) << d.day;
    EXPECT_EQ(d.test_violation_rate, 0.0) << d.day;
    EXPECT_EQ(d.unsafe_steps, 0.0) << d.day;
    EXPECT_LE(d.cost, 96 * 1e-6) << d.day;  // within the band's tolerance at every bus
    EXPECT_GT(d.safety_ms, 0.0) << d.day;
    moved += d.corrected_rate;
  }
  EXPECT_GT(moved, 0.0);
  EXPECT_TRUE(reference.final.safety);
  EXPECT_EQ(reference.final.violating_steps, 0.0);
  EXPECT_FALSE(Experiment(Small()).Run().final.safety);  // none: no safety keys

  EXPECT_TRUE(SameDays(StoppedAndResumed(o), reference.days));
}

// Lagrangian learning: the multiplier follows its dual ascent exactly (one
// environment: each round is one step, so after day d it is c_v + lr times
// the training cost of days 1..d, the cost never being negative; day 0 is the
// random warm-up, which leaves it at c_v); with a zero
// rate it stays c_v and the run is the paper's, bit for bit; a stop and
// LoadState continue bit for bit (the costs in the buffer, mu in the state).
TEST(Experiment, TheLagrangianMultiplierAscendsOnTheCostAndResumesBitForBit) {
  ExperimentOptions o = Small();
  o.training.lagrangian.enabled = true;
  o.training.lagrangian.multiplier_lr = 200.0;
  o.training.initial_random_steps = 96;  // day 0
  Experiment whole(o);
  const ExperimentSummary reference = whole.Run();
  ASSERT_EQ(reference.status, ExperimentStatus::kDone);
  double mu = o.env.cv;
  for (const Day& d : reference.days) {
    ASSERT_TRUE(std::isfinite(d.cost)) << d.day;
    if (d.day > 0) mu += 200.0 * d.cost;
    EXPECT_NEAR(d.multiplier, mu, 1e-9 * mu) << d.day;
    EXPECT_TRUE(std::isnan(d.corrected_rate));  // no layer
  }
  EXPECT_EQ(reference.days[0].multiplier, o.env.cv);  // the warm-up's violations do not count
  EXPECT_GT(reference.days[0].cost, 0.0);             // though it has some
  EXPECT_EQ(reference.final.multiplier, reference.days.back().multiplier);

  ExperimentOptions still = o, plain = o;
  still.training.lagrangian.multiplier_lr = 0.0;
  plain.training.lagrangian.enabled = false;
  const ExperimentSummary paper = Experiment(plain).Run(), fixed = Experiment(still).Run();
  EXPECT_TRUE(SameDays(std::vector<Day>(fixed.days.begin(), fixed.days.end()), [&] {
    std::vector<Day> days = paper.days;  // the paper's days, with the cost columns this run adds
    for (size_t i = 0; i < days.size(); ++i) {
      days[i].cost = fixed.days[i].cost;
      days[i].test_cost = fixed.days[i].test_cost;
      days[i].multiplier = fixed.days[i].multiplier;
    }
    return days;
  }()));
  EXPECT_EQ(fixed.days.back().multiplier, o.env.cv);
  EXPECT_FALSE(SameDays(reference.days, fixed.days));

  EXPECT_TRUE(SameDays(StoppedAndResumed(o), reference.days));
}

TEST(Experiment, BadOptionsAreInputErrorsBeforeAnythingIsBuilt) {
  ExperimentOptions o = Small();
  o.scenario.noise = 2.0;
  EXPECT_THROW(Experiment{o}, core::InputError);
}

// A residual method on the volt-var curve: no network model needed (a
// caller's network, no rx_scale), and at a tiny lambda the policy applies
// the curve's action, so its testing rewards are the volt-var baseline's.
TEST(Experiment, AResidualRunOnTheVoltVarCurveNeedsNoModelAndFollowsItsBase) {
  ExperimentOptions o = Small(agents::Method::kWmSac);
  o.network.feeder = "";
  o.network.network = std::make_shared<const grid::Network>(grid::BuiltinFeeder("ieee33"));
  o.training.lambda = 1e-6;
  o.baselines = true;
  EXPECT_THROW(o.Validate(), core::InputError);  // the OPF base needs rx_scale here
  o.base = ResidualBase::kVoltVar;
  o.Validate();
  EXPECT_FALSE(o.HasReferenceModel());
  Experiment e(o);
  const ExperimentSummary s = e.Run();
  ASSERT_EQ(s.status, ExperimentStatus::kDone) << s.message;
  ASSERT_FALSE(s.days.empty());
  for (const Day& d : s.days) {
    EXPECT_NEAR(d.test_reward, d.volt_var_reward, 1e-4) << "day " << d.day;
    EXPECT_TRUE(std::isfinite(d.droop_reward));
    EXPECT_TRUE(std::isfinite(d.mbo_reward));
    EXPECT_TRUE(std::isnan(d.wmbo_reward));  // no reference model, no WMBO
  }
  EXPECT_TRUE(s.final.local_baselines);
  EXPECT_TRUE(std::isnan(s.final.gap_closed_percent));  // WMBO -> MBO is not its gap
  ExperimentOptions sac = Small(agents::Method::kSac);
  sac.base = ResidualBase::kDroop;
  EXPECT_THROW(sac.Validate(), core::InputError);  // SAC has no base
}

// The cache plan: a trial's caches by their exact keys; the learner, λ and
// the seed do not change them, the scenario and the model do.
TEST(CachePlan, KeysFollowTheReferenceModelsInputsOnly) {
  ExperimentOptions wm = Small(agents::Method::kWmSac);
  const CachePlan a = PlanCaches(wm);
  ASSERT_EQ(a.caches.size(), 1u);
  wm.training.lambda = 0.7;
  wm.seed = 9;
  wm.training.sac.batch_size = 32;
  EXPECT_EQ(PlanCaches(wm).caches[0].key, a.caches[0].key);
  ExperimentOptions wmbo = Small(agents::Method::kWmbo);
  EXPECT_EQ(PlanCaches(wmbo).caches[0].key, a.caches[0].key);
  ExperimentOptions mbo = Small(agents::Method::kMbo);
  EXPECT_NE(PlanCaches(mbo).caches[0].key, a.caches[0].key);  // the accurate model
  ExperimentOptions longer = Small(agents::Method::kWmSac);
  longer.scenario.train_days = 3;
  EXPECT_NE(PlanCaches(longer).caches[0].key, a.caches[0].key);
  EXPECT_TRUE(PlanCaches(Small(agents::Method::kSac)).caches.empty());
  ExperimentOptions with_baselines = Small(agents::Method::kSac);
  with_baselines.baselines = true;
  EXPECT_EQ(PlanCaches(with_baselines).caches.size(), 2u);  // MBO and WMBO
  // Another reference error is another model: its own key and label; the
  // accurate model's cache is shared with the uniform error's runs.
  ExperimentOptions per_line = with_baselines;
  per_line.reference.error.kind = grid::ModelErrorKind::kPerLine;
  const CachePlan p = PlanCaches(per_line), u = PlanCaches(with_baselines);
  ASSERT_EQ(p.caches.size(), 2u);
  EXPECT_EQ(p.caches[0].key, u.caches[0].key);
  EXPECT_EQ(p.caches[0].label, "OPF, accurate model");
  EXPECT_NE(p.caches[1].key, u.caches[1].key);
  EXPECT_EQ(p.caches[1].label, "OPF, reference model (per-line R, X (lognormal, sigma 0.2, seed 0) x 1.5)");
}

// A residual run on a model with a wrong tie line and a low load forecast:
// its reference actions are the OPF's on exactly that model, and the run
// trains on them (the experiment's path, not only the cache's).
TEST(Experiment, AResidualRunLearnsAroundTheConfiguredModelError) {
  ExperimentOptions o = Small(agents::Method::kWmbo);
  o.reference.error.switched_lines = {35};
  o.reference.error.load_scale = 0.8;
  const grid::Network net = BuildNetwork(o);
  const grid::Scenario scenario = BuildScenario(o, net);
  const opf::ReferenceActions model = BuildReferenceActions(o, net, scenario, o.ReferenceModelError());
  grid::Network edited = grid::WithScaledImpedance(net, 1.5);
  edited.branches[35].in_service = true;
  grid::ScaleLoads(edited, 0.8);
  const opf::ReferenceActions by_hand = BuildReferenceActions(o, edited, scenario, grid::ModelError::Exact());
  EXPECT_EQ(model.q_mvar, by_hand.q_mvar);
  const opf::ReferenceActions uniform =
      BuildReferenceActions(o, net, scenario, grid::ModelError::Uniform(1.5));
  EXPECT_NE(model.q_mvar, uniform.q_mvar);
  // WMBO applies them: its rewards are another model's than the paper's.
  Experiment wrong(o);
  wrong.Run();
  ExperimentOptions paper = o;
  paper.reference.error = ReferenceModel::WithFeederDefaultScale();
  Experiment right(paper);
  right.Run();
  ASSERT_EQ(wrong.days().size(), right.days().size());
  ASSERT_FALSE(wrong.days().empty());
  EXPECT_NE(wrong.days()[0].train_reward, right.days()[0].train_reward);
}

// Topology switched day by day (topology.*): in the field, the model or
// both; the model's switched_lines on top of the field's switching; and a
// residual run on it trains to its end with the lines in its state.
TEST(Experiment, TopologyChangesReachTheFieldTheModelOrBoth) {
  ExperimentOptions o = Small(agents::Method::kWmbo);
  o.topology.options.mode = grid::TopologyMode::kRandom;
  o.topology.options.seed = 3;
  // Ties 32 and 33 and lines of their loops, so that the model's wrong tie
  // 35 below never islands a bus (it would be an error naming it).
  o.topology.options.switchable_lines = {32, 33, 8, 9, 19};
  const grid::Network net = BuildNetwork(o);
  const grid::ModelError model = o.ReferenceModelError();
  const auto lines = [&](const grid::Scenario& s, int day) {
    return grid::WithTopology(net, s, s.TopologyOf(day * grid::kStepsPerDay));
  };
  // Both (default): the model sees the field's topology every day.
  const grid::Scenario both = BuildScenario(o, net);
  ASSERT_TRUE(both.HasTopology());
  const grid::Scenario both_model = ModelScenario(o, net, both, model);
  for (int d = 0; d < both.NumDays(); ++d) {
    for (size_t l = 0; l < net.branches.size(); ++l)
      EXPECT_EQ(lines(both, d).branches[l].in_service, lines(both_model, d).branches[l].in_service);
  }
  // ... with the model's own wrong line 35 on top of it.
  ExperimentOptions wrong = o;
  wrong.reference.error.switched_lines = {35};
  const grid::Scenario wrong_model = ModelScenario(wrong, net, both, wrong.ReferenceModelError());
  for (int d = 0; d < both.NumDays(); ++d) {
    for (size_t l = 0; l < net.branches.size(); ++l) {
      EXPECT_EQ(lines(both, d).branches[l].in_service != lines(wrong_model, d).branches[l].in_service,
                l == 35);
    }
  }
  // Field only: the model keeps the case file's; MBO (exact) sees the field.
  o.topology.applies_to = TopologyTarget::kField;
  const grid::Scenario field = BuildScenario(o, net);
  EXPECT_EQ(field.step_topology, both.step_topology);
  EXPECT_FALSE(ModelScenario(o, net, field, model).HasTopology());
  EXPECT_TRUE(ModelScenario(o, net, field, grid::ModelError::Exact()).HasTopology());
  const opf::ReferenceActions stale = BuildReferenceActions(o, net, field, model);
  // Model only: the field keeps the case file's, the model switches.
  o.topology.applies_to = TopologyTarget::kModel;
  const grid::Scenario model_only = BuildScenario(o, net);
  EXPECT_FALSE(model_only.HasTopology());
  EXPECT_EQ(ModelScenario(o, net, model_only, model).step_topology, both.step_topology);
  // The model's OPF follows what it sees: switched days change its actions.
  o.topology.applies_to = TopologyTarget::kBoth;
  const opf::ReferenceActions follows = BuildReferenceActions(o, net, both, model);
  EXPECT_NE(stale.q_mvar, follows.q_mvar);
  EXPECT_NE(PlanCaches(o).caches[0].key, PlanCaches(Small(agents::Method::kWmbo)).caches[0].key);

  ExperimentOptions wm = Small(agents::Method::kWmSac);
  wm.topology = o.topology;
  wm.baselines = true;
  Experiment e(wm);
  const ExperimentSummary run = e.Run();
  ASSERT_EQ(run.status, ExperimentStatus::kDone) << run.message;
  ASSERT_FALSE(run.days.empty());
  for (const Day& d : run.days) {
    EXPECT_TRUE(std::isfinite(d.test_reward)) << d.day;
    EXPECT_TRUE(std::isfinite(d.volt_var_reward)) << d.day;
  }
}

}  // namespace
}  // namespace vvc::experiment

namespace vvc::experiment {
namespace {

// A three-phase feeder is one more feeder source: a short SAC on IEEE 13
// runs through the same Experiment, stops and resumes bit for bit, records
// every baseline (the three-phase OPF's MBO and WMBO, the local
// controllers'), runs WM-SAC on a local base, and what vvc does not have on
// it (the safety layer) is refused by its key before anything is built.
struct Warnings : BuildObserver {
  std::vector<std::string> lines;
  void OnWarning(const std::string& line) override { lines.push_back(line); }
};

TEST(Experiment, SacOnAThreePhaseFeederRunsStopsAndResumesBitForBit) {
  ExperimentOptions o = Small();
  o.network.feeder = "ieee13";
  o.baselines = true;  // the OPF's and the local controllers'
  Warnings w;
  Experiment e(o, &w);
  ASSERT_TRUE(e.network().IsThreePhase());
  EXPECT_EQ(e.training().environment().StateDim(), 3 * e.network().BusCount() + e.network().DeviceCount());
  for (const std::string& l : w.lines) EXPECT_EQ(l.find("local control"), std::string::npos) << l;
  const ExperimentSummary whole = e.Run();
  ASSERT_EQ(whole.status, ExperimentStatus::kDone) << whole.message;
  ASSERT_EQ(whole.days.size(), 2u);
  for (const Day& d : whole.days) {
    EXPECT_TRUE(std::isfinite(d.test_reward));
    EXPECT_TRUE(std::isfinite(d.volt_var_reward));
    EXPECT_TRUE(std::isfinite(d.droop_reward));
  }
  // MBO's optimum of the accurate model is at least as good as WMBO's of
  // the wrong one, and as either local law.
  ASSERT_TRUE(std::isfinite(whole.final.mbo_test_reward) && std::isfinite(whole.final.wmbo_test_reward));
  EXPECT_GE(whole.final.mbo_test_reward, whole.final.wmbo_test_reward - 1e-6);
  EXPECT_GE(whole.final.mbo_test_reward, whole.final.volt_var_test_reward - 1e-6);
  EXPECT_GE(whole.final.mbo_test_reward, whole.final.droop_test_reward - 1e-6);
  EXPECT_TRUE(SameDays(StoppedAndResumed(o), whole.days));

  ExperimentOptions local = o;
  local.training.method = agents::Method::kWmSac;
  local.base = ResidualBase::kVoltVar;
  local.baselines = false;
  const ExperimentSummary on_local = Experiment(local).Run();
  ASSERT_EQ(on_local.status, ExperimentStatus::kDone) << on_local.message;
  for (const Day& d : on_local.days) EXPECT_TRUE(std::isfinite(d.test_reward));
  ExperimentOptions safe = o;
  safe.env.safety_projection = true;
  EXPECT_THROW(safe.Validate(), core::InputError);
  // The balanced power flow's settings are refused by their keys, not ignored.
  for (const std::string key : {"env.pf_tolerance_pu", "env.pf_max_iterations"}) {
    ExperimentOptions pf = o;
    if (key == "env.pf_tolerance_pu") pf.env.power_flow.tolerance_pu = 1e-9;
    if (key == "env.pf_max_iterations") pf.env.power_flow.max_iterations = 50;
    try {
      pf.Validate();
      ADD_FAILURE() << "accepted " << key << " on ieee13";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

// Any OpenDSS script is a case file: IEEE 13's published script (the file
// the built-in ieee13 was compiled from) with devices at 675, 680 and 671
// runs day for day as the built-in feeder with the same devices.
TEST(Experiment, AnOpenDssScriptIsACaseFileAsTheBuiltInIsAFeeder) {
  ExperimentOptions builtin = Small();
  builtin.network.feeder = "ieee13";
  builtin.network.iber_buses = {675, 680};
  builtin.network.svc_buses = {671};
  ExperimentOptions file = builtin;
  file.network.feeder = "";
  file.network.case_file = std::string(VVC_SOURCE_DIR) + "/tests/data/opendss/ieee13/IEEE13Nodeckt.dss";
  ASSERT_TRUE(file.network.IsThreePhase());
  Experiment a(builtin), b(file);
  ASSERT_TRUE(b.network().IsThreePhase());
  EXPECT_EQ(b.network().DeviceCount(), 3);
  EXPECT_EQ(a.network().BusCount(), b.network().BusCount());
  EXPECT_TRUE(SameDays(a.Run().days, b.Run().days));
  file.network.iber_buses = {9999};
  EXPECT_THROW(Experiment{file}, core::InputError);  // no bus "9999"
}

}  // namespace
}  // namespace vvc::experiment
