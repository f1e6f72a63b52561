// Soft actor-critic learner (learner.h) on the actor-critic skeleton
// (learner_common.h): the tanh-squashed Gaussian head, the soft clipped
// double-Q target and the actor and temperature steps.
#include <ATen/ATen.h>

#include <cmath>
#include <memory>
#include <vector>

#include "learner_common.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents {
namespace {

class Sac final : public detail::ActorCriticLearner {
 public:
  explicit Sac(const SacOptions& options)
      : ActorCriticLearner("sac", detail::Validated(options), /*actor_outputs=*/2 * options.action_dim,
                           /*actor_target=*/false),
        sac_(options),
        target_entropy_(options.target_entropy ? *options.target_entropy
                                               : -static_cast<double>(options.action_dim)) {
    log_alpha_ = at::full({1}, std::log(sac_.initial_alpha), at::TensorOptions().dtype(at::kDouble))
                     .requires_grad_(true);
    alpha_opt_ = std::make_unique<nets::Adam>(std::vector<at::Tensor>{log_alpha_}, Adam(sac_.alpha_lr));
  }

 private:
  double Alpha() const { return std::exp(log_alpha_.item<double>()); }

  at::Tensor ActHead(const at::Tensor& s, bool deterministic) override {
    const at::Tensor out = actor_.Forward(s);
    if (deterministic) return at::tanh(nets::SplitGaussian(out, sac_.log_std_min, sac_.log_std_max).mean);
    return nets::SampleSquashedFused(out, Noise(s.size(0)), sac_.log_std_min, sac_.log_std_max).action;
  }

  at::Tensor CriticTarget(const detail::BatchTensors& b) override {
    const nets::SquashedSample next = nets::SampleSquashedFused(
        actor_.Forward(b.next_states), Noise(o_.batch_size), sac_.log_std_min, sac_.log_std_max);
    const at::Tensor sa = nets::CriticInput(b.next_states, next.action);
    const at::Tensor q_targ = at::minimum(q1_targ_.Forward(sa), q2_targ_.Forward(sa));
    return b.rewards + o_.gamma * (1.0 - b.dones) * (q_targ - Alpha() * next.log_prob.unsqueeze(1));
  }

  // The actor (gradients reach the actor only; the critics are not changed),
  // then the temperature, then the targets.
  bool ActorStep(const detail::BatchTensors& b, UpdateStats* stats) override {
    at::Tensor log_prob;
    const at::Tensor eps = Noise(o_.batch_size);
    const at::Tensor actor_loss = nets::SacActorLoss(actor_, q1_, q2_, b.states, eps, Alpha(),
                                                     sac_.log_std_min, sac_.log_std_max, &log_prob);
    const double mean_log_prob = log_prob.detach().to(at::kDouble).mean().item<double>();
    stats->entropy = -mean_log_prob;
    if (!StepActor(actor_loss, stats)) return false;
    if (sac_.learn_alpha) {
      // The gradient of nets::TemperatureLoss in closed form (no graph for a scalar).
      const double g = nets::TemperatureGradient(log_alpha_.item<double>(), mean_log_prob, target_entropy_);
      const std::vector<at::Tensor> alpha_grads = {at::full({1}, g, at::TensorOptions().dtype(at::kDouble))};
      if (!detail::StepOrFail(*alpha_opt_, alpha_grads, "temperature", stats)) return false;
    }
    stats->alpha = Alpha();
    UpdateTargets();
    return true;
  }

  void AddStateParts(detail::StateParts* parts) const override {
    parts->tensors.push_back({"log_alpha/", {log_alpha_}});
    parts->optimizers.push_back({"adam_alpha/", alpha_opt_.get()});
  }

  const SacOptions sac_;  // its own fields; the shared ones are the skeleton's o_
  const double target_entropy_;
  at::Tensor log_alpha_;
  std::unique_ptr<nets::Adam> alpha_opt_;
};

}  // namespace

std::unique_ptr<Learner> MakeSac(const SacOptions& options) { return std::make_unique<Sac>(options); }

}  // namespace vvc::agents
