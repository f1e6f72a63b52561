// The LibTorch-free option checks of the agents library (options.h,
// learner.h's option structs).
#include "vvc/agents/options.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "vvc/core/error.h"

namespace vvc::agents {

namespace {

using core::InputError;

const std::vector<std::string> kMethodNames = {"mbo", "wmbo", "sac", "wm_sac", "wm_sac_w", "td3", "wm_td3"};

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

void RequirePositive(const char* who, const char* field, int v) {
  if (v <= 0) throw InputError(std::string(who) + " " + field + " must be > 0, got " + std::to_string(v));
}

void RequireRate(const char* who, const char* field, double v) {
  if (!(v > 0.0 && std::isfinite(v))) {
    throw InputError(std::string(who) + " " + field + " must be a finite number > 0, got " + Num(v));
  }
}

void RequireHidden(const char* who, const char* field, const std::vector<int>& hidden) {
  if (hidden.empty()) throw InputError(std::string(who) + " " + field + " needs at least one hidden layer");
  for (size_t i = 0; i < hidden.size(); ++i) {
    if (hidden[i] <= 0) {
      throw InputError(std::string(who) + " " + field + "[" + std::to_string(i) + "] must be > 0, got " +
                       std::to_string(hidden[i]));
    }
  }
}

void RequireUnitOpen(const char* who, const char* field, double v) {
  if (!(v >= 0.0 && v < 1.0))
    throw InputError(std::string(who) + " " + field + " must be in [0, 1), got " + Num(v));
}

// The fields every learner has; messages name the field as spelled in
// LearnerOptions (the trainer maps them back to its keys).
void CheckCommon(const char* who, const LearnerOptions& o) {
  RequirePositive(who, "state_dim", o.state_dim);
  RequirePositive(who, "action_dim", o.action_dim);
  RequireHidden(who, "actor_hidden", o.actor_hidden);
  RequireHidden(who, "critic_hidden", o.critic_hidden);
  RequirePositive(who, "batch_size", o.batch_size);
  RequireRate(who, "actor_lr", o.actor_lr);
  RequireRate(who, "critic_lr", o.critic_lr);
  RequireUnitOpen(who, "adam_beta1", o.adam_beta1);
  RequireUnitOpen(who, "adam_beta2", o.adam_beta2);
  RequireRate(who, "adam_eps", o.adam_eps);
  if (!(o.gamma >= 0.0 && o.gamma < 1.0)) {
    throw InputError(std::string(who) + " gamma must be in [0, 1) (0 = single period), got " + Num(o.gamma));
  }
  if (!(o.tau > 0.0 && o.tau <= 1.0))
    throw InputError(std::string(who) + " tau must be in (0, 1], got " + Num(o.tau));
}

}  // namespace

void SacOptions::Validate() const {
  CheckCommon("sac", *this);
  RequireRate("sac", "alpha_lr", alpha_lr);
  RequireRate("sac", "initial_alpha", initial_alpha);
  if (target_entropy && !std::isfinite(*target_entropy)) {
    throw InputError("sac target_entropy must be finite, got " + Num(*target_entropy));
  }
  if (!(std::isfinite(log_std_min) && std::isfinite(log_std_max) && log_std_min < log_std_max)) {
    throw InputError("sac log_std_min < log_std_max (both finite) required, got log_std_min=" +
                     Num(log_std_min) + " log_std_max=" + Num(log_std_max));
  }
}

void Td3Options::Validate() const {
  CheckCommon("td3", *this);
  RequirePositive("td3", "policy_delay", policy_delay);
  if (!(exploration_noise >= 0.0 && std::isfinite(exploration_noise))) {
    throw InputError("td3 exploration_noise must be finite and >= 0, got " + Num(exploration_noise));
  }
  if (!(target_noise >= 0.0 && std::isfinite(target_noise))) {
    throw InputError("td3 target_noise must be finite and >= 0, got " + Num(target_noise));
  }
  if (!(target_noise_clip >= 0.0 && std::isfinite(target_noise_clip))) {
    throw InputError("td3 target_noise_clip must be finite and >= 0, got " + Num(target_noise_clip));
  }
}

GemmBackend ParseGemmBackend(const std::string& name) {
  if (name == "auto") return GemmBackend::kAuto;
  if (name == "blas") return GemmBackend::kBlas;
  if (name == "onednn") return GemmBackend::kOneDnn;
  throw InputError("gemm must be auto, blas or onednn, got '" + name + "'");
}

const char* ToString(Method method) { return kMethodNames[static_cast<int>(method)].c_str(); }
const std::vector<std::string>& MethodNames() { return kMethodNames; }

Method ParseMethod(const std::string& name) {
  for (size_t i = 0; i < kMethodNames.size(); ++i) {
    if (kMethodNames[i] == name) return static_cast<Method>(i);
  }
  std::string all;
  for (const std::string& n : kMethodNames) all += (all.empty() ? "" : ", ") + n;
  throw InputError("unknown method '" + name + "' (one of " + all + ")");
}

bool UsesLearner(Method m) { return m != Method::kMbo && m != Method::kWmbo; }
bool UsesReference(Method m) { return m != Method::kSac && m != Method::kTd3; }
bool IsTd3(Method m) { return m == Method::kTd3 || m == Method::kWmTd3; }

ActionMapKind MapKindOf(Method m) {
  switch (m) {
    case Method::kWmSac:
    case Method::kWmTd3:
      return ActionMapKind::kResidual;
    case Method::kWmSacW:
      return ActionMapKind::kResidualWide;
    default:
      return ActionMapKind::kLinear;
  }
}

void LagrangianOptions::Validate() const {
  if (!(multiplier_lr >= 0.0) || !std::isfinite(multiplier_lr))
    throw InputError("lagrangian multiplier_lr must be >= 0, got " + std::to_string(multiplier_lr));
  if (!(cost_limit_pu >= 0.0) || !std::isfinite(cost_limit_pu))
    throw InputError("lagrangian cost_limit_pu must be >= 0, got " + std::to_string(cost_limit_pu));
}

void TrainingOptions::Validate() const {
  if (total_steps < 1) throw InputError("training total_steps must be >= 1");
  if (initial_random_steps < 0) throw InputError("training initial_random_steps must be >= 0");
  if (updates_per_step < 0) throw InputError("training updates_per_step must be >= 0");
  if (buffer_size < 1) throw InputError("training buffer_size must be >= 1");
  if (num_envs < 1) throw InputError("training num_envs must be >= 1");
  if (num_threads < 1 || num_threads > num_envs)
    throw InputError("training num_threads must be in [1, num_envs]");
  if (!(lambda >= 0.0 && lambda <= 1.0))
    throw InputError("training lambda must be in [0, 1], got " + std::to_string(lambda));
  if (test_nan_at_update < 0) throw InputError("training test_nan_at_update must be >= 0");
  if (round_timeout.count() <= 0) throw InputError("training round_timeout must be > 0");
  lagrangian.Validate();
  // Both learners' options (a configuration sets their shared fields alike),
  // with the dimensions the environment will give them.
  SacOptions s = sac;
  s.state_dim = s.action_dim = 1;
  s.Validate();
  Td3Options t = td3;
  t.state_dim = t.action_dim = 1;
  t.Validate();
}

}  // namespace vvc::agents
