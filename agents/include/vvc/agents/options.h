// The training library's options and the paper's methods, apart from the
// training loop itself (training.h) so that code which only reads or checks
// options (the trainer's configuration, the fuzzers) builds without LibTorch:
// this header and learner.h's option structs belong to the LibTorch-free
// target vvc::agents_options (with action_map.h).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "vvc/agents/action_map.h"
#include "vvc/agents/learner.h"
#include "vvc/grid/profiles.h"

namespace vvc::agents {

enum class Method { kMbo, kWmbo, kSac, kWmSac, kWmSacW, kTd3, kWmTd3 };
// "mbo", "wmbo", "sac", "wm_sac", "wm_sac_w", "td3", "wm_td3".
const char* ToString(Method method);
// Throws core::InputError naming the allowed values.
Method ParseMethod(const std::string& name);
const std::vector<std::string>& MethodNames();
bool UsesLearner(Method method);
bool UsesReference(Method method);  // needs the reference actions a_m
bool IsTd3(Method method);
ActionMapKind MapKindOf(Method method);

// Lagrangian constrained learning (safety.mode: lagrangian): the voltage
// violation (StepInfo::violation_pu, the cost c) is charged at a learned
// multiplier mu instead of the fixed c_v. The replay buffer keeps each
// transition's cost and a sampled reward r = -loss - c_v c becomes
// r + (c_v - mu) c = -loss - mu c with the current mu (for gamma = 0 the
// critic's target is the expected reward, linear in mu, so one critic
// follows a slowly moving mu). After each round of the policy's own steps
// (not the random warm-up's: its violations say nothing of the policy, and
// counting them took mu from 50 to 12,500 in the 33-bus SAC run), dual
// ascent on the mean cost of its training steps: mu <- max(0, mu +
// multiplier_lr (c_mean - cost_limit_pu)), from mu = c_v (the paper's weight). As in Lagrangian SAC
// (Ha, Xu, Tan, Levine, Tan: "Learning to walk in the real world with
// minimal human effort", CoRL 2020) and the constrained-MDP safe RL of
// Safety-Gymnasium's baselines, with a cost per step in place of an
// episode's.
struct LagrangianOptions {
  bool enabled = false;
  double multiplier_lr = 10.0;  // per pu of cost above the limit, per round
  double cost_limit_pu = 0.0;   // the mean cost per step allowed
  // Throws core::InputError naming the bad field.
  void Validate() const;
};

struct TrainingOptions {
  Method method = Method::kWmSac;
  double lambda = 0.3;               // residual half-width factor of wm_sac / wm_td3, in [0, 1]
  std::int64_t total_steps = 28800;  // environment steps to train for (300 days of 96 steps)
  std::int64_t initial_random_steps = 960;
  int updates_per_step = 4;          // learner updates after each environment step
  std::int64_t buffer_size = 30000;  // replay capacity, transitions
  std::uint64_t seed = 0;            // exploration Rng(seed + e); batches Rng(seed, stream 7)
  int num_envs = 1;                  // environments stepped per round
  int num_threads = 1;               // threads stepping them (results do not depend on it)
  grid::DayRange train_days;         // days the episodes are drawn from; {0, 0}: every day
  // The learner's options (SAC for sac / wm_sac / wm_sac_w, TD3 for td3 /
  // wm_td3); state_dim and action_dim are set from the environment.
  SacOptions sac;
  Td3Options td3;
  LagrangianOptions lagrangian;
  std::chrono::nanoseconds round_timeout = std::chrono::minutes(10);
  // Testing hook, off (0) for every user run: poisons the batch of this
  // update (1-based) with NaN rewards, to exercise the NaN handling end to end.
  std::int64_t test_nan_at_update = 0;

  // Throws core::InputError naming the bad field; checks sac and td3 too
  // (their state_dim and action_dim aside, which the environment sets).
  void Validate() const;
};

}  // namespace vvc::agents
