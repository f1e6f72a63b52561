// Private LibTorch helpers shared by the SAC and TD3 learners.
#pragma once

#include <ATen/ATen.h>
#include <torch/serialize/archive.h>

#include <string>

#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents::detail {

at::ScalarType ToScalarType(Precision precision);
const char* PrecisionName(Precision precision);
std::string HiddenString(const std::vector<int>& hidden);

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

// TorchScript export of a tanh-mean policy: the actor's hidden layers plus
// the first `mean_rows` rows of its output layer (the mean head), then the
// action map (export.cpp).
void ExportTanhPolicy(const std::string& path, const nets::Mlp& actor, int mean_rows, const ActionMap& map,
                      const StateTransform& transform, const std::string& learner_name);

}  // namespace vvc::agents::detail
