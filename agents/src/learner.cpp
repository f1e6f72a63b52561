// Torch-free parts of learner.h: option checks, status names, checkpoint files.
#include "vvc/agents/learner.h"

#include <cmath>
#include <string>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::agents {

namespace {

using core::InputError;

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

void CheckCommon(const char* who, int state_dim, int action_dim, const std::vector<int>& actor_hidden,
                 const std::vector<int>& critic_hidden, int batch_size, double actor_lr, double critic_lr,
                 double beta1, double beta2, double eps, double gamma, double tau, int threads) {
  RequirePositive(who, "state_dim", state_dim);
  RequirePositive(who, "action_dim", action_dim);
  RequireHidden(who, "actor_hidden", actor_hidden);
  RequireHidden(who, "critic_hidden", critic_hidden);
  RequirePositive(who, "batch_size", batch_size);
  RequireRate(who, "actor_lr", actor_lr);
  RequireRate(who, "critic_lr", critic_lr);
  RequireUnitOpen(who, "adam_beta1", beta1);
  RequireUnitOpen(who, "adam_beta2", beta2);
  RequireRate(who, "adam_eps", eps);
  if (!(gamma >= 0.0 && gamma < 1.0)) {
    throw InputError(std::string(who) + " gamma must be in [0, 1) (0 = single period), got " + Num(gamma));
  }
  if (!(tau > 0.0 && tau <= 1.0))
    throw InputError(std::string(who) + " tau must be in (0, 1], got " + Num(tau));
  RequirePositive(who, "threads", threads);
}

}  // namespace

void SacOptions::Validate() const {
  CheckCommon("sac", state_dim, action_dim, actor_hidden, critic_hidden, batch_size, actor_lr, critic_lr,
              adam_beta1, adam_beta2, adam_eps, gamma, tau, threads);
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
  CheckCommon("td3", state_dim, action_dim, actor_hidden, critic_hidden, batch_size, actor_lr, critic_lr,
              adam_beta1, adam_beta2, adam_eps, gamma, tau, threads);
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

const char* ToString(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kOk:
      return "ok";
    case UpdateStatus::kNonFiniteInput:
      return "non-finite input";
    case UpdateStatus::kNonFiniteLoss:
      return "non-finite loss";
    case UpdateStatus::kNonFiniteGradient:
      return "non-finite gradient";
    case UpdateStatus::kNonFiniteParameter:
      return "non-finite parameter";
  }
  return "?";
}

void Learner::SaveCheckpoint(const std::string& path) const { core::WriteFileAtomically(path, SaveState()); }

void Learner::LoadCheckpoint(const std::string& path) {
  const std::string bytes = core::ReadFile(path);
  try {
    LoadState(bytes);
  } catch (const core::InputError& e) {
    throw core::InputError(path + ": " + e.what());
  }
}

}  // namespace vvc::agents
