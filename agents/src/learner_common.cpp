#include "learner_common.h"

#include <ATen/CPUGeneratorImpl.h>
#include <c10/util/Exception.h>

#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>
#include <type_traits>

#include "vvc/core/error.h"

namespace vvc::agents::detail {

at::ScalarType ToScalarType(Precision precision) {
  return precision == Precision::kFloat64 ? at::kDouble : at::kFloat;
}

const char* PrecisionName(Precision precision) {
  return precision == Precision::kFloat64 ? "float64" : "float32";
}

std::string HiddenString(const std::vector<int>& hidden) {
  std::string s;
  for (size_t i = 0; i < hidden.size(); ++i) s += (i ? "," : "") + std::to_string(hidden[i]);
  return s;
}

}  // namespace vvc::agents::detail

namespace vvc::agents {
std::string GemmCheckMessage() { return nets::CheckOneDnn().message; }
}  // namespace vvc::agents

namespace vvc::agents::detail {

nets::Gemm ResolveGemm(GemmBackend requested, Precision precision) {
  if (requested == GemmBackend::kBlas) return nets::Gemm::kBlas;
  if (precision == Precision::kFloat64) {
    if (requested == GemmBackend::kOneDnn) throw core::InputError("gemm onednn needs precision float32");
    return nets::Gemm::kBlas;
  }
  const nets::GemmCheck& check = nets::CheckOneDnn();
  if (check.onednn_ok) return nets::Gemm::kOneDnn;
  if (requested == GemmBackend::kOneDnn)
    throw core::InputError("gemm onednn requested, but " + check.message);
  return nets::Gemm::kBlas;
}

namespace {
template <typename T>
constexpr at::ScalarType ScalarTypeOf() {
  return std::is_same<T, float>::value ? at::kFloat : at::kDouble;
}

template <typename T>
bool Finite(const T* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) return false;
  }
  return true;
}
}  // namespace

template <typename T>
at::Tensor RowsToTensor(const T* data, int n, int d, at::ScalarType dtype) {
  at::Tensor t = at::from_blob(const_cast<T*>(data), {n, d}, at::TensorOptions().dtype(ScalarTypeOf<T>()));
  return t.scalar_type() == dtype ? t : t.to(dtype);
}

template <typename T>
void TensorToRows(const at::Tensor& t, T* out) {
  const at::Tensor c = t.to(ScalarTypeOf<T>()).contiguous();
  std::memcpy(out, c.data_ptr<T>(), sizeof(T) * c.numel());
}

template <typename T>
bool MakeBatchTensors(const TransitionBatch<T>& b, int batch_size, int state_dim, int action_dim,
                      bool need_next, at::ScalarType dtype, BatchTensors* out, std::string* message) {
  if (b.size != batch_size) {
    throw core::InputError("learner update: batch of " + std::to_string(b.size) + " transitions, expected " +
                           std::to_string(batch_size) + " (batch_size)");
  }
  if (!b.states || !b.pre_actions || !b.rewards) {
    throw core::InputError("learner update: states, pre_actions and rewards are required");
  }
  if (need_next && (!b.next_states || !b.dones)) {
    throw core::InputError("learner update: next_states and dones are required when gamma > 0");
  }
  const int64_t n = b.size;
  struct Part {
    const char* name;
    const T* data;
    int64_t count;
  };
  const Part parts[] = {{"states", b.states, n * state_dim},
                        {"pre_actions", b.pre_actions, n * action_dim},
                        {"rewards", b.rewards, n},
                        {"next_states", need_next ? b.next_states : nullptr, n * state_dim},
                        {"dones", need_next ? b.dones : nullptr, n}};
  for (const Part& p : parts) {
    if (p.data && !Finite(p.data, p.count)) {
      *message = std::string("NaN or Inf in the batch's ") + p.name;
      return false;
    }
  }
  out->states = RowsToTensor(b.states, b.size, state_dim, dtype);
  out->pre_actions = RowsToTensor(b.pre_actions, b.size, action_dim, dtype);
  out->rewards = RowsToTensor(b.rewards, b.size, 1, dtype);
  if (need_next) {
    out->next_states = RowsToTensor(b.next_states, b.size, state_dim, dtype);
    out->dones = RowsToTensor(b.dones, b.size, 1, dtype);
  }
  return true;
}

template at::Tensor RowsToTensor<float>(const float*, int, int, at::ScalarType);
template at::Tensor RowsToTensor<double>(const double*, int, int, at::ScalarType);
template void TensorToRows<float>(const at::Tensor&, float*);
template void TensorToRows<double>(const at::Tensor&, double*);
template bool MakeBatchTensors<float>(const TransitionBatch<float>&, int, int, int, bool, at::ScalarType,
                                      BatchTensors*, std::string*);
template bool MakeBatchTensors<double>(const TransitionBatch<double>&, int, int, int, bool, at::ScalarType,
                                       BatchTensors*, std::string*);

at::Tensor ActWith(const nets::Mlp& actor, const ActorHead& head, int action_dim, const at::Tensor& s,
                   bool deterministic, at::Generator& gen) {
  at::NoGradGuard no_grad;
  const at::Tensor out = actor.Forward(s);
  const auto topt = at::TensorOptions().dtype(out.scalar_type());
  if (head.kind == ActorHead::Kind::kSquashedGaussian) {
    if (deterministic) return at::tanh(nets::SplitGaussian(out, head.log_std_min, head.log_std_max).mean);
    return nets::SampleSquashedFused(out, at::randn({s.size(0), action_dim}, gen, topt), head.log_std_min,
                                     head.log_std_max)
        .action;
  }
  at::Tensor a = at::tanh(out);
  if (!deterministic && head.exploration_noise > 0.0) {
    a = at::clamp(a + head.exploration_noise * at::randn({s.size(0), action_dim}, gen, topt), -1.0, 1.0);
  }
  return a;
}

void WriteSignature(torch::serialize::OutputArchive& archive, const std::string& signature) {
  archive.write("signature", c10::IValue(signature));
}

void CheckSignature(torch::serialize::InputArchive& archive, const std::string& expected) {
  c10::IValue v;
  if (!archive.try_read("signature", v) || !v.isString()) {
    throw core::InputError("learner state has no signature (not a vvc learner state)");
  }
  const std::string got = v.toStringRef();
  if (got != expected) {
    throw core::InputError("learner state is for '" + got + "', this learner is '" + expected + "'");
  }
}

std::string ArchiveToBytes(torch::serialize::OutputArchive& archive) {
  std::ostringstream out;
  archive.save_to(out);
  return out.str();
}

void ArchiveFromBytes(const std::string& bytes, torch::serialize::InputArchive* archive) {
  try {
    archive->load_from(bytes.data(), bytes.size());
  } catch (const c10::Error& e) {
    throw core::InputError(std::string("learner state is not a readable torch archive: ") +
                           e.what_without_backtrace());
  }
}

void SaveGenerator(torch::serialize::OutputArchive& archive, const std::string& key, at::Generator gen) {
  std::lock_guard<std::mutex> lock(gen.mutex());
  archive.write(key, gen.get_state());
}

void LoadGenerator(torch::serialize::InputArchive& archive, const std::string& key, at::Generator& gen) {
  at::Tensor state;
  if (!archive.try_read(key, state)) throw core::InputError("learner state: missing '" + key + "'");
  std::lock_guard<std::mutex> lock(gen.mutex());
  try {
    gen.set_state(state);
  } catch (const c10::Error& e) {
    throw core::InputError("learner state: bad generator state '" + key + "': " + e.what_without_backtrace());
  }
}

void SaveInt(torch::serialize::OutputArchive& archive, const std::string& key, std::int64_t value) {
  archive.write(key, at::full({1}, value, at::kLong));
}

std::int64_t LoadInt(torch::serialize::InputArchive& archive, const std::string& key) {
  at::Tensor t;
  if (!archive.try_read(key, t) || t.numel() != 1)
    throw core::InputError("learner state: missing '" + key + "'");
  return t.item<int64_t>();
}

std::string LearnerSignature(const std::string& name, int state_dim, int action_dim,
                             const std::vector<int>& actor_hidden, const std::vector<int>& critic_hidden,
                             Precision precision, bool targets) {
  return name + " state_dim=" + std::to_string(state_dim) + " action_dim=" + std::to_string(action_dim) +
         " actor_hidden=" + HiddenString(actor_hidden) + " critic_hidden=" + HiddenString(critic_hidden) +
         " precision=" + PrecisionName(precision) + " targets=" + (targets ? "yes" : "no");
}

std::string SaveLearnerState(const std::string& signature, const StateParts& parts, std::int64_t updates) {
  torch::serialize::OutputArchive archive;
  WriteSignature(archive, signature);
  for (const auto& [prefix, tensors] : parts.tensors) nets::SaveTensors(archive, prefix, tensors);
  for (const auto& [prefix, opt] : parts.optimizers) opt->Save(archive, prefix);
  SaveGenerator(archive, "generator", parts.generator);
  SaveInt(archive, "updates", updates);
  return ArchiveToBytes(archive);
}

std::int64_t LoadLearnerState(const std::string& bytes, const std::string& signature,
                              const StateParts& parts) {
  torch::serialize::InputArchive archive;
  ArchiveFromBytes(bytes, &archive);
  CheckSignature(archive, signature);
  try {
    for (const auto& [prefix, tensors] : parts.tensors) nets::LoadTensors(archive, prefix, tensors);
    for (const auto& [prefix, opt] : parts.optimizers) opt->Load(archive, prefix);
    at::Generator gen = parts.generator;  // a handle: sets the learner's generator
    LoadGenerator(archive, "generator", gen);
    return LoadInt(archive, "updates");
  } catch (const c10::Error& e) {
    throw core::InputError(std::string("learner state: ") + e.what_without_backtrace());
  }
}

bool StepOrFail(nets::Adam& opt, const std::vector<at::Tensor>& grads, const char* what, UpdateStats* stats) {
  switch (opt.Step(grads)) {
    case nets::StepResult::kOk:
      return true;
    case nets::StepResult::kNonFiniteGradient:
      stats->status = UpdateStatus::kNonFiniteGradient;
      stats->message = std::string("NaN or Inf in the ") + what + " gradient; step not applied";
      return false;
    case nets::StepResult::kNonFiniteParameter:
      stats->status = UpdateStatus::kNonFiniteParameter;
      stats->message = std::string("a ") + what + " parameter became NaN or Inf";
      return false;
  }
  return false;
}

}  // namespace vvc::agents::detail
