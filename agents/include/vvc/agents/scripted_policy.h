// A policy exported by a run (policy.pt, Learner::ExportPolicy) loaded back
// from its TorchScript file: what `trainer --evaluate` runs, exactly the
// artefact a user deploys. Takes physical states (the file holds its state
// normalisation) and, for the residual maps, the reference action a_m;
// returns device set-points in MVAr.
//
// Every call is checked: the module's output must be one tensor of
// action_dim() finite values, or Act throws core::InputError naming the file
// (a broken or tampered policy is an error, never a read past a buffer). Load
// checks the file (a regular file within core::kMaxPolicyBytes), its
// attributes, the checksum of its parameters when the file carries one
// (policies exported since 2026-12-17), and one call on a zero state.
//
// Thread-safety: Act may be called from one thread at a time.
#pragma once

#include <chrono>
#include <memory>
#include <string>

namespace vvc::agents {

class ScriptedPolicy {
 public:
  // Throws core::InputError naming the path when the file is missing or is
  // not a vvc policy (no state_dim / action_dim / action_map attributes, a
  // parameter checksum that does not match, an output that does not fit).
  // `call_limit` > 0: each Act that takes longer (a looping module) throws
  // core::InputError; the call itself cannot be stopped (TorchScript has no
  // interrupt) and finishes, or not, on a thread of its own at idle priority
  // (the policy refuses further calls). The process then ends at exit()
  // without running static destructors, which that thread may be using.
  static ScriptedPolicy Load(const std::string& path,
                             std::chrono::milliseconds call_limit = std::chrono::milliseconds(0));

  int state_dim() const;
  int action_dim() const;
  bool residual() const;                  // forward takes a_m (the residual maps)
  const std::string& learner() const;     // "sac", "td3"
  const std::string& action_map() const;  // "linear", "residual", "residual_wide"
  // What made it ("method=wm_sac seed=0 config=<hash>"; "" for files exported
  // before 2026-12-17).
  const std::string& identity() const;

  // state: state_dim() values; a_m: action_dim() values (MVAr) when
  // residual(), ignored otherwise; q_mvar: action_dim() values (written only
  // when the call succeeds).
  void Act(const double* state, const double* a_m, double* q_mvar) const;

 private:
  struct Impl;
  struct Limit;
  explicit ScriptedPolicy(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
  std::shared_ptr<Limit> limit_;  // with a call time limit
};

}  // namespace vvc::agents
