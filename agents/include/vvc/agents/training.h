// The paper's training loop as a library (Algorithm 1 of the paper, with the
// baselines beside it): options in, a result out, an observer for the
// per-step and per-day records, and the whole training state as bytes.
//
// A round: the rollout pool hands over every environment's state; this
// thread acts on the whole batch (the learner's batched forward pass: the
// exploration action, and the deterministic action that is evaluated on the
// same state, the paper's testing); the pool steps the environments in
// parallel and stores the transitions; then `updates_per_step` learner
// updates per environment step. With num_envs = 1 this is the paper's
// sequential algorithm. Methods:
//   mbo, wmbo      the reference OPF's own action every step (accurate model /
//                  reference model: which one is the caller's choice of table)
//   sac, td3       the learner's pre-action through the linear map
//   wm_sac, wm_td3 the residual over a_m in the dynamic space of half-width
//                  lambda (a_max - a_min) / 2
//   wm_sac_w       the residual in the full-size space (the paper's ablation)
// Before `initial_random_steps` steps the learner's methods act uniformly at
// random in pre-action space, environment e from Rng(seed + e).
//
// Determinism: no caller or learner code runs on the pool's threads, so for
// the same prototype, reference table and options a run is bit-identical for
// any num_threads and from run to run (on the same kind of machine: see
// learner.h on GEMM libraries), and SaveState / LoadState in the middle
// continues bit for bit.
//
// Errors: bad options and inputs throw core::InputError before anything
// runs. During Run, numerical trouble is a status, never an exception: a
// learner update that is not ok (NaN loss, gradient, input) or a failed
// rollout (e.g. a non-finite action) ends the run with kFailed and the
// message; the state is then that of the last good round only up to the
// failing round (a caller that checkpoints keeps its last checkpoint).
// Thread-safety: one thread drives a Training (it owns a thread pool).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/agents/baselines.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/options.h"
#include "vvc/agents/residual_policy.h"
#include "vvc/core/binary_record.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::agents {

// One environment step of a round, as training saw it.
struct TrainingStep {
  int env_id = 0;
  int step = 0;          // scenario step t of the state acted on
  grid::StepInfo train;  // the step with the exploration action
  grid::StepInfo test;   // the deterministic action evaluated on the same state (= train for mbo / wmbo)
  bool reference_fallback = false;  // a_m of this step is an OPF fallback (methods that use a_m)
  // The baselines at the same scenario step (baselines.h), when the Training
  // was given their actions; default-constructed otherwise.
  grid::StepInfo mbo, wmbo, volt_var, droop;
};

struct TrainingRound {
  std::int64_t first_row = 0;        // index of steps[0] among all steps of the run
  std::vector<TrainingStep> steps;   // one per environment, id order
  std::vector<UpdateStats> updates;  // the round's learner updates (ok ones only)
  double update_ms = 0.0;            // wall time of those updates
  // Non-empty when an update of this round failed: Run ends with kFailed
  // after this round (whose steps did happen); do not checkpoint it.
  std::string failure;
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The per-day summary the paper plots: `steps` consecutive step records
// (96, a day).
struct TrainingDay {
  int day = 0;  // 0-based count of days recorded
  int steps = 0;
  double train_reward = 0, test_reward = 0, loss_mw = 0, test_loss_mw = 0;  // sums over the day
  double violation_rate = 0, test_violation_rate = 0;  // fraction of steps with a violation
  double vmin = 0, vmax = 0, test_vmin = 0, test_vmax = 0;
  double critic_loss = kNaN, actor_loss = kNaN, alpha = kNaN;  // means of the day's updates
  int pf_failures = 0;
  // The baselines on the same scenario steps (baselines.h): reward and loss
  // sums, violation rate; NaN when not evaluated.
  double mbo_reward = kNaN, mbo_loss_mw = kNaN, mbo_violation_rate = kNaN;
  double wmbo_reward = kNaN, wmbo_loss_mw = kNaN, wmbo_violation_rate = kNaN;
  double volt_var_reward = kNaN, volt_var_loss_mw = kNaN, volt_var_violation_rate = kNaN;
  double droop_reward = kNaN, droop_loss_mw = kNaN, droop_violation_rate = kNaN;
  // With the safety layer (grid::EnvironmentOptions::safety_projection),
  // NaN without it. The cost signal: sums of the applied actions' violation
  // (StepInfo::violation_pu), training and testing steps; the share of steps
  // whose proposal the layer moved; the mean correction (MVAr) over those;
  // steps the layer could not bring into the band (infeasible, unresolved or
  // no power flow); its mean time per training step (ms).
  double cost = kNaN, test_cost = kNaN;
  double corrected_rate = kNaN, test_corrected_rate = kNaN;
  double correction_mvar = kNaN, test_correction_mvar = kNaN;
  double unsafe_steps = kNaN, test_unsafe_steps = kNaN;
  double safety_ms = kNaN;
  // With Lagrangian learning (TrainingOptions::lagrangian): the multiplier
  // mu at the day's end; NaN otherwise. cost and test_cost are recorded too.
  double multiplier = kNaN;
};

class TrainingObserver {
 public:
  virtual ~TrainingObserver() = default;
  // After each round; the Training is between rounds (SaveState is allowed).
  // OnDay comes first for a day the round completed.
  virtual void OnRound(const TrainingRound& round) {}
  virtual void OnDay(const TrainingDay& day) {}
};

enum class TrainingStatus { kDone, kStopped, kFailed };
const char* ToString(TrainingStatus status);

struct TrainingResult {
  TrainingStatus status = TrainingStatus::kDone;
  std::string message;         // why it failed (kFailed)
  bool update_failed = false;  // kFailed by a learner update (non-finite loss or gradient), not the rollout
  std::int64_t steps = 0, updates = 0;
  int days = 0;          // whole days recorded
  double seconds = 0.0;  // wall time of this Run call
};

struct TrainingCounters {
  std::int64_t steps = 0;          // environment steps done
  std::int64_t updates = 0;        // learner updates done
  std::int64_t pf_failures = 0;    // steps whose reward power flow failed
  std::int64_t ref_fallbacks = 0;  // steps acted on with a fallback a_m
  int days = 0;                    // days recorded
};

class Training {
 public:
  // `prototype`: the environment (network, scenario, options) every worker
  // clones. `reference`: the reference OPF's actions for the prototype's
  // scenario (opf::LoadOrComputeReferenceActions on the reference model for
  // wm_* and wmbo, on the accurate one for mbo); required when
  // UsesReference(method), ignored otherwise. `baselines`: the MBO and WMBO
  // actions to evaluate beside every step (TrainingStep::mbo / wmbo,
  // TrainingDay::mbo_* / wmbo_*), on this thread between rounds; they never
  // change what the run learns. Throws core::InputError.
  Training(const grid::Environment& prototype, const opf::ReferenceActions* reference,
           const TrainingOptions& options, const BaselineActions& baselines = {});
  ~Training();
  Training(const Training&) = delete;
  Training& operator=(const Training&) = delete;

  // Rounds until total_steps, a failure, or `stop` returns true (checked
  // between rounds: the round in progress finishes). Only whole days are
  // reported (OnDay): a day in progress when the run stops, or when
  // total_steps ends mid-day, stays in the state, and a run continued from it
  // (to a larger total_steps) reports the days an uninterrupted one does.
  TrainingResult Run(TrainingObserver* observer = nullptr, const std::function<bool()>& stop = {});

  const TrainingOptions& options() const;
  TrainingCounters counters() const;
  const Learner* learner() const;  // null for mbo / wmbo
  const ResidualPolicy& policy() const;
  const grid::Environment& environment() const;  // the prototype's copy
  bool done() const;

  // TorchScript policy (Learner::ExportPolicy) that takes physical states:
  // the environment's state normalisation is its input transform. Throws
  // core::InputError for mbo / wmbo (no learner).
  void ExportPolicy(const std::string& path, const std::string& identity = "") const;

  // Everything that decides the rest of the run (counters, the day in
  // progress, random streams, learner, replay buffer, environments) as
  // bytes; LoadState on a Training built from the same inputs continues bit
  // for bit. Throws core::InputError on a state that does not fit.
  std::string SaveState() const;
  void LoadState(std::string_view bytes);
  // SaveState()'s bytes appended to `w` in place (a checkpoint's writer):
  // the replay buffer, most of the state, is then held once more, not thrice.
  void SaveState(core::RecordWriter& w) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The environment's state normalisation (environment.h) as a policy's input
// transform: input = (state - shift) / scale. Identity without normalisation.
StateTransform StateNormalisation(const grid::Environment& env);

}  // namespace vvc::agents
