// Soft actor-critic learner (learner.h).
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

class Sac final : public Learner {
 public:
  explicit Sac(const SacOptions& options) : o_(options), gen_(at::detail::createCPUGenerator(options.seed)) {
    o_.Validate();
    SetComputeThreads(o_.threads);
    dtype_ = detail::ToScalarType(o_.precision);
    signature_ = MakeSignature();
    head_ = MakeHead();
    target_entropy_ = o_.target_entropy ? *o_.target_entropy : -static_cast<double>(o_.action_dim);
    const int critic_in = o_.state_dim + o_.action_dim;
    actor_ = Mlp::Create(o_.state_dim, o_.actor_hidden, 2 * o_.action_dim, dtype_, gen_);
    q1_ = Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
    q2_ = Mlp::Create(critic_in, o_.critic_hidden, 1, dtype_, gen_);
    gemm_ = detail::ResolveGemm(o_.gemm, o_.precision);
    for (Mlp* m : {&actor_, &q1_, &q2_}) m->gemm = gemm_;
    if (o_.gamma > 0.0) {
      q1_targ_ = q1_.Clone();
      q2_targ_ = q2_.Clone();
    }
    log_alpha_ = at::full({1}, std::log(o_.initial_alpha), at::TensorOptions().dtype(at::kDouble))
                     .requires_grad_(true);
    actor_opt_ = std::make_unique<nets::Adam>(actor_.Parameters(), Adam(o_.actor_lr));
    critic_params_ = q1_.Parameters();
    for (const at::Tensor& p : q2_.Parameters()) critic_params_.push_back(p);
    critic_opt_ = std::make_unique<nets::Adam>(critic_params_, Adam(o_.critic_lr));
    alpha_opt_ = std::make_unique<nets::Adam>(std::vector<at::Tensor>{log_alpha_}, Adam(o_.alpha_lr));
  }

  const char* name() const override { return "sac"; }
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
    detail::ExportTanhPolicy(path, actor_, o_.action_dim, map, transform, "sac");
  }

 private:
  const std::string& Signature() const { return signature_; }

  nets::AdamOptions Adam(double lr) const { return {lr, o_.adam_beta1, o_.adam_beta2, o_.adam_eps}; }

  std::string MakeSignature() const {
    return detail::LearnerSignature("sac", o_.state_dim, o_.action_dim, o_.actor_hidden, o_.critic_hidden,
                                    o_.precision, o_.gamma > 0.0);
  }

  // Everything SaveState writes (learner_common.h).
  detail::StateParts StateParts() const {
    detail::StateParts p;
    p.tensors = {{"actor/", actor_.Parameters()}, {"q1/", q1_.Parameters()}, {"q2/", q2_.Parameters()}};
    if (o_.gamma > 0.0) {
      p.tensors.push_back({"q1_targ/", q1_targ_.Parameters()});
      p.tensors.push_back({"q2_targ/", q2_targ_.Parameters()});
    }
    p.tensors.push_back({"log_alpha/", {log_alpha_}});
    p.optimizers = {{"adam_actor/", actor_opt_.get()},
                    {"adam_critic/", critic_opt_.get()},
                    {"adam_alpha/", alpha_opt_.get()}};
    p.generator = gen_;
    return p;
  }

  detail::ActorHead MakeHead() const {
    detail::ActorHead c;
    c.kind = detail::ActorHead::Kind::kSquashedGaussian;
    c.log_std_min = o_.log_std_min;
    c.log_std_max = o_.log_std_max;
    return c;
  }

  double Alpha() const { return std::exp(log_alpha_.item<double>()); }

  template <typename T>
  void ActImpl(int n, const T* states, bool deterministic, T* pre_actions) {
    if (n <= 0) return;
    const at::Tensor s = detail::RowsToTensor(states, n, o_.state_dim, dtype_);
    detail::TensorToRows(detail::ActWith(actor_, head_, o_.action_dim, s, deterministic, gen_), pre_actions);
  }

  UpdateStats Fail(UpdateStats stats, UpdateStatus status, const std::string& message,
                   std::chrono::steady_clock::time_point t0) {
    stats.status = status;
    stats.message = message;
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
  }

  template <typename T>
  UpdateStats UpdateImpl(const TransitionBatch<T>& batch) {
    const auto t0 = std::chrono::steady_clock::now();
    UpdateStats stats;
    detail::BatchTensors b;
    std::string message;
    const bool multi_period = o_.gamma > 0.0;
    if (!detail::MakeBatchTensors(batch, o_.batch_size, o_.state_dim, o_.action_dim, multi_period, dtype_, &b,
                                  &message)) {
      return Fail(stats, UpdateStatus::kNonFiniteInput, message, t0);
    }
    ++updates_;
    const double alpha = Alpha();
    const auto topt = at::TensorOptions().dtype(dtype_);
    const int64_t n = o_.batch_size;

    // Critic target: r (single period) or the clipped double-Q soft target.
    at::Tensor y;
    if (!multi_period) {
      y = b.rewards;
    } else {
      at::NoGradGuard no_grad;
      const nets::SquashedSample next =
          nets::SampleSquashedFused(actor_.Forward(b.next_states), at::randn({n, o_.action_dim}, gen_, topt),
                                    o_.log_std_min, o_.log_std_max);
      const at::Tensor sa = nets::CriticInput(b.next_states, next.action);
      const at::Tensor q_targ = at::minimum(q1_targ_.Forward(sa), q2_targ_.Forward(sa));
      y = b.rewards + o_.gamma * (1.0 - b.dones) * (q_targ - alpha * next.log_prob.unsqueeze(1));
    }

    // Critics.
    const at::Tensor sa = nets::CriticInput(b.states, b.pre_actions);
    const at::Tensor q1 = q1_.Forward(sa);
    const at::Tensor q2 = q2_.Forward(sa);
    const at::Tensor loss1 = nets::CriticLoss(q1, y);
    const at::Tensor loss2 = nets::CriticLoss(q2, y);
    const at::Tensor critic_loss = loss1 + loss2;
    stats.critic_loss = 0.5 * critic_loss.item<double>();
    stats.q_mean = q1.mean().item<double>();
    if (!std::isfinite(stats.critic_loss)) {
      return Fail(stats, UpdateStatus::kNonFiniteLoss, "critic loss is " + std::to_string(stats.critic_loss),
                  t0);
    }
    const std::vector<at::Tensor> critic_grads = torch::autograd::grad({critic_loss}, critic_params_);
    if (!detail::StepOrFail(*critic_opt_, critic_grads, "critic", &stats)) {
      return Fail(stats, stats.status, stats.message, t0);
    }

    // Actor (gradients reach the actor only; the critics are not changed).
    at::Tensor log_prob;
    const at::Tensor eps = at::randn({n, o_.action_dim}, gen_, topt);
    const at::Tensor actor_loss =
        nets::SacActorLoss(actor_, q1_, q2_, b.states, eps, alpha, o_.log_std_min, o_.log_std_max, &log_prob);
    stats.actor_loss = actor_loss.item<double>();
    const double mean_log_prob = log_prob.detach().to(at::kDouble).mean().item<double>();
    stats.entropy = -mean_log_prob;
    if (!std::isfinite(stats.actor_loss)) {
      return Fail(stats, UpdateStatus::kNonFiniteLoss, "actor loss is " + std::to_string(stats.actor_loss),
                  t0);
    }
    const std::vector<at::Tensor> actor_grads = torch::autograd::grad({actor_loss}, actor_.Parameters());
    if (!detail::StepOrFail(*actor_opt_, actor_grads, "actor", &stats))
      return Fail(stats, stats.status, stats.message, t0);
    stats.actor_updated = true;

    // Temperature.
    if (o_.learn_alpha) {
      // The gradient of nets::TemperatureLoss in closed form (no graph for a scalar).
      const double g = nets::TemperatureGradient(log_alpha_.item<double>(), mean_log_prob, target_entropy_);
      const std::vector<at::Tensor> alpha_grads = {at::full({1}, g, at::TensorOptions().dtype(at::kDouble))};
      if (!detail::StepOrFail(*alpha_opt_, alpha_grads, "temperature", &stats)) {
        return Fail(stats, stats.status, stats.message, t0);
      }
    }
    stats.alpha = Alpha();

    if (multi_period) {
      q1_targ_.PolyakFrom(q1_, o_.tau);
      q2_targ_.PolyakFrom(q2_, o_.tau);
    }
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
  }

  SacOptions o_;
  at::Generator gen_;
  at::ScalarType dtype_ = at::kFloat;
  nets::Gemm gemm_ = nets::Gemm::kBlas;
  double target_entropy_ = 0.0;
  Mlp actor_, q1_, q2_, q1_targ_, q2_targ_;
  std::vector<at::Tensor> critic_params_;
  at::Tensor log_alpha_;
  std::unique_ptr<nets::Adam> actor_opt_, critic_opt_, alpha_opt_;
  std::int64_t updates_ = 0;
  std::string signature_;
  detail::ActorHead head_;
};

}  // namespace

std::unique_ptr<Learner> MakeSac(const SacOptions& options) { return std::make_unique<Sac>(options); }

}  // namespace vvc::agents
