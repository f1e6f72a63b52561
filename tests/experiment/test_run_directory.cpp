// The run directory's formats and reader (experiment/run_directory.h): days.csv
// round trips, summary.yaml, and the one rule of what a status and a lock say.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "apps_test_util.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"
#include "vvc/experiment/run_directory.h"

namespace vvc::experiment {
namespace {

using apps::testing::TempDir;
using apps::testing::WriteText;

TEST(DaysCsv, RowsRoundTripAndColumnsAreReadByName) {
  Day d;
  d.day = 3;
  d.test_reward = -4.12345678;
  d.mbo_reward = -4.0;
  d.pf_failures = 2;
  const std::string text = DaysCsvHeader() + DaysCsvRow(d);
  const std::vector<Day> back = ParseDaysCsv(text, "days.csv");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].day, 3);
  EXPECT_DOUBLE_EQ(back[0].test_reward, -4.12345678);
  EXPECT_TRUE(std::isnan(back[0].wmbo_reward));  // an empty cell
  EXPECT_EQ(back[0].pf_failures, 2);
  // Another column order, an extra column, no baselines columns (an older file).
  const std::vector<Day> other = ParseDaysCsv("test_reward,extra,day\n-1.5,7,0\n-2.5,7,1\n", "old.csv");
  ASSERT_EQ(other.size(), 2u);
  EXPECT_DOUBLE_EQ(other[1].test_reward, -2.5);
  EXPECT_TRUE(std::isnan(other[1].mbo_reward));
  EXPECT_THROW(ParseDaysCsv("day,test_reward\n0,abc\n", "bad.csv"), core::InputError);
  EXPECT_THROW(ParseDaysCsv("day,test_reward\n0\n", "bad.csv"), core::InputError);
  EXPECT_THROW(ParseDaysCsv("test_reward\n1\n", "bad.csv"), core::InputError);  // no day column
}

TEST(SummaryFile, FlatKeysNumbersAndNaN) {
  SummaryFile f;
  f.Add("status", "done");
  f.AddNumber("final_test_reward", -4.25);
  f.AddNumber("gap_closed_percent", NAN);
  f.AddInteger("steps", 96);
  EXPECT_EQ(f.Text(), "status: done\nfinal_test_reward: -4.25\ngap_closed_percent: .nan\nsteps: 96\n");
  const SummaryFile back = SummaryFile::Parse("# comment\n" + f.Text());
  EXPECT_EQ(*back.Get("status"), "done");
  EXPECT_DOUBLE_EQ(*back.Number("final_test_reward"), -4.25);
  EXPECT_TRUE(std::isnan(*back.Number("gap_closed_percent")));
  EXPECT_FALSE(back.Number("status").has_value());
  EXPECT_FALSE(back.Get("missing").has_value());
}

TEST(RunRecord, StatusAndLockSayWhatStateARunIsIn) {
  TempDir dir;
  EXPECT_EQ(ReadRun(dir / "missing").state, RunState::kNone);
  WriteText(dir / "done/status.txt", "done\n");
  WriteText(dir / "done/checkpoint.bin", "x");
  WriteText(dir / "done/summary.yaml", "status: done\nwall_seconds: 321.5\n");
  const RunRecord done = ReadRun(dir / "done");
  EXPECT_EQ(done.state, RunState::kDone);
  EXPECT_FALSE(done.Resumable());
  EXPECT_DOUBLE_EQ(*done.summary.Number("wall_seconds"), 321.5);
  // "running" that nobody holds was killed: interrupted, resumable.
  WriteText(dir / "killed/status.txt", "running\n");
  WriteText(dir / "killed/checkpoint.bin", "x");
  EXPECT_EQ(ReadRun(dir / "killed").state, RunState::kInterrupted);
  EXPECT_TRUE(ReadRun(dir / "killed").Resumable());
  {
    const core::DirectoryLock held = core::DirectoryLock::Acquire(dir / "killed");
    const RunRecord running = ReadRun(dir / "killed");
    EXPECT_EQ(running.state, RunState::kRunning);
    EXPECT_EQ(running.holder, ::getpid());
    EXPECT_FALSE(running.Resumable());
  }
  WriteText(dir / "failed/status.txt", "failed: nan loss\n");
  WriteText(dir / "failed/checkpoint.bin", "x");
  EXPECT_EQ(ReadRun(dir / "failed").state, RunState::kFailed);
  EXPECT_EQ(ReadRun(dir / "failed").status, "failed: nan loss");
  EXPECT_TRUE(ReadRun(dir / "failed").Resumable());
  WriteText(dir / "early/status.txt", "running\n");
  EXPECT_FALSE(ReadRun(dir / "early").Resumable());  // killed before its first checkpoint
  EXPECT_EQ(StateOf("interrupted", false), RunState::kInterrupted);
  EXPECT_EQ(StateOf("", true), RunState::kRunning);
}

}  // namespace
}  // namespace vvc::experiment
