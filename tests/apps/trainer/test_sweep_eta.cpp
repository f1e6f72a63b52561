#include <gtest/gtest.h>

#include "sweep_eta.h"

namespace vvc::apps {
namespace {

TEST(SweepEta, NothingMeasuredIsNoEstimate) {
  EXPECT_LT(EstimateSecondsLeft({{"sac", 100, 0, -1}, {"sac", 100, 50, -1}}, 2), 0);
}

TEST(SweepEta, EachAlgorithmAtItsOwnSpeed) {
  // mbo: 1 s per 100 steps; wm_sac: 10 s per 100 steps (two samples, 10 and 30 s for 100 and 300 steps).
  const std::vector<TrialProgress> trials = {
      {"mbo", 100, 100, 1},      // done
      {"wm_sac", 100, 100, 10},  // done
      {"wm_sac", 400, 300, 30},  // running: 100 steps left -> 10 s
      {"wm_sac", 1000, 0, -1},   // pending -> 100 s
      {"mbo", 1000, 0, -1},      // pending -> 10 s
  };
  EXPECT_NEAR(EstimateSecondsLeft(trials, 1), 120.0, 1e-9);
  // Two slots halve the work, but the 100 s trial cannot be split.
  EXPECT_NEAR(EstimateSecondsLeft(trials, 2), 100.0, 1e-9);
}

TEST(SweepEta, UnseenAlgorithmIsAsSlowAsTheSlowestSeen) {
  const std::vector<TrialProgress> trials = {{"mbo", 100, 100, 1}, {"sac", 100, 100, 20}, {"td3", 50, 0, -1}};
  EXPECT_NEAR(EstimateSecondsLeft(trials, 1), 10.0, 1e-9);
}

TEST(SweepEta, RandomActionStepsAreFree) {
  // 100 random steps then 200 learning steps at 0.1 s each: 10 s for the first
  // 100 learning steps says 10 s for the other 100, and 20 s for a pending trial.
  const std::vector<TrialProgress> trials = {{"sac", 300, 200, 10, 100}, {"sac", 300, 0, -1, 100}};
  EXPECT_NEAR(EstimateSecondsLeft(trials, 1), 30.0, 1e-9);
  // Still in its random steps: nothing measured yet.
  EXPECT_LT(EstimateSecondsLeft({{"sac", 300, 50, 1, 100}}, 1), 0);
}

TEST(SweepEta, AResumedTrialIsTimedFromItsCheckpoint) {
  // Resumed at step 200 of 300 (100 random steps), 10 s for the 50 steps
  // since: 0.2 s a step, so 10 s for its last 50 and 40 s for a pending one.
  const std::vector<TrialProgress> trials = {{"sac", 300, 250, 10, 100, 200}, {"sac", 300, 0, -1, 100}};
  EXPECT_NEAR(EstimateSecondsLeft(trials, 1), 50.0, 1e-9);
  // Not past its checkpoint yet (its days.csv rows beyond it are redone): nothing measured.
  EXPECT_LT(EstimateSecondsLeft({{"sac", 300, 190, 10, 100, 200}}, 1), 0);
}

TEST(SweepEta, UnknownStepsAndFinishedTrialsAddNothing) {
  const std::vector<TrialProgress> trials = {{"sac", 100, 100, 20}, {"sac", 0, 0, -1}};
  EXPECT_EQ(EstimateSecondsLeft(trials, 2), 0.0);
}

}  // namespace
}  // namespace vvc::apps
