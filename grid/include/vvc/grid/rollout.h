// Parallel experience generation: a fixed pool of worker threads stepping
// their own copies of an Environment with a policy (an ActionSource) into a
// core::ReplayBuffer.
//
// Environments and threads: `num_envs` environments (ids 0..num_envs-1) run on
// `num_threads` threads; environment e always runs on thread e % num_threads.
// Environment e draws its policy randomness from Rng(base_seed + e) and its
// episode schedule from Rng(base_seed + e, /*stream=*/1) (core/rng.h).
//
// Episodes start at the first step of a day of `days`. DayOrder::kStrided:
// environment e's j-th episode starts on day days.first_day + (e + j *
// num_envs) mod days.num_days, so with one environment the days come in order
// (the paper's sequential pass over the training days) and with N they are
// dealt out in turn; DayOrder::kRandom: each episode's day is drawn uniformly
// from the environment's schedule stream. When an episode ends exactly where
// the next one starts (consecutive days) the environment simply continues:
// no Reset, the last action stays applied (the authors' convention).
//
// Synchronous mode (RunRound): every environment steps once (in parallel);
// then the calling thread inserts the transitions into the buffer in
// environment-id order. Given the prototype, the options, the policy (if it
// is deterministic in its input and Rng, and thread-safe for distinct
// environments), the buffer content and the step records are bit-identical
// from run to run and for ANY num_threads: thread timing never matters.
// With num_envs = 1 a round is exactly one step of the paper's sequential
// algorithm (observe, act, step, store); the caller then runs its N updates.
// Environment e's trajectory does not depend on num_envs under kRandom; under
// kStrided its days do (they are dealt out among the environments).
//
// Asynchronous mode (StartAsync): each thread loops over its environments
// (act, step, then limiter->AwaitInsert(1), then insert) until StopAsync,
// Close, an error, or max_steps steps in total. With a rate limiter the
// learner's AwaitSample calls fix the samples-per-insert ratio; blocked
// workers re-check the stop flag every poll_interval. Insertion order, and
// so the buffer content, depends on thread timing in this mode.
//
// Errors: an exception inside a worker (from the policy or the environment)
// never escapes the thread. It stops the pool: RunRound / StopAsync /
// WaitAsync report it (RolloutResult::error), nothing of that round is
// inserted, and every later RunRound or StartAsync fails with the same error.
// A synchronous round that exceeds its timeout fails the pool the same way
// (its environments may have stepped without their transitions stored).
// Power-flow failures are not errors: they are flagged in StepInfo.
//
// Thread-safety: the pool's own methods are for one controlling thread.
// counters() may be read from any thread at any time.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vvc/core/rate_limiter.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/core/thread_pool.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::grid {

struct ActInput {
  int env_id = 0;
  int step = 0;                            // scenario step t of the state
  const double* state = nullptr;           // Environment::StateDim() values
  const double* reference_mvar = nullptr;  // a_m (ActionDim values), nullptr without a table
  const ActionMap* action_map = nullptr;   // the environment's device bounds
};

struct ActOutput {
  double* stored_action = nullptr;  // ActionDim values kept in the buffer (e.g. a_p or a_rp)
  double* applied_mvar = nullptr;   // ActionDim set-points to apply, MVAr (the environment clips)
  double* eval_mvar = nullptr;      // ActionDim set-points to Evaluate on the same state
  bool evaluate = false;            // set to true to have eval_mvar evaluated before the step
};

// A policy as the rollout workers see it (implemented by the agents library).
// Act must fill stored_action and applied_mvar. It is called from worker
// threads: concurrently for different env_id (always one call at a time per
// env_id). Synchronous-mode reproducibility needs Act to be a deterministic
// function of (input, rng state, the policy's own state).
class ActionSource {
 public:
  virtual ~ActionSource() = default;
  virtual void Act(const ActInput& in, ActOutput& out, core::Rng& rng) = 0;
};

// Uniformly random pre-actions a_p ~ U(-1, 1) per device (Rng::Uniform),
// stored as they are and applied through the linear map. Thread-safe.
class UniformRandomActions : public ActionSource {
 public:
  void Act(const ActInput& in, ActOutput& out, core::Rng& rng) override;
};

enum class DayOrder { kStrided, kRandom };

struct RolloutOptions {
  int num_envs = 1;
  int num_threads = 1;
  bool pin_threads = false;
  std::uint64_t base_seed = 0;
  DayRange days;  // num_days = 0: every day of the scenario
  DayOrder day_order = DayOrder::kStrided;
  std::chrono::milliseconds poll_interval{20};

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// One environment step of a round.
struct StepRecord {
  int env_id = 0;
  StepInfo info;
  bool evaluated = false;
  StepInfo eval;             // when evaluated: the Evaluate outcome on the same state
  std::uint64_t ticket = 0;  // the transition's replay-buffer ticket
};

struct RolloutResult {
  core::WaitStatus wait = core::WaitStatus::kOk;
  std::string error;  // non-empty when a worker failed (the pool is then stopped)
  bool ok() const { return wait == core::WaitStatus::kOk && error.empty(); }
};

struct RolloutCounters {
  std::int64_t steps = 0;
  std::int64_t pf_failures = 0;  // steps whose reward solve did not converge
  std::int64_t violated_steps = 0;
  double reward_sum = 0.0;
  double loss_mw_sum = 0.0;
};

class RolloutPool {
 public:
  // Clones `prototype` num_envs times and starts each environment's first
  // episode. The policy and the buffer must outlive the pool; the buffer's
  // dimensions must match the environment's. Throws core::InputError.
  RolloutPool(const Environment& prototype, ActionSource& policy, core::ReplayBuffer& buffer,
              const RolloutOptions& options);
  ~RolloutPool();
  RolloutPool(const RolloutPool&) = delete;
  RolloutPool& operator=(const RolloutPool&) = delete;

  int num_envs() const;
  int num_threads() const;
  bool pinning_ok() const;
  // Access between rounds (synchronous mode) or while stopped.
  Environment& env(int e);
  core::Rng& rng(int e);

  // Synchronous mode: one step of every environment (see above). `records`,
  // when given, receives one record per environment in id order.
  RolloutResult RunRound(std::chrono::nanoseconds timeout, std::vector<StepRecord>* records = nullptr);

  // Asynchronous mode. `limiter` may be null (no rate limit); it must outlive
  // the run. max_steps < 0: no limit.
  RolloutResult StartAsync(core::RateLimiter* limiter, std::int64_t max_steps = -1);
  // Tells the workers to stop, then waits for them.
  RolloutResult StopAsync(std::chrono::nanoseconds timeout);
  // Waits for the workers to stop by themselves (max_steps, error, Close).
  RolloutResult WaitAsync(std::chrono::nanoseconds timeout);
  bool async_running() const;

  RolloutCounters counters() const;

  // Every environment's state, random streams, episode counters and step
  // counters as bytes, for checkpoints (synchronous mode, between rounds).
  // LoadState on a pool built from the same prototype and options continues
  // bit for bit. Throws core::InputError on a state that does not fit.
  std::string SaveState() const;
  void LoadState(const std::string& bytes);

  // Stops everything and joins the threads. Idempotent.
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvc::grid
