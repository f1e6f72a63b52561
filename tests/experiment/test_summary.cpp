// The summary's figures, each defined once (experiment/summary.h).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "vvc/experiment/summary.h"

namespace vvc::experiment {
namespace {

TEST(GapClosed, ShareOfTheWay_AndNaNWhenTheGapIsRoundingOrMissing) {
  EXPECT_DOUBLE_EQ(GapClosedPercent(-4.0, -5.0, -3.0), 50.0);
  EXPECT_DOUBLE_EQ(GapClosedPercent(-5.0, -5.0, -3.0), 0.0);
  EXPECT_DOUBLE_EQ(GapClosedPercent(-2.0, -5.0, -3.0), 150.0);
  EXPECT_TRUE(std::isnan(GapClosedPercent(NAN, -5.0, -3.0)));
  EXPECT_TRUE(std::isnan(GapClosedPercent(-4.0, NAN, -3.0)));
  // MBO not better than WMBO: no gap to close.
  EXPECT_TRUE(std::isnan(GapClosedPercent(-4.0, -3.0, -5.0)));
  // The one-step 118-bus warm-up of the λ sweep: a gap of 3.1e-6 relative is
  // float rounding, not a gap (it printed 0.2 %).
  EXPECT_TRUE(std::isnan(GapClosedPercent(-0.0683845693, -0.0683845697, -0.0683843544)));
  // The real 118-bus gap, 8.6e-4 relative, stays.
  EXPECT_TRUE(std::isfinite(GapClosedPercent(-11.62, -11.6285, -11.6185)));
}

TEST(FinalMeans, TheLastFiftyDaysFiniteValuesOnly) {
  std::vector<Day> days(60);
  for (int i = 0; i < 60; ++i) {
    days[i].day = i;
    days[i].test_reward = i;
    days[i].critic_loss = i % 2 ? NAN : 1.0;
    days[i].mbo_reward = -1.0;
    days[i].wmbo_reward = -3.0;
  }
  const FinalMetrics m = FinalMeans(days);
  EXPECT_EQ(m.first_day, 10u);
  EXPECT_EQ(m.days, 50);
  EXPECT_DOUBLE_EQ(m.test_reward, (10 + 59) / 2.0);
  EXPECT_DOUBLE_EQ(m.critic_loss, 1.0);
  EXPECT_DOUBLE_EQ(m.gap_closed_percent, 100.0 * (34.5 - -3.0) / (-1.0 - -3.0));
  EXPECT_TRUE(std::isnan(m.wmbo_test_loss_mw));  // TrainingDay's NaN default: not evaluated
  const FinalMetrics all = MeansFrom(days, 0);
  EXPECT_EQ(all.days, 60);
  EXPECT_DOUBLE_EQ(all.test_reward, 29.5);
  // summary.yaml's keys, in order, the gap last.
  const auto keys = ResultKeys(m);
  EXPECT_EQ(keys.front().first, "final_train_reward");
  EXPECT_EQ(keys.back().first, "gap_closed_percent");
}

}  // namespace
}  // namespace vvc::experiment
