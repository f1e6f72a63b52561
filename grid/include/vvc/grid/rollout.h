// Parallel experience generation, EnvPool style: `num_threads` threads step
// `num_envs` copies of an Environment; the CALLER acts.
//
// A round (RunRound): the caller reads every environment's state (states(),
// row e for environment e, and state_steps()), computes the whole batch's
// actions on its own thread (e.g. one batched forward pass of a policy), and
// hands them over; the calling thread and num_threads - 1 worker threads
// step each environment once with its row (and first Evaluate another action
// on the same state when asked); once all have stepped, the same threads
// store the transitions into the replay buffer (if any) in tickets claimed
// for the round, so their order is the environments' ids. The
// threads run Environment code only in a round: no policy, learner or other
// caller state. So, given the prototype, the options and the caller's
// actions, the environments' trajectories, the buffer's content and the step
// records are bit-identical from run to run and for ANY num_threads.
// With num_envs = 1 a round is exactly one step of the paper's sequential
// algorithm (observe, act, step, store).
//
// Environments and threads: thread t (thread 0: the calling thread) always
// steps and stores the contiguous block of environments [t * num_envs / num_threads,
// (t + 1) * num_envs / num_threads); environment e (ids 0..num_envs-1) draws
// its episode schedule from Rng(base_seed + e, /*stream=*/1) (core/rng.h).
//
// Episodes start at the first step of a day of `days`. DayOrder::kStrided:
// environment e's j-th episode starts on day days.first_day + (e + j *
// num_envs) mod days.num_days, so with one environment the days come in order
// (the paper's sequential pass over the training days) and with N they are
// dealt out in turn; DayOrder::kRandom: each episode's day is drawn uniformly
// from the environment's schedule stream. When an episode ends exactly where
// the next one starts (consecutive days) the environment simply continues:
// no Reset, the last action stays applied (the authors' convention).
// Environment e's trajectory does not depend on num_envs under kRandom; under
// kStrided its days do (they are dealt out among the environments).
//
// Errors: an exception inside a worker (a non-finite action, the
// environment) never escapes the thread. It stops the pool: RunRound reports
// it (RolloutResult::error), nothing of that round is inserted, and every
// later RunRound fails with the same error. A round whose stepping exceeds
// its timeout fails the pool the same way (its environments may have stepped
// without their transitions stored; states() is then unspecified). Power-flow
// failures are not errors: they are flagged in StepInfo.
//
// Thread-safety: the pool's methods are for one controlling thread.
// counters() may be read from any thread at any time.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/core/thread_pool.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::grid {

// The caller's actions for one round: row-major [num_envs][action_dim]
// arrays, row e for environment e; read during RunRound only.
struct ActionBatch {
  const double* stored = nullptr;        // kept in the replay buffer (e.g. the pre-action a_p or a_rp)
  const double* applied_mvar = nullptr;  // set-points to step with, MVAr (the environment clips)
  // Set-points to Evaluate on the same state before the step (the paper's
  // testing of the deterministic action), or null: no evaluation.
  const double* eval_mvar = nullptr;
};

enum class DayOrder { kStrided, kRandom };

// The first step of the `episode`-th episode (0-based) of environment
// `env_id` of `num_envs` under `order`, as described above; kRandom draws the
// day from `schedule_rng` (the environment's Rng(base_seed + env_id,
// /*stream=*/1)). The one definition of the schedule: the pool and other
// drivers of single environments (the Python package) call it.
int EpisodeStartStep(const DayRange& days, DayOrder order, int env_id, int num_envs, std::int64_t episode,
                     core::Rng& schedule_rng);

// After a step that ended an episode (`last.done`), whether `env` goes on
// into the episode starting at `next_start` without a Reset: it already
// stands there (consecutive days; the last action stays applied), which is
// not the case after the scenario's last step.
bool ContinuesInto(const Environment& env, const StepInfo& last, int next_start);

struct RolloutOptions {
  int num_envs = 1;
  int num_threads = 1;
  std::uint64_t base_seed = 0;
  DayRange days;  // num_days = 0: every day of the scenario
  DayOrder day_order = DayOrder::kStrided;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// One environment step of a round.
struct StepRecord {
  int env_id = 0;
  StepInfo info;
  // The set-points the step applied (MVAr): clipped, and moved by the safety
  // layer when the environment has one.
  std::vector<double> applied_mvar;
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
  // episode. `buffer` may be null (transitions are not stored); otherwise it
  // must outlive the pool and its dimensions must match the environment's.
  // Throws core::InputError.
  RolloutPool(const Environment& prototype, core::ReplayBuffer* buffer, const RolloutOptions& options);
  ~RolloutPool();
  RolloutPool(const RolloutPool&) = delete;
  RolloutPool& operator=(const RolloutPool&) = delete;

  int num_envs() const;
  int num_threads() const;
  int state_dim() const;
  int action_dim() const;
  // Access between rounds.
  Environment& env(int e);

  // The states the next round acts on: [num_envs][state_dim], row e holds
  // environment e's state; and the scenario step t of each.
  const std::vector<double>& states() const;
  const std::vector<int>& state_steps() const;
  // Environment e's state right after its step of the last round (state_dim
  // values: the transition's s_{t+1}), before its next episode started when
  // that step ended one; equal to row e of states() otherwise. Valid until
  // the next round.
  const double* next_state(int e) const;

  // Ends every environment's episode where it stands and starts its next
  // one from the schedule with a Reset (between rounds; gymnasium's reset of
  // a vector environment).
  void StartNextEpisodes();

  // One step of every environment with `actions` (see above). `records`,
  // when given, receives one record per environment in id order.
  RolloutResult RunRound(const ActionBatch& actions, std::chrono::nanoseconds timeout,
                         std::vector<StepRecord>* records = nullptr);

  RolloutCounters counters() const;

  // Every environment's state, schedule stream, episode and step counters as
  // bytes, for checkpoints (between rounds). LoadState on a pool built from
  // the same prototype and options continues bit for bit. Throws
  // core::InputError on a state that does not fit.
  std::string SaveState() const;
  void LoadState(const std::string& bytes);

  // Stops the threads. Idempotent; RunRound fails afterwards.
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvc::grid
