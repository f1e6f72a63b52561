// TD3 learner (learner.h): deterministic tanh actor, twin critics with clipped
// double-Q, target policy smoothing and delayed actor updates. With gamma = 0
// the critics regress the immediate reward (single-period form) and no target
// networks exist.
#include <ATen/ATen.h>
#include <ATen/CPUGeneratorImpl.h>
#include <torch/csrc/autograd/autograd.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "learner_common.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents {
namespace {

using nets::Mlp;

class Td3 final : public Learner {
 public:
  explicit Td3(const Td3Options& options) : o_(options), gen_(at::detail::createCPUGenerator(options.seed)) {
    o_.Validate();
    SetComputeThreads(o_.threads);
    dtype_ = detail::ToScalarType(o_.precision);
    signature_ = MakeSignature();
    head_ = MakeHead();
    const int critic_in = o_.state_dim + o_.action_dim;
    actor_ = Mlp::Create(o_.state_dim, o_.actor_hidden, o_.action_dim, dtype_, gen_);
    q1_ = Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
    q2_ = Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
    gemm_ = detail::ResolveGemm(o_.gemm, o_.precision);
    for (Mlp* m : {&actor_, &q1_, &q2_}) m->gemm = gemm_;
    if (o_.gamma > 0.0) {
      actor_targ_ = actor_.Clone();
      q1_targ_ = q1_.Clone();
      q2_targ_ = q2_.Clone();
    }
    actor_opt_ = std::make_unique<nets::Adam>(actor_.Parameters(), Adam(o_.actor_lr));
    critic_params_ = q1_.Parameters();
    for (const at::Tensor& p : q2_.Parameters()) critic_params_.push_back(p);
    critic_opt_ = std::make_unique<nets::Adam>(critic_params_, Adam(o_.critic_lr));
  }

  const char* name() const override { return "td3"; }
  int state_dim() const override { return o_.state_dim; }
  int action_dim() const override { return o_.action_dim; }
  int batch_size() const override { return o_.batch_size; }
  const char* gemm() const override { return nets::ToString(gemm_); }
  std::int64_t update_count() const override { return updates_; }

  void Act(int n, const float* states, bool deterministic, float* pre_actions) override {
    ActImpl(n, states, deterministic, pre_actions);
  }
  void Act(int n, const double* states, bool deterministic, double* pre_actions) override {
    ActImpl(n, states, deterministic, pre_actions);
  }
  UpdateStats Update(const TransitionBatch<float>& batch) override { return UpdateImpl(batch); }
  UpdateStats Update(const TransitionBatch<double>& batch) override { return UpdateImpl(batch); }

  std::string SaveState() const override {
    return detail::SaveLearnerState(Signature(), StateParts(), updates_);
  }
  void LoadState(const std::string& bytes) override {
    updates_ = detail::LoadLearnerState(bytes, Signature(), StateParts());
  }

  void ExportPolicy(const std::string& path, const ActionMap& map,
                    const StateTransform& transform) const override {
    detail::ExportTanhPolicy(path, actor_, o_.action_dim, map, transform, "td3");
  }

 private:
  const std::string& Signature() const { return signature_; }

  nets::AdamOptions Adam(double lr) const { return {lr, o_.adam_beta1, o_.adam_beta2, o_.adam_eps}; }

  std::string MakeSignature() const {
    return detail::LearnerSignature("td3", o_.state_dim, o_.action_dim, o_.actor_hidden, o_.critic_hidden,
                                    o_.precision, o_.gamma > 0.0);
  }

  // Everything SaveState writes (learner_common.h).
  detail::StateParts StateParts() const {
    detail::StateParts p;
    p.tensors = {{"actor/", actor_.Parameters()}, {"q1/", q1_.Parameters()}, {"q2/", q2_.Parameters()}};
    if (o_.gamma > 0.0) {
      p.tensors.push_back({"actor_targ/", actor_targ_.Parameters()});
      p.tensors.push_back({"q1_targ/", q1_targ_.Parameters()});
      p.tensors.push_back({"q2_targ/", q2_targ_.Parameters()});
    }
    p.optimizers = {{"adam_actor/", actor_opt_.get()}, {"adam_critic/", critic_opt_.get()}};
    p.generator = gen_;
    return p;
  }

  detail::ActorHead MakeHead() const {
    detail::ActorHead c;
    c.kind = detail::ActorHead::Kind::kDeterministic;
    c.exploration_noise = o_.exploration_noise;
    return c;
  }

  template <typename T>
  void ActImpl(int n, const T* states, bool deterministic, T* pre_actions) {
    if (n <= 0) return;
    const at::Tensor s = detail::RowsToTensor(states, n, o_.state_dim, dtype_);
    detail::TensorToRows(detail::ActWith(actor_, head_, o_.action_dim, s, deterministic, gen_), pre_actions);
  }

  static UpdateStats Finish(UpdateStats stats, std::chrono::steady_clock::time_point t0) {
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
  }

  template <typename T>
  UpdateStats UpdateImpl(const TransitionBatch<T>& batch) {
    const auto t0 = std::chrono::steady_clock::now();
    UpdateStats stats;
    detail::BatchTensors b;
    const bool multi_period = o_.gamma > 0.0;
    if (!detail::MakeBatchTensors(batch, o_.batch_size, o_.state_dim, o_.action_dim, multi_period, dtype_, &b,
                                  &stats.message)) {
      stats.status = UpdateStatus::kNonFiniteInput;
      return Finish(stats, t0);
    }
    ++updates_;
    const int64_t n = o_.batch_size;

    at::Tensor y;
    if (!multi_period) {
      y = b.rewards;
    } else {
      at::NoGradGuard no_grad;
      const at::Tensor noise =
          at::clamp(o_.target_noise * at::randn({n, o_.action_dim}, gen_, at::TensorOptions().dtype(dtype_)),
                    -o_.target_noise_clip, o_.target_noise_clip);
      const at::Tensor next_a = at::clamp(at::tanh(actor_targ_.Forward(b.next_states)) + noise, -1.0, 1.0);
      const at::Tensor sa = nets::CriticInput(b.next_states, next_a);
      const at::Tensor q_targ = at::minimum(q1_targ_.Forward(sa), q2_targ_.Forward(sa));
      y = b.rewards + o_.gamma * (1.0 - b.dones) * q_targ;
    }

    const at::Tensor sa = nets::CriticInput(b.states, b.pre_actions);
    const at::Tensor q1 = q1_.Forward(sa);
    const at::Tensor q2 = q2_.Forward(sa);
    const at::Tensor critic_loss = nets::CriticLoss(q1, y) + nets::CriticLoss(q2, y);
    stats.critic_loss = 0.5 * critic_loss.item<double>();
    stats.q_mean = q1.mean().item<double>();
    if (!std::isfinite(stats.critic_loss)) {
      stats.status = UpdateStatus::kNonFiniteLoss;
      stats.message = "critic loss is " + std::to_string(stats.critic_loss);
      return Finish(stats, t0);
    }
    if (!detail::StepOrFail(*critic_opt_, torch::autograd::grad({critic_loss}, critic_params_), "critic",
                            &stats)) {
      return Finish(stats, t0);
    }

    if (updates_ % o_.policy_delay == 0) {
      const at::Tensor actor_loss = nets::Td3ActorLoss(actor_, q1_, b.states);
      stats.actor_loss = actor_loss.item<double>();
      if (!std::isfinite(stats.actor_loss)) {
        stats.status = UpdateStatus::kNonFiniteLoss;
        stats.message = "actor loss is " + std::to_string(stats.actor_loss);
        return Finish(stats, t0);
      }
      if (!detail::StepOrFail(*actor_opt_, torch::autograd::grad({actor_loss}, actor_.Parameters()), "actor",
                              &stats)) {
        return Finish(stats, t0);
      }
      stats.actor_updated = true;
      if (multi_period) {
        actor_targ_.PolyakFrom(actor_, o_.tau);
        q1_targ_.PolyakFrom(q1_, o_.tau);
        q2_targ_.PolyakFrom(q2_, o_.tau);
      }
    }
    return Finish(stats, t0);
  }

  Td3Options o_;
  at::Generator gen_;
  at::ScalarType dtype_ = at::kFloat;
  nets::Gemm gemm_ = nets::Gemm::kBlas;
  Mlp actor_, q1_, q2_, actor_targ_, q1_targ_, q2_targ_;
  std::vector<at::Tensor> critic_params_;
  std::unique_ptr<nets::Adam> actor_opt_, critic_opt_;
  std::int64_t updates_ = 0;
  std::string signature_;
  detail::ActorHead head_;
};

}  // namespace

std::unique_ptr<Learner> MakeTd3(const Td3Options& options) { return std::make_unique<Td3>(options); }

}  // namespace vvc::agents
