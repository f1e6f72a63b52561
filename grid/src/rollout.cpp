#include "vvc/grid/rollout.h"

#include <algorithm>
#include <cmath>
#include <exception>

#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;
using core::WaitStatus;

}  // namespace

int EpisodeStartStep(const DayRange& days, DayOrder order, int env_id, int num_envs, std::int64_t episode,
                     core::Rng& schedule_rng) {
  int day;
  if (order == DayOrder::kStrided) {
    day = days.first_day +
          static_cast<int>((env_id + episode * static_cast<std::int64_t>(num_envs)) % days.num_days);
  } else {
    day =
        days.first_day + static_cast<int>(schedule_rng.UniformInt(static_cast<std::uint64_t>(days.num_days)));
  }
  return day * kStepsPerDay;
}

bool ContinuesInto(const Environment& env, const StepInfo& last, int next_start) {
  return next_start == env.step() && env.step() != last.step;
}

void RolloutOptions::Validate() const {
  if (num_envs < 1) throw InputError("rollout num_envs must be >= 1, got " + std::to_string(num_envs));
  if (num_threads < 1 || num_threads > num_envs) {
    throw InputError("rollout num_threads must be in [1, num_envs = " + std::to_string(num_envs) + "], got " +
                     std::to_string(num_threads));
  }
  if (days.first_day < 0 || days.num_days < 0) {
    throw InputError("rollout days must have first_day >= 0 and num_days >= 0");
  }
}

// Per-environment worker state; touched only by its thread while a round runs.
struct EnvSlot {
  Environment env;
  core::Rng schedule_rng;
  std::int64_t episode = 0;
  std::vector<double> obs, next_obs;
  StepRecord record;
  // Counters: written by the owning thread only, read by anyone.
  std::atomic<std::int64_t> steps{0}, pf_failures{0}, violated{0};
  std::atomic<double> reward_sum{0.0}, loss_sum{0.0};

  EnvSlot(Environment e, std::uint64_t seed) : env(std::move(e)), schedule_rng(seed, /*stream=*/1) {}
};

constexpr std::chrono::microseconds kWorkerSpin{50};

struct RolloutPool::Impl {
  RolloutOptions options;
  core::ReplayBuffer* buffer;
  int state_dim = 0, action_dim = 0;
  std::vector<std::unique_ptr<EnvSlot>> slots;
  DayRange days;
  int num_threads = 1;
  // num_threads - 1 workers (none for one thread): the calling thread steps
  // share 0 itself, so a round costs one hand-off less (a one-thread pool
  // none at all). A hand-off (wake a worker, wait for it) cost about 27 us
  // per round on this project's VMs, a fifth of an 8-environment round.
  std::unique_ptr<core::ThreadPool> workers;
  core::ThreadPool::Task round_task, finish_task;  // the two phases of a round
  // Of the round in progress: the caller's actions and records, and the
  // first of the tickets claimed for its transitions.
  ActionBatch actions;
  std::vector<StepRecord>* records = nullptr;
  std::uint64_t first_ticket = 0;
  std::vector<double> states;
  std::vector<int> state_steps;

  std::atomic<bool> failed{false};
  bool closed = false;
  mutable std::mutex error_mutex;
  std::string error;

  Impl(const Environment& prototype, core::ReplayBuffer* b, const RolloutOptions& o) : options(o), buffer(b) {
    options.Validate();
    num_threads = std::max(1, std::min(options.num_threads, options.num_envs));
    if (num_threads > 1) {
      core::ThreadPoolOptions t;
      t.num_threads = num_threads - 1;
      // Rounds often follow each other at once (evaluation, baselines, the
      // vector environment): a worker that polls briefly starts the next
      // without a wake-up. Between training rounds (the learner's updates,
      // milliseconds) it sleeps after this.
      t.spin = kWorkerSpin;
      workers = std::make_unique<core::ThreadPool>(t);
    }
    state_dim = prototype.StateDim();
    action_dim = prototype.ActionDim();
    if (buffer != nullptr && (buffer->obs_dim() != state_dim || buffer->action_dim() != action_dim)) {
      throw InputError("rollout: replay buffer has obs_dim/action_dim " + std::to_string(buffer->obs_dim()) +
                       "/" + std::to_string(buffer->action_dim()) + ", the environment " +
                       std::to_string(state_dim) + "/" + std::to_string(action_dim));
    }
    const int scenario_days = prototype.scenario().NumDays();
    days = options.days;
    if (days.num_days == 0) days = DayRange{0, scenario_days};
    if (days.num_days < 1 || days.first_day + days.num_days > scenario_days) {
      throw InputError("rollout days [" + std::to_string(days.first_day) + ", " +
                       std::to_string(days.first_day + days.num_days) + ") exceed the scenario's " +
                       std::to_string(scenario_days) + " days");
    }
    for (int e = 0; e < options.num_envs; ++e) {
      auto slot =
          std::make_unique<EnvSlot>(prototype.Clone(), options.base_seed + static_cast<std::uint64_t>(e));
      slot->obs.assign(state_dim, 0.0);
      slot->next_obs.assign(state_dim, 0.0);
      slot->record.env_id = e;
      slot->record.applied_mvar.assign(action_dim, 0.0);
      slot->env.Reset(EpisodeStart(*slot, e));
      std::copy(slot->env.state().begin(), slot->env.state().end(), slot->next_obs.begin());
      slots.push_back(std::move(slot));
    }
    states.assign(static_cast<size_t>(options.num_envs) * state_dim, 0.0);
    state_steps.assign(options.num_envs, 0);
    GatherStates();
    round_task = [this](int worker) { StepBlock(worker + 1); };
    finish_task = [this](int worker) { FinishBlock(worker + 1); };
  }

  // First step of slot's next episode (advances its episode counter).
  int EpisodeStart(EnvSlot& slot, int e) {
    const int start =
        EpisodeStartStep(days, options.day_order, e, options.num_envs, slot.episode, slot.schedule_rng);
    ++slot.episode;
    return start;
  }

  void GatherStates() {
    for (int e = 0; e < options.num_envs; ++e) GatherState(e);
  }

  // Environment e's state into row e of `states` (its thread does this at
  // the end of its step).
  void GatherState(int e) {
    const Environment& env = slots[e]->env;
    std::copy(env.state().begin(), env.state().end(), states.begin() + static_cast<size_t>(e) * state_dim);
    state_steps[e] = env.step();
  }

  void Fail(const std::string& message) {
    {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (error.empty()) error = message;
    }
    failed.store(true);
  }

  std::string Error() const {
    std::lock_guard<std::mutex> lock(error_mutex);
    return error;
  }

  // One step of environment e into its slot (no insert). Returns false after
  // recording an error.
  bool StepEnv(int e) {
    EnvSlot& s = *slots[e];
    try {
      Environment& env = s.env;
      const size_t row = static_cast<size_t>(e) * action_dim;
      for (int d = 0; d < action_dim; ++d) {
        if (!std::isfinite(actions.stored[row + d]))
          throw InputError("the policy returned a non-finite action to store");
      }
      std::copy(env.state().begin(), env.state().end(), s.obs.begin());
      s.record.evaluated = actions.eval_mvar != nullptr;
      if (s.record.evaluated) s.record.eval = env.Evaluate(actions.eval_mvar + row);
      s.record.info = env.Step(actions.applied_mvar + row);
      std::copy(env.applied_action().begin(), env.applied_action().end(), s.record.applied_mvar.begin());
      std::copy(env.state().begin(), env.state().end(), s.next_obs.begin());
      if (s.record.info.done) {
        const int next = EpisodeStart(s, e);
        // Consecutive episodes continue (the environment already stands at
        // `next` with the last action applied); otherwise start afresh.
        if (!ContinuesInto(env, s.record.info, next)) env.Reset(next);
      }
      GatherState(e);
      const StepInfo& info = s.record.info;
      s.steps.store(s.steps.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      if (!info.pf_ok())
        s.pf_failures.store(s.pf_failures.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      if (info.violated)
        s.violated.store(s.violated.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      s.reward_sum.store(s.reward_sum.load(std::memory_order_relaxed) + info.reward,
                         std::memory_order_relaxed);
      s.loss_sum.store(s.loss_sum.load(std::memory_order_relaxed) + info.loss_mw, std::memory_order_relaxed);
      return true;
    } catch (const std::exception& ex) {
      Fail("environment " + std::to_string(e) + ": " + ex.what());
    } catch (...) {
      Fail("environment " + std::to_string(e) + ": unknown exception");
    }
    return false;
  }

  // Environment e's transition into its claimed ticket, its record into
  // `records` (when asked for).
  void FinishEnv(int e) {
    EnvSlot& s = *slots[e];
    s.record.ticket = 0;
    if (buffer != nullptr) {
      s.record.ticket = first_ticket + static_cast<std::uint64_t>(e);
      buffer->InsertClaimed(s.record.ticket, Transition(e));
    }
    if (records != nullptr) (*records)[e] = s.record;
  }

  core::TransitionIn Transition(int e) const {
    const EnvSlot& s = *slots[e];
    core::TransitionIn t;
    t.obs = s.obs.data();
    t.action = actions.stored + static_cast<size_t>(e) * action_dim;
    t.reward = s.record.info.reward;
    t.next_obs = s.next_obs.data();
    t.done = s.record.info.done;
    t.cost = s.record.info.violation_pu;  // kept by a buffer with a cost field
    return t;
  }

  // Thread `thread`'s share of a round (0: the calling thread's): a
  // contiguous block of environments, whose memory then stays in its
  // thread's cache from round to round. Split in turns (e % num_threads),
  // the two-thread pool ran 6-7 % slower (bench env --efficiency,
  // alternated: 1.63-1.66 against 1.76-1.77 times one thread).
  void StepBlock(int thread) {
    for (int e = BlockFirst(thread); e < BlockFirst(thread + 1); ++e) {
      if (failed.load(std::memory_order_relaxed) || !StepEnv(e)) return;
    }
  }

  // The second phase of a round, once every environment has stepped: each
  // thread stores its own block's transitions, in claimed tickets, so the
  // buffer's order is the environments' ids whatever the threads' timing.
  // The calling thread stored all of them alone before: that serial part
  // (about 4 % of a two-thread round, mostly the other thread's cache lines
  // coming over) now runs in parallel, at the cost of one hand-off.
  void FinishBlock(int thread) {
    for (int e = BlockFirst(thread); e < BlockFirst(thread + 1); ++e) FinishEnv(e);
  }

  int BlockFirst(int thread) const { return thread * options.num_envs / num_threads; }

  // One phase of a round: `task` on the workers and thread 0's `share` on
  // this thread. False (the pool then failed) on an error or the timeout.
  bool RunPhase(const core::ThreadPool::Task& task, void (Impl::*share)(int),
                std::chrono::nanoseconds timeout, RolloutResult& r) {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + timeout;
    auto left = [&]() { return std::max(deadline - Clock::now(), Clock::duration::zero()); };
    core::JobResult job;
    WaitStatus w = workers ? workers->Launch(task, left()) : WaitStatus::kOk;
    if (w == WaitStatus::kOk) {
      (this->*share)(0);
      if (workers) w = workers->Wait(left(), &job);
      if (w == WaitStatus::kOk && Clock::now() > deadline) w = WaitStatus::kTimeout;
    }
    if (w == WaitStatus::kTimeout) Fail("a round did not finish within its timeout");
    if (!job.ok()) Fail(job.error);
    r.wait = w;
    r.error = Error();
    return r.ok();
  }
};

RolloutPool::RolloutPool(const Environment& prototype, core::ReplayBuffer* buffer,
                         const RolloutOptions& options)
    : impl_(std::make_unique<Impl>(prototype, buffer, options)) {}

RolloutPool::~RolloutPool() { Close(); }

int RolloutPool::num_envs() const { return impl_->options.num_envs; }
int RolloutPool::num_threads() const { return impl_->num_threads; }
int RolloutPool::state_dim() const { return impl_->state_dim; }
int RolloutPool::action_dim() const { return impl_->action_dim; }
Environment& RolloutPool::env(int e) { return impl_->slots.at(e)->env; }
const std::vector<double>& RolloutPool::states() const { return impl_->states; }
const std::vector<int>& RolloutPool::state_steps() const { return impl_->state_steps; }
const double* RolloutPool::next_state(int e) const { return impl_->slots.at(e)->next_obs.data(); }

void RolloutPool::StartNextEpisodes() {
  Impl& p = *impl_;
  for (int e = 0; e < p.options.num_envs; ++e) {
    EnvSlot& s = *p.slots[e];
    s.env.Reset(p.EpisodeStart(s, e));
    std::copy(s.env.state().begin(), s.env.state().end(), s.next_obs.begin());
  }
  p.GatherStates();
}

RolloutResult RolloutPool::RunRound(const ActionBatch& actions, std::chrono::nanoseconds timeout,
                                    std::vector<StepRecord>* records) {
  Impl& p = *impl_;
  RolloutResult r;
  if (p.closed) {
    r.wait = WaitStatus::kClosed;
    return r;
  }
  if (p.failed.load()) {
    r.error = p.Error();
    return r;
  }
  if (actions.stored == nullptr || actions.applied_mvar == nullptr) {
    throw InputError("rollout: RunRound needs the stored and the applied actions");
  }
  p.actions = actions;
  // The timeout is the stepping's, the calling thread's share included, and
  // then again the storing's (microseconds; a guard only).
  // After a failed phase a late worker may still read the round's actions
  // and records: they stay as they are (the pool is stopped).
  if (!p.RunPhase(p.round_task, &Impl::StepBlock, timeout, r)) return r;
  // Every environment stepped: now their transitions may be stored.
  if (records != nullptr) records->resize(p.options.num_envs);
  p.records = records;
  if (p.buffer != nullptr) p.first_ticket = p.buffer->Claim(p.options.num_envs);
  if ((p.buffer != nullptr || records != nullptr) &&
      !p.RunPhase(p.finish_task, &Impl::FinishBlock, timeout, r))
    return r;
  p.records = nullptr;
  p.actions = ActionBatch{};
  return r;
}

RolloutCounters RolloutPool::counters() const {
  RolloutCounters c;
  for (const auto& s : impl_->slots) {
    c.steps += s->steps.load(std::memory_order_relaxed);
    c.pf_failures += s->pf_failures.load(std::memory_order_relaxed);
    c.violated_steps += s->violated.load(std::memory_order_relaxed);
    c.reward_sum += s->reward_sum.load(std::memory_order_relaxed);
    c.loss_mw_sum += s->loss_sum.load(std::memory_order_relaxed);
  }
  return c;
}

void RolloutPool::Close() {
  impl_->closed = true;
  if (impl_->workers) impl_->workers->Close();
}

std::string RolloutPool::SaveState() const {
  core::RecordWriter w;
  w.I32(static_cast<std::int32_t>(impl_->slots.size()));
  for (const auto& slot : impl_->slots) {
    w.Bytes(slot->env.SaveState());
    for (std::uint64_t word : slot->schedule_rng.GetState()) w.U64(word);
    w.I64(slot->episode);
    w.I64(slot->steps.load());
    w.I64(slot->pf_failures.load());
    w.I64(slot->violated.load());
    w.F64(slot->reward_sum.load());
    w.F64(slot->loss_sum.load());
  }
  return w.Take();
}

void RolloutPool::LoadState(const std::string& bytes) {
  core::RecordReader r(bytes, "rollout pool state");
  if (r.I32() != static_cast<std::int32_t>(impl_->slots.size()))
    r.Fail("saved for another number of environments");
  for (auto& slot : impl_->slots) {
    slot->env.LoadState(r.Bytes());
    core::Rng::State state;
    for (std::uint64_t& word : state) word = r.U64();
    slot->schedule_rng.SetState(state);
    slot->episode = r.I64();
    slot->steps = r.I64();
    slot->pf_failures = r.I64();
    slot->violated = r.I64();
    slot->reward_sum = r.F64();
    slot->loss_sum = r.F64();
  }
  r.ExpectEnd();
  impl_->GatherStates();
}

}  // namespace vvc::grid
