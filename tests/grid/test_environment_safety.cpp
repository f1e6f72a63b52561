// The environment with the safety layer (safety_projection): every applied
// action is in band by an independent power flow, the reward is the
// documented one, and clones and saved states still continue bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "env_test_util.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/powerflow.h"

namespace vvc::grid {
namespace {

using test::NoisyScenario;

// Heavier loads than the paper's, so that random set-points leave the band
// often (under 0.95 at the peak, over 1.05 at night with full injection).
Network Heavy() {
  Network net = BuiltinFeeder("ieee33");
  ScaleLoads(net, 1.3);
  return net;
}

EnvironmentOptions Projecting() {
  EnvironmentOptions o;
  o.safety_projection = true;
  return o;
}

std::vector<double> RandomAction(const Environment& env, core::Rng& rng) {
  std::vector<double> a(env.ActionDim());
  for (int d = 0; d < env.ActionDim(); ++d)
    a[d] = rng.Uniform(env.action_low_mvar()[d], env.action_high_mvar()[d]);
  return a;
}

// A day of random actions: the layer moves the unsafe ones; what it applies
// is what an environment without it measures in band; the reward is the
// applied action's plus c_v times the proposal's own violation, which is what
// the environment without the layer charges for the proposal.
TEST(EnvironmentSafety, EveryAppliedActionIsInBandAndChargedAsDocumented) {
  const Network net = Heavy();
  const auto scenario = NoisyScenario(net, 1, 3);
  Environment shielded(net, scenario, Projecting());
  Environment plain(net, scenario);  // follows the applied actions
  core::Rng rng(8);
  int moved = 0;
  for (int t = 0; t < 96; ++t) {
    const std::vector<double> proposal = RandomAction(shielded, rng);
    const StepInfo unshielded = plain.Evaluate(proposal.data());
    const StepInfo info = shielded.Step(proposal.data());
    ASSERT_TRUE(info.safety_status == SafetyStatus::kSafe || info.safety_status == SafetyStatus::kCorrected)
        << t << " " << ToString(info.safety_status);
    const std::vector<double> applied = shielded.applied_action();
    const StepInfo truth = plain.Step(applied.data());
    EXPECT_FALSE(truth.violated) << t;
    EXPECT_FALSE(info.violated) << t;
    EXPECT_NEAR(info.loss_mw, truth.loss_mw, 1e-7) << t;
    EXPECT_NEAR(info.proposal_violation_pu, unshielded.violation_pu, 1e-7) << t;
    if (info.safety_status == SafetyStatus::kSafe) {
      EXPECT_EQ(applied, proposal) << t;
      EXPECT_EQ(info.correction_mvar, 0.0);
      EXPECT_NEAR(info.reward, unshielded.reward, 1e-7) << t;
    } else {
      ++moved;
      EXPECT_GT(unshielded.violation_pu, 0.0) << t;
      EXPECT_GT(info.correction_mvar, 0.0) << t;
      EXPECT_NEAR(info.reward, truth.reward - 50.0 * unshielded.violation_pu, 1e-7) << t;
    }
    EXPECT_GE(info.safety_seconds, 0.0);
    EXPECT_EQ(shielded.state(), plain.state()) << t;  // the same loads met the same action
  }
  EXPECT_GT(moved, 10);  // the heavy day exercises the layer
  EXPECT_LT(moved, 96);
}

// Evaluate applies the layer too, and its reward is the applied action's.
TEST(EnvironmentSafety, EvaluateIsShieldedWithTheAppliedActionsReward) {
  const Network net = Heavy();
  const auto scenario = NoisyScenario(net, 1, 3);
  Environment shielded(net, scenario, Projecting());
  Environment plain(net, scenario);
  shielded.Reset(44);
  plain.Reset(44);
  const std::vector<double> absorb = {-2.0, -2.0, -2.0, 0.0};  // deep under 0.95 at the peak
  const StepInfo info = shielded.Evaluate(absorb.data());
  ASSERT_EQ(info.safety_status, SafetyStatus::kCorrected);
  EXPECT_FALSE(info.violated);
  EXPECT_GT(info.proposal_violation_pu, 0.01);
  EXPECT_NEAR(info.reward, -info.loss_mw, 1e-12);
  EXPECT_EQ(shielded.step(), 44);  // nothing moved
}

TEST(EnvironmentSafety, CloneAndSavedStateContinueBitForBit) {
  const Network net = Heavy();
  Environment a(net, NoisyScenario(net, 2, 14), Projecting());
  core::Rng rng(4);
  for (int k = 0; k < 37; ++k) a.Step(RandomAction(a, rng).data());
  Environment b = a.Clone();
  Environment c(net, NoisyScenario(net, 2, 14), Projecting());
  c.LoadState(a.SaveState());
  int moved = 0;
  for (int k = 0; k < 80; ++k) {
    const std::vector<double> q = RandomAction(a, rng);
    const StepInfo ea = a.Evaluate(q.data()), eb = b.Evaluate(q.data()), ec = c.Evaluate(q.data());
    ASSERT_EQ(ea.reward, eb.reward) << k;
    ASSERT_EQ(ea.reward, ec.reward) << k;
    const StepInfo sa = a.Step(q.data()), sb = b.Step(q.data()), sc = c.Step(q.data());
    ASSERT_EQ(sa.reward, sb.reward) << k;
    ASSERT_EQ(sa.reward, sc.reward) << k;
    ASSERT_EQ(a.applied_action(), b.applied_action()) << k;
    ASSERT_EQ(a.applied_action(), c.applied_action()) << k;
    ASSERT_EQ(a.state(), c.state()) << k;
    moved += sa.safety_status != SafetyStatus::kSafe;
  }
  EXPECT_GT(moved, 5);
}

TEST(EnvironmentSafety, BadLayerSettingsAreRejected) {
  const Network net = BuiltinFeeder("ieee33");
  EnvironmentOptions o = Projecting();
  o.safety_margin_pu = -0.1;
  EXPECT_THROW(Environment(net, NoisyScenario(net, 1, 1), o), core::InputError);
  o = Projecting();
  o.safety_max_linearisations = 0;
  EXPECT_THROW(Environment(net, NoisyScenario(net, 1, 1), o), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
