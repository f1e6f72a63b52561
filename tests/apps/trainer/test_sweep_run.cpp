// The sweep driver end to end with a fake trainer (tests/apps/fake_trainer.sh):
// scheduling, thread settings, the cache warm-up, the index, resumability,
// interruption and the Open MPI path with 2 ranks on localhost.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <thread>

#include "apps_test_util.h"
#include "sweep.h"
#include "sweep_index.h"
#include "test_process.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using testing::Lines;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

struct Invocation {
  bool start = false;
  long pid = 0;
  double t = 0;
  std::string out, rest;
  std::map<std::string, std::string> fields;
  bool HasSet(const std::string& kv) const {
    return (" " + fields.at("sets") + " ").find(" " + kv + " ") != std::string::npos;
  }
};

std::vector<Invocation> ReadInvocations(const std::string& log) {
  std::vector<Invocation> out;
  for (const std::string& line : Lines(ReadText(log))) {
    Invocation inv;
    inv.start = line.rfind("start ", 0) == 0;
    const size_t sets = line.find(" sets=");
    const std::string head = sets == std::string::npos ? line : line.substr(0, sets);
    if (sets != std::string::npos) inv.fields["sets"] = line.substr(sets + 6);
    std::stringstream ss(head);
    std::string tok;
    while (ss >> tok) {
      const size_t eq = tok.find('=');
      if (eq != std::string::npos) inv.fields[tok.substr(0, eq)] = tok.substr(eq + 1);
    }
    inv.pid = std::stol(inv.fields["pid"]);
    inv.t = std::stod(inv.fields["t"]);
    inv.out = inv.fields["out"];
    out.push_back(inv);
  }
  return out;
}

std::vector<Invocation> Starts(const std::vector<Invocation>& all, bool warmup) {
  std::vector<Invocation> out;
  for (const auto& inv : all) {
    if (inv.start && (inv.out.find("/warmup/") != std::string::npos) == warmup) out.push_back(inv);
  }
  return out;
}

// Rows of index.csv keyed by trial name (column name -> value).
std::map<std::string, std::map<std::string, std::string>> ReadIndex(const std::string& path) {
  const auto rows = ParseCsv(ReadText(path));
  std::map<std::string, std::map<std::string, std::string>> out;
  for (size_t r = 1; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[0].size() && c < rows[r].size(); ++c)
      out[rows[r][0]][rows[0][c]] = rows[r][c];
  }
  return out;
}

class SweepRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteText(dir_ / "base.yaml", "algorithm: {name: wm_sac}\n");
    log_ = dir_ / "fake.log";
    ::setenv("FAKE_TRAINER_LOG", log_.c_str(), 1);
    ::setenv("OMP_NUM_THREADS", "7", 1);  // the driver must override it for the trials
  }
  void TearDown() override {
    for (const char* v : {"OMP_NUM_THREADS", "FAKE_SLEEP", "FAKE_DIE", "FAKE_FAIL_WHEN"}) ::unsetenv(v);
  }
  int Sweep(const std::string& spec_text, int jobs, bool dry_run = false) {
    WriteText(dir_ / "spec.yaml", spec_text);
    SweepArgs args;
    args.spec_path = dir_ / "spec.yaml";
    args.jobs = jobs;
    args.out_dir = out_;
    args.trainer_exe = VVC_FAKE_TRAINER;
    args.dry_run = dry_run;
    return RunSweep(args);
  }
  int SleepySweep(const char* seconds, const std::string& spec_text, int jobs) {
    ::setenv("FAKE_SLEEP", seconds, 1);
    return Sweep(spec_text, jobs);
  }
  TempDir dir_;
  std::string log_;
  std::string out_ = dir_ / "sweep";
};

TEST_F(SweepRunTest, RunsEveryTrialTwoAtATimeWithOneThreadEach) {
  ASSERT_EQ(SleepySweep("1", "base: base.yaml\nlambda: [0.1, 0.2, 0.3]\nseed: [0, 1]\n", 2), 0);
  const auto all = ReadInvocations(log_);
  const auto warmups = Starts(all, true);
  const auto trials = Starts(all, false);
  ASSERT_EQ(warmups.size(), 1u);  // one cache group
  ASSERT_EQ(trials.size(), 6u);
  EXPECT_TRUE(all.front().start && all.front().out.find("/warmup/") != std::string::npos) << "warm-up first";
  EXPECT_TRUE(warmups[0].HasSet("run.max_steps=1"));
  EXPECT_TRUE(warmups[0].HasSet("algorithm.cache_jobs=2"));
  std::set<std::string> outs;
  for (const auto& inv : trials) {
    EXPECT_EQ(inv.fields.at("omp"), "1");
    EXPECT_EQ(inv.fields.at("openblas"), "1");
    EXPECT_EQ(inv.fields.at("resume"), "0");
    EXPECT_TRUE(inv.HasSet("agent.threads=1"));
    EXPECT_TRUE(inv.HasSet("algorithm.cache_dir=" + out_ + "/refcache"));
    EXPECT_FALSE(inv.HasSet("run.max_steps=1"));
    outs.insert(inv.out);
  }
  EXPECT_EQ(outs.size(), 6u);
  EXPECT_TRUE(outs.count(out_ + "/trials/lambda0.2-seed1"));
  for (const auto& inv : trials) {
    if (inv.out != out_ + "/trials/lambda0.1-seed1") continue;
    EXPECT_TRUE(inv.HasSet("algorithm.lambda=0.1"));
    EXPECT_TRUE(inv.HasSet("run.seed=1"));
  }

  // Never more than 2 at once, and 2 did run together.
  std::vector<std::pair<double, int>> events;
  for (const auto& inv : all) {
    if (inv.out.find("/trials/") != std::string::npos) events.emplace_back(inv.t, inv.start ? 1 : -1);
  }
  std::sort(events.begin(), events.end());
  int now = 0, peak = 0;
  for (const auto& e : events) peak = std::max(peak, now += e.second);
  EXPECT_EQ(peak, 2);

  const auto index = ReadIndex(out_ + "/index.csv");
  ASSERT_EQ(index.size(), 6u);
  for (const auto& [name, row] : index) {
    EXPECT_EQ(row.at("status"), "done") << name;
    EXPECT_EQ(row.at("run_dir"), "trials/" + name);
    EXPECT_EQ(row.at("exit_code"), "0");
    EXPECT_EQ(row.at("attempts"), "1");
    EXPECT_TRUE(fs::exists(out_ + "/logs/" + name + ".txt"));
  }
  EXPECT_EQ(index.at("lambda0.3-seed0").at("lambda"), "0.3");
  EXPECT_EQ(index.at("lambda0.3-seed0").at("seed"), "0");
  EXPECT_TRUE(fs::exists(out_ + "/refcache/fake.refcache"));

  // A second launch finds everything done and starts nothing (not even the warm-up).
  ASSERT_EQ(SleepySweep("1", "base: base.yaml\nlambda: [0.1, 0.2, 0.3]\nseed: [0, 1]\n", 2), 0);
  EXPECT_EQ(ReadInvocations(log_).size(), all.size());
  for (const auto& [name, row] : ReadIndex(out_ + "/index.csv")) {
    EXPECT_EQ(row.at("status"), "done");
    EXPECT_EQ(row.at("message"), "found done");
    EXPECT_EQ(row.at("wall_seconds"), "1.5");  // from summary.yaml
  }
}

TEST_F(SweepRunTest, SkipsDoneResumesCheckpointedRestartsStale) {
  const std::string trials = out_ + "/trials/";
  WriteText(trials + "seed0/status.txt", "done\n");
  WriteText(trials + "seed1/status.txt", "running\n");
  WriteText(trials + "seed1/checkpoint.bin", "x");
  WriteText(trials + "seed1/fake_sets.txt", "algorithm.name=wm_sac\n");
  // A start killed before its first checkpoint: its own files are cleared,
  // a file vvc did not write stays (the real trainer would then refuse it).
  WriteText(trials + "seed2/.vvc-manifest", "kind: run\nfile: status.txt\nfile: metrics.csv\n");
  WriteText(trials + "seed2/status.txt", "running\n");
  WriteText(trials + "seed2/metrics.csv", "step\n0\n");
  WriteText(trials + "seed2/notes.txt", "the user's");
  ASSERT_EQ(Sweep("base: base.yaml\nseed: [0, 1, 2]\n", 1), 0);
  const auto starts = Starts(ReadInvocations(log_), false);
  ASSERT_EQ(starts.size(), 2u);
  std::map<std::string, Invocation> by_out;
  for (const auto& s : starts) by_out[s.out] = s;
  ASSERT_EQ(by_out.count(trials + "seed0"), 0u);
  EXPECT_EQ(by_out.at(trials + "seed1").fields.at("resume"), "1");
  EXPECT_EQ(by_out.at(trials + "seed2").fields.at("resume"), "0");
  EXPECT_FALSE(fs::exists(trials + "seed2/metrics.csv"));
  EXPECT_EQ(ReadText(trials + "seed2/notes.txt"), "the user's");
  const auto index = ReadIndex(out_ + "/index.csv");
  EXPECT_EQ(index.at("seed0").at("message"), "found done");
  EXPECT_EQ(index.at("seed0").at("attempts"), "0");
  EXPECT_EQ(index.at("seed1").at("message"), "resumed from checkpoint");
  for (const auto& [name, row] : index) EXPECT_EQ(row.at("status"), "done") << name;
}

TEST_F(SweepRunTest, KilledTrialFailsThenResumesOnTheNextLaunch) {
  const std::string spec = "base: base.yaml\nseed: [4]\n";
  ::setenv("FAKE_DIE", "1", 1);
  EXPECT_EQ(Sweep(spec, 2), 1);
  auto row = ReadIndex(out_ + "/index.csv").at("seed4");
  EXPECT_EQ(row.at("status"), "failed");
  EXPECT_EQ(row.at("exit_code"), std::to_string(128 + SIGKILL));
  EXPECT_EQ(row.at("message"), "killed by signal 9");
  EXPECT_EQ(Sweep(spec, 2), 0);
  row = ReadIndex(out_ + "/index.csv").at("seed4");
  EXPECT_EQ(row.at("status"), "done");
  const auto starts = Starts(ReadInvocations(log_), false);
  ASSERT_EQ(starts.size(), 2u);
  EXPECT_EQ(starts[0].fields.at("resume"), "0");
  EXPECT_EQ(starts[1].fields.at("resume"), "1");
  EXPECT_EQ(starts[1].fields.at("argc"), "2");  // --resume <dir> alone: the run keeps its own config
}

TEST_F(SweepRunTest, FailuresAreReportedAndOthersStillRun) {
  ::setenv("FAKE_FAIL_WHEN", "scenario.noise=0.3", 1);
  EXPECT_EQ(Sweep("base: base.yaml\naxes: {scenario.noise: [0.1, 0.3]}\nseed: [0, 1]\n", 2), 1);
  const auto index = ReadIndex(out_ + "/index.csv");
  ASSERT_EQ(index.size(), 4u);
  EXPECT_EQ(index.at("seed0-noise0.1").at("status"), "done");
  EXPECT_EQ(index.at("seed1-noise0.1").at("status"), "done");
  EXPECT_EQ(index.at("seed0-noise0.3").at("status"), "failed");
  EXPECT_EQ(index.at("seed1-noise0.3").at("message"), "failed: asked to (exit code 1)");
}

// SAC and TD3 read reference actions only for the baselines: without them
// no warm-up runs; with them (the default) one warm-up for both.
TEST_F(SweepRunTest, MethodsWithoutReferenceActionsNeedNoWarmUp) {
  ASSERT_EQ(Sweep("base: base.yaml\nalgorithm: [sac, td3]\nset: {run.baselines: false}\n", 2), 0);
  const auto all = ReadInvocations(log_);
  EXPECT_TRUE(Starts(all, true).empty());
  EXPECT_EQ(Starts(all, false).size(), 2u);
}

TEST_F(SweepRunTest, TheBaselinesCachesAreWarmedUpOnceForEveryMethod) {
  ASSERT_EQ(Sweep("base: base.yaml\nalgorithm: [sac, td3, wm_sac]\n", 2), 0);
  const auto all = ReadInvocations(log_);
  EXPECT_EQ(Starts(all, true).size(), 1u);
  EXPECT_EQ(Starts(all, false).size(), 3u);
}

TEST_F(SweepRunTest, DryRunLaunchesAndWritesNothing) {
  EXPECT_EQ(Sweep("base: base.yaml\nlambda: [0.1, 0.2]\n", 2, /*dry_run=*/true), 0);
  EXPECT_FALSE(fs::exists(out_));
  EXPECT_FALSE(fs::exists(log_));
}

TEST_F(SweepRunTest, BadInputIsExitCode2) {
  EXPECT_EQ(Sweep("base: base.yaml\nlamda: [0.1]\n", 2), 2);
  EXPECT_EQ(Sweep("base: base.yaml\n", 0), 2);
  EXPECT_FALSE(fs::exists(out_));
}

// The driver binary runs as a child process (tests/common/test_process.h).
const auto SpawnDriver = vvc::test::Spawn;
using vvc::test::WaitExit;

// Kills a driver the test did not wait for (after a failed assertion).
struct KillOnExit {
  pid_t pid;
  ~KillOnExit() {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
    }
  }
};

// Waits (up to a minute) until `done` holds; a condition wait, not a timing check.
template <typename F>
bool WaitFor(F done) {
  for (int i = 0; i < 600; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

TEST_F(SweepRunTest, SigtermStopsRunningTrialsAndMarksThemInterrupted) {
  WriteText(dir_ / "spec.yaml", "base: base.yaml\nseed: [0, 1, 2]\n");
  ::setenv("FAKE_SLEEP", "120", 1);
  const pid_t driver =
      SpawnDriver({VVC_SWEEP_DRIVER, dir_ / "spec.yaml", "2", out_, VVC_FAKE_TRAINER}, dir_ / "driver.log");
  KillOnExit guard{driver};
  ASSERT_TRUE(WaitFor([&] { return Starts(ReadInvocations(log_), false).size() == 2; }));
  ::kill(driver, SIGTERM);
  EXPECT_EQ(WaitExit(driver), 128 + SIGTERM);
  const auto starts = Starts(ReadInvocations(log_), false);
  ASSERT_EQ(starts.size(), 2u);
  for (const auto& s : starts) {
    EXPECT_NE(::kill(static_cast<pid_t>(s.pid), 0), 0) << "trial process " << s.pid << " still alive";
  }
  const auto index = ReadIndex(out_ + "/index.csv");
  EXPECT_EQ(index.at("seed0").at("status"), "interrupted");
  EXPECT_EQ(index.at("seed1").at("status"), "interrupted");
  EXPECT_EQ(index.at("seed2").at("status"), "pending");
}

TEST_F(SweepRunTest, ASecondSweepIntoTheSameDirectoryIsRefused) {
  WriteText(dir_ / "spec.yaml", "base: base.yaml\nseed: [0, 1, 2]\n");
  ::setenv("FAKE_SLEEP", "120", 1);
  const pid_t first =
      SpawnDriver({VVC_SWEEP_DRIVER, dir_ / "spec.yaml", "2", out_, VVC_FAKE_TRAINER}, dir_ / "first.log");
  KillOnExit guard{first};
  ASSERT_TRUE(WaitFor([&] { return Starts(ReadInvocations(log_), false).size() == 2; }));
  const std::string index = ReadText(out_ + "/index.csv");
  const pid_t second =
      SpawnDriver({VVC_SWEEP_DRIVER, dir_ / "spec.yaml", "2", out_, VVC_FAKE_TRAINER}, dir_ / "second.log");
  KillOnExit guard2{second};
  EXPECT_EQ(WaitExit(second), 2);
  const std::string said = ReadText(dir_ / "second.log");
  EXPECT_NE(said.find("sweep directory " + out_ + " is in use by process " + std::to_string(first)),
            std::string::npos)
      << said;
  EXPECT_EQ(Starts(ReadInvocations(log_), false).size(), 2u) << "the second sweep started trials";
  EXPECT_EQ(ReadText(out_ + "/index.csv"), index);
  ::kill(first, SIGTERM);
  EXPECT_EQ(WaitExit(first), 128 + SIGTERM);
}

TEST_F(SweepRunTest, OpenMpiTwoRanksShareTheTrials) {
  WriteText(dir_ / "spec.yaml", "base: base.yaml\nlambda: [0.0, 0.5, 1.0]\nseed: [0, 1]\n");
  ::setenv("FAKE_SLEEP", "0.2", 1);
  const std::string mpiexec = VVC_MPIEXEC;
  ASSERT_FALSE(mpiexec.empty()) << "mpiexec not found (scripts/setup.sh installs openmpi-bin)";
  const pid_t driver =
      SpawnDriver({mpiexec, "--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "-np", "2",
                   VVC_SWEEP_DRIVER, dir_ / "spec.yaml", "1", out_, VVC_FAKE_TRAINER},
                  dir_ / "mpirun.log");
  KillOnExit guard{driver};
  ASSERT_EQ(WaitExit(driver), 0) << ReadText(dir_ / "mpirun.log");
  const auto all = ReadInvocations(log_);
  ASSERT_EQ(Starts(all, true).size(), 1u) << "one warm-up, on rank 0";
  const auto starts = Starts(all, false);
  ASSERT_EQ(starts.size(), 6u);
  std::set<std::string> outs;
  for (const auto& s : starts) {
    outs.insert(s.out);
    EXPECT_EQ(s.fields.at("ompi"), "none") << "trials must not inherit the MPI launcher's variables";
    EXPECT_EQ(s.fields.at("omp"), "1");
  }
  EXPECT_EQ(outs.size(), 6u) << "each trial ran exactly once";
  const auto rows = ParseCsv(ReadText(out_ + "/index.csv"));
  ASSERT_EQ(rows.size(), 7u);
  const size_t rank_col = std::find(rows[0].begin(), rows[0].end(), "rank") - rows[0].begin();
  for (size_t r = 1; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r][1], "done") << rows[r][0];
    EXPECT_EQ(rows[r][rank_col], std::to_string((r - 1) % 2)) << rows[r][0];
  }
  // Each rank launched its own share (the drivers' lines name the rank).
  const std::string driver_log = ReadText(dir_ / "mpirun.log");
  for (size_t r = 1; r < rows.size(); ++r) {
    const std::string line = "[sweep rank " + std::to_string((r - 1) % 2) + "] start " + rows[r][0] + " ";
    EXPECT_NE(driver_log.find(line), std::string::npos) << line << "\n" << driver_log;
  }
}

}  // namespace
}  // namespace vvc::apps
