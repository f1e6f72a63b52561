// Reference actions of a scenario and their on-disk cache.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include "test_util.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/scenario.h"
#include "vvc/grid/three_phase.h"
#include "vvc/opf/ipopt_solver.h"
#include "vvc/opf/reference_cache.h"

namespace {

using vvc::opf::OpfStatus;
using vvc::opf::ReferenceActions;
using vvc::opf::ReferenceCacheOptions;

// `steps` steps of smoothly varying load and PV with +-20 % noise.
vvc::grid::Scenario MakeScenario(const vvc::grid::Network& net, int steps, unsigned seed) {
  vvc::grid::Scenario s;
  s.num_steps = steps;
  s.num_buses = net.BusCount();
  for (const auto& d : net.devices) s.num_ibers += d.kind == vvc::grid::DeviceKind::kIber ? 1 : 0;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(0.8, 1.2);
  for (int t = 0; t < steps; ++t) {
    const double load = 0.8 + 0.2 * std::sin(0.3 * t);
    const double pv = 0.75 + 0.6 * std::sin(0.2 * t);
    for (int i = 0; i < s.num_buses; ++i) s.load_multiplier.push_back(load * noise(rng));
    for (int k = 0; k < s.num_ibers; ++k) s.iber_p_mw.push_back(pv * noise(rng));
  }
  return s;
}

// A fresh, empty directory under the system temp dir, removed at the end.
class TempDir {
 public:
  TempDir() {
    path_ = (std::filesystem::temp_directory_path() /
             ("vvc_refcache_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++)))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::string& path() const { return path_; }
  int FileCount() const {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(path_))
      n += e.path().extension() == ".lock" ? 0 : 1;
    return n;
  }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

void ExpectSameActions(const ReferenceActions& a, const ReferenceActions& b, double tol) {
  ASSERT_EQ(a.num_steps, b.num_steps);
  ASSERT_EQ(a.num_devices, b.num_devices);
  EXPECT_EQ(a.key, b.key);
  EXPECT_EQ(a.failed_steps, b.failed_steps);
  for (int t = 0; t < a.num_steps; ++t) {
    EXPECT_EQ(a.status[t], b.status[t]) << "step " << t;
    for (int d = 0; d < a.num_devices; ++d)
      EXPECT_NEAR(a.Q(t, d), b.Q(t, d), tol) << "step " << t << " device " << d;
  }
}

// Bit for bit: the same doubles (memcmp) and statuses.
void ExpectIdenticalActions(const ReferenceActions& a, const ReferenceActions& b) {
  ExpectSameActions(a, b, 0.0);
  ASSERT_EQ(a.q_mvar.size(), b.q_mvar.size());
  EXPECT_EQ(std::memcmp(a.q_mvar.data(), b.q_mvar.data(), a.q_mvar.size() * sizeof(double)), 0)
      << "the actions differ in their bits";
}

// No child process is left (running or unreaped).
bool NoChildren() { return ::waitpid(-1, nullptr, WNOHANG) == -1 && errno == ECHILD; }

// An executable shell script standing in for the worker program.
std::string WriteScript(const std::string& dir, const std::string& name, const std::string& body) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
  std::filesystem::permissions(path, std::filesystem::perms::owner_all);
  return path;
}

class ReferenceCache : public testing::Test {
 protected:
  vvc::grid::Network net_ = vvc::grid::BuiltinFeeder("ieee33");
  vvc::grid::Scenario scenario_ = MakeScenario(net_, /*steps=*/30, /*seed=*/5);

  // Three warm-start blocks of 10 steps, so that jobs > 1 starts workers.
  static ReferenceCacheOptions Blocks(int jobs) {
    ReferenceCacheOptions o;
    o.block_steps = 10;
    o.jobs = jobs;
    return o;
  }
};

TEST_F(ReferenceCache, ActionsAreTheSoftOpfOnTheScaledModel) {
  ReferenceCacheOptions options;
  options.model.rx_scale = vvc::opf::DefaultRxScale("ieee33");
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  ASSERT_EQ(a.num_steps, 30);
  ASSERT_EQ(a.num_devices, net_.DeviceCount());
  EXPECT_EQ(a.failed_steps, 0);
  const vvc::grid::Network model = vvc::grid::WithScaledImpedance(net_, 1.5);
  for (int t : {0, 13, 29}) {
    vvc::grid::Network step = model;
    vvc::grid::ApplyScenarioStep(model, scenario_, t, step);
    const vvc::opf::OpfSummary s = vvc::opf::SolveOpf(step, vvc::opf::OpfOptions{});
    ASSERT_TRUE(s.optimal());
    for (int d = 0; d < a.num_devices; ++d) EXPECT_NEAR(a.Q(t, d), s.q_mvar[d], 1e-4) << "step " << t;
  }
}

// Another model error's actions are the OPF's on that model: the per-line
// error against the network edited by hand and solved as an exact model.
TEST_F(ReferenceCache, ActionsOfAPerLineErrorAreTheOpfOnThatModel) {
  ReferenceCacheOptions options;
  options.model.kind = vvc::grid::ModelErrorKind::kPerLine;
  options.model.rx_scale = 1.0;
  options.model.per_line_spread = 0.3;
  options.model.per_line_seed = 3;
  options.model.switched_lines = {34};
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  vvc::grid::Network edited = net_;
  const std::vector<double> f =
      vvc::grid::PerLineFactors(options.model, static_cast<int>(edited.branches.size()));
  for (size_t l = 0; l < edited.branches.size(); ++l) {
    edited.branches[l].r_pu *= f[l];
    edited.branches[l].x_pu *= f[l];
  }
  edited.branches[34].in_service = !edited.branches[34].in_service;
  ReferenceCacheOptions exact;
  exact.model = vvc::grid::ModelError::Exact();
  const ReferenceActions b = vvc::opf::ComputeReferenceActions(edited, scenario_, exact);
  ASSERT_EQ(a.q_mvar.size(), b.q_mvar.size());
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.q_mvar, b.q_mvar);  // the same doubles
  EXPECT_NE(a.key, b.key);        // keyed by the model error and the model
  // ... and not the uniform model's.
  const ReferenceActions u = vvc::opf::ComputeReferenceActions(net_, scenario_, ReferenceCacheOptions{});
  double diff = 0;
  for (size_t i = 0; i < a.q_mvar.size(); ++i) diff = std::max(diff, std::abs(a.q_mvar[i] - u.q_mvar[i]));
  EXPECT_GT(diff, 1e-3);
}

// A scenario with a topology (tie 34 closed and line 9 opened from step 15):
// each step's action is the OPF's on that step's network, built by hand,
// and worker processes (the job file carries the topology) give the same bits.
TEST_F(ReferenceCache, ActionsFollowTheScenariosTopology) {
  vvc::grid::Scenario switched = scenario_;
  const int branches = static_cast<int>(net_.branches.size());
  switched.num_branches = branches;
  for (int k = 0; k < 2; ++k) {
    for (int l = 0; l < branches; ++l) {
      bool in = net_.branches[l].in_service;
      if (k == 1 && (l == 34 || l == 9)) in = !in;
      switched.branch_status.push_back(in ? 1 : 0);
    }
  }
  for (int t = 0; t < switched.num_steps; ++t) switched.step_topology.push_back(t < 15 ? 0 : 1);
  ReferenceCacheOptions options = Blocks(/*jobs=*/1);
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net_, switched, options);
  const vvc::grid::Network model = vvc::grid::WithScaledImpedance(net_, 1.5);
  for (const int t : {3, 20}) {
    vvc::grid::Network step = model;
    vvc::grid::ApplyScenarioStep(model, scenario_, t, step);
    if (t >= 15) {
      step.branches[34].in_service = true;
      step.branches[9].in_service = false;
    }
    const vvc::opf::OpfSummary s = vvc::opf::SolveOpf(step, vvc::opf::OpfOptions{});
    ASSERT_TRUE(s.optimal());
    for (int d = 0; d < a.num_devices; ++d) EXPECT_NEAR(a.Q(t, d), s.q_mvar[d], 1e-4) << "step " << t;
  }
  const ReferenceActions plain = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  double diff = 0;
  for (int d = 0; d < a.num_devices; ++d) diff = std::max(diff, std::abs(a.Q(20, d) - plain.Q(20, d)));
  EXPECT_GT(diff, 1e-3);  // the switched step is another problem
  EXPECT_EQ(a.Q(3, 0), plain.Q(3, 0));
  EXPECT_NE(a.key, plain.key);
  options.jobs = 3;
  ExpectIdenticalActions(a, vvc::opf::ComputeReferenceActions(net_, switched, options));
}

TEST_F(ReferenceCache, BlocksStartColdAndWarmStartWithin) {
  // Oracle: a fresh OpfSolver per block of 10 steps, run by hand.
  const ReferenceCacheOptions options = Blocks(/*jobs=*/1);
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  const vvc::grid::Network model = vvc::grid::WithScaledImpedance(net_, options.model.rx_scale);
  vvc::grid::Network step = model;
  std::optional<vvc::opf::OpfSolver> solver;
  for (int t = 0; t < scenario_.num_steps; ++t) {
    if (t % 10 == 0) solver.emplace(options.opf);
    vvc::grid::ApplyScenarioStep(model, scenario_, t, step);
    const vvc::opf::OpfSummary& s = solver->Solve(step);
    ASSERT_EQ(s.warm_started, t % 10 != 0) << "step " << t;
    ASSERT_EQ(a.status[t], s.status) << "step " << t;
    for (int d = 0; d < a.num_devices; ++d) ASSERT_EQ(a.Q(t, d), s.q_mvar[d]) << "step " << t;
  }
  // The default block is one day: 30 steps are one block, warm-started throughout.
  EXPECT_EQ(ReferenceCacheOptions{}.block_steps, 96);
}

TEST_F(ReferenceCache, MultiProcessBuildEqualsSingleProcessBitForBitAndReportsProgress) {
  std::vector<int> seen;
  auto record = [&](int done, int total) {
    EXPECT_EQ(total, 30);
    seen.push_back(done);
  };
  ReferenceCacheOptions options = Blocks(/*jobs=*/1);
  options.progress = record;
  const ReferenceActions single = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), 30);
  // 3 workers of one block each; 2 workers of 1 + 2 blocks; 8 jobs for 3
  // blocks start 3 workers; uneven blocks (7 steps: 7+7+7+7+2).
  for (int jobs : {3, 2, 8}) {
    SCOPED_TRACE("jobs " + std::to_string(jobs));
    seen.clear();
    options.jobs = jobs;
    const ReferenceActions multi = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
    ASSERT_FALSE(seen.empty());
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
    EXPECT_EQ(seen.back(), 30);
    ExpectIdenticalActions(single, multi);
  }
  options.block_steps = 7;
  options.jobs = 1;
  const ReferenceActions single7 = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  options.jobs = 2;
  ExpectIdenticalActions(single7, vvc::opf::ComputeReferenceActions(net_, scenario_, options));
  EXPECT_NE(single7.key, single.key);
  EXPECT_TRUE(NoChildren());
}

// A build split into parts (trainer --build-cache under MPI): parts of
// whole blocks, solved separately (locally with workers too), assembled in
// order, are the single build bit for bit; more parts than blocks leaves
// some empty; parts that do not tile the scenario are refused.
TEST_F(ReferenceCache, PartsAssembleToTheSingleBuildBitForBit) {
  ReferenceCacheOptions options = Blocks(/*jobs=*/1);
  const ReferenceActions single = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  for (int parts : {1, 2, 3, 5}) {
    SCOPED_TRACE("parts " + std::to_string(parts));
    options.jobs = parts == 2 ? 2 : 1;  // a part's own workers
    std::vector<vvc::opf::SolvedSteps> solved;
    for (int p = 0; p < parts; ++p)
      solved.push_back(vvc::opf::ComputeReferencePart(net_, scenario_, options, p, parts));
    if (parts == 2) {
      EXPECT_EQ(solved[0].num_steps, 10);  // 3 blocks: 1 + 2
      EXPECT_EQ(solved[1].first_step, 10);
    }
    if (parts == 5) {
      EXPECT_EQ(solved[0].num_steps, 0);
    }
    const ReferenceActions assembled = vvc::opf::AssembleReferenceActions(net_, scenario_, options, solved);
    ExpectIdenticalActions(single, assembled);
    EXPECT_EQ(assembled.key, single.key);
    if (parts == 3) {
      std::swap(solved[0], solved[1]);
      EXPECT_THROW(vvc::opf::AssembleReferenceActions(net_, scenario_, options, solved),
                   vvc::core::InputError);
      solved.pop_back();
      std::swap(solved[0], solved[1]);
      EXPECT_THROW(vvc::opf::AssembleReferenceActions(net_, scenario_, options, solved),
                   vvc::core::InputError);
    }
  }
  EXPECT_THROW(vvc::opf::ComputeReferencePart(net_, scenario_, options, 2, 2), vvc::core::InputError);
  // The cache file written from the assembled actions is the one the cache loads.
  TempDir dir;
  options.cache_dir = dir.path();
  vvc::opf::WriteCachedReferenceActions(options, single);
  ReferenceActions loaded;
  std::string note;
  ASSERT_TRUE(vvc::opf::LoadCachedReferenceActions(net_, scenario_, options, &loaded, &note)) << note;
  ExpectIdenticalActions(single, loaded);
  EXPECT_TRUE(vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options).loaded_from_disk);
  options.model.rx_scale = 1.3;
  EXPECT_FALSE(vvc::opf::LoadCachedReferenceActions(net_, scenario_, options, &loaded, &note));
  EXPECT_EQ(note, "no cache file");
  EXPECT_TRUE(NoChildren());
}

TEST_F(ReferenceCache, WorkersStartFromAProcessThatRunsThreads) {
  const ReferenceActions single = vvc::opf::ComputeReferenceActions(net_, scenario_, Blocks(/*jobs=*/1));
  // Threads that, at any moment, hold a mutex, the allocator's locks or the
  // process's Ipopt lock: a fork without exec would copy them locked.
  std::atomic<bool> stop{false};
  std::atomic<long> spins{0}, allocations{0}, solves{0};
  std::mutex held, contended;
  std::vector<std::thread> threads;
  threads.emplace_back([&] {
    const std::lock_guard<std::mutex> lock(held);
    while (!stop) spins.fetch_add(1, std::memory_order_relaxed);
  });
  threads.emplace_back([&] {
    while (!stop) {
      const std::lock_guard<std::mutex> lock(contended);
      spins.fetch_add(1, std::memory_order_relaxed);
    }
  });
  threads.emplace_back([&] {
    std::mt19937 rng(1);
    std::vector<std::unique_ptr<char[]>> blocks(64);
    while (!stop) {
      const size_t size = 16u << (rng() % 14);  // 16 B .. 128 kB: every malloc path
      blocks[rng() % blocks.size()].reset(new char[size]);
      allocations.fetch_add(1, std::memory_order_relaxed);
    }
  });
  threads.emplace_back([&] {
    vvc::opf::OpfSolver solver;
    const vvc::grid::Network model = vvc::grid::WithScaledImpedance(net_, 1.5);
    vvc::grid::Network step = model;
    for (int t = 0; !stop; t = (t + 1) % scenario_.num_steps) {
      vvc::grid::ApplyScenarioStep(model, scenario_, t, step);
      solver.Solve(step);
      solves.fetch_add(1);
    }
  });
  while (spins.load() == 0 || allocations.load() == 0 || solves.load() == 0) std::this_thread::yield();

  const ReferenceActions multi = vvc::opf::ComputeReferenceActions(net_, scenario_, Blocks(/*jobs=*/2));
  const long solves_during = solves.load();
  stop = true;
  for (std::thread& t : threads) t.join();
  ExpectIdenticalActions(single, multi);
  EXPECT_GT(solves_during, 1);
}

TEST_F(ReferenceCache, MissingWorkerProgramIsAClearError) {
  ReferenceCacheOptions options = Blocks(/*jobs=*/2);
  options.worker_executable = "/nonexistent_vvc_dir/vvc-opf-worker";
  try {
    vvc::opf::ComputeReferenceActions(net_, scenario_, options);
    FAIL() << "no error for a missing worker";
  } catch (const vvc::core::IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/nonexistent_vvc_dir/vvc-opf-worker"), std::string::npos) << what;
    EXPECT_NE(what.find("worker_executable"), std::string::npos) << what;
  }
  // Also for a scenario of one block (solved in this process either way).
  options.block_steps = 96;
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net_, scenario_, options), vvc::core::IoError);
  // A directory is no program.
  options.worker_executable = "/tmp";
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net_, scenario_, options), vvc::core::IoError);
  // jobs = 1 never needs it.
  options.jobs = 1;
  EXPECT_EQ(vvc::opf::ComputeReferenceActions(net_, scenario_, options).num_steps, 30);
  // The default: the worker beside the running executable (this test, in the build's bin).
  EXPECT_EQ(vvc::opf::ResolveWorkerExecutable(""), std::string(VVC_BIN_DIR) + "/vvc-opf-worker");
}

TEST_F(ReferenceCache, FailedWorkerIsAnError) {
  ReferenceCacheOptions options = Blocks(/*jobs=*/2);
  options.cache_dir = "/nonexistent_vvc_dir/sub";  // no room for the job and part files
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net_, scenario_, options), vvc::core::IoError);

  TempDir scripts;
  TempDir scratch;
  struct Case {
    std::string name;
    std::string script;
    std::vector<std::string> message_parts;
  };
  const std::vector<Case> cases = {
      {"exit status", "exit 1", {"failed (exit status 1) without a message"}},
      {"reported error",
       "echo 'step 1' >&3\necho 'error the fake worker gives up' >&3\nexit 7",
       {"failed (exit status 7): the fake worker gives up"}},
      {"signal", "kill -9 $$", {"was killed by signal 9"}},
      {"no part", "echo done >&3", {"left no part"}},
      {"corrupt part", "echo garbage > \"${2%.job}.part\"\necho done >&3", {"wrote a corrupt part"}},
      {"outside the protocol", "echo hello >&3", {"outside the protocol", "hello"}},
      {"silent exit 0", "exit 0", {"exited without reporting its part"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    options.worker_executable =
        WriteScript(scripts.path(), "worker" + std::to_string(&c - cases.data()), c.script);
    options.cache_dir = scratch.path();
    try {
      vvc::opf::ComputeReferenceActions(net_, scenario_, options);
      ADD_FAILURE() << "no error";
    } catch (const vvc::core::IoError& e) {
      const std::string what = e.what();
      // Worker 0 has steps 0..9 (one block), worker 1 steps 10..29 (two).
      EXPECT_TRUE(what.find("worker 0 (steps 0..9) ") != std::string::npos ||
                  what.find("worker 1 (steps 10..29) ") != std::string::npos)
          << what;
      for (const std::string& part : c.message_parts) EXPECT_NE(what.find(part), std::string::npos) << what;
    }
    EXPECT_EQ(scratch.FileCount(), 0) << "job or part files left behind";
    EXPECT_TRUE(NoChildren());
  }
}

TEST_F(ReferenceCache, AFailureKillsTheOtherWorkersAtOnce) {
  TempDir scripts;
  ReferenceCacheOptions options = Blocks(/*jobs=*/3);
  // Worker 1 fails; workers 0 and 2 would take a minute (and keep the pipe open).
  options.worker_executable =
      WriteScript(scripts.path(), "worker",
                  "case \"$2\" in *-1.job) echo 'error worker one fails' >&3; exit 3;; esac\nexec sleep 60");
  const auto t0 = std::chrono::steady_clock::now();
  try {
    vvc::opf::ComputeReferenceActions(net_, scenario_, options);
    FAIL() << "no error";
  } catch (const vvc::core::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("worker 1 (steps 10..19) failed (exit status 3): worker one fails"),
              std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
  EXPECT_TRUE(NoChildren());
}

// Job and part files a killed caller left in the scratch directory (its pid
// gone) are removed by the next build there; a live process's are not, nor
// other files.
TEST_F(ReferenceCache, ScratchFilesOfADeadProcessAreRemoved) {
  TempDir scratch;
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);  // now a pid no process has
  const std::string dead = scratch.path() + "/vvc-ref-" + std::to_string(child) + "-0-00000000000000ab-";
  const std::string live =
      scratch.path() + "/vvc-ref-" + std::to_string(::getppid()) + "-0-00000000000000ab-0.job";
  const std::string other = scratch.path() + "/notes.txt";
  for (const std::string& f : {dead + "0.job", dead + "1.part", live, other}) std::ofstream(f) << "x";
  ReferenceCacheOptions options = Blocks(/*jobs=*/2);
  options.cache_dir = scratch.path();
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net_, scenario_, options);
  EXPECT_EQ(a.failed_steps, 0);
  EXPECT_FALSE(std::filesystem::exists(dead + "0.job"));
  EXPECT_FALSE(std::filesystem::exists(dead + "1.part"));
  EXPECT_TRUE(std::filesystem::exists(live));
  EXPECT_TRUE(std::filesystem::exists(other));
  EXPECT_TRUE(NoChildren());
}

TEST_F(ReferenceCache, AThrowingProgressCallbackStopsTheWorkers) {
  TempDir scratch;
  ReferenceCacheOptions options = Blocks(/*jobs=*/2);
  options.cache_dir = scratch.path();
  struct Stop {};
  int calls = 0;
  options.progress = [&](int, int) {
    ++calls;
    throw Stop{};
  };
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net_, scenario_, options), Stop);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(scratch.FileCount(), 0) << "job or part files left behind";
  EXPECT_TRUE(NoChildren());
}

TEST_F(ReferenceCache, KeyChangesWithEveryInput) {
  const ReferenceCacheOptions base;
  const std::uint64_t k0 = vvc::opf::ReferenceCacheKey(net_, scenario_, base);
  EXPECT_EQ(k0, vvc::opf::ReferenceCacheKey(net_, scenario_, base));
  std::vector<std::uint64_t> keys;
  auto with_net = [&](auto change) {
    vvc::grid::Network n = net_;
    change(n);
    keys.push_back(vvc::opf::ReferenceCacheKey(n, scenario_, base));
  };
  with_net([](vvc::grid::Network& n) { n.buses[4].pd_mw += 1e-9; });
  with_net([](vvc::grid::Network& n) { n.branches[7].r_pu *= 1.0001; });
  with_net([](vvc::grid::Network& n) { n.branches[3].in_service = !n.branches[3].in_service; });
  with_net([](vvc::grid::Network& n) { n.devices[1].q_max_mvar = 1.9; });
  with_net([](vvc::grid::Network& n) { n.devices[0].bus = 18; });
  auto with_options = [&](auto change) {
    ReferenceCacheOptions o;
    change(o);
    keys.push_back(vvc::opf::ReferenceCacheKey(net_, scenario_, o));
  };
  with_options([](ReferenceCacheOptions& o) { o.model.rx_scale = 1.3; });
  with_options([](ReferenceCacheOptions& o) { o.opf.mode = vvc::opf::VoltageMode::kHard; });
  with_options([](ReferenceCacheOptions& o) { o.opf.cv = 49.0; });
  with_options([](ReferenceCacheOptions& o) { o.opf.vmin_pu = 0.94; });
  with_options([](ReferenceCacheOptions& o) { o.opf.vmax_pu = 1.06; });
  with_options([](ReferenceCacheOptions& o) { o.opf.tolerance = 1e-7; });
  with_options([](ReferenceCacheOptions& o) { o.opf.max_iterations = 100; });
  with_options([](ReferenceCacheOptions& o) { o.opf.warm_start = false; });
  with_options([](ReferenceCacheOptions& o) { o.block_steps = 48; });
  with_options([](ReferenceCacheOptions& o) { o.model.kind = vvc::grid::ModelErrorKind::kPerLine; });
  with_options([](ReferenceCacheOptions& o) {
    o.model.kind = vvc::grid::ModelErrorKind::kPerLine;
    o.model.per_line_seed = 1;
  });
  with_options([](ReferenceCacheOptions& o) {
    o.model.kind = vvc::grid::ModelErrorKind::kLines;
    o.model.lines = {4};
  });
  with_options([](ReferenceCacheOptions& o) { o.model.switched_lines = {33}; });
  with_options([](ReferenceCacheOptions& o) { o.model.load_scale = 0.9; });
  auto with_scenario = [&](auto change) {
    vvc::grid::Scenario s = scenario_;
    change(s);
    keys.push_back(vvc::opf::ReferenceCacheKey(net_, s, base));
  };
  with_scenario([](vvc::grid::Scenario& s) { s.load_multiplier[100] += 1e-12; });
  with_scenario([](vvc::grid::Scenario& s) { s.iber_p_mw.back() *= 0.5; });
  with_scenario([](vvc::grid::Scenario& s) {
    s.num_steps -= 1;
    s.load_multiplier.resize(s.load_multiplier.size() - s.num_buses);
    s.iber_p_mw.resize(s.iber_p_mw.size() - s.num_ibers);
  });
  with_scenario([&](vvc::grid::Scenario& s) {  // one topology: the network's own, stated
    s.num_branches = static_cast<int>(net_.branches.size());
    for (const vvc::grid::Branch& br : net_.branches) s.branch_status.push_back(br.in_service ? 1 : 0);
    s.step_topology.assign(s.num_steps, 0);
  });
  for (size_t i = 0; i < keys.size(); ++i) {
    EXPECT_NE(keys[i], k0) << "change " << i << " did not change the key";
    for (size_t j = 0; j < i; ++j) EXPECT_NE(keys[i], keys[j]) << "changes " << i << " and " << j;
  }
  // What does not change the actions does not change the key.
  ReferenceCacheOptions same = base;
  same.jobs = 4;
  same.cache_dir = "/somewhere";
  same.opf.print_level = 5;
  same.progress = [](int, int) {};
  same.worker_executable = "/somewhere/vvc-opf-worker";
  same.model.per_line_seed = 7;  // unused by a uniform error
  same.model.per_line_spread = 0.9;
  EXPECT_EQ(vvc::opf::ReferenceCacheKey(net_, scenario_, same), k0);
}

TEST_F(ReferenceCache, DiskRoundTripAndReuse) {
  TempDir dir;
  ReferenceCacheOptions options;
  options.cache_dir = dir.path() + "/nested";  // created on demand
  const ReferenceActions first = vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options);
  EXPECT_FALSE(first.loaded_from_disk);
  const std::string path = vvc::opf::ReferenceCachePath(options.cache_dir, first.key);
  ASSERT_TRUE(std::filesystem::exists(path)) << first.cache_note;
  const ReferenceActions second = vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options);
  EXPECT_TRUE(second.loaded_from_disk) << second.cache_note;
  ExpectSameActions(first, second, 0.0);
  // Serialisation is exact.
  ReferenceActions parsed;
  std::string reason;
  ASSERT_TRUE(vvc::opf::ParseReferenceActions(vvc::opf::SerializeReferenceActions(first), first.key,
                                              first.num_steps, first.num_devices, &parsed, &reason))
      << reason;
  ExpectSameActions(first, parsed, 0.0);
  // Another scenario gets its own file.
  const auto other = MakeScenario(net_, 30, /*seed=*/6);
  const ReferenceActions third = vvc::opf::LoadOrComputeReferenceActions(net_, other, options);
  EXPECT_FALSE(third.loaded_from_disk);
  EXPECT_NE(third.key, first.key);
}

TEST_F(ReferenceCache, TruncatedOrCorruptedFileIsDetectedAndRecomputed) {
  TempDir dir;
  ReferenceCacheOptions options;
  options.cache_dir = dir.path();
  const ReferenceActions good = vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options);
  const std::string path = vvc::opf::ReferenceCachePath(dir.path(), good.key);
  const std::string bytes = vvc::core::ReadFile(path);

  struct Damage {
    std::string name;
    std::string bytes;
    std::string reason_part;
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x01;
  std::string wrong_header = bytes;
  wrong_header[0] = 'X';
  std::vector<Damage> damages = {
      {"truncated", bytes.substr(0, bytes.size() - 9), "truncated"},
      {"cut to the header", bytes.substr(0, 30), "too short"},
      {"bit flip", flipped, "checksum"},
      {"bad magic", wrong_header, "magic"},
      {"padded", bytes + "x", "size"},
      {"empty", "", "too short"},
  };
  for (const Damage& d : damages) {
    SCOPED_TRACE(d.name);
    vvc::core::WriteFileAtomically(path, d.bytes);
    ReferenceActions parsed;
    std::string reason;
    EXPECT_FALSE(vvc::opf::ParseReferenceActions(d.bytes, good.key, good.num_steps, good.num_devices, &parsed,
                                                 &reason));
    EXPECT_NE(reason.find(d.reason_part), std::string::npos) << reason;
    const ReferenceActions again = vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options);
    EXPECT_FALSE(again.loaded_from_disk);
    EXPECT_NE(again.cache_note.find("invalid cache file"), std::string::npos) << again.cache_note;
    ExpectSameActions(good, again, 0.0);
    EXPECT_EQ(vvc::core::ReadFile(path), bytes) << "the file was not rewritten whole";
  }
  // A valid file of other dimensions or another key is not taken either.
  ReferenceActions parsed;
  std::string reason;
  EXPECT_FALSE(vvc::opf::ParseReferenceActions(bytes, good.key + 1, good.num_steps, good.num_devices, &parsed,
                                               &reason));
  EXPECT_NE(reason.find("key"), std::string::npos);
  EXPECT_FALSE(vvc::opf::ParseReferenceActions(bytes, good.key, good.num_steps + 1, good.num_devices, &parsed,
                                               &reason));
  EXPECT_NE(reason.find("dimensions"), std::string::npos);
  EXPECT_EQ(dir.FileCount(), 1) << "temporary files left behind";
}

TEST_F(ReferenceCache, ProcessesSharingACacheBuildItOnce) {
  TempDir dir;
  ReferenceCacheOptions options;
  options.cache_dir = dir.path();
  std::vector<pid_t> children;
  for (int k = 0; k < 2; ++k) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      int code = 1;
      try {
        const ReferenceActions a = vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options);
        code = a.loaded_from_disk ? 10 : 20;
      } catch (...) {
      }
      ::_exit(code);
    }
    children.push_back(pid);
  }
  std::vector<int> codes;
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    codes.push_back(WEXITSTATUS(status));
  }
  std::sort(codes.begin(), codes.end());
  EXPECT_EQ(codes, (std::vector<int>{10, 20})) << "expected one build and one load";
  EXPECT_TRUE(vvc::opf::LoadOrComputeReferenceActions(net_, scenario_, options).loaded_from_disk);
}

// Steps alternate between feasible and (hard-mode) infeasible operating points.
// On a three-phase feeder: the actions are the three-phase OPF's on the
// reference model (every line's impedance matrix x 1.5, built here by hand),
// workers and parts (MPI ranks) give them bit for bit (job files carry the
// feeder), a disk cache reads them back, and the key tells feeders of the
// same shape apart.
TEST(ReferenceCacheThreePhase, ActionsAreTheOpfOnTheScaledFeederInAnyNumberOfProcesses) {
  const vvc::grid::OpenDssCircuit circuit = vvc::grid::BuiltinOpenDss("ieee13");
  const vvc::grid::Network net = vvc::grid::ThreePhaseNetwork(circuit, {}, "ieee13");
  const vvc::grid::Scenario scenario = MakeScenario(net, /*steps=*/20, /*seed=*/3);
  ReferenceCacheOptions options;
  options.model = vvc::grid::ModelError::Uniform(1.5);
  options.block_steps = 10;
  const ReferenceActions single = vvc::opf::ComputeReferenceActions(net, scenario, options);
  ASSERT_EQ(single.num_devices, net.DeviceCount());
  EXPECT_EQ(single.failed_steps, 0);
  auto scaled = std::make_shared<vvc::grid::ThreePhaseFeeder>(*net.three_phase);
  for (vvc::grid::MpLine& l : scaled->network.lines) l.z_ohm *= 1.5;
  vvc::grid::Network model = net;
  model.three_phase = scaled;
  for (int t : {0, 11, 19}) {
    vvc::grid::Network step = model;
    vvc::grid::ApplyScenarioStep(model, scenario, t, step);
    const vvc::opf::OpfSummary s = vvc::opf::SolveOpf(step, vvc::opf::OpfOptions{});
    ASSERT_TRUE(s.optimal()) << s.message;
    for (int d = 0; d < single.num_devices; ++d)
      EXPECT_NEAR(single.Q(t, d), s.q_mvar[d], 1e-4) << "step " << t;
  }
  options.jobs = 2;
  ExpectIdenticalActions(single, vvc::opf::ComputeReferenceActions(net, scenario, options));
  // Split across ranks (trainer --build-cache under mpirun): two parts assembled.
  options.jobs = 1;
  const std::vector<vvc::opf::SolvedSteps> parts = {
      vvc::opf::ComputeReferencePart(net, scenario, options, 0, 2),
      vvc::opf::ComputeReferencePart(net, scenario, options, 1, 2)};
  ExpectIdenticalActions(single, vvc::opf::AssembleReferenceActions(net, scenario, options, parts));
  TempDir dir;
  options.cache_dir = dir.path();
  const ReferenceActions built = vvc::opf::LoadOrComputeReferenceActions(net, scenario, options);
  ExpectIdenticalActions(single, built);
  EXPECT_EQ(dir.FileCount(), 1);
  ExpectIdenticalActions(single, vvc::opf::LoadOrComputeReferenceActions(net, scenario, options));
  // Another feeder of the same positions and devices (one line's impedance
  // changed): another key.
  auto other = std::make_shared<vvc::grid::ThreePhaseFeeder>(*net.three_phase);
  other->network.lines[0].z_ohm *= 1.01;
  vvc::grid::Network changed = net;
  changed.three_phase = other;
  EXPECT_NE(vvc::opf::ReferenceCacheKey(changed, scenario, options), single.key);
  EXPECT_TRUE(NoChildren());
}

TEST(ReferenceCacheFallback, FailedStepsTakeTheLastGoodActionOrZero) {
  const vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee69");
  vvc::grid::Scenario s;
  s.num_buses = net.BusCount();
  s.num_ibers = 4;
  // (load, pv): 1.2/0.0 is infeasible under hard limits (opf_points.csv).
  const std::vector<std::pair<double, double>> points = {{1.2, 0.0}, {1.0, 0.75}, {1.0, 1.5}, {1.2, 0.0},
                                                         {1.2, 0.0}, {0.6, 0.75}, {1.2, 0.0}, {1.0, 0.75}};
  s.num_steps = static_cast<int>(points.size());
  for (const auto& [load, pv] : points) {
    for (int i = 0; i < s.num_buses; ++i) s.load_multiplier.push_back(load);
    for (int k = 0; k < s.num_ibers; ++k) s.iber_p_mw.push_back(pv);
  }
  ReferenceCacheOptions options;
  options.model.rx_scale = 1.0;
  options.opf.mode = vvc::opf::VoltageMode::kHard;
  const ReferenceActions a = vvc::opf::ComputeReferenceActions(net, s, options);
  EXPECT_EQ(a.failed_steps, 4);
  const std::vector<OpfStatus> expected = {
      OpfStatus::kInfeasible, OpfStatus::kOptimal, OpfStatus::kOptimal,    OpfStatus::kInfeasible,
      OpfStatus::kInfeasible, OpfStatus::kOptimal, OpfStatus::kInfeasible, OpfStatus::kOptimal};
  for (int t = 0; t < a.num_steps; ++t) EXPECT_EQ(a.status[t], expected[t]) << "step " << t;
  for (int d = 0; d < a.num_devices; ++d) {
    EXPECT_EQ(a.Q(0, d), 0.0);  // no good action yet: zero (inside every device's range here)
    EXPECT_EQ(a.Q(3, d), a.Q(2, d));
    EXPECT_EQ(a.Q(4, d), a.Q(2, d));
    EXPECT_EQ(a.Q(6, d), a.Q(5, d));
  }
  // The optimal steps match MATPOWER's optima (same rows as opf_points.csv).
  EXPECT_NEAR(a.Q(1, 0), 0.483918, 1e-4);
  EXPECT_NEAR(a.Q(7, 4), 0.227548, 1e-4);
  // Blocks of 2 steps in 4 workers: blocks that start at a failed step take
  // the fallback from the block before; bit for bit as in one process.
  options.block_steps = 2;
  const ReferenceActions single = vvc::opf::ComputeReferenceActions(net, s, options);
  for (int t = 0; t < a.num_steps; ++t) EXPECT_EQ(single.status[t], expected[t]) << "step " << t;
  for (int d = 0; d < a.num_devices; ++d) {
    EXPECT_EQ(single.Q(4, d), single.Q(2, d));
    EXPECT_EQ(single.Q(6, d), single.Q(5, d));
  }
  options.jobs = 4;
  ExpectIdenticalActions(single, vvc::opf::ComputeReferenceActions(net, s, options));
}

TEST(ReferenceCacheInput, DefaultDirectoryFollowsXdgThenHome) {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const std::string old_xdg = xdg ? xdg : "", old_home = home ? home : "";
  ::setenv("XDG_CACHE_HOME", "/x/cache", 1);
  ::setenv("HOME", "/h", 1);
  EXPECT_EQ(vvc::opf::DefaultReferenceCacheDir(), "/x/cache/vvc/refcache");
  ::setenv("XDG_CACHE_HOME", "", 1);
  EXPECT_EQ(vvc::opf::DefaultReferenceCacheDir(), "/h/.cache/vvc/refcache");
  ::unsetenv("XDG_CACHE_HOME");
  ::unsetenv("HOME");
  EXPECT_EQ(vvc::opf::DefaultReferenceCacheDir(), "/tmp/vvc-refcache");
  if (xdg) ::setenv("XDG_CACHE_HOME", old_xdg.c_str(), 1);
  if (home) ::setenv("HOME", old_home.c_str(), 1);
}

TEST(ReferenceCacheInput, BadInputsAreRejected) {
  const vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee33");
  EXPECT_DOUBLE_EQ(vvc::opf::DefaultRxScale("ieee33"), 1.5);
  EXPECT_DOUBLE_EQ(vvc::opf::DefaultRxScale("ieee69"), 1.5);
  EXPECT_DOUBLE_EQ(vvc::opf::DefaultRxScale("ieee118"), 1.3);
  EXPECT_DOUBLE_EQ(vvc::opf::DefaultRxScale("case118zh"), 1.3);
  EXPECT_THROW(vvc::opf::DefaultRxScale("mycase"), vvc::core::InputError);
  vvc::grid::Scenario s = MakeScenario(net, 4, 1);
  ReferenceCacheOptions options;
  options.model.rx_scale = 0.0;
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net, s, options), vvc::core::InputError);
  options = ReferenceCacheOptions{};
  options.jobs = 0;
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net, s, options), vvc::core::InputError);
  options = ReferenceCacheOptions{};
  options.block_steps = 0;
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net, s, options), vvc::core::InputError);
  options = ReferenceCacheOptions{};
  s.num_ibers = 2;
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net, s, options), vvc::core::InputError);
  s = MakeScenario(net, 4, 1);
  s.load_multiplier.pop_back();
  EXPECT_THROW(vvc::opf::ComputeReferenceActions(net, s, options), vvc::core::InputError);
  s = MakeScenario(net, 4, 1);
  EXPECT_THROW(vvc::opf::LoadOrComputeReferenceActions(net, s, options), vvc::core::InputError);  // no dir
}

}  // namespace
