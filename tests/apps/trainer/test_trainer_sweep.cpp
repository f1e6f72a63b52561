// The real trainer under its own sweep driver (`trainer --sweep`): a run
// killed after its first checkpoint resumes on the next launch and its CSVs
// then hold every step and day exactly once; under mpirun with 2 ranks (the
// trainer links Ipopt's sequential MUMPS, whose MPI stubs must not shadow
// Open MPI). Skipped until ${VVC_BIN_DIR}/trainer exists (it needs LibTorch).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <sstream>
#include <thread>

#include "apps_test_util.h"
#include "sweep_index.h"
#include "test_process.h"
#include "vvc/experiment/run_directory.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using testing::Lines;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

const std::string kTrainer = std::string(VVC_BIN_DIR) + "/trainer";

using vvc::test::Spawn;
using vvc::test::WaitExit;

// True once process `pid` no longer runs (gone or a zombie), within a minute.
bool WaitGone(long pid) {
  for (int i = 0; i < 600; ++i) {
    const std::string stat = ReadText("/proc/" + std::to_string(pid) + "/stat");
    const size_t paren = stat.rfind(')');
    if (stat.empty() || (paren != std::string::npos && stat.compare(paren + 2, 1, "Z") == 0)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

// True once `path` exists, within five minutes.
bool WaitForFile(const std::string& path) {
  for (int i = 0; i < 6000; ++i) {
    if (fs::exists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// The pid a sweep driver's log gives after `marker` ("... start <trial> (pid "), or 0.
long PidAfter(const std::string& log, const std::string& marker) {
  const size_t at = log.find(marker);
  return at == std::string::npos ? 0 : std::stol(log.substr(at + marker.size()));
}

// The first column of every data row of a CSV file.
std::vector<long> FirstColumn(const std::string& path) {
  std::vector<long> out;
  const auto lines = Lines(ReadText(path));
  for (size_t i = 1; i < lines.size(); ++i) out.push_back(std::stol(lines[i].substr(0, lines[i].find(','))));
  return out;
}

TEST(TrainerSweep, KilledTrialResumesAndCountsEveryStepOnce) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: e2e, seed: 0, checkpoint_every_days: 1, export_policy: false}\n"
            "network: {feeder: ieee33}\n"
            "scenario: {train_days: 5, test_days: 0}\n"
            "algorithm: {name: wm_sac, lambda: 0.3}\n"
            "agent: {hidden: [16, 16], batch_size: 32, buffer_size: 1000, initial_random_steps: 48,\n"
            "        updates_per_step: 1}\n");
  WriteText(dir / "spec.yaml", "base: base.yaml\nseed: [3]\n");
  const std::string out = dir / "sweep";
  const std::string run = out + "/trials/seed3";
  const std::vector<std::string> cmd = {kTrainer, "--sweep", dir / "spec.yaml", "--jobs", "1", "--out", out};

  // First launch: kill the driver as soon as the first checkpoint exists; the
  // trial dies with it (PR_SET_PDEATHSIG).
  const pid_t first = Spawn(cmd, dir / "driver.log");
  bool checkpointed = false;
  for (int i = 0; i < 6000 && !checkpointed; ++i) {  // up to 10 minutes
    checkpointed = fs::exists(run + "/checkpoint.bin");
    if (!checkpointed) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    int status = 0;
    if (!checkpointed && ::waitpid(first, &status, WNOHANG) == first) FAIL() << ReadText(dir / "driver.log");
  }
  ASSERT_TRUE(checkpointed) << ReadText(dir / "driver.log");
  ::kill(first, SIGKILL);
  WaitExit(first);
  // Wait for the orphaned trial process to be gone (or a zombie) before relaunching.
  const std::string log = ReadText(dir / "driver.log");
  const size_t at = log.find("start seed3 (pid ");
  ASSERT_NE(at, std::string::npos) << log;
  const long trial_pid = std::stol(log.substr(at + 17));
  ASSERT_TRUE(WaitGone(trial_pid)) << "trial process " << trial_pid << " outlived its driver";
  ASSERT_NE(vvc::experiment::ReadStatusLine(run), "done")
      << "the 5-day run finished before it could be killed";
  ASSERT_TRUE(vvc::experiment::ReadRun(run, /*with_days=*/false).Resumable());

  // Second launch: resumes and finishes.
  const pid_t second = Spawn(cmd, dir / "driver.log");
  ASSERT_EQ(WaitExit(second), 0) << ReadText(dir / "driver.log") << ReadText(out + "/logs/seed3.txt");
  EXPECT_EQ(vvc::experiment::ReadStatusLine(run), "done");
  const auto rows = ParseCsv(ReadText(out + "/index.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][1], "done");
  EXPECT_NE(ReadText(run + "/log.txt").find("resum"), std::string::npos);

  const std::vector<long> steps = FirstColumn(run + "/metrics.csv");
  ASSERT_EQ(steps.size(), 5u * 96u);
  for (size_t i = 0; i < steps.size(); ++i) ASSERT_EQ(steps[i], static_cast<long>(i));
  const std::vector<long> days = FirstColumn(run + "/days.csv");
  ASSERT_EQ(days.size(), 5u);
  for (size_t i = 0; i < days.size(); ++i) EXPECT_EQ(days[i], static_cast<long>(i));
}

TEST(TrainerSweep, TwoMpiRanksRunTheirShares) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: mpi, export_policy: false}\nnetwork: {feeder: ieee33}\n"
            "scenario: {train_days: 1, test_days: 0}\nalgorithm: {name: wm_sac}\n"
            "agent: {hidden: [8, 8], batch_size: 16, buffer_size: 200, initial_random_steps: 32,"
            " updates_per_step: 1}\n");
  WriteText(dir / "spec.yaml", "base: base.yaml\nlambda: [0.1, 0.9]\nextra: [{algorithm: sac}]\n");
  const std::string out = dir / "sweep";
  const pid_t pid = Spawn({VVC_MPIEXEC, "--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "-np",
                           "2", kTrainer, "--sweep", dir / "spec.yaml", "--jobs", "1", "--out", out},
                          dir / "mpirun.log");
  ASSERT_EQ(WaitExit(pid), 0) << ReadText(dir / "mpirun.log");
  const auto rows = ParseCsv(ReadText(out + "/index.csv"));
  ASSERT_EQ(rows.size(), 4u);
  for (size_t r = 1; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r][1], "done") << rows[r][0];
    EXPECT_EQ(vvc::experiment::ReadStatusLine(out + "/" + rows[r][2]), "done");
  }
  const std::string log = ReadText(dir / "mpirun.log");
  EXPECT_NE(log.find("[sweep rank 1] start lambda0.9 "), std::string::npos) << log;
  EXPECT_NE(log.find("[sweep rank 0] start sac "), std::string::npos) << log;
}

// trainer --build-cache: the caches a run reads, built by 2 MPI ranks, are
// the files a single process builds, byte for byte; a second build finds
// them and solves nothing; a run then loads them.
TEST(TrainerBuildCache, TwoRanksWriteTheFilesOneProcessWrites) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: cache, export_policy: false}\nnetwork: {feeder: ieee33}\n"
            "scenario: {train_days: 3, test_days: 0}\nalgorithm: {name: wm_sac, cache_jobs: 1}\n"
            "agent: {hidden: [8, 8], batch_size: 16, buffer_size: 200, initial_random_steps: 32}\n");
  // The ranks' directory does not exist: with two workers per rank (the
  // default cache_jobs) rank 1 once wrote its job file before rank 0 made it.
  const std::string local = dir / "local", ranks = dir / "new/ranks";
  const pid_t one = Spawn({kTrainer, "--build-cache", "-q", "--config", dir / "base.yaml", "--set",
                           "algorithm.cache_dir=" + local, "--set", "algorithm.cache_jobs=2"},
                          dir / "local.log");
  ASSERT_EQ(WaitExit(one), 0) << ReadText(dir / "local.log");
  const std::vector<std::string> mpi = {VVC_MPIEXEC,
                                        "--allow-run-as-root",
                                        "--oversubscribe",
                                        "--bind-to",
                                        "none",
                                        "-np",
                                        "2",
                                        kTrainer,
                                        "--build-cache",
                                        "-q",
                                        "--config",
                                        dir / "base.yaml",
                                        "--set",
                                        "algorithm.cache_dir=" + ranks,
                                        "--set",
                                        "algorithm.cache_jobs=2"};
  ASSERT_EQ(WaitExit(Spawn(mpi, dir / "mpirun.log")), 0) << ReadText(dir / "mpirun.log");
  const std::string log = ReadText(dir / "mpirun.log");
  EXPECT_NE(log.find("(2 ranks,"), std::string::npos) << log;
  int files = 0;
  for (const auto& e : fs::directory_iterator(local)) {
    if (e.path().extension() != ".refcache") continue;
    ++files;
    const std::string twin = ranks + "/" + e.path().filename().string();
    ASSERT_TRUE(fs::exists(twin)) << twin;
    EXPECT_EQ(ReadText(e.path().string()), ReadText(twin)) << twin;  // byte for byte
  }
  EXPECT_EQ(files, 2) << "the reference model's (wm_sac) and the accurate model's (the MBO baseline)";
  // The same files whichever way they were built: the caches and their locks.
  auto listing = [](const std::string& d) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(d)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  };
  EXPECT_EQ(listing(local), listing(ranks));
  EXPECT_EQ(listing(local).size(), 4u);
  ASSERT_EQ(WaitExit(Spawn(mpi, dir / "again.log")), 0) << ReadText(dir / "again.log");
  const std::string again = ReadText(dir / "again.log");
  EXPECT_NE(again.find("OPF, accurate model: already built"), std::string::npos) << again;
  EXPECT_EQ(again.find("wrote"), std::string::npos) << again;
  // A run reads them as they are.
  const pid_t run = Spawn({kTrainer, "-q", "--config", dir / "base.yaml", "--set",
                           "algorithm.cache_dir=" + ranks, "--set", "run.max_steps=96", "--out", dir / "run"},
                          dir / "run.log");
  ASSERT_EQ(WaitExit(run), 0) << ReadText(dir / "run.log");
  EXPECT_NE(ReadText(dir / "run/log.txt").find("loaded " + ranks), std::string::npos);
  // Bad input is exit 2.
  EXPECT_EQ(
      WaitExit(Spawn({kTrainer, "--build-cache", "--config", dir / "base.yaml", "--set", "agent.nope=1"},
                     dir / "bad.log")),
      2);
  EXPECT_EQ(WaitExit(Spawn({kTrainer, "--build-cache"}, dir / "bad2.log")), 2);
}

// scripts/reproduction_runs.sh and scripts/collect_records.sh: a sweep's
// records (the four files of every finished trial and index.csv, nothing
// else) are enough, in a fresh checkout with no runs/, for the next launch
// to count its trials done and run nothing, for their index rows to keep the
// real attempts and wall times, and for `report` to work from them alone; a
// second sweep of the same feeder reads the first one's caches.
TEST(ReproductionRuns, CommittedRecordsMarkTrialsDoneInAFreshCheckout) {
  TempDir dir;
  fs::create_directories(dir / "configs");
  WriteText(dir / "configs/base.yaml",
            "run: {name: rec, export_policy: false}\nnetwork: {feeder: ieee33}\n"
            "scenario: {train_days: 1, test_days: 1}\nalgorithm: {name: wm_sac}\n"
            "agent: {hidden: [8, 8], batch_size: 16, buffer_size: 200, initial_random_steps: 32,"
            " updates_per_step: 1}\n");
  WriteText(dir / "configs/sweep_tiny.yaml", "base: base.yaml\nseed: [0, 1]\n");
  WriteText(dir / "configs/sweep_tiny2.yaml", "base: base.yaml\nseed: [2]\n");  // same feeder and scenario
  const std::string script = std::string(VVC_SOURCE_DIR) + "/scripts/reproduction_runs.sh";
  const std::string build = fs::path(VVC_BIN_DIR).parent_path().string();
  const std::string records = dir / "records";
  const auto launch = [&](const std::string& runs, const std::string& log) {
    return WaitExit(Spawn({script, "--build", build, "--runs", runs, "--configs", dir / "configs",
                           "--records", records, "--only", "sweep_tiny,sweep_tiny2"},
                          log));
  };
  ASSERT_EQ(launch(dir / "runs1", dir / "first.log"), 0) << ReadText(dir / "first.log");
  // The second sweep read the first one's reference-action caches: no OPF solved.
  auto solved = [](const std::string& sweep) {
    int n = 0;
    for (const auto& e : fs::recursive_directory_iterator(sweep))
      if (e.path().extension() == ".txt")
        n += ReadText(e.path().string()).find("computed and wrote") != std::string::npos;
    return n;
  };
  EXPECT_GT(solved(dir / "runs1/sweep_tiny"), 0);
  EXPECT_EQ(solved(dir / "runs1/sweep_tiny2"), 0);
  EXPECT_EQ(vvc::experiment::ReadStatusLine(dir / "runs1/sweep_tiny2/trials/seed2"), "done");
  const std::string index = ReadText(records + "/sweep_tiny/index.csv");
  const auto rows = ParseCsv(index);
  ASSERT_EQ(rows.size(), 3u) << index;
  for (size_t r = 1; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r][1], "done") << index;
    EXPECT_EQ(rows[r][rows[r].size() - 4], "1") << "attempts: " << index;
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(records + "/sweep_tiny/" + rows[r][2]))
      files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    EXPECT_EQ(files, (std::vector<std::string>{"config.yaml", "days.csv", "status.txt", "summary.yaml"}));
  }
  const std::string days = ReadText(records + "/sweep_tiny/trials/seed1/days.csv");
  ASSERT_FALSE(days.empty());

  // A fresh checkout: no runs/ at all.
  ASSERT_EQ(launch(dir / "runs2", dir / "second.log"), 0) << ReadText(dir / "second.log");
  const std::string second = ReadText(dir / "second.log");
  EXPECT_NE(second.find("2/2 done, 0 running, 0 failed, 0 pending"), std::string::npos) << second;
  EXPECT_NE(second.find("1/1 done, 0 running, 0 failed, 0 pending"), std::string::npos) << second;
  EXPECT_EQ(second.find("] start "), std::string::npos) << "nothing may run again: " << second;
  EXPECT_EQ(ReadText(records + "/sweep_tiny/index.csv"), index) << "the first session's rows are kept";
  EXPECT_EQ(ReadText(records + "/sweep_tiny/trials/seed1/days.csv"), days);

  const auto report = vvc::test::RunCommand(std::string(VVC_BIN_DIR) + "/report " + records +
                                            "/sweep_tiny --final-days 1 --out " + (dir / "report"));
  EXPECT_EQ(report.exit_code, 0) << report.output;
  EXPECT_TRUE(fs::exists(dir / "report/summary.md")) << report.output;

  EXPECT_EQ(WaitExit(Spawn({script, "--configs", dir / "configs", "--only", "nope"}, dir / "bad.log")), 2);
  EXPECT_NE(ReadText(dir / "bad.log").find("no sweep nope"), std::string::npos) << ReadText(dir / "bad.log");
}

// A rank whose share fails (here rank 1 cannot make its cache directory):
// rank 0 reports it with the rank's reason, every rank exits non-zero, and
// no cache file is written.
TEST(TrainerBuildCache, AFailedRankIsReportedByRankZeroAndEveryRankExitsNonZero) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: cache, export_policy: false, baselines: false}\nnetwork: {feeder: ieee33}\n"
            "scenario: {train_days: 1, test_days: 0}\nalgorithm: {name: wm_sac, cache_jobs: 1}\n");
  WriteText(dir / "file", "a file, not a directory\n");
  const std::string good = dir / "cache";
  const std::vector<std::string> mpi = {VVC_MPIEXEC,
                                        "--allow-run-as-root",
                                        "--oversubscribe",
                                        "--bind-to",
                                        "none",
                                        "-np",
                                        "1",
                                        kTrainer,
                                        "--build-cache",
                                        "-q",
                                        "--config",
                                        dir / "base.yaml",
                                        "--set",
                                        "algorithm.cache_dir=" + good,
                                        ":",
                                        "-np",
                                        "1",
                                        kTrainer,
                                        "--build-cache",
                                        "-q",
                                        "--config",
                                        dir / "base.yaml",
                                        "--set",
                                        "algorithm.cache_dir=" + (dir / "file/cache")};
  const int code = WaitExit(Spawn(mpi, dir / "mpirun.log"));
  const std::string log = ReadText(dir / "mpirun.log");
  EXPECT_NE(code, 0) << log;
  EXPECT_NE(log.find("error: OPF, reference model (R, X x 1.5): the build failed"), std::string::npos) << log;
  EXPECT_NE(log.find("rank 1: cannot create cache directory " + (dir / "file/cache")), std::string::npos)
      << log;
  bool wrote = false;
  for (const auto& e : fs::directory_iterator(good)) wrote = wrote || e.path().extension() == ".refcache";
  EXPECT_FALSE(wrote);
}

// A batch system's stop: Slurm's time limit and scancel send SIGTERM to every
// process of the job, so a trial gets one from Slurm and one from its sweep
// driver. The second once ended the trial at once, mid-checkpoint (status
// `running`, checkpoint.bin.tmp.* left, the days since the last checkpoint
// lost) while index.csv said "stopped by the sweep". Now every trial stops
// with its checkpoint, the index says so, and the next launch finishes the
// sweep with the days of an uninterrupted one.
TEST(TrainerSweep, SigtermToEveryProcessStopsEachTrialWithItsCheckpoint) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: term, seed: 0, checkpoint_every_days: 1, export_policy: false}\n"
            "network: {feeder: ieee33}\n"
            "scenario: {train_days: 12, test_days: 0}\n"
            "algorithm: {name: wm_sac, lambda: 0.3}\n"
            "agent: {hidden: [16, 16], batch_size: 32, buffer_size: 2000, initial_random_steps: 48,\n"
            "        updates_per_step: 1}\n");
  WriteText(dir / "spec.yaml", "base: base.yaml\nseed: [3]\n");
  const std::string out = dir / "sweep", straight = dir / "straight";
  ASSERT_EQ(WaitExit(Spawn({kTrainer, "--sweep", dir / "spec.yaml", "--jobs", "1", "--out", straight},
                           dir / "straight.log")),
            0)
      << ReadText(dir / "straight.log");
  const std::string run = out + "/trials/seed3";
  const std::vector<std::string> cmd = {kTrainer, "--sweep", dir / "spec.yaml", "--jobs", "1", "--out", out};
  const pid_t driver = Spawn(cmd, dir / "driver.log");
  ASSERT_TRUE(WaitForFile(run + "/checkpoint.bin")) << ReadText(dir / "driver.log");
  const pid_t trial = static_cast<pid_t>(PidAfter(ReadText(dir / "driver.log"), "start seed3 (pid "));
  ASSERT_NE(trial, 0) << ReadText(dir / "driver.log");
  // As Slurm does: the trial and the driver each get one, and the driver passes its own on.
  ::kill(trial, SIGTERM);
  ::kill(driver, SIGTERM);
  ::kill(trial, SIGTERM);
  EXPECT_EQ(WaitExit(driver), 128 + SIGTERM) << ReadText(dir / "driver.log");
  ASSERT_TRUE(WaitGone(trial));
  ASSERT_NE(vvc::experiment::ReadStatusLine(run), "done") << "the run finished before the stop";
  EXPECT_EQ(vvc::experiment::ReadStatusLine(run), "interrupted") << ReadText(run + "/log.txt");
  for (const auto& e : fs::directory_iterator(run))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  const auto rows = ParseCsv(ReadText(out + "/index.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][1], "interrupted");
  EXPECT_NE(ReadText(out + "/index.csv").find("stopped by the sweep; resumes from its checkpoint"),
            std::string::npos)
      << ReadText(out + "/index.csv");
  ASSERT_EQ(WaitExit(Spawn(cmd, dir / "again.log")), 0) << ReadText(dir / "again.log");
  EXPECT_EQ(ReadText(run + "/days.csv"), ReadText(straight + "/trials/seed3/days.csv"));
}

// One MPI rank killed (SIGKILL: the OOM killer, a node lost): Open MPI ends
// the job; the killed rank's trial stops with its checkpoint (its driver's
// death sends it SIGTERM), and the relaunch takes every trial up and finishes
// them, each step counted once and no temporary file left.
TEST(TrainerSweep, AKilledRankLeavesNothingARelaunchCannotTakeUp) {
  TempDir dir;
  WriteText(dir / "base.yaml",
            "run: {name: rank, seed: 0, checkpoint_every_days: 1, export_policy: false}\n"
            "network: {feeder: ieee33}\n"
            "scenario: {train_days: 8, test_days: 0}\n"
            "algorithm: {name: wm_sac}\n"
            "agent: {hidden: [16, 16], batch_size: 32, buffer_size: 2000, initial_random_steps: 48,\n"
            "        updates_per_step: 1}\n");
  WriteText(dir / "spec.yaml", "base: base.yaml\nlambda: [0.1, 0.5]\n");
  const std::string out = dir / "sweep";
  const std::vector<std::string> mpi = {
      VVC_MPIEXEC, "--allow-run-as-root", "--oversubscribe", "--bind-to", "none",  "-np", "2", kTrainer,
      "--sweep",   dir / "spec.yaml",     "--jobs",          "1",         "--out", out};
  const pid_t job = Spawn(mpi, dir / "mpirun.log");
  const std::string rank1_trial = out + "/trials/lambda0.5";
  ASSERT_TRUE(WaitForFile(rank1_trial + "/checkpoint.bin")) << ReadText(dir / "mpirun.log");
  const long trial = PidAfter(ReadText(dir / "mpirun.log"), "[sweep rank 1] start lambda0.5 (pid ");
  ASSERT_NE(trial, 0) << ReadText(dir / "mpirun.log");
  // Rank 1's driver is the trial's parent.
  const std::string stat = ReadText("/proc/" + std::to_string(trial) + "/stat");
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));  // state, then the parent's pid
  std::string state;
  long parent = 0;
  ASSERT_TRUE(fields >> state >> parent) << stat;
  const pid_t rank1 = static_cast<pid_t>(parent);
  ::kill(rank1, SIGKILL);
  EXPECT_NE(WaitExit(job), 0);
  ASSERT_TRUE(WaitGone(trial));
  ASSERT_NE(vvc::experiment::ReadStatusLine(rank1_trial), "done") << "the trial finished before the kill";
  ASSERT_TRUE(vvc::experiment::ReadRun(rank1_trial, /*with_days=*/false).Resumable());
  ASSERT_EQ(WaitExit(Spawn(mpi, dir / "again.log")), 0) << ReadText(dir / "again.log");
  for (const std::string& trial_dir : {out + "/trials/lambda0.1", rank1_trial}) {
    EXPECT_EQ(vvc::experiment::ReadStatusLine(trial_dir), "done");
    const std::vector<long> steps = FirstColumn(trial_dir + "/metrics.csv");
    ASSERT_EQ(steps.size(), 8u * 96u) << trial_dir;
    for (size_t i = 0; i < steps.size(); ++i) ASSERT_EQ(steps[i], static_cast<long>(i)) << trial_dir;
    for (const auto& e : fs::directory_iterator(trial_dir))
      EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
}

}  // namespace
}  // namespace vvc::apps
