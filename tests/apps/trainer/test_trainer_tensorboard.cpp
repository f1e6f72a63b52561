// A real trainer run's tb/ read back by an independent reader (tb_reader.h)
// and checked against days.csv, metrics.csv and summary.yaml.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tb_reader.h"
#include "tensorboard.h"
#include "test_process.h"
#include "vvc/core/owned_files.h"

namespace {

using namespace vvc::test::tb;  // NOLINT: the test's own reader

// ---------------------------------------------------------------------------
// A real run.

const std::string kTrainer = std::string(VVC_BIN_DIR) + "/trainer";
const std::string kConfig = std::string(VVC_SOURCE_DIR) + "/configs/quickstart.yaml";
const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";

std::vector<std::vector<std::string>> Csv(const std::string& path) {
  std::istringstream in(ReadAll(path));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    size_t start = 0;
    for (size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1)
      cells.push_back(line.substr(start, comma - start));
    cells.push_back(line.substr(start));
    rows.push_back(cells);
  }
  return rows;
}

std::int64_t SummaryInt(const std::string& run_dir, const std::string& key) {
  std::istringstream in(ReadAll(run_dir + "/summary.yaml"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ": ", 0) == 0) return std::stoll(line.substr(key.size() + 2));
  ADD_FAILURE() << "summary.yaml: no " << key;
  return -1;
}

// A run stopped after day 2 (a checkpoint), a session that "died" after
// writing events past that checkpoint (the stale records and a torn one),
// then --resume to day 4: tb/ holds every days.csv value and every round's
// loss exactly once, in files whose every record checks out.
TEST(TensorBoard, RunWritesDaysCsvAndLossesOnceAcrossAResume) {
  const std::string dir = TempDir("run");
  const std::string args = " --config " + kConfig + " -q --set algorithm.cache_dir=" + kCache +
                           " --set scenario.train_days=4 --set scenario.test_days=1"
                           " --set agent.hidden=[64,64] --set agent.initial_random_steps=96"
                           " --set run.export_policy=false --set algorithm.name=wm_sac"
                           " --set run.checkpoint_every_days=1";
  const double started = vvc::apps::UnixSeconds();
  const vvc::test::CommandRun first =
      vvc::test::RunCommand(kTrainer + args + " --out " + dir + " --set run.max_steps=192");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ASSERT_EQ(EventFiles(dir).size(), 1u);
  {
    // What a session killed after the checkpoint leaves behind (its event
    // file listed in the run's manifest, as a run lists it).
    vvc::apps::TensorBoardWriter stale(dir, [&dir](const std::string& relative) {
      vvc::core::Manifest m = *vvc::core::Manifest::Read(dir);
      m.AddFile(relative);
      m.Write(dir);
      return dir + "/" + relative;
    });
    stale.Add("day/test_reward", 2, 999.0, 1.0);
    stale.Add("update/critic_loss", 1000000, 999.0, 1.0);
    stale.Flush();
    std::ofstream(stale.path(), std::ios::app | std::ios::binary)
        << vvc::apps::TfRecord("torn").substr(0, 10);
  }
  const vvc::test::CommandRun resumed =
      vvc::test::RunCommand(kTrainer + " --resume " + dir + " -q --set run.max_steps=384");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const double finished = vvc::apps::UnixSeconds();

  // Every record of every file, each file opening with its file_version.
  std::map<std::pair<std::string, std::int64_t>, int> seen;
  std::map<std::pair<std::string, std::int64_t>, float> value;
  const std::vector<std::string> files = EventFiles(dir);
  ASSERT_EQ(files.size(), 3u);
  for (const std::string& f : files) {
    const std::vector<Event> events = ReadEventFile(f);
    ASSERT_FALSE(events.empty()) << f;
    EXPECT_EQ(events[0].file_version, "brain.Event:2") << f;
    for (size_t i = 1; i < events.size(); ++i) {
      ASSERT_EQ(events[i].values.size(), 1u) << f << " record " << i;
      const ScalarValue& v = events[i].values[0];
      EXPECT_TRUE(v.has_value) << v.tag;
      EXPECT_GE(events[i].wall_time, started - 1.0) << v.tag;
      EXPECT_LE(events[i].wall_time, finished + 1.0) << v.tag;
      ++seen[{v.tag, events[i].step}];
      value[{v.tag, events[i].step}] = v.value;
    }
  }
  for (const auto& [key, count] : seen) EXPECT_EQ(count, 1) << key.first << " step " << key.second;

  // day/<column> at step <day> for every non-empty cell of days.csv, nothing else.
  const auto days = Csv(dir + "/days.csv");
  ASSERT_EQ(days.size(), 5u);  // header + 4 days
  size_t day_records = 0;
  for (size_t r = 1; r < days.size(); ++r) {
    const std::int64_t day = std::stoll(days[r][0]);
    EXPECT_EQ(day, static_cast<std::int64_t>(r - 1));
    for (size_t c = 1; c < days[0].size(); ++c) {
      const std::pair<std::string, std::int64_t> key{"day/" + days[0][c], day};
      if (days[r][c].empty()) {
        EXPECT_EQ(seen.count(key), 0u) << key.first << " day " << day << " is empty in days.csv";
        continue;
      }
      ++day_records;
      ASSERT_EQ(seen.count(key), 1u) << key.first << " day " << day;
      EXPECT_FLOAT_EQ(value[key], static_cast<float>(std::stod(days[r][c]))) << key.first << " day " << day;
    }
  }
  EXPECT_GE(day_records, 4u * 14u - 2u * 3u);  // days 0 and 1 may lack the learner's means
  size_t day_tags = 0, critic = 0;
  for (const auto& [key, count] : seen) {
    if (key.first.rfind("day/", 0) == 0) ++day_tags;
    if (key.first == "update/critic_loss") ++critic;
  }
  EXPECT_EQ(day_tags, day_records);

  // update/critic_loss: one record per round with updates (a metrics.csv row
  // with a critic_loss, one environment), the last at the run's update count.
  const auto metrics = Csv(dir + "/metrics.csv");
  const size_t column = std::find(metrics[0].begin(), metrics[0].end(), "critic_loss") - metrics[0].begin();
  ASSERT_LT(column, metrics[0].size());
  std::vector<float> from_csv, from_tb;
  for (size_t r = 1; r < metrics.size(); ++r)
    if (!metrics[r][column].empty()) from_csv.push_back(static_cast<float>(std::stod(metrics[r][column])));
  std::int64_t last_step = 0;
  for (const auto& [key, v] : value) {
    if (key.first != "update/critic_loss") continue;
    from_tb.push_back(v);
    last_step = key.second;
  }
  ASSERT_EQ(from_tb.size(), from_csv.size());
  ASSERT_GT(from_tb.size(), 100u);
  for (size_t i = 0; i < from_tb.size(); ++i) EXPECT_FLOAT_EQ(from_tb[i], from_csv[i]) << "round " << i;
  EXPECT_EQ(last_step, SummaryInt(dir, "updates"));
  EXPECT_EQ(critic, from_tb.size());
  EXPECT_GT(seen.count({"update/alpha", last_step}), 0u);
  EXPECT_GT(seen.count({"update/actor_loss", last_step}), 0u);

  // A new run into the directory starts tb/ afresh.
  const vvc::test::CommandRun again =
      vvc::test::RunCommand(kTrainer + args + " --out " + dir + " --overwrite --set run.max_steps=96");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_EQ(EventFiles(dir).size(), 1u);
  fs::remove_all(dir);
}

}  // namespace
