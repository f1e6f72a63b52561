// bench env: environment steps per second with uniformly random actions on a
// built-in feeder with the paper's devices and the built-in noisy scenario,
// stepped by the rollout pool into a replay buffer of the paper's size.
//
//   bench env --builtin ieee33 --threads N --steps S [--envs E] [--mode async|sync]
//
// Each step is the environment's full MDP step (two warm-started power flows:
// the reward solve and the next-state solve) plus the buffer insert. async
// (default): every thread loops over its environments until S steps in total;
// sync: rounds in which every environment steps once, inserted in id order.
// The last line is env_steps_per_s=<value> (wall clock); the line before
// also gives the process CPU time per step, which tells a busy machine from a
// slow step.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>

#include "vvc/core/replay_buffer.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/rollout.h"

namespace vvc::bench {

void AddEnvBench(CLI::App& app) {
  auto* cmd = app.add_subcommand("env", "environment steps per second with random actions");
  struct Args {
    std::string feeder = "ieee33";
    int threads = 1;
    int envs = 0;
    long long steps = 200000;
    std::string mode = "async";
    int days = 30;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--builtin", args->feeder, "ieee33, ieee69 or ieee118");
  cmd->add_option("--threads", args->threads, "worker threads")->check(CLI::PositiveNumber);
  cmd->add_option("--envs", args->envs, "environments (default: one per thread)");
  cmd->add_option("--steps", args->steps, "environment steps in total")->check(CLI::PositiveNumber);
  cmd->add_option("--mode", args->mode, "async or sync")->check(CLI::IsMember({"async", "sync"}));
  cmd->add_option("--days", args->days, "days of the built-in scenario")->check(CLI::PositiveNumber);
  cmd->callback([args]() {
    const grid::Network net = grid::BuiltinFeeder(args->feeder);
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
    grid::UniformRandomActions policy;
    grid::RolloutOptions ro;
    ro.num_threads = args->threads;
    ro.num_envs = args->envs > 0 ? args->envs : args->threads;
    ro.base_seed = 7;
    grid::RolloutPool pool(prototype, policy, buffer, ro);

    timespec cpu0, cpu1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
    const auto t0 = std::chrono::steady_clock::now();
    if (args->mode == "async") {
      const grid::RolloutResult started = pool.StartAsync(/*limiter=*/nullptr, args->steps);
      const grid::RolloutResult done = started.ok() ? pool.WaitAsync(std::chrono::hours(1)) : started;
      if (!done.ok()) throw std::runtime_error("bench env: rollout failed: " + done.error);
    } else {
      long long taken = 0;
      while (taken < args->steps) {
        const grid::RolloutResult r = pool.RunRound(std::chrono::minutes(5));
        if (!r.ok()) throw std::runtime_error("bench env: rollout failed: " + r.error);
        taken += pool.num_envs();
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
    const double seconds = std::chrono::duration<double>(t1 - t0).count();
    const double cpu_seconds = (cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * (cpu1.tv_nsec - cpu0.tv_nsec);
    const grid::RolloutCounters c = pool.counters();
    std::printf(
        "feeder=%s buses=%d state_dim=%d action_dim=%d mode=%s threads=%d envs=%d steps=%lld "
        "pf_failures=%lld mean_reward=%.5f seconds=%.3f cpu_us_per_step=%.2f\n",
        args->feeder.c_str(), net.BusCount(), prototype.StateDim(), prototype.ActionDim(), args->mode.c_str(),
        pool.num_threads(), pool.num_envs(), static_cast<long long>(c.steps),
        static_cast<long long>(c.pf_failures), c.steps > 0 ? c.reward_sum / c.steps : 0.0, seconds,
        c.steps > 0 ? 1e6 * cpu_seconds / c.steps : 0.0);
    std::printf("env_steps_per_s=%.0f\n", static_cast<double>(c.steps) / seconds);
  });
}

}  // namespace vvc::bench
