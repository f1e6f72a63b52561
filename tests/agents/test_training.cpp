// The training library without the app: the residual policy's table and
// composition against ActionMap, runs bit-identical for any number of
// threads with the learner acting (the race this design fixes), save/load
// in the middle of a run, the residual method at lambda = 0 against the
// reference OPF's own trajectory, and a short run that learns.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "training_util.h"
#include "vvc/agents/residual_policy.h"
#include "vvc/agents/training.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::agents {
namespace {

using test::MakeEnv;
using test::Recorder;

// A synthetic table (no Ipopt): smooth a_m per step, step 5 failed.
opf::ReferenceActions SyntheticReference(const grid::Environment& env) {
  opf::ReferenceActions r;
  r.num_steps = env.scenario().num_steps;
  r.num_devices = env.ActionDim();
  for (int t = 0; t < r.num_steps; ++t) {
    for (int d = 0; d < r.num_devices; ++d) r.q_mvar.push_back(1.5 * std::sin(0.05 * t + d) + 0.5);
    r.status.push_back(t == 5 ? opf::OpfStatus::kInfeasible : opf::OpfStatus::kOptimal);
  }
  r.failed_steps = 1;
  return r;
}

// test::SmallOptions with `envs` environments on `threads` threads, 240
// steps of one update each (seed 11).
TrainingOptions SmallOptions(Method method, int envs, int threads) {
  TrainingOptions o = test::SmallOptions(method, 240);
  o.updates_per_step = 1;
  o.seed = 11;
  o.num_envs = envs;
  o.num_threads = threads;
  return o;
}

void ExpectSameSteps(const std::vector<TrainingStep>& a, const std::vector<TrainingStep>& b,
                     size_t from = 0) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = from; i < a.size(); ++i) {
    ASSERT_EQ(a[i].env_id, b[i].env_id) << i;
    ASSERT_EQ(a[i].step, b[i].step) << i;
    ASSERT_EQ(a[i].train.reward, b[i].train.reward) << i;  // bit for bit
    ASSERT_EQ(a[i].test.reward, b[i].test.reward) << i;
    ASSERT_EQ(a[i].train.loss_mw, b[i].train.loss_mw) << i;
  }
}

TEST(ReferenceTable, ClipsFlagsFallbacksAndChecksItsInput) {
  const std::vector<double> lo = {-2.0, 0.0}, hi = {2.0, 2.0};
  opf::ReferenceActions r;
  r.num_steps = 3;
  r.num_devices = 2;
  r.q_mvar = {0.5, 2.0000001, -2.5, 1.0, 0.5, 2.0000001};  // step 1 failed: opf left its fallback there
  r.status = {opf::OpfStatus::kOptimal, opf::OpfStatus::kInfeasible, opf::OpfStatus::kOptimal};
  const ReferenceTable table = ReferenceTable::FromOpf(r, lo, hi);
  EXPECT_EQ(table.num_steps(), 3);
  EXPECT_EQ(table.fallback_steps(), 1);
  EXPECT_FALSE(table.Fallback(0));
  EXPECT_TRUE(table.Fallback(1));
  EXPECT_FALSE(table.Fallback(7));
  EXPECT_EQ(table.Row(0)[1], 2.0);   // an overshoot of the bound by solver tolerance is clipped
  EXPECT_EQ(table.Row(1)[0], -2.0);  // rows are clipped whatever their status
  EXPECT_EQ(table.Row(2)[0], 0.5);
  EXPECT_THROW(table.Row(3), core::InputError);
  EXPECT_THROW(table.Row(-1), core::InputError);
  opf::ReferenceActions wrong = r;
  wrong.num_devices = 3;
  EXPECT_THROW(ReferenceTable::FromOpf(wrong, lo, hi), core::InputError);
  opf::ReferenceActions nan = r;
  nan.q_mvar[3] = NAN;
  EXPECT_THROW(ReferenceTable::FromOpf(nan, lo, hi), core::InputError);
}

TEST(ResidualPolicy, ComposesThroughTheActionMapWithEachStepsReference) {
  const std::vector<double> lo = {-2.0, 0.0}, hi = {2.0, 2.0};
  auto table = std::make_shared<const ReferenceTable>(std::vector<double>{0.5, 1.5, -1.0, 0.2, 1.9, 0.0},
                                                      std::vector<bool>{true, true, true}, lo, hi);
  const ActionMap map(lo, hi, {ActionMapKind::kResidual, 0.4});
  const ResidualPolicy policy(map, table);
  const int steps[3] = {2, 0, 1};
  const double pre[6] = {0.3, -1.0, 1.0, 0.0, -0.5, 0.7};
  double mvar[6], one[2];
  policy.Compose(3, steps, pre, mvar);
  for (int i = 0; i < 3; ++i) {
    map.Map(pre + 2 * i, table->Row(steps[i]), one);
    EXPECT_EQ(mvar[2 * i], one[0]);
    EXPECT_EQ(mvar[2 * i + 1], one[1]);
  }
  // The model-based action is a_m itself, stored as its linear pre-action.
  double stored[6];
  policy.ReferenceActions(3, steps, stored, mvar);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(mvar[2 * i], table->Row(steps[i])[0]);
    double back[2];
    ActionMap(lo, hi, {}).Map(stored + 2 * i, nullptr, back);
    EXPECT_NEAR(back[0], mvar[2 * i], 1e-15);
    EXPECT_NEAR(back[1], mvar[2 * i + 1], 1e-15);
  }
  EXPECT_THROW(ResidualPolicy(map, nullptr), core::InputError);
  const ResidualPolicy linear(ActionMap(lo, hi, {}), nullptr);
  EXPECT_THROW(linear.ReferenceActions(1, steps, stored, mvar), core::InputError);
}

// The determinism the rollout race broke: several environments, the learner
// acting (exploration and deterministic actions, learning phase included),
// 1 and 2 threads, and a repeat.
TEST(Training, BitIdenticalForAnyThreadCountWithTheLearnerActing) {
  const grid::Environment env = MakeEnv(2);
  const opf::ReferenceActions ref = SyntheticReference(env);
  for (Method method : {Method::kWmSac, Method::kTd3}) {
    Recorder one, two, again;
    Training(env, &ref, SmallOptions(method, 4, 1)).Run(&one);
    Training(env, &ref, SmallOptions(method, 4, 2)).Run(&two);
    Training(env, &ref, SmallOptions(method, 4, 2)).Run(&again);
    ASSERT_EQ(one.steps.size(), 240u);
    ExpectSameSteps(one.steps, two.steps);
    ExpectSameSteps(two.steps, again.steps);
    ASSERT_FALSE(one.losses.empty()) << "the learning phase was reached";
    ASSERT_EQ(one.losses.size(), two.losses.size());
    for (size_t i = 0; i < one.losses.size(); ++i) {
      if (std::isnan(one.losses[i])) {
        EXPECT_TRUE(std::isnan(two.losses[i]));
      } else {
        EXPECT_EQ(one.losses[i], two.losses[i]) << ToString(method) << " " << i;
      }
    }
    // Learned actions differ from step to step (the learner really acted).
    EXPECT_NE(one.steps[200].train.reward, one.steps[201].train.reward);
  }
}

TEST(Training, SaveAndLoadInTheMiddleContinueBitForBit) {
  const grid::Environment env = MakeEnv(2);
  const opf::ReferenceActions ref = SyntheticReference(env);
  Recorder whole;
  Training(env, &ref, SmallOptions(Method::kWmSac, 2, 2)).Run(&whole);

  Recorder first, second;
  Training a(env, &ref, SmallOptions(Method::kWmSac, 2, 2));
  int rounds = 0;
  a.Run(&first, [&rounds] { return rounds++ == 70; });  // stopped mid-day, in the learning phase
  EXPECT_EQ(a.counters().steps, 140);
  const std::string state = a.SaveState();
  Training b(env, &ref, SmallOptions(Method::kWmSac, 2, 1));  // another thread count
  b.LoadState(state);
  EXPECT_EQ(b.counters().steps, 140);
  const TrainingResult r = b.Run(&second);
  EXPECT_EQ(r.status, TrainingStatus::kDone);
  first.steps.insert(first.steps.end(), second.steps.begin(), second.steps.end());
  ExpectSameSteps(whole.steps, first.steps);
  first.days.insert(first.days.end(), second.days.begin(), second.days.end());
  ASSERT_EQ(first.days.size(), whole.days.size());
  for (size_t i = 0; i < whole.days.size(); ++i)
    EXPECT_EQ(first.days[i].test_reward, whole.days[i].test_reward);

  // A state of another shape is refused with a clear error.
  Training other(env, &ref, SmallOptions(Method::kWmSac, 3, 1));
  EXPECT_THROW(other.LoadState(state), core::InputError);
  EXPECT_THROW(b.LoadState(state.substr(0, state.size() / 2)), core::InputError);
}

// The residual method at lambda = 0 applies a_m exactly: whatever the
// learner does, its training steps are those of WMBO bit for bit. And the
// model-based run tests its own action (test = train).
TEST(Training, ResidualAtLambdaZeroFollowsTheReferenceOpf) {
  const grid::Environment env = MakeEnv(1);
  const opf::ReferenceActions ref = SyntheticReference(env);
  TrainingOptions wm = SmallOptions(Method::kWmSac, 1, 1);
  wm.lambda = 0.0;
  wm.total_steps = 96;
  TrainingOptions wmbo = wm;
  wmbo.method = Method::kWmbo;
  Recorder residual, model;
  Training(env, &ref, wm).Run(&residual);
  const TrainingResult r = Training(env, &ref, wmbo).Run(&model);
  EXPECT_EQ(r.updates, 0);
  ASSERT_EQ(residual.steps.size(), model.steps.size());
  for (size_t i = 0; i < model.steps.size(); ++i) {
    ASSERT_EQ(residual.steps[i].train.reward, model.steps[i].train.reward) << i;
    ASSERT_EQ(residual.steps[i].test.reward, model.steps[i].train.reward) << i;
    ASSERT_EQ(model.steps[i].test.reward, model.steps[i].train.reward);
    EXPECT_EQ(model.steps[i].reference_fallback, model.steps[i].step == 5);
  }
  ASSERT_EQ(model.days.size(), 1u);
  EXPECT_EQ(Training(env, &ref, wmbo).counters().ref_fallbacks, 0);
}

// A few hundred steps through the library alone, on the real reference OPF
// (Ipopt, the 1.5x R/X model): it runs to the end, reports every whole day
// (not the partial last one, which a longer run would finish), and
// the critic learns the reward (its loss falls more than 4x from the first
// learning day to the fourth day).
TEST(Training, AShortRunThroughTheLibraryAloneLearns) {
  const grid::Environment env = MakeEnv(4);
  opf::ReferenceCacheOptions co;
  co.model.rx_scale = 1.5;
  const opf::ReferenceActions ref = opf::ComputeReferenceActions(env.network(), env.scenario(), co);
  TrainingOptions o = SmallOptions(Method::kWmSac, 1, 1);
  o.total_steps = 4 * 96 + 20;  // a partial last day too
  o.initial_random_steps = 96;
  o.updates_per_step = 4;
  for (auto* hidden : {&o.sac.actor_hidden, &o.sac.critic_hidden}) *hidden = {64, 64};
  o.sac.batch_size = 32;
  o.train_days = grid::DayRange{0, 4};
  Recorder rec;
  Training training(env, &ref, o);
  const TrainingResult r = training.Run(&rec);
  EXPECT_EQ(r.status, TrainingStatus::kDone) << r.message;
  EXPECT_EQ(r.steps, o.total_steps);
  EXPECT_EQ(r.updates, 4 * (o.total_steps - 96 + 1));  // from the last random step on
  ASSERT_EQ(rec.days.size(), 4u);
  EXPECT_EQ(r.days, 4);
  for (const TrainingDay& d : rec.days) EXPECT_EQ(d.steps, 96);
  EXPECT_TRUE(std::isnan(rec.days[0].critic_loss) || rec.days[0].critic_loss > 0);
  ASSERT_TRUE(std::isfinite(rec.days[1].critic_loss));
  EXPECT_LT(rec.days[3].critic_loss, 0.25 * rec.days[1].critic_loss)
      << rec.days[1].critic_loss << " -> " << rec.days[3].critic_loss;
  EXPECT_TRUE(training.done());
  EXPECT_EQ(Training(env, &ref, o).Run(nullptr, [] { return true; }).status, TrainingStatus::kStopped);
}

TEST(Training, BadOptionsAndMissingReferenceAreInputErrors) {
  const grid::Environment env = MakeEnv(1);
  TrainingOptions o = SmallOptions(Method::kWmSac, 1, 1);
  EXPECT_THROW(Training(env, nullptr, o), core::InputError);  // wm_sac needs a_m
  o.method = Method::kSac;
  EXPECT_NO_THROW(Training(env, nullptr, o));
  o.num_threads = 2;
  EXPECT_THROW(Training(env, nullptr, o), core::InputError);
  o.num_threads = 1;
  o.lambda = 1.5;
  EXPECT_THROW(Training(env, nullptr, o), core::InputError);
  EXPECT_THROW(ParseMethod("ppo"), core::InputError);
  EXPECT_EQ(ParseMethod("wm_sac_w"), Method::kWmSacW);
  EXPECT_STREQ(ToString(Method::kWmTd3), "wm_td3");
}

}  // namespace
}  // namespace vvc::agents
