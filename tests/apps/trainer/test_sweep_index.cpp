// index.csv and what a run directory says about its trial.
#include <gtest/gtest.h>

#include "apps_test_util.h"
#include "sweep_index.h"

namespace vvc::apps {
namespace {

using testing::TempDir;
using testing::WriteText;

TEST(SweepIndex, ColumnsRowsAndQuoting) {
  TempDir dir;
  WriteText(dir / "base.yaml", "run: {seed: 0}\n");
  const SweepSpec spec = ParseSweepSpec(
      "base: base.yaml\nlambda: [0.1, 0.2]\naxes: {agent.hidden: [[8, 8]]}\n", "s", dir.path());
  const auto trials = ExpandTrials(spec);
  std::vector<TrialState> states(2);
  states[0].status = TrialStatus::kDone;
  states[0].exit_code = 0;
  states[0].attempts = 1;
  states[0].wall_seconds = 12.34;
  states[1].status = TrialStatus::kFailed;
  states[1].exit_code = 137;
  states[1].rank = 1;
  states[1].message = "failed: \"nan\", at step 3";
  const std::string csv = FormatIndex(spec, trials, states);
  const auto rows = ParseCsv(csv);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"trial", "status", "run_dir", "lambda", "agent.hidden",
                                               "exit_code", "attempts", "wall_seconds", "rank", "message"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"lambda0.1-hidden8x8", "done", "trials/lambda0.1-hidden8x8",
                                               "0.1", "[8, 8]", "0", "1", "12.3", "0", ""}));
  EXPECT_EQ(rows[2],
            (std::vector<std::string>{"lambda0.2-hidden8x8", "failed", "trials/lambda0.2-hidden8x8", "0.2",
                                      "[8, 8]", "137", "0", "", "1", "failed: \"nan\", at step 3"}));
  // The raw text quotes only what needs it.
  EXPECT_NE(csv.find(",\"[8, 8]\","), std::string::npos);
  EXPECT_NE(csv.find("\"failed: \"\"nan\"\", at step 3\""), std::string::npos);
}

TEST(SweepIndex, ParseCsvEdgeCases) {
  EXPECT_EQ(ParseCsv("a,b\n\"x\ny\",\n"), (std::vector<std::vector<std::string>>{{"a", "b"}, {"x\ny", ""}}));
  EXPECT_EQ(ParseCsv("a\r\nb"), (std::vector<std::vector<std::string>>{{"a"}, {"b"}}));
  EXPECT_TRUE(ParseCsv("").empty());
}

}  // namespace
}  // namespace vvc::apps
