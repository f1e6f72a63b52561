#include "learner_common.h"

#include <ATen/CPUGeneratorImpl.h>
#include <c10/util/Exception.h>
#include <torch/csrc/autograd/autograd.h>
#include <torch/serialize/archive.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <type_traits>

#include "vvc/core/error.h"

namespace vvc::agents {
std::string GemmCheckMessage() { return nets::CheckOneDnn().message; }
}  // namespace vvc::agents

namespace vvc::agents::detail {
namespace {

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

// The GEMM library for a learner's networks (GemmBackend's rules);
// core::InputError when kOneDnn cannot be had.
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
// Wraps n rows of d values (no copy) and converts to dtype.
template <typename T>
at::Tensor RowsToTensor(const T* data, int n, int d, at::ScalarType dtype) {
  at::Tensor t = at::from_blob(const_cast<T*>(data), {n, d}, at::TensorOptions().dtype(ScalarTypeOf<T>()));
  return t.scalar_type() == dtype ? t : t.to(dtype);
}

// Copies a [n, d] tensor into a row-major array.
template <typename T>
void TensorToRows(const at::Tensor& t, T* out) {
  const at::Tensor c = t.to(ScalarTypeOf<T>()).contiguous();
  std::memcpy(out, c.data_ptr<T>(), sizeof(T) * c.numel());
}

// The batch as tensors (BatchTensors). Throws core::InputError for a wrong
// size or a missing array; returns false (and fills `message`) when the
// batch holds NaN/Inf.
template <typename T>
bool MakeBatchTensors(const TransitionBatch<T>& b, const LearnerOptions& o, at::ScalarType dtype,
                      BatchTensors* out, std::string* message) {
  const int batch_size = o.batch_size, state_dim = o.state_dim, action_dim = o.action_dim;
  const bool need_next = o.gamma > 0.0;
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

// Learner-state archives: a signature string written first and compared on
// load (core::InputError naming both on mismatch), then the tensors.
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

// "<name> state_dim=.. action_dim=.. actor_hidden=.. critic_hidden=..
// precision=.. targets=yes|no": what a saved learner state must match. Part
// of every checkpoint: changing it makes existing checkpoints unreadable.
std::string LearnerSignature(const std::string& name, const LearnerOptions& o) {
  return name + " state_dim=" + std::to_string(o.state_dim) + " action_dim=" + std::to_string(o.action_dim) +
         " actor_hidden=" + HiddenString(o.actor_hidden) + " critic_hidden=" + HiddenString(o.critic_hidden) +
         " precision=" + PrecisionName(o.precision) + " targets=" + (o.gamma > 0.0 ? "yes" : "no");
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

// Loads into `parts` and returns the update count. core::InputError for
// another learner's state (signature), missing keys or wrong shapes.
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

}  // namespace

bool ResolvedGemmIsOneDnn(GemmBackend requested, Precision precision) {
  return ResolveGemm(requested, precision) == nets::Gemm::kOneDnn;
}

bool Fail(UpdateStatus status, std::string message, UpdateStats* stats) {
  stats->status = status;
  stats->message = std::move(message);
  return false;
}

bool StepOrFail(nets::Adam& opt, const std::vector<at::Tensor>& grads, const char* what, UpdateStats* stats) {
  switch (opt.Step(grads)) {
    case nets::StepResult::kOk:
      return true;
    case nets::StepResult::kNonFiniteGradient:
      return Fail(UpdateStatus::kNonFiniteGradient,
                  std::string("NaN or Inf in the ") + what + " gradient; step not applied", stats);
    case nets::StepResult::kNonFiniteParameter:
      return Fail(UpdateStatus::kNonFiniteParameter,
                  std::string("a ") + what + " parameter became NaN or Inf", stats);
  }
  return false;
}

ActorCriticLearner::ActorCriticLearner(const char* name, const LearnerOptions& options, int actor_outputs,
                                       bool actor_target)
    : o_(options),
      gen_(at::detail::createCPUGenerator(options.seed)),
      dtype_(ToScalarType(options.precision)),
      name_(name),
      actor_target_(actor_target),
      signature_(LearnerSignature(name, options)) {
  const int critic_in = o_.state_dim + o_.action_dim;
  actor_ = nets::Mlp::Create(o_.state_dim, o_.actor_hidden, actor_outputs, dtype_, gen_);
  q1_ = nets::Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
  q2_ = nets::Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
  gemm_ = ResolveGemm(o_.gemm, o_.precision);
  for (nets::Mlp* m : {&actor_, &q1_, &q2_}) m->gemm = gemm_;
  if (multi_period()) {
    if (actor_target_) actor_targ_ = actor_.Clone();
    q1_targ_ = q1_.Clone();
    q2_targ_ = q2_.Clone();
  }
  actor_opt_ = std::make_unique<nets::Adam>(actor_.Parameters(), Adam(o_.actor_lr));
  critic_params_ = q1_.Parameters();
  for (const at::Tensor& p : q2_.Parameters()) critic_params_.push_back(p);
  critic_opt_ = std::make_unique<nets::Adam>(critic_params_, Adam(o_.critic_lr));
}

template <typename T>
void ActorCriticLearner::ActImpl(int n, const T* states, bool deterministic, T* pre_actions) {
  if (n <= 0) return;
  const at::Tensor s = RowsToTensor(states, n, o_.state_dim, dtype_);
  at::NoGradGuard no_grad;
  TensorToRows(ActHead(s, deterministic), pre_actions);
}

void ActorCriticLearner::Act(int n, const float* states, bool deterministic, float* pre_actions) {
  ActImpl(n, states, deterministic, pre_actions);
}
void ActorCriticLearner::Act(int n, const double* states, bool deterministic, double* pre_actions) {
  ActImpl(n, states, deterministic, pre_actions);
}

UpdateStats ActorCriticLearner::Update(const TransitionBatch<float>& batch) { return UpdateImpl(batch); }
UpdateStats ActorCriticLearner::Update(const TransitionBatch<double>& batch) { return UpdateImpl(batch); }

template <typename T>
UpdateStats ActorCriticLearner::UpdateImpl(const TransitionBatch<T>& batch) {
  const auto t0 = std::chrono::steady_clock::now();
  UpdateStats stats;
  BatchTensors b;
  std::string message;
  if (!MakeBatchTensors(batch, o_, dtype_, &b, &message)) {
    Fail(UpdateStatus::kNonFiniteInput, std::move(message), &stats);
  } else {
    ++updates_;
    at::Tensor y = b.rewards;
    if (multi_period()) {
      at::NoGradGuard no_grad;
      y = CriticTarget(b);
    }
    if (CriticStep(b, y, &stats)) ActorStep(b, &stats);
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

bool ActorCriticLearner::CriticStep(const BatchTensors& b, const at::Tensor& y, UpdateStats* stats) {
  const at::Tensor sa = nets::CriticInput(b.states, b.pre_actions);
  const at::Tensor q1 = q1_.Forward(sa);
  const at::Tensor q2 = q2_.Forward(sa);
  const at::Tensor critic_loss = nets::CriticLoss(q1, y) + nets::CriticLoss(q2, y);
  stats->critic_loss = 0.5 * critic_loss.item<double>();
  stats->q_mean = q1.mean().item<double>();
  if (!std::isfinite(stats->critic_loss)) {
    return Fail(UpdateStatus::kNonFiniteLoss, "critic loss is " + std::to_string(stats->critic_loss), stats);
  }
  return StepOrFail(*critic_opt_, torch::autograd::grad({critic_loss}, critic_params_), "critic", stats);
}

bool ActorCriticLearner::StepActor(const at::Tensor& loss, UpdateStats* stats) {
  stats->actor_loss = loss.item<double>();
  if (!std::isfinite(stats->actor_loss)) {
    return Fail(UpdateStatus::kNonFiniteLoss, "actor loss is " + std::to_string(stats->actor_loss), stats);
  }
  if (!StepOrFail(*actor_opt_, torch::autograd::grad({loss}, actor_.Parameters()), "actor", stats)) {
    return false;
  }
  stats->actor_updated = true;
  return true;
}

at::Tensor ActorCriticLearner::Noise(std::int64_t rows) {
  return at::randn({rows, o_.action_dim}, gen_, at::TensorOptions().dtype(dtype_));
}

void ActorCriticLearner::UpdateTargets() {
  if (!multi_period()) return;
  if (actor_target_) actor_targ_.PolyakFrom(actor_, o_.tau);
  q1_targ_.PolyakFrom(q1_, o_.tau);
  q2_targ_.PolyakFrom(q2_, o_.tau);
}

StateParts ActorCriticLearner::Parts() const {
  StateParts p;
  p.tensors = {{"actor/", actor_.Parameters()}, {"q1/", q1_.Parameters()}, {"q2/", q2_.Parameters()}};
  if (multi_period()) {
    if (actor_target_) p.tensors.push_back({"actor_targ/", actor_targ_.Parameters()});
    p.tensors.push_back({"q1_targ/", q1_targ_.Parameters()});
    p.tensors.push_back({"q2_targ/", q2_targ_.Parameters()});
  }
  p.optimizers = {{"adam_actor/", actor_opt_.get()}, {"adam_critic/", critic_opt_.get()}};
  p.generator = gen_;
  AddStateParts(&p);
  return p;
}

std::string ActorCriticLearner::SaveState() const { return SaveLearnerState(signature_, Parts(), updates_); }

void ActorCriticLearner::LoadState(const std::string& bytes) {
  updates_ = LoadLearnerState(bytes, signature_, Parts());
}

void ActorCriticLearner::ExportPolicy(const std::string& path, const ActionMap& map,
                                      const StateTransform& transform, const std::string& identity) const {
  ExportTanhPolicy(path, actor_, o_.action_dim, map, transform, name_, identity);
}

}  // namespace vvc::agents::detail
