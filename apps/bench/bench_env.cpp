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
#include <algorithm>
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
#include "vvc/grid/scenario.h"

namespace vvc::bench {
namespace {

constexpr int kDefaultEnvsPerThread = 8;
constexpr std::uint64_t kBaseSeed = 7;

using Clock = std::chrono::steady_clock;

double ProcessCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

struct Rate {
  long long steps = 0;
  double seconds = 0.0, cpu_seconds = 0.0;
  grid::RolloutCounters counters;
  double PerSecond() const { return seconds > 0.0 ? steps / seconds : 0.0; }
};

core::ReplayBuffer MakeBuffer(const grid::Environment& prototype) {
  core::ReplayBufferOptions bo;
  bo.capacity = 30000;
  bo.obs_dim = prototype.StateDim();
  bo.action_dim = prototype.ActionDim();
  return core::ReplayBuffer(bo);
}

// `steps` (rounded up to whole rounds) through a rollout pool of `threads`
// workers and `envs` environments, random actions drawn on this thread.
Rate PoolRate(const grid::Environment& prototype, int threads, int envs, long long steps) {
  core::ReplayBuffer buffer = MakeBuffer(prototype);
  grid::RolloutOptions ro;
  ro.num_threads = threads;
  ro.num_envs = envs;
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

  Rate rate;
  const double cpu0 = ProcessCpuSeconds();
  const auto t0 = Clock::now();
  while (rate.steps < steps) {
    for (int e = 0; e < num_envs; ++e) {
      for (int d = 0; d < m; ++d) pre[static_cast<size_t>(e) * m + d] = rngs[e].Uniform(-1.0, 1.0);
    }
    map.MapBatch(num_envs, pre.data(), /*references=*/nullptr, mvar.data());
    const grid::RolloutResult r = pool.RunRound(batch, std::chrono::minutes(5));
    if (!r.ok()) throw std::runtime_error("bench env: rollout failed: " + r.error);
    rate.steps += num_envs;
  }
  rate.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  rate.cpu_seconds = ProcessCpuSeconds() - cpu0;
  rate.counters = pool.counters();
  return rate;
}

// One environment stepped on this thread, no pool: the same random actions,
// consecutive days, and (with `insert`) the same buffer insert per step.
Rate SingleRate(const grid::Environment& prototype, int days, long long steps, bool insert) {
  core::ReplayBuffer buffer = MakeBuffer(prototype);
  grid::Environment env = prototype.Clone();
  const int m = env.ActionDim();
  const agents::ActionMap map(prototype.action_low_mvar(), prototype.action_high_mvar(), {});
  core::Rng rng(kBaseSeed);
  std::vector<double> pre(m), mvar(m), obs(env.StateDim());
  int day = 0;
  Rate rate;
  const double cpu0 = ProcessCpuSeconds();
  const auto t0 = Clock::now();
  for (; rate.steps < steps; ++rate.steps) {
    for (int d = 0; d < m; ++d) pre[d] = rng.Uniform(-1.0, 1.0);
    map.MapBatch(1, pre.data(), /*references=*/nullptr, mvar.data());
    std::copy(env.state().begin(), env.state().end(), obs.begin());
    const grid::StepInfo info = env.Step(mvar.data());
    if (insert) buffer.Insert({obs.data(), pre.data(), info.reward, env.state().data(), info.done});
    if (info.done) {
      day = (day + 1) % days;
      env.Reset(day * grid::kStepsPerDay);
    }
  }
  rate.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  rate.cpu_seconds = ProcessCpuSeconds() - cpu0;
  return rate;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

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
    bool efficiency = false, single = false;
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
  cmd->add_flag("--efficiency", args->efficiency,
                "also time one environment stepped alone and a one-thread pool, in alternating blocks "
                "with the pool, and print pool_scaling (against one thread) and pool_efficiency = pool "
                "steps/s / (threads x the single environment's)");
  cmd->add_flag("--single", args->single,
                "only one environment stepped on the calling thread, no pool and no buffer (what one "
                "Python environment's step does: scripts/bench_python.py compares the two)");
  cmd->callback([args]() {
    PrintMachine();
    const grid::Network net = args->feeder.Load();
    grid::ScenarioOptions so;
    so.num_days = args->days;
    so.seed = 1;
    auto scenario = std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, so));
    const grid::Environment prototype(net, scenario);
    const int envs = args->envs > 0 ? args->envs : kDefaultEnvsPerThread * args->threads;
    if (args->single) {
      const Rate r = SingleRate(prototype, args->days, args->steps, /*insert=*/false);
      std::printf("feeder=%s buses=%d single steps=%lld seconds=%.3f cpu_us_per_step=%.2f\n",
                  args->feeder.Name().c_str(), net.BusCount(), r.steps, r.seconds,
                  1e6 * r.cpu_seconds / r.steps);
      std::printf("env_steps_per_s=%.0f\n", r.PerSecond());
      return;
    }
    if (!args->efficiency) {
      const Rate r = PoolRate(prototype, args->threads, envs, args->steps);
      const grid::RolloutCounters& c = r.counters;
      std::printf(
          "feeder=%s buses=%d state_dim=%d action_dim=%d mode=sync threads=%d envs=%d steps=%lld "
          "pf_failures=%lld mean_reward=%.5f seconds=%.3f cpu_us_per_step=%.2f\n",
          args->feeder.Name().c_str(), net.BusCount(), prototype.StateDim(), prototype.ActionDim(),
          args->threads, envs, static_cast<long long>(c.steps), static_cast<long long>(c.pf_failures),
          c.steps > 0 ? c.reward_sum / c.steps : 0.0, r.seconds,
          c.steps > 0 ? 1e6 * r.cpu_seconds / c.steps : 0.0);
      std::printf("env_steps_per_s=%.0f\n", r.PerSecond());
      return;
    }
    // Five blocks of each, alternating, so that both see the same machine;
    // each figure is the median of its own blocks.
    constexpr int kBlocks = 5;
    const long long block = std::max<long long>(args->steps / kBlocks, envs);
    const int envs_one = std::max(1, envs / args->threads);  // one thread's share of the environments
    std::vector<double> single, one, pooled;
    for (int i = 0; i < kBlocks; ++i) {
      single.push_back(SingleRate(prototype, args->days, block, /*insert=*/true).PerSecond());
      one.push_back(PoolRate(prototype, 1, envs_one, block).PerSecond());
      pooled.push_back(PoolRate(prototype, args->threads, envs, block).PerSecond());
    }
    const double single_rate = Median(single), one_rate = Median(one), pool_rate = Median(pooled);
    std::printf("feeder=%s buses=%d threads=%d envs=%d steps_per_block=%lld blocks=%d\n",
                args->feeder.Name().c_str(), net.BusCount(), args->threads, envs, block, kBlocks);
    std::printf("single_env_steps_per_s=%.0f\n", single_rate);
    std::printf("one_thread_pool_steps_per_s=%.0f (%d envs)\n", one_rate, envs_one);
    std::printf("pool_scaling=%.3f (threads=%d against one thread)\n", pool_rate / one_rate, args->threads);
    std::printf("pool_efficiency=%.3f\n", pool_rate / (args->threads * single_rate));
    std::printf("env_steps_per_s=%.0f\n", pool_rate);
  });
}

}  // namespace vvc::bench
