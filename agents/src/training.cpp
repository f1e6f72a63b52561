#include "vvc/agents/training.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "baseline_set.h"
#include "day_accumulator.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/grid/rollout.h"

namespace vvc::agents {
namespace {

using core::InputError;

// 2: the day in progress holds the baselines; 3: and the local baselines'
// sums (a state of 2 is still read: a run made before them resumes).
constexpr char kStateMagic[] = "VVCTRAIN3";
constexpr char kStateMagicWithoutLocal[] = "VVCTRAIN2";

// The learner's options with the environment's dimensions.
template <typename Options>
Options WithDims(Options o, const grid::Environment& env) {
  o.state_dim = env.StateDim();
  o.action_dim = env.ActionDim();
  return o;
}

// Whether the learner's updates read next states and dones (gamma > 0).
bool NeedsNextStates(const TrainingOptions& o) { return (IsTd3(o.method) ? o.td3.gamma : o.sac.gamma) > 0.0; }

}  // namespace

const char* ToString(TrainingStatus status) {
  switch (status) {
    case TrainingStatus::kDone:
      return "done";
    case TrainingStatus::kStopped:
      return "stopped";
    case TrainingStatus::kFailed:
      return "failed";
  }
  return "?";
}

StateTransform StateNormalisation(const grid::Environment& env) {
  StateTransform t;
  const grid::EnvironmentOptions& o = env.options();
  if (!o.normalize_state) return t;
  const int n = env.BusCount();
  const int m = env.ActionDim();
  t.shift.assign(env.StateDim(), 0.0);
  t.scale.assign(env.StateDim(), 1.0);  // branch statuses (0 or 1) as they are
  std::fill(t.scale.begin(), t.scale.begin() + 2 * n, o.state_power_scale_mva);
  for (int i = 0; i < n; ++i) {
    t.shift[2 * n + i] = 1.0;
    t.scale[2 * n + i] = 0.05;
  }
  for (int d = 0; d < m; ++d) {
    const double s = std::max(std::fabs(env.action_low_mvar()[d]), std::fabs(env.action_high_mvar()[d]));
    t.scale[3 * n + d] = s > 0.0 ? s : 1.0;
  }
  return t;
}

struct Training::Impl {
  TrainingOptions options;
  grid::Environment env;
  std::unique_ptr<ResidualPolicy> policy;
  std::unique_ptr<Learner> learner;
  std::unique_ptr<core::ReplayBuffer> buffer;
  std::unique_ptr<grid::RolloutPool> pool;
  std::vector<core::Rng> explore_rngs;  // environment e's uniform initial actions
  core::Rng sample_rng;                 // the learner's batches
  TrainingCounters counters;
  detail::Baselines baselines;
  detail::DayAccumulator day;

  // Round buffers (sized once).
  int num_envs = 0, state_dim = 0, action_dim = 0, batch = 0;
  std::vector<double> stored, applied, deterministic, eval;
  std::vector<grid::StepRecord> records;
  std::vector<float> obs, act, rew, next_obs, done, cost;
  // The Lagrangian multiplier mu of the cost (options.lagrangian; c_v at first).
  double multiplier = 0.0;

  Impl(const grid::Environment& prototype, const opf::ReferenceActions* reference, const TrainingOptions& o,
       const BaselineActions& baseline_actions)
      : options(o),
        env(prototype.Clone()),
        sample_rng(o.seed, /*stream=*/7),
        baselines(prototype, baseline_actions),
        day(baseline_actions,
            /*has_cost=*/env.options().safety_projection || o.lagrangian.enabled,
            /*has_layer=*/env.options().safety_projection),
        multiplier(env.options().cv) {
    options.Validate();
    num_envs = options.num_envs;
    state_dim = env.StateDim();
    action_dim = env.ActionDim();
    std::shared_ptr<const ReferenceTable> table;
    if (UsesReference(options.method)) {
      if (reference == nullptr) {
        throw InputError(std::string("method ") + ToString(options.method) + " needs reference actions");
      }
      if (reference->num_steps != env.scenario().num_steps) {
        throw InputError("reference actions cover " + std::to_string(reference->num_steps) +
                         " steps, the scenario has " + std::to_string(env.scenario().num_steps));
      }
      table = std::make_shared<ReferenceTable>(
          ReferenceTable::FromOpf(*reference, env.action_low_mvar(), env.action_high_mvar()));
    }
    ActionMapOptions mo;
    mo.kind = MapKindOf(options.method);
    mo.lambda = options.lambda;
    policy = std::make_unique<ResidualPolicy>(ActionMap(env.action_low_mvar(), env.action_high_mvar(), mo),
                                              std::move(table));
    if (UsesLearner(options.method)) {
      if (IsTd3(options.method)) {
        learner = MakeTd3(WithDims(options.td3, env));
      } else {
        learner = MakeSac(WithDims(options.sac, env));
      }
      batch = learner->batch_size();
    }
    core::ReplayBufferOptions bo;
    bo.capacity = options.buffer_size;
    bo.obs_dim = state_dim;
    bo.action_dim = action_dim;
    bo.cost = options.lagrangian.enabled;
    buffer = std::make_unique<core::ReplayBuffer>(bo);
    grid::RolloutOptions ro;
    ro.num_envs = options.num_envs;
    ro.num_threads = options.num_threads;
    ro.base_seed = options.seed;
    ro.days = options.train_days;
    pool = std::make_unique<grid::RolloutPool>(env, buffer.get(), ro);
    for (int e = 0; e < num_envs; ++e)
      explore_rngs.emplace_back(options.seed + static_cast<std::uint64_t>(e));
    const size_t actions = static_cast<size_t>(num_envs) * action_dim;
    stored.resize(actions);
    applied.resize(actions);
    deterministic.resize(actions);
    eval.resize(actions);
    obs.resize(static_cast<size_t>(batch) * state_dim);
    act.resize(static_cast<size_t>(batch) * action_dim);
    rew.resize(batch);
    if (learner && NeedsNextStates(options)) {  // gamma = 0 (the paper's): the next states are never read
      next_obs.resize(obs.size());
      done.resize(batch);
    }
    if (options.lagrangian.enabled) cost.resize(batch);
  }

  // Lagrangian: a sampled reward -loss - c_v c becomes -loss - mu c.
  void Reweigh() {
    const double shift = env.options().cv - multiplier;
    for (int i = 0; i < batch; ++i) rew[i] = static_cast<float>(rew[i] + shift * cost[i]);
  }

  // Lagrangian: dual ascent on the round's mean training cost.
  void AscendMultiplier(const TrainingRound& round) {
    double mean = 0.0;
    for (const TrainingStep& s : round.steps) mean += s.train.violation_pu;
    mean /= static_cast<double>(round.steps.size());
    const LagrangianOptions& l = options.lagrangian;
    multiplier = std::max(0.0, multiplier + l.multiplier_lr * (mean - l.cost_limit_pu));
  }

  // Fills the round's actions from the pool's states (this thread only).
  void Act() {
    const double* states = pool->states().data();
    const int* steps = pool->state_steps().data();
    if (!learner) {
      policy->ReferenceActions(num_envs, steps, stored.data(), applied.data());
      return;
    }
    if (counters.steps < options.initial_random_steps) {
      for (int e = 0; e < num_envs; ++e) {
        for (int d = 0; d < action_dim; ++d) {
          stored[static_cast<size_t>(e) * action_dim + d] = explore_rngs[e].Uniform(-1.0, 1.0);
        }
      }
    } else {
      learner->Act(num_envs, states, /*deterministic=*/false, stored.data());
    }
    policy->Compose(num_envs, steps, stored.data(), applied.data());
    learner->Act(num_envs, states, /*deterministic=*/true, deterministic.data());
    policy->Compose(num_envs, steps, deterministic.data(), eval.data());
  }

  // The paper's N updates per environment step; false (and why) on a bad one.
  bool Update(TrainingRound& round, std::string* failure) {
    if (!learner || counters.steps < options.initial_random_steps || buffer->size() < batch) return true;
    for (int u = 0; u < options.updates_per_step * num_envs; ++u) {
      core::BatchOut out{obs.data(), act.data(), rew.data(), nullptr, nullptr, nullptr};
      if (!next_obs.empty()) {  // a multi-period learner's (gamma > 0)
        out.next_obs = next_obs.data();
        out.done = done.data();
      }
      out.cost = cost.empty() ? nullptr : cost.data();
      buffer->Sample(batch, sample_rng, out);
      if (options.lagrangian.enabled) Reweigh();
      if (options.test_nan_at_update > 0 && counters.updates + 1 == options.test_nan_at_update) {
        std::fill(rew.begin(), rew.end(), std::numeric_limits<float>::quiet_NaN());
      }
      const TransitionBatch<float> b{batch, obs.data(), act.data(), rew.data(), out.next_obs, out.done};
      const UpdateStats stats = learner->Update(b);
      ++counters.updates;
      round.update_ms += stats.seconds * 1000.0;
      if (!stats.ok()) {
        *failure = std::string("training stopped: ") + ToString(stats.status) + ": " + stats.message +
                   " (update " + std::to_string(counters.updates) + ", step " +
                   std::to_string(counters.steps) + ")";
        return false;
      }
      round.updates.push_back(stats);
    }
    return true;
  }
};

Training::Training(const grid::Environment& prototype, const opf::ReferenceActions* reference,
                   const TrainingOptions& options, const BaselineActions& baselines)
    : impl_(std::make_unique<Impl>(prototype, reference, options, baselines)) {}

Training::~Training() = default;

TrainingResult Training::Run(TrainingObserver* observer, const std::function<bool()>& stop) {
  Impl& p = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  TrainingResult result;
  TrainingRound round;
  round.steps.resize(p.num_envs);
  auto finish = [&](TrainingStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.steps = p.counters.steps;
    result.updates = p.counters.updates;
    result.days = p.counters.days;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  };
  while (p.counters.steps < p.options.total_steps) {
    if (stop && stop()) return finish(TrainingStatus::kStopped, "");
    p.Act();
    const grid::ActionBatch actions{p.stored.data(), p.applied.data(), p.learner ? p.eval.data() : nullptr};
    const grid::RolloutResult rr = p.pool->RunRound(actions, p.options.round_timeout, &p.records);
    if (!rr.ok()) {
      return finish(
          TrainingStatus::kFailed,
          "rollout failed: " + (rr.error.empty() ? std::string(core::ToString(rr.wait)) : rr.error));
    }
    round.first_row = p.counters.steps;
    p.counters.steps += p.num_envs;
    round.updates.clear();
    round.update_ms = 0.0;
    round.failure.clear();
    const bool updated = p.Update(round, &round.failure);
    for (int e = 0; e < p.num_envs; ++e) {
      const grid::StepRecord& rec = p.records[e];
      TrainingStep& s = round.steps[e];
      s.env_id = e;
      s.step = rec.info.step;
      s.train = rec.info;
      s.test = rec.evaluated ? rec.eval : rec.info;
      s.reference_fallback = UsesReference(p.options.method) && p.policy->Fallback(rec.info.step);
      p.baselines.Fill(s);
    }
    // The multiplier's step on this round's costs, once the policy acts (the
    // random warm-up's violations say nothing of it); the days the round
    // completes record the result.
    if (p.options.lagrangian.enabled && round.first_row >= p.options.initial_random_steps) {
      p.AscendMultiplier(round);
    }
    // The round's steps are recorded even when an update failed: they happened.
    for (const TrainingStep& s : round.steps) {
      if (!s.train.pf_ok()) ++p.counters.pf_failures;
      if (s.reference_fallback) ++p.counters.ref_fallbacks;
      p.day.Add(s, round.updates);
      if (p.day.steps() == grid::kStepsPerDay) {
        TrainingDay day = p.day.Day(p.counters.days++);
        if (p.options.lagrangian.enabled) day.multiplier = p.multiplier;
        p.day.Clear();
        if (observer) observer->OnDay(day);
      }
    }
    if (observer) observer->OnRound(round);
    if (!updated) {
      result.update_failed = true;
      return finish(TrainingStatus::kFailed, round.failure);
    }
  }
  // A day cut short (total_steps not a whole number of days: a run's
  // max_steps) is not reported: it stays in the state, so that a run
  // continued to a larger total_steps reports exactly the days an
  // uninterrupted run does.
  return finish(TrainingStatus::kDone, "");
}

const TrainingOptions& Training::options() const { return impl_->options; }
TrainingCounters Training::counters() const { return impl_->counters; }
const Learner* Training::learner() const { return impl_->learner.get(); }
const ResidualPolicy& Training::policy() const { return *impl_->policy; }
const grid::Environment& Training::environment() const { return impl_->env; }
bool Training::done() const { return impl_->counters.steps >= impl_->options.total_steps; }

void Training::ExportPolicy(const std::string& path, const std::string& identity) const {
  if (!impl_->learner) {
    throw InputError(std::string("method ") + ToString(impl_->options.method) + " has no policy to export");
  }
  impl_->learner->ExportPolicy(path, impl_->policy->map(), StateNormalisation(impl_->env), identity);
}

std::string Training::SaveState() const {
  core::RecordWriter w;
  SaveState(w);
  return w.Take();
}

void Training::SaveState(core::RecordWriter& w) const {
  const Impl& p = *impl_;
  const std::string learner_state = p.learner ? p.learner->SaveState() : std::string();
  const std::string pool_state = p.pool->SaveState();
  // Room for all of it (the day in progress and the counters are small), so
  // the buffer's bytes, most of the state, are written once and never moved.
  w.Reserve(w.size() + (1 << 20) + learner_state.size() + p.buffer->StateBytes() + pool_state.size());
  w.Bytes(kStateMagic);
  w.I64(p.counters.steps);
  w.I64(p.counters.updates);
  w.I64(p.counters.pf_failures);
  w.I64(p.counters.ref_fallbacks);
  w.I32(p.counters.days);
  p.day.Save(w);
  if (p.options.lagrangian.enabled) w.F64(p.multiplier);  // only then: other states are as before
  for (std::uint64_t word : p.sample_rng.GetState()) w.U64(word);
  w.I32(p.num_envs);
  for (const core::Rng& rng : p.explore_rngs) {
    for (std::uint64_t word : rng.GetState()) w.U64(word);
  }
  w.Bytes(learner_state);
  const std::size_t buffer_at = w.BeginBytes();
  p.buffer->SaveState(w);
  w.EndBytes(buffer_at);
  w.Bytes(pool_state);
}

void Training::LoadState(std::string_view bytes) {
  Impl& p = *impl_;
  core::RecordReader r(bytes, "training state");
  const std::string magic(r.Bytes());
  if (magic != kStateMagic && magic != kStateMagicWithoutLocal)
    r.Fail("not a training state of this version");
  TrainingCounters c;
  c.steps = r.I64();
  c.updates = r.I64();
  c.pf_failures = r.I64();
  c.ref_fallbacks = r.I64();
  c.days = r.I32();
  detail::DayAccumulator day = p.day;
  day.Load(r, /*local_sums=*/magic == kStateMagic);
  const double multiplier = p.options.lagrangian.enabled ? r.F64() : p.multiplier;
  core::Rng::State sample;
  for (std::uint64_t& word : sample) word = r.U64();
  if (r.I32() != p.num_envs) r.Fail("saved with another number of environments");
  std::vector<core::Rng::State> explore(p.num_envs);
  for (core::Rng::State& s : explore) {
    for (std::uint64_t& word : s) word = r.U64();
  }
  const std::string learner_state = r.Bytes();
  if (p.learner) {
    p.learner->LoadState(learner_state);
  } else if (!learner_state.empty()) {
    r.Fail("holds a learner, this method has none");
  }
  p.buffer->LoadState(r.BytesView());
  p.pool->LoadState(r.Bytes());
  r.ExpectEnd();
  p.counters = c;
  p.day = day;
  p.multiplier = multiplier;
  p.sample_rng.SetState(sample);
  for (int e = 0; e < p.num_envs; ++e) p.explore_rngs[e].SetState(explore[e]);
}

}  // namespace vvc::agents
