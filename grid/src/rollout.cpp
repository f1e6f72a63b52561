#include "vvc/grid/rollout.h"

#include <algorithm>
#include <cmath>
#include <exception>

#include "state_io.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;
using core::WaitStatus;

}  // namespace

void UniformRandomActions::Act(const ActInput& in, ActOutput& out, core::Rng& rng) {
  const int m = in.action_map->size();
  for (int d = 0; d < m; ++d) out.stored_action[d] = rng.Uniform(-1.0, 1.0);
  in.action_map->PreToMvar(out.stored_action, out.applied_mvar);
  out.evaluate = false;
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
  if (poll_interval.count() <= 0) throw InputError("rollout poll_interval must be > 0");
}

// Per-environment worker state; touched only by its thread while a job runs.
struct EnvSlot {
  Environment env;
  core::Rng policy_rng;
  core::Rng schedule_rng;
  std::int64_t episode = 0;
  std::vector<double> obs, stored, applied, eval, next_obs;
  StepRecord record;
  // Counters: written by the owning thread only, read by anyone.
  std::atomic<std::int64_t> steps{0}, pf_failures{0}, violated{0};
  std::atomic<double> reward_sum{0.0}, loss_sum{0.0};

  EnvSlot(Environment e, std::uint64_t seed)
      : env(std::move(e)), policy_rng(seed), schedule_rng(seed, /*stream=*/1) {}
};

struct RolloutPool::Impl {
  RolloutOptions options;
  ActionSource& policy;
  core::ReplayBuffer& buffer;
  std::vector<std::unique_ptr<EnvSlot>> slots;
  DayRange days;
  core::ThreadPool threads;
  core::ThreadPool::Task round_task;
  core::ThreadPool::Task async_task;

  std::atomic<bool> stop{false};
  std::atomic<bool> failed{false};
  bool async_running = false;
  core::RateLimiter* limiter = nullptr;
  std::int64_t max_steps = -1;
  std::atomic<std::int64_t> reserved_steps{0};
  mutable std::mutex error_mutex;
  std::string error;

  Impl(const Environment& prototype, ActionSource& p, core::ReplayBuffer& b, const RolloutOptions& o)
      : options(o), policy(p), buffer(b), threads(ThreadOptions(o)) {
    options.Validate();
    const int state_dim = prototype.StateDim(), action_dim = prototype.ActionDim();
    if (buffer.obs_dim() != state_dim || buffer.action_dim() != action_dim) {
      throw InputError("rollout: replay buffer has obs_dim/action_dim " + std::to_string(buffer.obs_dim()) +
                       "/" + std::to_string(buffer.action_dim()) + ", the environment " +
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
      slot->stored.assign(action_dim, 0.0);
      slot->applied.assign(action_dim, 0.0);
      slot->eval.assign(action_dim, 0.0);
      slot->record.env_id = e;
      slot->env.Reset(EpisodeStart(*slot, e));
      slots.push_back(std::move(slot));
    }
    round_task = [this](int thread) { RoundTask(thread); };
    async_task = [this](int thread) { AsyncTask(thread); };
  }

  static core::ThreadPoolOptions ThreadOptions(const RolloutOptions& o) {
    core::ThreadPoolOptions t;
    t.num_threads = std::max(1, std::min(o.num_threads, o.num_envs));
    t.pin_threads = o.pin_threads;
    return t;
  }

  // First step of slot's next episode (advances its episode counter).
  int EpisodeStart(EnvSlot& slot, int e) {
    int day;
    if (options.day_order == DayOrder::kStrided) {
      day =
          days.first_day +
          static_cast<int>((e + slot.episode * static_cast<std::int64_t>(options.num_envs)) % days.num_days);
    } else {
      day = days.first_day +
            static_cast<int>(slot.schedule_rng.UniformInt(static_cast<std::uint64_t>(days.num_days)));
    }
    ++slot.episode;
    return day * kStepsPerDay;
  }

  void Fail(const std::string& message) {
    {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (error.empty()) error = message;
    }
    failed.store(true);
    stop.store(true);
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
      std::copy(env.state().begin(), env.state().end(), s.obs.begin());
      ActInput in;
      in.env_id = e;
      in.step = env.step();
      in.state = s.obs.data();
      in.reference_mvar = env.ReferenceAction(env.step());
      in.action_map = &env.action_map();
      ActOutput out;
      out.stored_action = s.stored.data();
      out.applied_mvar = s.applied.data();
      out.eval_mvar = s.eval.data();
      policy.Act(in, out, s.policy_rng);
      for (double v : s.stored) {
        if (!std::isfinite(v)) throw InputError("the policy returned a non-finite action to store");
      }
      s.record.evaluated = out.evaluate;
      if (out.evaluate) s.record.eval = env.Evaluate(s.eval.data());
      s.record.info = env.StepMvar(s.applied.data());
      std::copy(env.state().begin(), env.state().end(), s.next_obs.begin());
      if (s.record.info.done) {
        const int next = EpisodeStart(s, e);
        // Consecutive episodes continue (the environment already stands at
        // `next` with the last action applied); otherwise start afresh.
        const bool continues = next == env.step() && env.step() != s.record.info.step;
        if (!continues) env.Reset(next);
      }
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

  std::uint64_t InsertSlot(int e) {
    EnvSlot& s = *slots[e];
    core::TransitionIn t;
    t.obs = s.obs.data();
    t.action = s.stored.data();
    t.reward = s.record.info.reward;
    t.next_obs = s.next_obs.data();
    t.done = s.record.info.done;
    s.record.ticket = buffer.Insert(t);
    return s.record.ticket;
  }

  void RoundTask(int thread) {
    const int t = threads.size();
    for (int e = thread; e < options.num_envs; e += t) {
      if (!StepEnv(e)) return;
    }
  }

  void AsyncTask(int thread) {
    const int t = threads.size();
    while (!stop.load(std::memory_order_relaxed)) {
      for (int e = thread; e < options.num_envs; e += t) {
        if (stop.load(std::memory_order_relaxed)) return;
        if (max_steps >= 0 && reserved_steps.fetch_add(1) >= max_steps) {
          stop.store(true);
          return;
        }
        if (!StepEnv(e)) return;
        if (limiter != nullptr) {
          for (;;) {
            const WaitStatus w = limiter->AwaitInsert(1, options.poll_interval);
            if (w == WaitStatus::kOk) break;
            if (w == WaitStatus::kClosed) {
              stop.store(true);
              return;
            }
            if (stop.load(std::memory_order_relaxed)) return;
          }
        }
        InsertSlot(e);
      }
    }
  }

  RolloutResult Finish(WaitStatus w, const core::JobResult& job) {
    RolloutResult r;
    r.wait = w;
    if (!job.ok()) Fail(job.error);
    r.error = Error();
    return r;
  }
};

RolloutPool::RolloutPool(const Environment& prototype, ActionSource& policy, core::ReplayBuffer& buffer,
                         const RolloutOptions& options)
    : impl_(std::make_unique<Impl>(prototype, policy, buffer, options)) {}

RolloutPool::~RolloutPool() { Close(); }

int RolloutPool::num_envs() const { return impl_->options.num_envs; }
int RolloutPool::num_threads() const { return impl_->threads.size(); }
bool RolloutPool::pinning_ok() const { return impl_->threads.pinning_ok(); }
Environment& RolloutPool::env(int e) { return impl_->slots.at(e)->env; }
core::Rng& RolloutPool::rng(int e) { return impl_->slots.at(e)->policy_rng; }

RolloutResult RolloutPool::RunRound(std::chrono::nanoseconds timeout, std::vector<StepRecord>* records) {
  Impl& p = *impl_;
  RolloutResult r;
  if (p.failed.load()) {
    r.error = p.Error();
    return r;
  }
  if (p.async_running) {
    r.error = "RunRound while the asynchronous mode is running";
    return r;
  }
  core::JobResult job;
  const WaitStatus w = p.threads.Run(p.round_task, timeout, &job);
  if (w == WaitStatus::kTimeout) p.Fail("a synchronous round did not finish within its timeout");
  r = p.Finish(w, job);
  if (!r.ok()) return r;
  if (records != nullptr) records->resize(p.options.num_envs);
  for (int e = 0; e < p.options.num_envs; ++e) {
    p.InsertSlot(e);
    if (records != nullptr) (*records)[e] = p.slots[e]->record;
  }
  return r;
}

RolloutResult RolloutPool::StartAsync(core::RateLimiter* limiter, std::int64_t max_steps) {
  Impl& p = *impl_;
  RolloutResult r;
  if (p.failed.load()) {
    r.error = p.Error();
    return r;
  }
  if (p.async_running) {
    r.error = "StartAsync while the asynchronous mode is running";
    return r;
  }
  p.limiter = limiter;
  p.max_steps = max_steps;
  p.reserved_steps.store(0);
  p.stop.store(false);
  r.wait = p.threads.Launch(p.async_task, std::chrono::seconds(0));
  p.async_running = r.wait == WaitStatus::kOk;
  return r;
}

RolloutResult RolloutPool::WaitAsync(std::chrono::nanoseconds timeout) {
  Impl& p = *impl_;
  if (!p.async_running) return RolloutResult{WaitStatus::kOk, p.Error()};
  core::JobResult job;
  const WaitStatus w = p.threads.Wait(timeout, &job);
  if (w != WaitStatus::kTimeout) p.async_running = false;
  return p.Finish(w, job);
}

RolloutResult RolloutPool::StopAsync(std::chrono::nanoseconds timeout) {
  impl_->stop.store(true);
  return WaitAsync(timeout);
}

bool RolloutPool::async_running() const { return impl_->async_running; }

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
  impl_->stop.store(true);
  impl_->threads.Close();
  impl_->async_running = false;
}

std::string RolloutPool::SaveState() const {
  detail::StateWriter w;
  w.Pod(static_cast<std::int32_t>(impl_->slots.size()));
  for (const auto& slot : impl_->slots) {
    w.Bytes(slot->env.SaveState());
    for (const core::Rng* rng : {&slot->policy_rng, &slot->schedule_rng}) {
      for (std::uint64_t word : rng->GetState()) w.Pod(word);
    }
    w.Pod(slot->episode);
    w.Pod(slot->steps.load());
    w.Pod(slot->pf_failures.load());
    w.Pod(slot->violated.load());
    w.Pod(slot->reward_sum.load());
    w.Pod(slot->loss_sum.load());
  }
  w.Pod(impl_->reserved_steps.load());
  return w.Take();
}

void RolloutPool::LoadState(const std::string& bytes) {
  detail::StateReader r(bytes, "rollout pool");
  if (r.Pod<std::int32_t>() != static_cast<std::int32_t>(impl_->slots.size())) r.Fail();
  for (auto& slot : impl_->slots) {
    slot->env.LoadState(r.Bytes());
    for (core::Rng* rng : {&slot->policy_rng, &slot->schedule_rng}) {
      core::Rng::State state;
      for (std::uint64_t& word : state) word = r.Pod<std::uint64_t>();
      rng->SetState(state);
    }
    slot->episode = r.Pod<std::int64_t>();
    slot->steps = r.Pod<std::int64_t>();
    slot->pf_failures = r.Pod<std::int64_t>();
    slot->violated = r.Pod<std::int64_t>();
    slot->reward_sum = r.Pod<double>();
    slot->loss_sum = r.Pod<double>();
  }
  impl_->reserved_steps = r.Pod<std::int64_t>();
  r.ExpectEnd();
}

}  // namespace vvc::grid
