// Private LibTorch helpers shared by the SAC and TD3 learners.
#pragma once

#include <ATen/ATen.h>
#include <torch/serialize/archive.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents::detail {

at::ScalarType ToScalarType(Precision precision);
const char* PrecisionName(Precision precision);
std::string HiddenString(const std::vector<int>& hidden);
// The GEMM library for a learner's networks (GemmBackend's rules);
// core::InputError when kOneDnn cannot be had.
nets::Gemm ResolveGemm(GemmBackend requested, Precision precision);

// The batch as tensors of the learner's dtype (views of the caller's arrays
// when the dtype matches). next_states/dones are undefined when not needed.
struct BatchTensors {
  at::Tensor states, pre_actions, rewards, next_states, dones;  // rewards/dones: [B, 1]
};
// Throws core::InputError for a wrong size or a missing array; returns false
// (and fills `message`) when the batch holds NaN/Inf.
template <typename T>
bool MakeBatchTensors(const TransitionBatch<T>& batch, int batch_size, int state_dim, int action_dim,
                      bool need_next, at::ScalarType dtype, BatchTensors* out, std::string* message);

// Wraps n rows of d values (no copy) and converts to dtype.
template <typename T>
at::Tensor RowsToTensor(const T* data, int n, int d, at::ScalarType dtype);
// Copies a [n, d] tensor into a row-major array.
template <typename T>
void TensorToRows(const at::Tensor& t, T* out);

// Learner-state archives: a signature string written first and compared on
// load (core::InputError naming both on mismatch), then the tensors.
void WriteSignature(torch::serialize::OutputArchive& archive, const std::string& signature);
void CheckSignature(torch::serialize::InputArchive& archive, const std::string& expected);
std::string ArchiveToBytes(torch::serialize::OutputArchive& archive);
// Throws core::InputError when the bytes are not a torch archive.
void ArchiveFromBytes(const std::string& bytes, torch::serialize::InputArchive* archive);
void SaveGenerator(torch::serialize::OutputArchive& archive, const std::string& key, at::Generator gen);
void LoadGenerator(torch::serialize::InputArchive& archive, const std::string& key, at::Generator& gen);
void SaveInt(torch::serialize::OutputArchive& archive, const std::string& key, std::int64_t value);
std::int64_t LoadInt(torch::serialize::InputArchive& archive, const std::string& key);

// "<name> state_dim=.. action_dim=.. actor_hidden=.. critic_hidden=..
// precision=.. targets=yes|no": what a learner state must match.
std::string LearnerSignature(const std::string& name, int state_dim, int action_dim,
                             const std::vector<int>& actor_hidden, const std::vector<int>& critic_hidden,
                             Precision precision, bool targets);

// What a learner state holds besides its signature and update count: groups
// of tensors by key prefix (handles: loading copies into them in place), the
// Adam optimisers by prefix, and the sampling generator.
struct StateParts {
  std::vector<std::pair<std::string, std::vector<at::Tensor>>> tensors;
  std::vector<std::pair<std::string, nets::Adam*>> optimizers;
  at::Generator generator;
};
std::string SaveLearnerState(const std::string& signature, const StateParts& parts, std::int64_t updates);
// Loads into `parts` and returns the update count. core::InputError for
// another learner's state (signature), missing keys or wrong shapes.
std::int64_t LoadLearnerState(const std::string& bytes, const std::string& signature,
                              const StateParts& parts);

// One optimiser step on `grads`; false (status and message in `stats`, the
// step not applied or its NaN reported) when a gradient or parameter is not
// finite. `what` names the network in the message.
bool StepOrFail(nets::Adam& opt, const std::vector<at::Tensor>& grads, const char* what, UpdateStats* stats);

// How a learner acts with its actor: the SAC head (tanh-squashed Gaussian)
// or the TD3 head (tanh output plus clipped Gaussian exploration noise).
struct ActorHead {
  enum class Kind { kSquashedGaussian, kDeterministic };
  Kind kind = Kind::kSquashedGaussian;
  double log_std_min = -20.0, log_std_max = 2.0;  // kSquashedGaussian
  double exploration_noise = 0.0;                 // kDeterministic
};

// Pre-actions of an actor for states s (no grad): the SAC head (tanh of the
// mean, or a squashed sample) or the TD3 head (tanh, plus clipped noise).
at::Tensor ActWith(const nets::Mlp& actor, const ActorHead& head, int action_dim, const at::Tensor& s,
                   bool deterministic, at::Generator& gen);

// TorchScript export of a tanh-mean policy: the actor's hidden layers plus
// the first `mean_rows` rows of its output layer (the mean head), then the
// action map (export.cpp).
void ExportTanhPolicy(const std::string& path, const nets::Mlp& actor, int mean_rows, const ActionMap& map,
                      const StateTransform& transform, const std::string& learner_name);

}  // namespace vvc::agents::detail
