// bench env: environment steps per second with uniformly random actions on a
// built-in feeder with the paper's devices and the built-in noisy scenario,
// stepped by the rollout pool into a replay buffer of the paper's size.
//
//   bench env --builtin ieee33 --threads N --steps S [--envs E] [--days D]
//
// Synchronous rounds, EnvPool style (grid/rollout.h): the calling thread
// draws every environment's pre-actions a_p ~ U(-1, 1) (core::Rng(7 + e) for
// environment e), maps them linearly onto the device bounds (the paper's
// a = k a_p + b), and hands the batch to RunRound; the workers step every
// environment once and the transitions (a_p stored) are inserted in id order.
// The time counted is the whole loop, the caller's action draws included.
// Each step is the environment's full MDP step (two warm-started power flows:
// the reward solve and the next-state solve) plus the buffer insert. The pool
// no longer has an asynchronous mode, so the former `--mode async|sync` flag
// is gone; every run is what `--mode sync` measured. A round costs a
// thread-pool hand-off, so by default each thread gets 8 environments.
// The last line is env_steps_per_s=<value> (wall clock); the line before
// also gives the process CPU time per step, which tells a busy machine from a
// slow step.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vvc/agents/action_map.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/rollout.h"

namespace vvc::bench {
namespace {

constexpr int kDefaultEnvsPerThread = 8;
constexpr std::uint64_t kBaseSeed = 7;

}  // namespace

void AddEnvBench(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("env", "environment steps per second with random actions (synchronous rounds)");
  struct Args {
    BenchFeeder feeder;
    int threads = 1;
    int envs = 0;
    long long steps = 200000;
    int days = 30;
  };
  auto args = std::make_shared<Args>();
  args->feeder.AddOptions(cmd);
  cmd->add_option("--threads", args->threads, "worker threads")->check(CLI::PositiveNumber);
  cmd->add_option("--envs", args->envs,
                  "environments (default: 8 per thread; each round steps every one once)");
  cmd->add_option("--steps", args->steps, "environment steps in total (rounded up to whole rounds)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--days", args->days, "days of the built-in scenario")->check(CLI::PositiveNumber);
  cmd->footer("The asynchronous mode (--mode async) was removed with the pool's; every run is synchronous.");
  cmd->callback([args]() {
    const grid::Network net = args->feeder.Load();
    grid::ScenarioOptions so;
    so.num_days = args->days;
    so.seed = 1;
    auto scenario = std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, so));
    const grid::Environment prototype(net, scenario);
    core::ReplayBufferOptions bo;
    bo.capacity = 30000;
    bo.obs_dim = prototype.StateDim();
    bo.action_dim = prototype.ActionDim();
    core::ReplayBuffer buffer(bo);
    grid::RolloutOptions ro;
    ro.num_threads = args->threads;
    ro.num_envs = args->envs > 0 ? args->envs : kDefaultEnvsPerThread * args->threads;
    ro.base_seed = kBaseSeed;
    grid::RolloutPool pool(prototype, &buffer, ro);

    const int num_envs = pool.num_envs();
    const int m = pool.action_dim();
    const agents::ActionMap map(prototype.action_low_mvar(), prototype.action_high_mvar(), {});  // linear
    std::vector<core::Rng> rngs;
    rngs.reserve(num_envs);
    for (int e = 0; e < num_envs; ++e) rngs.emplace_back(kBaseSeed + static_cast<std::uint64_t>(e));
    std::vector<double> pre(static_cast<size_t>(num_envs) * m), mvar(pre.size());
    const grid::ActionBatch batch{/*stored=*/pre.data(), /*applied_mvar=*/mvar.data(), /*eval_mvar=*/nullptr};

    timespec cpu0, cpu1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
    const auto t0 = std::chrono::steady_clock::now();
    long long taken = 0;
    while (taken < args->steps) {
      for (int e = 0; e < num_envs; ++e) {
        for (int d = 0; d < m; ++d) pre[static_cast<size_t>(e) * m + d] = rngs[e].Uniform(-1.0, 1.0);
      }
      map.MapBatch(num_envs, pre.data(), /*references=*/nullptr, mvar.data());
      const grid::RolloutResult r = pool.RunRound(batch, std::chrono::minutes(5));
      if (!r.ok()) throw std::runtime_error("bench env: rollout failed: " + r.error);
      taken += num_envs;
    }
    const auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
    const double seconds = std::chrono::duration<double>(t1 - t0).count();
    const double cpu_seconds = (cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * (cpu1.tv_nsec - cpu0.tv_nsec);
    const grid::RolloutCounters c = pool.counters();
    std::printf(
        "feeder=%s buses=%d state_dim=%d action_dim=%d mode=sync threads=%d envs=%d steps=%lld "
        "pf_failures=%lld mean_reward=%.5f seconds=%.3f cpu_us_per_step=%.2f\n",
        args->feeder.Name().c_str(), net.BusCount(), prototype.StateDim(), prototype.ActionDim(),
        pool.num_threads(), num_envs, static_cast<long long>(c.steps), static_cast<long long>(c.pf_failures),
        c.steps > 0 ? c.reward_sum / c.steps : 0.0, seconds, c.steps > 0 ? 1e6 * cpu_seconds / c.steps : 0.0);
    std::printf("env_steps_per_s=%.0f\n", static_cast<double>(c.steps) / seconds);
  });
}

}  // namespace vvc::bench
