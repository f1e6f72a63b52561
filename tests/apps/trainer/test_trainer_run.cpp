// End-to-end runs of the real trainer binary on small configurations.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_process.h"

namespace fs = std::filesystem;

namespace {

const std::string kTrainer = std::string(VVC_BIN_DIR) + "/trainer";
const std::string kConfig = std::string(VVC_SOURCE_DIR) + "/configs/quickstart.yaml";
// Shared by the tests (and across runs): reference actions are deterministic.
const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";
const std::string kShared = VVC_SHARED_DATA;

using vvc::test::CommandRun;
using vvc::test::RunCommand;

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_trainer_test_" + std::to_string(getpid()) + "_" + name;
  fs::remove_all(dir);
  return dir;
}

// A small, fast configuration: 33-bus, tiny networks, few days.
std::string SmallArgs(int train_days, const std::string& algorithm) {
  return " --config " + kConfig + " -q --set algorithm.cache_dir=" + kCache +
         " --set scenario.train_days=" + std::to_string(train_days) +
         " --set scenario.test_days=1 --set agent.hidden=[64,64] --set agent.initial_random_steps=96"
         " --set run.export_policy=false --set algorithm.name=" +
         algorithm;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// metrics.csv without the update_ms column (wall time, the only column that
// legitimately differs between two runs).
std::string MetricsWithoutTiming(const std::string& run_dir) {
  std::istringstream in(ReadAll(run_dir + "/metrics.csv"));
  std::string line, out;
  int timing_column = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (timing_column < 0) {
      for (size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == "update_ms") timing_column = static_cast<int>(i);
    }
    for (size_t i = 0; i < cells.size(); ++i)
      if (static_cast<int>(i) != timing_column) out += cells[i] + ",";
    out += "\n";
  }
  return out;
}

// Column `name` of days.csv.
std::vector<double> DayColumn(const std::string& run_dir, const std::string& name) {
  std::istringstream in(ReadAll(run_dir + "/days.csv"));
  std::string line;
  std::getline(in, line);
  int column = -1, i = 0;
  std::stringstream header(line);
  std::string cell;
  while (std::getline(header, cell, ',')) {
    if (cell == name) column = i;
    ++i;
  }
  std::vector<double> values;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    for (int k = 0; std::getline(ss, cell, ','); ++k)
      if (k == column) values.push_back(std::stod(cell));
  }
  return values;
}

// The value of `key` in a run's summary.yaml (NaN when absent or .nan).
double SummaryValue(const std::string& run_dir, const std::string& key) {
  std::istringstream in(ReadAll(run_dir + "/summary.yaml"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ": ", 0) == 0) {
      const std::string v = line.substr(key.size() + 2);
      return v == ".nan" ? NAN : std::stod(v);
    }
  }
  return NAN;
}

double MeanOfLast(const std::vector<double>& v, size_t n) {
  double s = 0;
  for (size_t i = v.size() - n; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(n);
}

TEST(Trainer, ResumeGivesIdenticalMetrics) {
  const std::string straight = TempDir("straight"), split = TempDir("split");
  const std::string args = SmallArgs(4, "wm_sac") + " --set run.checkpoint_every_days=1";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + straight).exit_code, 0);
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + split + " --set run.max_steps=192").exit_code, 0);
  // Only run.* keys may change on resume: anything else changes the experiment.
  const CommandRun refused = RunCommand(kTrainer + " --resume " + split + " -q --set agent.batch_size=3");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("agent.batch_size=3: a resumed run takes only run.* keys"), std::string::npos)
      << refused.output;
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + split + " -q --set run.max_steps=384");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const std::string a = MetricsWithoutTiming(straight), b = MetricsWithoutTiming(split);
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 385);
  EXPECT_EQ(a, b);
  EXPECT_EQ(ReadAll(straight + "/days.csv"), ReadAll(split + "/days.csv"));
  EXPECT_EQ(ReadAll(split + "/status.txt"), "done\n");
  fs::remove_all(straight);
  fs::remove_all(split);
}

// The local baselines: days.csv's volt_var_* and droop_* columns and
// summary.yaml's keys; a run whose days.csv has no such columns (as a run
// made before vvc had them) resumes without them, to the bytes of a run made
// so throughout; a residual run on the volt-var curve needs no rx_scale.
TEST(Trainer, TheLocalBaselinesAreRecordedAndAnOlderRunResumesWithoutThem) {
  const std::string with = TempDir("local_with"), without = TempDir("local_without"),
                    split = TempDir("local_split"), curve = TempDir("local_curve");
  const std::string args = SmallArgs(2, "wm_sac") + " --set run.checkpoint_every_days=1";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + with).exit_code, 0);
  const std::string header = ReadAll(with + "/days.csv").substr(0, ReadAll(with + "/days.csv").find('\n'));
  EXPECT_NE(header.find(",pf_failures,volt_var_reward,volt_var_loss_mw,volt_var_violation_rate,droop_reward,"
                        "droop_loss_mw,droop_violation_rate"),
            std::string::npos)
      << header;
  for (const double r : DayColumn(with, "volt_var_reward")) EXPECT_LT(r, 0.0);
  EXPECT_LT(SummaryValue(with, "droop_test_reward"), 0.0);

  const std::string old_style = args + " --set run.local_baselines=false";
  ASSERT_EQ(RunCommand(kTrainer + old_style + " --out " + without).exit_code, 0);
  EXPECT_EQ(ReadAll(without + "/days.csv").find("volt_var"), std::string::npos);
  ASSERT_EQ(RunCommand(kTrainer + old_style + " --out " + split + " --set run.max_steps=96").exit_code, 0);
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + split +
                                        " -q --set run.max_steps=0 --set run.local_baselines=true");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(ReadAll(without + "/days.csv"), ReadAll(split + "/days.csv"));
  EXPECT_NE(ReadAll(split + "/log.txt").find("resumed without those baselines"), std::string::npos);
  // The paper's columns are the same with the local baselines or without.
  EXPECT_EQ(DayColumn(with, "test_reward"), DayColumn(without, "test_reward"));
  EXPECT_EQ(DayColumn(with, "wmbo_reward"), DayColumn(without, "wmbo_reward"));

  const CommandRun base = RunCommand(kTrainer + args +
                                     " --set algorithm.base=volt_var --set run.export_policy=true"
                                     " --out " +
                                     curve);
  ASSERT_EQ(base.exit_code, 0) << base.output;
  EXPECT_NE(ReadAll(curve + "/log.txt").find("local control volt_var"), std::string::npos);
  // Its policy evaluated on the test day (the curve's actions its base there
  // too, built by the evaluation from the run's configuration).
  const CommandRun eval = RunCommand(kTrainer + " --evaluate " + curve + " -q --out " + curve + "_eval");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_EQ(DayColumn(curve + "_eval", "volt_var_reward").size(), 1u);
  EXPECT_TRUE(std::isfinite(DayColumn(curve + "_eval", "test_reward")[0]));
  for (const std::string& d : {with, without, split, curve, curve + "_eval"}) fs::remove_all(d);
}

// safety.mode: projection through the trainer: days.csv carries the
// layer's columns, no step leaves the band, a stopped run resumes to the
// same bytes, and a policy trained without the layer is evaluated with it.
TEST(Trainer, TheSafetyLayerRunsResumesAndEvaluates) {
  const std::string straight = TempDir("safe_straight"), split = TempDir("safe_split"),
                    plain = TempDir("safe_plain"), eval = TempDir("safe_eval");
  const std::string args =
      SmallArgs(2, "sac") + " --set run.checkpoint_every_days=1 --set safety.mode=projection";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + straight).exit_code, 0);
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + split + " --set run.max_steps=96").exit_code, 0);
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + split + " -q --set run.max_steps=0");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(ReadAll(straight + "/days.csv"), ReadAll(split + "/days.csv"));
  EXPECT_EQ(MetricsWithoutTiming(straight), MetricsWithoutTiming(split));
  const std::string metrics = ReadAll(straight + "/metrics.csv");
  EXPECT_NE(metrics.substr(0, metrics.find('\n')).find(",safety_status,test_safety_status,correction_mvar"),
            std::string::npos);
  EXPECT_NE(metrics.find(",corrected,"), std::string::npos);  // the random phase needs the layer
  EXPECT_EQ(DayColumn(straight, "test_violation_rate"), std::vector<double>(2, 0.0));
  EXPECT_EQ(DayColumn(straight, "violation_rate"), std::vector<double>(2, 0.0));  // the random phase too
  EXPECT_EQ(DayColumn(straight, "unsafe_steps"), std::vector<double>(2, 0.0));
  EXPECT_GT(DayColumn(straight, "corrected_rate")[0], 0.0);
  EXPECT_EQ(SummaryValue(straight, "final_violating_steps"), 0.0);
  EXPECT_GT(SummaryValue(straight, "final_safety_ms"), 0.0);

  ASSERT_EQ(
      RunCommand(kTrainer + SmallArgs(2, "sac") + " --set run.export_policy=true --out " + plain).exit_code,
      0);
  EXPECT_EQ(ReadAll(plain + "/days.csv").find("corrected_rate"), std::string::npos);  // none: as before
  EXPECT_EQ(ReadAll(plain + "/metrics.csv").find("safety_status"), std::string::npos);
  EXPECT_TRUE(std::isnan(SummaryValue(plain, "final_test_cost")));
  const CommandRun shielded =
      RunCommand(kTrainer + " --evaluate " + plain + " --set safety.mode=projection --out " + eval);
  ASSERT_EQ(shielded.exit_code, 0) << shielded.output;
  EXPECT_NE(shielded.output.find("safety layer: moved"), std::string::npos) << shielded.output;
  EXPECT_EQ(DayColumn(eval, "test_violation_rate"), std::vector<double>(1, 0.0));
  EXPECT_EQ(SummaryValue(eval, "final_test_unsafe_steps"), 0.0);
  for (const std::string& d : {straight, split, plain, eval}) fs::remove_all(d);
}

// A committed record is reproducible from its own config.yaml: rerunning it
// with run.max_steps = N gives the first N / 96 rows of its days.csv, byte
// for byte (docs/REPRODUCTION.md relies on this).
TEST(Trainer, AShortRerunOfARunsConfigIsAPrefixOfItsDays) {
  const std::string whole = TempDir("prefix_whole"), prefix = TempDir("prefix_short");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(3, "wm_sac") + " --out " + whole).exit_code, 0);
  const CommandRun rerun =
      RunCommand(kTrainer + " -q --config " + whole + "/config.yaml --set run.max_steps=192 --out " + prefix);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.output;
  const std::string a = ReadAll(whole + "/days.csv"), b = ReadAll(prefix + "/days.csv");
  ASSERT_EQ(std::count(a.begin(), a.end(), '\n'), 4);  // header + 3 days
  ASSERT_EQ(std::count(b.begin(), b.end(), '\n'), 3);  // header + 2 days
  EXPECT_EQ(a.substr(0, b.size()), b);
  fs::remove_all(whole);
  fs::remove_all(prefix);
}

TEST(Trainer, KillNineThenResumeLosesNothing) {
  const std::string reference = TempDir("ref"), killed = TempDir("killed");
  const std::string args = SmallArgs(6, "sac") + " --set run.checkpoint_every_days=1";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + reference).exit_code, 0);

  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const std::string cmd = kTrainer + args + " --out " + killed + " >/dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait for a checkpoint, then kill the process mid-run.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (!fs::exists(killed + "/checkpoint.bin") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(fs::exists(killed + "/checkpoint.bin"));
  const bool finished_anyway = ReadAll(killed + "/status.txt") == "done\n";
  if (!finished_anyway) {
    EXPECT_TRUE(WIFSIGNALED(status));
    EXPECT_EQ(ReadAll(killed + "/status.txt"), "running\n");
  }
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + killed + " -q");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(MetricsWithoutTiming(killed), MetricsWithoutTiming(reference));
  EXPECT_EQ(ReadAll(killed + "/days.csv"), ReadAll(reference + "/days.csv"));
  for (const auto& entry : fs::directory_iterator(killed)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << "left-over " << entry.path();
  }
  fs::remove_all(reference);
  fs::remove_all(killed);
}

TEST(Trainer, NanInTrainingStopsWithClearMessageAndKeepsCheckpoint) {
  const std::string dir = TempDir("nan");
  // Day 1 ends at step 192 (checkpoint); update 400 is during day 2. The
  // fault is the trainer's testing hook, an environment variable.
  const std::string fault = "VVC_TEST_NAN_AT_UPDATE=400 ";
  const CommandRun r =
      RunCommand(fault + kTrainer + SmallArgs(4, "sac") + " --set run.checkpoint_every_days=1 --out " + dir);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("non-finite"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("warning: VVC_TEST_NAN_AT_UPDATE=400"), std::string::npos) << r.output;
  EXPECT_EQ(ReadAll(dir + "/config.yaml").find("nan_at_update"), std::string::npos);  // not a config key
  const std::string status = ReadAll(dir + "/status.txt");
  EXPECT_EQ(status.rfind("failed:", 0), 0u) << status;
  EXPECT_TRUE(fs::exists(dir + "/checkpoint.bin"));
  // The kept checkpoint is a good one: the run resumes from it (and, the fault
  // being set again, fails again at the same update, not earlier).
  const CommandRun again = RunCommand(fault + kTrainer + " --resume " + dir + " -q");
  EXPECT_EQ(again.exit_code, 1) << again.output;
  EXPECT_NE(again.output.find("update 400"), std::string::npos) << again.output;
  fs::remove_all(dir);
}

TEST(Trainer, BadInputIsExitTwoAndWritesNothing) {
  const std::string dir = TempDir("bad");
  // The first 2,000 bytes of the 33-bus MATPOWER case: a truncated file.
  const std::string truncated_case = dir + "_truncated.m";
  std::ofstream(truncated_case) << ReadAll(kShared + "/cases/case33bw.m").substr(0, 2000);
  struct Case {
    std::string args, expected;
  } cases[] = {
      {" --config " + kConfig + " --set agent.batchsize=3", "agent.batchsize"},
      {" --config " + kConfig + " --set algorithm.lambda=-1", "algorithm.lambda"},
      {" --config " + kConfig + " --set agent.batch_size=0", "agent.batch_size"},
      {" --config " + kConfig + " --set agent.buffer_size=10", "agent.buffer_size"},
      {" --config /nonexistent.yaml", "/nonexistent.yaml"},
      {" --config " + kConfig + " --set network.feeder=ieee5", "network.feeder"},
      {" --config " + kConfig + " --set workers.mode=sync", "workers.mode: this key was removed"},
      {" --config " + kConfig +
           " --set scenario.source=npy --set scenario.load_file=/nope.npy"
           " --set scenario.gen_file=/nope.npy",
       "/nope.npy"},
      // The authors' 401-day profiles are too short for 500 training days.
      {" --config " + kConfig + " --set scenario.source=npy --set scenario.load_file=" + kShared +
           "/profiles/load96.npy --set scenario.gen_file=" + kShared +
           "/profiles/gen96.npy --set scenario.train_days=500",
       "holds 401 days"},
      {" --config " + kConfig + " --set network.feeder= --set network.case_file=" + truncated_case +
           " --set network.iber_buses=[17,21]",
       truncated_case + ":"},
  };
  for (const Case& c : cases) {
    const CommandRun r = RunCommand(kTrainer + c.args + " --out " + dir);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir)) << c.args;
  }
  // An unwritable place for the run directory is a clear error too.
  const CommandRun unwritable = RunCommand(kTrainer + SmallArgs(1, "sac") + " --out /proc/vvc_no_such_run");
  EXPECT_EQ(unwritable.exit_code, 2) << unwritable.output;
  EXPECT_NE(unwritable.output.find("/proc/vvc_no_such_run"), std::string::npos) << unwritable.output;
  const std::string yaml = dir + ".yaml";
  std::ofstream(yaml) << "agent: {batch_size: [1,\n";
  const CommandRun malformed = RunCommand(kTrainer + " --config " + yaml + " --out " + dir);
  EXPECT_EQ(malformed.exit_code, 2);
  EXPECT_NE(malformed.output.find("malformed YAML"), std::string::npos) << malformed.output;
  EXPECT_FALSE(fs::exists(dir));
  fs::remove(yaml);
  fs::remove(truncated_case);
}

// The paper's claims at small scale: SAC learns (its testing reward is far
// above a random policy's), and WM-SAC, which only corrects the reference
// OPF, is about as good as the reference OPF from the start.
TEST(Trainer, ShortRunsLearn) {
  const std::string sac = TempDir("sac"), random = TempDir("random"), wm = TempDir("wm"),
                    wmbo = TempDir("wmbo");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(6, "sac") + " --out " + sac).exit_code, 0);
  ASSERT_EQ(
      RunCommand(kTrainer + SmallArgs(6, "sac") + " --set agent.initial_random_steps=100000 --out " + random)
          .exit_code,
      0);
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(6, "wm_sac") + " --out " + wm).exit_code, 0);
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(6, "wmbo") + " --out " + wmbo).exit_code, 0);
  // Daily reward sums (96 steps); the same days and noise in every run.
  const double random_reward = MeanOfLast(DayColumn(random, "train_reward"), 2);
  const double sac_test = MeanOfLast(DayColumn(sac, "test_reward"), 2);
  const double wm_test = MeanOfLast(DayColumn(wm, "test_reward"), 2);
  const double wmbo_reward = MeanOfLast(DayColumn(wmbo, "test_reward"), 2);
  std::printf("daily reward: random %.3f, SAC %.3f, WM-SAC %.3f, WMBO %.3f\n", random_reward, sac_test,
              wm_test, wmbo_reward);
  EXPECT_GT(sac_test, random_reward + 0.5 * std::fabs(random_reward));
  EXPECT_GE(wm_test, wmbo_reward - 0.05 * std::fabs(wmbo_reward));
  // The residual method never loses the reference's voltage safety by much.
  EXPECT_LE(MeanOfLast(DayColumn(wm, "test_violation_rate"), 2), 0.05);

  // Every run evaluates WMBO beside itself (run.baselines): on each day its
  // columns are what the WMBO run itself got (to the power flow's tolerance).
  const std::vector<double> wmbo_days = DayColumn(wmbo, "test_reward");
  for (const std::string& run : {sac, wm}) {
    const std::vector<double> beside = DayColumn(run, "wmbo_reward");
    ASSERT_EQ(beside.size(), wmbo_days.size()) << run;
    for (size_t d = 0; d < beside.size(); ++d)
      EXPECT_NEAR(beside[d], wmbo_days[d], 1e-5) << run << " day " << d;
    EXPECT_NEAR(SummaryValue(run, "wmbo_test_reward"), MeanOfLast(wmbo_days, wmbo_days.size()), 1e-5);
    // The summary's gap is (run - WMBO) / (MBO - WMBO) of its own keys.
    const double mine = SummaryValue(run, "final_test_reward"), w = SummaryValue(run, "wmbo_test_reward"),
                 m = SummaryValue(run, "mbo_test_reward");
    EXPECT_GT(m, w) << "the accurate model's OPF beats the reference model's";
    // (from the 9 digits summary.yaml prints: about 1e-5 points here)
    const double gap = 100.0 * (mine - w) / (m - w);
    EXPECT_NEAR(SummaryValue(run, "gap_closed_percent"), gap, 1e-6 * std::fabs(gap) + 1e-4);
  }
  for (const auto& d : {sac, random, wm, wmbo}) fs::remove_all(d);
}

// trainer --evaluate: the run's policy.pt on the test days, with the
// baselines; checked against a WMBO run that visits the same days, and its
// bad input is exit 2.
TEST(Trainer, EvaluateRunsTheExportedPolicyOnTheTestDays) {
  const std::string run = TempDir("eval_run"), out = TempDir("eval_out"), wmbo = TempDir("eval_wmbo"),
                    sac = TempDir("eval_noexport");
  const std::string two_and_two =
      " --set scenario.train_days=2 --set scenario.test_days=2 --set run.export_policy=true";
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(2, "wm_sac") + two_and_two + " --out " + run).exit_code, 0);
  const CommandRun eval = RunCommand(kTrainer + " --evaluate " + run + " --out " + out);
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_NE(eval.output.find("WMBO (reference model)"), std::string::npos) << eval.output;
  EXPECT_NE(eval.output.find("2 test days (scenario days 2 to 3)"), std::string::npos) << eval.output;
  const std::vector<double> policy = DayColumn(out, "test_reward"), beside = DayColumn(out, "wmbo_reward");
  ASSERT_EQ(policy.size(), 2u);
  EXPECT_EQ(DayColumn(out, "train_reward"), policy);
  EXPECT_TRUE(fs::exists(out + "/config.yaml"));
  EXPECT_NEAR(SummaryValue(out, "final_test_reward"), MeanOfLast(policy, 2), 1e-9);
  EXPECT_EQ(SummaryValue(out, "first_day"), 2);

  // The same 4-day scenario (2 + 2 days), all of it visited by a WMBO run.
  ASSERT_EQ(
      RunCommand(kTrainer + SmallArgs(4, "wmbo") + " --set scenario.test_days=0 --out " + wmbo).exit_code, 0);
  const std::vector<double> wmbo_days = DayColumn(wmbo, "test_reward");
  ASSERT_EQ(wmbo_days.size(), 4u);
  EXPECT_NEAR(beside[0], wmbo_days[2], 1e-5);
  EXPECT_NEAR(beside[1], wmbo_days[3], 1e-5);

  // Another noise seed is other days: other results.
  const CommandRun other = RunCommand(kTrainer + " --evaluate " + run + " --out " + out +
                                      "_seed --set scenario.seed=9 -q --set algorithm.cache_dir=" + kCache);
  ASSERT_EQ(other.exit_code, 0) << other.output;
  EXPECT_NE(DayColumn(out + "_seed", "test_reward")[0], policy[0]);

  // A distribution shift: more PV than the policy saw. The same days with
  // every IB-ER's power x 1.5: other results for the policy and the
  // baselines alike, the shift recorded in the evaluation's config.yaml.
  const CommandRun shifted =
      RunCommand(kTrainer + " --evaluate " + run + " --out " + out +
                 "_pv --set scenario.pv_scale=1.5 -q --set algorithm.cache_dir=" + kCache);
  ASSERT_EQ(shifted.exit_code, 0) << shifted.output;
  EXPECT_NE(DayColumn(out + "_pv", "test_reward")[0], policy[0]);
  EXPECT_NE(DayColumn(out + "_pv", "volt_var_reward")[0], DayColumn(out, "volt_var_reward")[0]);
  EXPECT_NE(ReadAll(out + "_pv/config.yaml").find("pv_scale: 1.5"), std::string::npos);

  // Another topology: a tie line closed and a line of its loop opened every
  // test day. The policy, trained on the case file's, sees no line statuses.
  const CommandRun switched =
      RunCommand(kTrainer + " --evaluate " + run + " --out " + out +
                 "_tie --set topology.mode=schedule --set 'topology.schedule=[[0, 34, 9]]' -q "
                 "--set algorithm.cache_dir=" +
                 kCache);
  ASSERT_EQ(switched.exit_code, 0) << switched.output;
  EXPECT_NE(DayColumn(out + "_tie", "test_reward")[0], policy[0]);
  EXPECT_NE(DayColumn(out + "_tie", "mbo_reward")[0], DayColumn(out, "mbo_reward")[0]);
  EXPECT_NE(ReadAll(out + "_tie/config.yaml").find("schedule: [[0, 34, 9]]"), std::string::npos);

  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(1, "sac") + " --out " + sac).exit_code, 0);
  struct Case {
    std::string args, expected;
  } cases[] = {
      {" --evaluate " + run + " --out " + out, "already holds"},
      {" --evaluate " + sac + " --out " + out + "_x", "no policy in the run"},
      {" --evaluate " + wmbo + " --out " + out + "_x", "has no policy to evaluate"},
      {" --evaluate " + run + " --out " + out + "_x --set network.feeder=ieee69", "state values"},
      {" --evaluate " + run + " --out " + out + "_x --set scenario.test_days=0", "scenario.test_days is 0"},
      {" --evaluate " + run + " --out " + out + "_x --set agent.batchsize=3", "agent.batchsize"},
      {" --evaluate " + run, "--out"},
      {" --evaluate /nonexistent --out " + out + "_x", "not a run directory"},
  };
  for (const Case& c : cases) {
    const CommandRun r = RunCommand(kTrainer + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(out + "_x/days.csv"));
  EXPECT_EQ(RunCommand(kTrainer + " --evaluate " + run + " --out " + out + " --overwrite -q").exit_code, 0);
  for (const auto& d : {run, out, out + "_seed", out + "_pv", out + "_x", wmbo, sac}) fs::remove_all(d);
}

// A full disk mid-run: the checkpoint that does not fit is not taken for a
// whole one. The run stops with the system's reason, leaves no temporary file,
// and its last good checkpoint resumes to the same result as a run that never
// failed. The disk is a tmpfs sized to hold the first checkpoint but not the
// temporary copy of the second (needs CAP_SYS_ADMIN, as root in CI).
TEST(Trainer, FullDiskStopsCleanlyAndTheLastCheckpointResumes) {
  const std::string reference = TempDir("disk_ref"), mount_point = TempDir("disk_full"),
                    rescued = TempDir("disk_rescued");
  const std::string args =
      SmallArgs(4, "sac") + " --set agent.buffer_size=2000 --set run.checkpoint_every_days=1";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + reference).exit_code, 0);
  const auto checkpoint_bytes = fs::file_size(reference + "/checkpoint.bin");

  fs::create_directories(mount_point);
  const std::string size = "size=" + std::to_string(checkpoint_bytes * 3 / 2 + 256 * 1024);
  if (mount("tmpfs", mount_point.c_str(), "tmpfs", 0, size.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    fs::remove_all(reference);
    fs::remove_all(mount_point);
    GTEST_SKIP() << "cannot mount a small tmpfs (" << reason << "); run as root to test a full disk";
  }
  const std::string run = mount_point + "/run";
  const CommandRun full = RunCommand(kTrainer + args + " --out " + run);
  EXPECT_NE(full.exit_code, 0) << full.output;
  EXPECT_NE(full.output.find("No space left on device"), std::string::npos) << full.output;
  EXPECT_NE(full.output.find(run + "/checkpoint.bin"), std::string::npos) << full.output;
  EXPECT_EQ(ReadAll(run + "/status.txt").rfind("failed: ", 0), 0u) << ReadAll(run + "/status.txt");
  for (const auto& entry : fs::directory_iterator(run)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << "left-over " << entry.path();
  }
  // Move the run to a disk with room, as a user would, and resume it.
  fs::copy(run, rescued, fs::copy_options::recursive);
  EXPECT_EQ(umount(mount_point.c_str()), 0) << std::strerror(errno);
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + rescued + " -q");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(MetricsWithoutTiming(rescued), MetricsWithoutTiming(reference));
  EXPECT_EQ(ReadAll(rescued + "/days.csv"), ReadAll(reference + "/days.csv"));
  for (const auto& d : {reference, mount_point, rescued}) fs::remove_all(d);
}

// A step whose loads no power flow can carry (50 x nominal) in the middle of a
// run: the power flow fails and so does the reference OPF. The run goes on;
// the step is flagged (pf_ok 0, ref_fallback 1) with the paper's finite
// penalty and counted in summary.yaml.
TEST(Trainer, DivergingPowerFlowAndFailedOpfAreCountedNotFatal) {
  const std::string dir = TempDir("spike"), csv = dir + "_profile.csv";
  {
    std::ofstream out(csv);
    out << "step,l,g\n";
    for (int k = 0; k < 3 * 96; ++k) out << k << "," << (k == 130 ? 50.0 : 0.5) << ",0.3\n";
  }
  const CommandRun r = RunCommand(
      kTrainer + SmallArgs(2, "wm_sac") + " --set scenario.source=csv --set scenario.load_file=" + csv +
      " --set scenario.csv_load_column=l --set scenario.csv_gen_column=g --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = ReadAll(dir + "/summary.yaml");
  EXPECT_NE(summary.find("pf_failures: 1\n"), std::string::npos) << summary;
  EXPECT_NE(summary.find("ref_fallbacks: 1\n"), std::string::npos) << summary;
  std::istringstream metrics(ReadAll(dir + "/metrics.csv"));
  std::string line;
  int rows = 0;
  while (std::getline(metrics, line)) {
    if (line.rfind("130,", 0) == 0) {
      EXPECT_NE(line.find(",-165,-165,"), std::string::npos) << line;  // -cv * 0.1 pu * 33 buses
      EXPECT_EQ(line.substr(line.size() - 4), ",0,1") << line;         // pf_ok, ref_fallback
    }
    ++rows;
  }
  EXPECT_EQ(rows, 1 + 2 * 96);
  EXPECT_EQ(DayColumn(dir, "pf_failures"), (std::vector<double>{0, 1}));
  fs::remove_all(dir);
  fs::remove(csv);
}

// ---------------------------------------------------------------------------
// Run directories that cannot be lost: ownership, no silent overwrite,
// graceful stops (docs/RUN_DIRECTORY.md).

// Starts `trainer <args>` in the background (its output appended to `log`).
pid_t StartTrainer(const std::string& args, const std::string& log) {
  return vvc::test::Spawn({"/bin/sh", "-c", "exec " + kTrainer + args + " >>" + log + " 2>&1"}, "/dev/null");
}

// True once `pid` has ended (it stays waitable: WNOWAIT).
bool Exited(pid_t pid) {
  siginfo_t info{};
  return ::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
         info.si_pid == pid;
}

// Lines of metrics.csv so far (header included), 0 when there is none yet.
long MetricsLines(const std::string& run_dir) {
  const std::string text = ReadAll(run_dir + "/metrics.csv");
  return std::count(text.begin(), text.end(), '\n');
}

// Waits (up to three minutes) until `done` holds; a condition, not a timing check.
template <typename F>
bool WaitUntil(F done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

TEST(RunDirectory, ASecondProcessIsRefusedAndChangesNothing) {
  const std::string dir = TempDir("owned"), log = dir + "_first.log";
  const std::string args = SmallArgs(100, "sac") + " --out " + dir;  // runs until stopped below
  const pid_t first = StartTrainer(args, log);
  ASSERT_TRUE(WaitUntil([&] { return MetricsLines(dir) > 50; }));
  for (const std::string& second : {args, " --resume " + dir + " -q", args + " --overwrite"}) {
    const std::string log_before = ReadAll(dir + "/log.txt");
    const CommandRun r = RunCommand(kTrainer + second);
    EXPECT_EQ(r.exit_code, 2) << second << "\n" << r.output;
    EXPECT_NE(r.output.find("run directory " + dir + " is in use by process " + std::to_string(first)),
              std::string::npos)
        << r.output;
    // Nothing of the second process reached the directory (the first one
    // keeps appending its own lines).
    const std::string log_after = ReadAll(dir + "/log.txt");
    EXPECT_EQ(log_after.compare(0, log_before.size(), log_before), 0);
    EXPECT_EQ(log_after.find("starting", log_before.size()), std::string::npos);
  }
  ::kill(first, SIGTERM);
  EXPECT_EQ(vvc::test::WaitExit(first), 128 + SIGTERM) << ReadAll(log);
  EXPECT_EQ(ReadAll(dir + "/status.txt"), "interrupted\n");
  fs::remove_all(dir);
  fs::remove(log);
}

TEST(RunDirectory, ANewRunIntoAFinishedOneNeedsOverwrite) {
  const std::string dir = TempDir("finished");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(1, "wmbo") + " --out " + dir).exit_code, 0);
  const std::string metrics = ReadAll(dir + "/metrics.csv");
  const CommandRun refused = RunCommand(kTrainer + SmallArgs(1, "sac") + " --out " + dir);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  for (const std::string& words :
       {dir + " already holds a run (status: done)", "--resume " + dir, std::string("--overwrite")})
    EXPECT_NE(refused.output.find(words), std::string::npos) << refused.output;
  EXPECT_EQ(ReadAll(dir + "/metrics.csv"), metrics);
  const CommandRun replaced = RunCommand(kTrainer + SmallArgs(1, "sac") + " --overwrite --out " + dir);
  ASSERT_EQ(replaced.exit_code, 0) << replaced.output;
  EXPECT_NE(ReadAll(dir + "/config.yaml").find("name: sac"), std::string::npos);
  EXPECT_NE(ReadAll(dir + "/metrics.csv"), metrics);
  EXPECT_EQ(ReadAll(dir + "/log.txt").find("wmbo"), std::string::npos) << "the old run's log was kept";
  // An empty directory takes a new run; --overwrite and --resume exclude each other.
  const std::string empty = TempDir("empty");
  fs::create_directories(empty);
  EXPECT_EQ(RunCommand(kTrainer + SmallArgs(1, "wmbo") + " --out " + empty).exit_code, 0);
  EXPECT_EQ(RunCommand(kTrainer + " --resume " + dir + " --overwrite").exit_code, 2);
  fs::remove_all(dir);
  fs::remove_all(empty);
}

TEST(RunDirectory, SigtermAndSigintCheckpointAndResumeBitForBit) {
  const std::string reference = TempDir("sig_ref");
  const std::string args = SmallArgs(4, "sac");  // checkpoints every 10 days: none before the signal
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + reference).exit_code, 0);
  for (int signal : {SIGTERM, SIGINT}) {
    const std::string dir = TempDir("sig" + std::to_string(signal)), log = dir + ".log";
    const pid_t trainer = StartTrainer(args + " --out " + dir, log);
    ASSERT_TRUE(WaitUntil([&] { return MetricsLines(dir) > 150; }));  // mid-day 2, learning
    ::kill(trainer, signal);
    const auto sent = std::chrono::steady_clock::now();
    EXPECT_EQ(vvc::test::WaitExit(trainer), 128 + signal) << ReadAll(log);
    EXPECT_LT(std::chrono::steady_clock::now() - sent,
              std::chrono::seconds(20));  // a loose bound, not a timing test
    EXPECT_EQ(ReadAll(dir + "/status.txt"), "interrupted\n");
    EXPECT_TRUE(fs::exists(dir + "/checkpoint.bin"));
    EXPECT_NE(ReadAll(log).find("trainer --resume " + dir), std::string::npos) << ReadAll(log);
    EXPECT_NE(ReadAll(dir + "/summary.yaml").find("status: interrupted"), std::string::npos);
    const CommandRun resumed = RunCommand(kTrainer + " --resume " + dir + " -q");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
    EXPECT_EQ(MetricsWithoutTiming(dir), MetricsWithoutTiming(reference)) << "signal " << signal;
    EXPECT_EQ(ReadAll(dir + "/days.csv"), ReadAll(reference + "/days.csv"));
    fs::remove_all(dir);
    fs::remove(log);
  }
  fs::remove_all(reference);
}

// The chaos test: one run killed again and again at random moments (SIGKILL
// and SIGTERM mixed, some of them while a checkpoint is being written), each
// time resumed, ends with the metrics of a run never interrupted.
TEST(RunDirectory, ChaosKillsAndResumesLoseNothing) {
  const std::string reference = TempDir("chaos_ref"), dir = TempDir("chaos"), log = dir + ".log";
  const std::string args = SmallArgs(12, "sac") + " --set run.checkpoint_every_days=1";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + reference).exit_code, 0);
  std::mt19937 rng(2026);
  int kills = 0, terms = 0, during_checkpoint = 0, stale_reported = 0, rounds = 0;
  bool done = false;
  while (!done && rounds < 60) {
    ++rounds;
    const bool fresh = !fs::exists(dir + "/checkpoint.bin");
    const pid_t trainer =
        StartTrainer(fresh ? args + " --overwrite --out " + dir : " --resume " + dir + " -q", log);
    const int mode =
        static_cast<int>(rng() % 3);  // 0: at a random time, 1: during a checkpoint write, 2: SIGTERM
    bool exited = false;              // by itself, before a signal was sent
    if (mode == 1) {
      // Kill as soon as a temporary checkpoint file shows up.
      ASSERT_TRUE(WaitUntil([&] {
        if (Exited(trainer)) {
          exited = true;
          return true;
        }
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(dir, ec))
          if (e.path().string().find("checkpoint.bin.tmp.") != std::string::npos) return true;
        return false;
      }));
      if (!exited) {
        ::kill(trainer, SIGKILL);
        ++during_checkpoint;
      }
    } else {
      // SIGKILL at any moment, start-up included; SIGTERM once the run steps
      // (before its handler exists a SIGTERM simply kills, like a SIGKILL).
      if (mode == 2) {
        const long lines = MetricsLines(dir);
        ASSERT_TRUE(WaitUntil([&] { return MetricsLines(dir) > lines + 1 || Exited(trainer); }));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 900));
      ::kill(trainer, mode == 2 ? SIGTERM : SIGKILL);
    }
    {
      const int code = vvc::test::WaitExit(trainer);
      // It may have finished just before the signal, or the signal may have
      // come after the run was complete (status "done") and ended the process
      // on its way out: both are a finished run.
      done = code == 0 || ReadAll(dir + "/status.txt") == "done\n";
      EXPECT_TRUE(!exited || done) << "exited by itself with " << code << "\n" << ReadAll(log);
      if (!done) {
        EXPECT_TRUE(code == 128 + SIGKILL || code == 128 + SIGTERM) << code << "\n" << ReadAll(log);
        (mode == 2 ? terms : kills) += 1;
        if (mode == 2 && code == 128 + SIGTERM) {
          EXPECT_EQ(ReadAll(dir + "/status.txt"), "interrupted\n");
        }
        if (code == 128 + SIGKILL && ReadAll(dir + "/status.txt") == "running\n") ++stale_reported;
      }
    }
  }
  ASSERT_TRUE(done) << "the run did not finish in " << rounds << " rounds";
  std::printf("chaos: %d rounds, %d SIGKILL (%d during a checkpoint write), %d SIGTERM\n", rounds, kills,
              during_checkpoint, terms);
  EXPECT_GE(kills + terms, 8);
  EXPECT_GE(during_checkpoint, 1);
  EXPECT_GE(terms, 1);
  EXPECT_EQ(MetricsWithoutTiming(dir), MetricsWithoutTiming(reference));
  EXPECT_EQ(ReadAll(dir + "/days.csv"), ReadAll(reference + "/days.csv"));
  EXPECT_EQ(ReadAll(dir + "/status.txt"), "done\n");
  for (const auto& e :
       fs::directory_iterator(dir)) {  // killed writers' temporary files are cleared on resume
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "left-over " << e.path();
  }
  if (stale_reported > 0) {  // a SIGKILL left "running": the resume said it was interrupted
    EXPECT_NE(ReadAll(log).find("was interrupted"), std::string::npos);
  }
  fs::remove_all(reference);
  fs::remove_all(dir);
  fs::remove(log);
}

}  // namespace

namespace {

// SAC on the three-phase IEEE 123 feeder end to end with the trainer, from
// the shipped configs/sac_ieee123.yaml shortened: config.yaml records the
// feeder sized devices, the run stops at max_steps and resumes to the bytes
// of the uninterrupted run, the exported policy evaluates on the test days;
// WM-SAC runs there on the three-phase OPF's reference actions with every
// baseline (the local controllers' too), and on the volt-var controller's
// actions; the safety layer, which vvc does not have there, is refused
// (exit 2) by its key.
TEST(Trainer, SacOnIeee123RunsResumesAndEvaluates) {
  const std::string config = std::string(VVC_SOURCE_DIR) + "/configs/sac_ieee123.yaml";
  const std::string args = " --config " + config +
                           " -q --set scenario.train_days=2 --set scenario.test_days=1 "
                           "--set agent.hidden=[32,32] --set agent.initial_random_steps=96 "
                           "--set agent.updates_per_step=1 --set run.checkpoint_every_days=1";
  const std::string straight = TempDir("ieee123"), split = TempDir("ieee123_split"),
                    eval = TempDir("ieee123_eval");
  const CommandRun whole = RunCommand(kTrainer + args + " --out " + straight);
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  const std::string written = ReadAll(straight + "/config.yaml");
  EXPECT_NE(written.find("feeder: ieee123"), std::string::npos);
  EXPECT_NE(written.find("iber_p_max_mw: 0.43625"), std::string::npos) << written;  // 3,490 kW / (2 x 4)
  EXPECT_NE(ReadAll(straight + "/log.txt").find("278 phase nodes"), std::string::npos);
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + split + " --set run.max_steps=120").exit_code, 0);
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + split + " -q --set run.max_steps=192");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(ReadAll(straight + "/days.csv"), ReadAll(split + "/days.csv"));
  EXPECT_EQ(MetricsWithoutTiming(straight), MetricsWithoutTiming(split));
  const std::vector<double> test = DayColumn(straight, "test_reward");
  ASSERT_EQ(test.size(), 2u);
  for (const double r : test) EXPECT_TRUE(std::isfinite(r));

  const CommandRun evaluated = RunCommand(kTrainer + " --evaluate " + straight + " --out " + eval);
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.output;
  ASSERT_EQ(DayColumn(eval, "test_reward").size(), 1u);

  // The reference-model method there: WM-SAC's actions from the three-phase
  // OPF's cache (built by two worker processes), MBO and WMBO baselines.
  const std::string wm = TempDir("ieee123_wm_sac");
  const CommandRun wm_sac = RunCommand(kTrainer + args +
                                       " --set algorithm.name=wm_sac --set algorithm.cache_jobs=2"
                                       " --set run.baselines=true --set scenario.train_days=1 --out " +
                                       wm);
  ASSERT_EQ(wm_sac.exit_code, 0) << wm_sac.output;
  const std::vector<double> wm_test = DayColumn(wm, "test_reward"), mbo = DayColumn(wm, "mbo_reward"),
                            wmbo = DayColumn(wm, "wmbo_reward");
  ASSERT_EQ(wm_test.size(), 1u);
  ASSERT_EQ(mbo.size(), 1u);
  ASSERT_EQ(wmbo.size(), 1u);
  EXPECT_TRUE(std::isfinite(wm_test[0]));
  EXPECT_GE(mbo[0], wmbo[0] - 1e-6);  // the accurate model's optimum is no worse
  for (const char* local : {"volt_var_reward", "droop_reward"}) {
    const std::vector<double> r = DayColumn(wm, local);
    ASSERT_EQ(r.size(), 1u) << local;
    EXPECT_TRUE(std::isfinite(r[0])) << local;
    EXPECT_GE(mbo[0], r[0] - 1e-6) << local;  // no local law beats the accurate OPF
  }
  const std::string on_volt_var = TempDir("ieee123_volt_var");
  const CommandRun residual = RunCommand(kTrainer + args +
                                         " --set algorithm.name=wm_sac --set algorithm.base=volt_var"
                                         " --set scenario.train_days=1 --out " +
                                         on_volt_var);
  ASSERT_EQ(residual.exit_code, 0) << residual.output;
  ASSERT_EQ(DayColumn(on_volt_var, "test_reward").size(), 1u);
  // What vvc does not have there is refused by its key (exit 2).
  const CommandRun refused =
      RunCommand(kTrainer + args + " --set safety.mode=projection --out " + TempDir("ieee123_bad"));
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("safety.mode: projection needs the balanced safety layer"), std::string::npos)
      << refused.output;
  for (const std::string& d : {straight, split, eval, wm, on_volt_var}) fs::remove_all(d);
}

}  // namespace
