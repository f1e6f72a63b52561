// The hardening pass's findings on the real trainer, each once a silent or
// unbounded failure: inputs that never end (/dev/zero, a FIFO), sizes found
// too late, checkpoints without integrity or identity, resumes that misaligned
// days.csv, a run killed before its first checkpoint, records that did not say
// where they came from.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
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
const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";

using vvc::test::CommandRun;
using vvc::test::RunCommand;

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_hardening_" + std::to_string(getpid()) + "_" + name;
  fs::remove_all(dir);
  return dir;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// A small SAC run: `days` training days, a checkpoint every day.
std::string SmallArgs(int days) {
  return " --config " + kConfig + " -q --set algorithm.cache_dir=" + kCache +
         " --set scenario.train_days=" + std::to_string(days) +
         " --set scenario.test_days=1 --set agent.hidden=[16,16] --set agent.initial_random_steps=48"
         " --set run.baselines=false --set algorithm.name=sac --set run.checkpoint_every_days=1"
         " --set run.export_policy=false";
}

void ExpectRefused(const CommandRun& r, const std::string& words) {
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(words), std::string::npos) << "expected '" << words << "' in:\n" << r.output;
}

// metrics.csv without its wall-time column (update_ms).
std::string Metrics(const std::string& dir) {
  std::istringstream in(ReadAll(dir + "/metrics.csv"));
  std::string line, out;
  int timing = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    for (size_t i = 0; timing < 0 && i < cells.size(); ++i)
      if (cells[i] == "update_ms") timing = static_cast<int>(i);
    for (size_t i = 0; i < cells.size(); ++i)
      if (static_cast<int>(i) != timing) out += cells[i] + ",";
    out += "\n";
  }
  return out;
}

TEST(Hardening, InputsThatNeverEndAreRefusedAtOnce) {
  const std::string dir = TempDir("inputs");
  fs::create_directories(dir);
  const std::string fifo = dir + "/case.m";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // /dev/zero grew the trainer to 16.9 GB; a FIFO hung it.
  ExpectRefused(
      RunCommand(kTrainer + SmallArgs(1) +
                 " --set network.feeder= --set network.case_file=/dev/zero --set network.iber_buses=[3]"
                 " --out " +
                 dir + "/a"),
      "a device");
  ExpectRefused(RunCommand("timeout 60 " + kTrainer + SmallArgs(1) +
                           " --set network.feeder= --set network.case_file=" + fifo +
                           " --set network.iber_buses=[3] --out " + dir + "/b"),
                "a FIFO");
  ExpectRefused(
      RunCommand(kTrainer + SmallArgs(1) +
                 " --set scenario.source=csv --set scenario.load_file=/dev/zero --out " + dir + "/c"),
      "a device");
  ExpectRefused(RunCommand("timeout 60 " + kTrainer + " --config " + fifo + " --out " + dir + "/d"),
                "a FIFO");
  for (const char* d : {"a", "b", "c", "d"}) EXPECT_FALSE(fs::exists(dir + "/" + d)) << d;
  fs::remove_all(dir);
}

// A replay buffer of 1e9 transitions grew to 8 GB before bad_alloc; 65536-wide
// layers ended in a 25-frame backtrace and a 27-line status.txt. Both are
// refused with the estimate before anything is written.
TEST(Hardening, RunsTooBigForTheMemoryAreRefusedWithTheEstimate) {
  const std::string dir = TempDir("sizes");
  const CommandRun buffer =
      RunCommand(kTrainer + SmallArgs(1) + " --set agent.buffer_size=1000000000 --out " + dir);
  ExpectRefused(buffer, "replay buffer");
  EXPECT_NE(buffer.output.find("GB"), std::string::npos) << buffer.output;
  ExpectRefused(RunCommand(kTrainer + SmallArgs(1) + " --set agent.hidden=[65536,65536] --out " + dir),
                "networks");
  ExpectRefused(RunCommand(kTrainer + SmallArgs(1) + " --set run.max_memory_gb=0.001 --out " + dir),
                "run.max_memory_gb");
  EXPECT_FALSE(fs::exists(dir));
}

// 12 of 12 single-bit flips resumed (5 changing days.csv silently), a
// checkpoint of another run resumed, an edited config.yaml was accepted.
TEST(Hardening, CheckpointsCarryAChecksumAndTheIdentityOfTheirRun) {
  const std::string run = TempDir("ckpt"), other = TempDir("ckpt_other");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(3) + " --set run.max_steps=96 --out " + run).exit_code, 0);
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(3) + " --set run.seed=1 --set run.max_steps=96 --out " + other)
                .exit_code,
            0);
  const std::string good = ReadAll(run + "/checkpoint.bin");
  ASSERT_GT(good.size(), 1000u);
  std::mt19937_64 rng(7);
  for (int flip = 0; flip < 12; ++flip) {
    std::string bad = good;
    const size_t bit = rng() % (bad.size() * 8);
    bad[bit / 8] = static_cast<char>(bad[bit / 8] ^ (1 << (bit % 8)));
    WriteAll(run + "/checkpoint.bin", bad);
    ExpectRefused(RunCommand(kTrainer + " --resume " + run + " -q --set run.max_steps=192"), "corrupt");
  }
  WriteAll(run + "/checkpoint.bin", ReadAll(other + "/checkpoint.bin"));
  ExpectRefused(RunCommand(kTrainer + " --resume " + run + " -q --set run.max_steps=192"), "seed 1");
  WriteAll(run + "/checkpoint.bin", good);
  const std::string config = ReadAll(run + "/config.yaml");
  std::string edited = config;
  edited.replace(edited.find("batch_size: 128"), 15, "batch_size: 64");
  WriteAll(run + "/config.yaml", edited);
  ExpectRefused(RunCommand(kTrainer + " --resume " + run + " -q --set run.max_steps=192"),
                "config.yaml was edited");
  // The run's own files resume (the control: nothing above changed the run).
  WriteAll(run + "/config.yaml", config);
  EXPECT_EQ(RunCommand(kTrainer + " --resume " + run + " -q --set run.max_steps=192").exit_code, 0);
  fs::remove_all(run);
  fs::remove_all(other);
}

// Stopping at run.max_steps mid-day and resuming to a larger one gave 4 rows
// for 288 steps; a smaller one than done marked the run done.
TEST(Hardening, ResumingToALargerMaxStepsGivesTheUninterruptedRun) {
  const std::string straight = TempDir("straight"), stopped = TempDir("stopped");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(3) + " --out " + straight).exit_code, 0);
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(3) + " --set run.max_steps=100 --out " + stopped).exit_code, 0);
  const std::string first = ReadAll(stopped + "/days.csv");
  EXPECT_EQ(std::count(first.begin(), first.end(), '\n'), 2);  // the header and day 0; day 1 is in progress
  ExpectRefused(RunCommand(kTrainer + " --resume " + stopped + " -q --set run.max_steps=50"),
                "below the 100 steps");
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + stopped + " -q --set run.max_steps=0");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(ReadAll(stopped + "/days.csv"), ReadAll(straight + "/days.csv"));
  EXPECT_EQ(Metrics(stopped), Metrics(straight));
  fs::remove_all(straight);
  fs::remove_all(stopped);
}

// A run killed before its first checkpoint said "continue it with --resume",
// and --resume said "no checkpoint.bin to resume from".
TEST(Hardening, ARunKilledBeforeItsFirstCheckpointResumesFromStepZero) {
  const std::string straight = TempDir("zero_straight"), killed = TempDir("zero_killed");
  const std::string args = SmallArgs(4) + " --set run.checkpoint_every_days=5";
  ASSERT_EQ(RunCommand(kTrainer + args + " --out " + straight).exit_code, 0);
  const pid_t child = vvc::test::Spawn({"/bin/sh", "-c", "exec " + kTrainer + args + " --out " + killed},
                                       TempDir("zero.log"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(2);
  // Killed once it has stepped (metrics rows written at its first day's end).
  while (ReadAll(killed + "/days.csv").find("\n0,") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(child, SIGKILL);
  vvc::test::WaitExit(child);
  ASSERT_FALSE(fs::exists(killed + "/checkpoint.bin"));
  const CommandRun resumed = RunCommand(kTrainer + " --resume " + killed + " -q");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("from step 0"), std::string::npos) << resumed.output;
  EXPECT_EQ(ReadAll(killed + "/days.csv"), ReadAll(straight + "/days.csv"));
  EXPECT_EQ(Metrics(killed), Metrics(straight));
  fs::remove_all(straight);
  fs::remove_all(killed);

  // A directory whose owner is still before its first checkpoint is in use
  // (it said "no checkpoint").
  const std::string busy = TempDir("zero_busy");
  const pid_t owner = vvc::test::Spawn(
      {"/bin/sh", "-c",
       "exec " + kTrainer + SmallArgs(30) + " --set run.checkpoint_every_days=50 --out " + busy},
      TempDir("zero_busy.log"));
  while (ReadAll(busy + "/metrics.csv").empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ExpectRefused(RunCommand(kTrainer + " --resume " + busy + " -q"), "in use by process");
  ::kill(owner, SIGKILL);
  vvc::test::WaitExit(owner);
  fs::remove_all(busy);
}

// The records did not say which machine, commit or GEMM library made them.
TEST(Hardening, RecordsSayWhereTheyCameFrom) {
  const std::string run = TempDir("provenance");
  ASSERT_EQ(RunCommand(kTrainer + SmallArgs(1) + " --out " + run).exit_code, 0);
  const std::string summary = ReadAll(run + "/summary.yaml"), config = ReadAll(run + "/config.yaml");
  for (const std::string key :
       {"vvc_version: ", "vvc_commit: ", "build_type: ", "cpu: ", "isa: ", "gemm: ", "gemm_isa: ", "blas: ",
        "torch: ", "onednn: ", "opf: ipopt", "linear_algebra: "}) {
    EXPECT_NE(summary.find("\n" + key), std::string::npos) << key << "\n" << summary;
  }
  EXPECT_NE(config.find("# Made by: vvc_version="), std::string::npos) << config;
  fs::remove_all(run);
}

// The value of `key: ` in a summary.yaml's text ("" when absent).
std::string SummaryValue(const std::string& summary, const std::string& key) {
  const size_t at = summary.find("\n" + key + ": ");
  if (at == std::string::npos) return "";
  const size_t start = at + key.size() + 3;
  return summary.substr(start, summary.find('\n', start) - start);
}

// The first line where two texts differ, both versions.
std::string FirstDifference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(sa, la)),
               more_b = static_cast<bool>(std::getline(sb, lb));
    if (!more_a && !more_b) return "";
    if (la != lb || more_a != more_b) {
      return "line " + std::to_string(line) + ":\n  committed: " + la + "\n  this run:  " + lb;
    }
  }
}

const std::string kGolden = std::string(VVC_SOURCE_DIR) + "/tests/golden/portable";

bool RunsPortable() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

// run.portable's promise: the same days.csv on every x86-64 CPU with AVX2.
// The committed record (tests/golden/portable/README.md) was made on an
// AVX-512 CPU; this test, run on another kind, checks the promise there.
TEST(Portable, AShortRunGivesTheCommittedDays) {
  if (!RunsPortable()) GTEST_SKIP() << "portable runs need AVX2 and FMA";
  const std::string run = TempDir("portable");
  const CommandRun r = RunCommand(kTrainer + " --config " + kGolden +
                                  "/config.yaml -q --set algorithm.cache_dir=" + kCache + " --out " + run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = ReadAll(run + "/summary.yaml");
  EXPECT_EQ(SummaryValue(summary, "portable"), "true") << summary;
  EXPECT_EQ(SummaryValue(summary, "aten_isa"), "avx2") << summary;
  const std::string gemm = SummaryValue(summary, "gemm");
  EXPECT_EQ(SummaryValue(summary, "gemm_isa"), gemm == "onednn" ? "avx2" : "haswell") << summary;
  const std::string days = ReadAll(run + "/days.csv"), committed = ReadAll(kGolden + "/days.csv");
  EXPECT_TRUE(days == committed) << "days.csv differs from the committed portable record at "
                                 << FirstDifference(committed, days)
                                 << "\nthis machine: " << SummaryValue(summary, "cpu") << ", "
                                 << SummaryValue(summary, "isa");
  fs::remove_all(run);
}

// On an AVX-512 CPU the default run takes the wider kernels, which round
// otherwise from the first learning day: the pinning acts (elsewhere the two
// may agree, and this test has nothing to show).
TEST(Portable, OnAnAvx512CpuTheDefaultKernelsAreOthers) {
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("avx512f") || !RunsPortable()) GTEST_SKIP() << "needs an AVX-512 CPU";
  const std::string run = TempDir("default_kernels");
  const CommandRun r =
      RunCommand(kTrainer + " --config " + kGolden + "/config.yaml -q --set algorithm.cache_dir=" + kCache +
                 " --set run.portable=false --out " + run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = ReadAll(run + "/summary.yaml");
  EXPECT_EQ(SummaryValue(summary, "portable"), "false");
  EXPECT_EQ(SummaryValue(summary, "aten_isa"), "avx512") << summary;
  std::istringstream days(ReadAll(run + "/days.csv")), committed(ReadAll(kGolden + "/days.csv"));
  std::string a, b;
  for (int line = 0; line < 2; ++line) {  // the header and the day of random actions: the same
    std::getline(days, a);
    std::getline(committed, b);
    EXPECT_EQ(a, b) << "line " << line + 1;
  }
  std::getline(days, a);
  std::getline(committed, b);
  EXPECT_NE(a, b) << "the first learning day is the same with and without portable kernels";
  fs::remove_all(run);
}

}  // namespace
