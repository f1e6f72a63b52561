// A policy exported by a run (policy.pt, Learner::ExportPolicy) loaded back
// from its TorchScript file: what `trainer --evaluate` runs, exactly the
// artefact a user deploys. Takes physical states (the file holds its state
// normalisation) and, for the residual maps, the reference action a_m;
// returns device set-points in MVAr.
//
// Thread-safety: Act may be called from one thread at a time.
#pragma once

#include <memory>
#include <string>

namespace vvc::agents {

class ScriptedPolicy {
 public:
  // Throws core::InputError naming the path when the file is missing or is
  // not a vvc policy (no state_dim / action_dim / action_map attributes).
  static ScriptedPolicy Load(const std::string& path);

  int state_dim() const;
  int action_dim() const;
  bool residual() const;                  // forward takes a_m (the residual maps)
  const std::string& learner() const;     // "sac", "td3"
  const std::string& action_map() const;  // "linear", "residual", "residual_wide"

  // state: state_dim() values; a_m: action_dim() values (MVAr) when
  // residual(), ignored otherwise; q_mvar: action_dim() values.
  void Act(const double* state, const double* a_m, double* q_mvar) const;

 private:
  struct Impl;
  explicit ScriptedPolicy(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
};

}  // namespace vvc::agents
