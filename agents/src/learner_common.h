// Private LibTorch parts shared by the SAC and TD3 learners: the learner
// skeleton (networks, optimisers, the update's steps, state archives) and the
// TorchScript export of a tanh policy.
#pragma once

#include <ATen/ATen.h>
#include <torch/csrc/jit/api/module.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents::detail {

// The batch as tensors of the learner's dtype (views of the caller's arrays
// when the dtype matches); rewards and dones are [B, 1]. next_states and
// dones are undefined when gamma == 0.
struct BatchTensors {
  at::Tensor states, pre_actions, rewards, next_states, dones;
};

// What a learner state holds besides its signature and update count: groups
// of tensors by key prefix (handles: loading copies into them in place), the
// Adam optimisers by prefix, and the sampling generator. SaveState writes
// them in this order, so the order is part of the bytes.
struct StateParts {
  std::vector<std::pair<std::string, std::vector<at::Tensor>>> tensors;
  std::vector<std::pair<std::string, nets::Adam*>> optimizers;
  at::Generator generator;
};

// Records a failed update in `stats` (status and message) and returns false,
// for `return Fail(...)` in a step that ends the update.
bool Fail(UpdateStatus status, std::string message, UpdateStats* stats);

// One optimiser step on `grads`; false (Fail: kNonFiniteGradient with the
// step not applied, or kNonFiniteParameter) when a gradient or parameter is
// not finite. `what` names the network in the message.
bool StepOrFail(nets::Adam& opt, const std::vector<at::Tensor>& grads, const char* what, UpdateStats* stats);

// `options` after options.Validate(), for a learner's base initialiser (the
// skeleton builds its networks from options that passed their checks).
template <typename Options>
const Options& Validated(const Options& options) {
  options.Validate();
  return options;
}

// An off-policy actor-critic learner without its algorithm: an actor, twin
// critics q1/q2 and, when gamma > 0, their target copies (and the actor's
// when asked for), one Adam for the actor and one for both critics, the
// learner's generator and update count. It is the whole Learner interface;
// a learner adds its actor head (ActHead), the critics' regression target
// for gamma > 0 (CriticTarget), its actor step (ActorStep) and any state of
// its own (AddStateParts).
//
// Construction draws from the generator seeded by options.seed in this
// order: actor, q1, q2 (Mlp::Create). An update:
//  1. batch checks: InputError for a wrong size or missing arrays; kNonFiniteInput
//     for NaN/Inf, nothing changed;
//  2. update_count + 1;
//  3. y = r (gamma == 0) or CriticTarget (under no grad);
//  4. one critic step on MSE(Q1(s, a), y) + MSE(Q2(s, a), y) (critic_loss in
//     the stats is half of it, q_mean the mean of Q1);
//  5. ActorStep.
// The first failure ends the update with its status and message, and the
// stats' seconds is set however it ended.
class ActorCriticLearner : public Learner {
 public:
  const char* name() const override { return name_; }
  int state_dim() const override { return o_.state_dim; }
  int action_dim() const override { return o_.action_dim; }
  int batch_size() const override { return o_.batch_size; }
  const char* gemm() const override { return nets::ToString(gemm_); }
  std::int64_t update_count() const override { return updates_; }

  void Act(int n, const float* states, bool deterministic, float* pre_actions) override;
  void Act(int n, const double* states, bool deterministic, double* pre_actions) override;
  UpdateStats Update(const TransitionBatch<float>& batch) override;
  UpdateStats Update(const TransitionBatch<double>& batch) override;
  std::string SaveState() const override;
  void LoadState(const std::string& bytes) override;
  // The first action_dim outputs of the actor, tanh-squashed (SAC: its mean).
  void ExportPolicy(const std::string& path, const ActionMap& map, const StateTransform& transform,
                    const std::string& identity) const override;

 protected:
  // name: "sac" or "td3" (a string literal: it is kept as a pointer).
  // options: validated (Validated above). actor_outputs: the actor's output
  // width; actor_target: keep a target copy of the actor when gamma > 0.
  // Throws core::InputError when the GEMM library cannot be had.
  ActorCriticLearner(const char* name, const LearnerOptions& options, int actor_outputs, bool actor_target);

  // Pre-actions [n, action_dim] for states s [n, state_dim] (called under no
  // grad); deterministic: no draw from gen_.
  virtual at::Tensor ActHead(const at::Tensor& s, bool deterministic) = 0;
  // The critics' regression target [B, 1] for gamma > 0 (called under no grad).
  virtual at::Tensor CriticTarget(const BatchTensors& b) = 0;
  // After the critic step; false when it failed (Fail).
  virtual bool ActorStep(const BatchTensors& b, UpdateStats* stats) = 0;
  // State of the learner's own, appended after the skeleton's parts.
  virtual void AddStateParts(StateParts* parts) const = 0;

  // The actor's step on `loss` (a scalar of the actor's parameters): its
  // value in stats->actor_loss, Fail for a non-finite loss (step not taken)
  // or gradient/parameter; actor_updated on success.
  bool StepActor(const at::Tensor& loss, UpdateStats* stats);
  // Polyak averaging of every target network towards its network with rate
  // tau (gamma > 0 only; there are no targets otherwise).
  void UpdateTargets();
  // Standard normal draws [rows, action_dim] of the learner's dtype from gen_.
  at::Tensor Noise(std::int64_t rows);
  nets::AdamOptions Adam(double lr) const { return {lr, o_.adam_beta1, o_.adam_beta2, o_.adam_eps}; }
  bool multi_period() const { return o_.gamma > 0.0; }

  // For the hooks, which read them and draw from gen_; the networks are
  // changed only by the skeleton's steps (critic step, StepActor, UpdateTargets).
  const LearnerOptions o_;
  at::Generator gen_;
  const at::ScalarType dtype_;
  nets::Mlp actor_, q1_, q2_;
  nets::Mlp actor_targ_, q1_targ_, q2_targ_;  // gamma > 0 (actor_targ_: when asked for)

 private:
  template <typename T>
  void ActImpl(int n, const T* states, bool deterministic, T* pre_actions);
  template <typename T>
  UpdateStats UpdateImpl(const TransitionBatch<T>& batch);
  bool CriticStep(const BatchTensors& b, const at::Tensor& y, UpdateStats* stats);
  StateParts Parts() const;

  const char* name_;
  bool actor_target_;
  std::string signature_;  // what a saved state must match (LoadState)
  nets::Gemm gemm_ = nets::Gemm::kBlas;
  std::vector<at::Tensor> critic_params_;  // q1's then q2's
  std::unique_ptr<nets::Adam> actor_opt_, critic_opt_;
  std::int64_t updates_ = 0;
};

// TorchScript export of a tanh-mean policy: the actor's hidden layers plus
// the first `mean_rows` rows of its output layer (the mean head), then the
// action map (export.cpp).
void ExportTanhPolicy(const std::string& path, const nets::Mlp& actor, int mean_rows, const ActionMap& map,
                      const StateTransform& transform, const std::string& learner_name,
                      const std::string& identity);

// True when `requested` resolves to oneDNN's sgemm here (GemmBackend's rules).
bool ResolvedGemmIsOneDnn(GemmBackend requested, Precision precision);

// The extra files of an exported policy's archive: the checksum of its
// tensors (PolicyChecksum, 16 hex digits) and what made it.
inline constexpr char kPolicyChecksumFile[] = "vvc_checksum";
inline constexpr char kPolicyIdentityFile[] = "vvc_identity";
// FNV-1a 64 of a module's parameters and buffers (names, shapes, bytes).
std::uint64_t PolicyChecksum(const torch::jit::Module& module);

}  // namespace vvc::agents::detail
