// TD3 learner (learner.h) on the actor-critic skeleton (learner_common.h):
// deterministic tanh actor, target policy smoothing and delayed actor
// updates. With gamma = 0 the critics regress the immediate reward
// (single-period form) and no target networks exist.
#include <ATen/ATen.h>

#include <memory>

#include "learner_common.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"

namespace vvc::agents {
namespace {

class Td3 final : public detail::ActorCriticLearner {
 public:
  explicit Td3(const Td3Options& options)
      : ActorCriticLearner("td3", detail::Validated(options), /*actor_outputs=*/options.action_dim,
                           /*actor_target=*/true),
        td3_(options) {}

 private:
  at::Tensor ActHead(const at::Tensor& s, bool deterministic) override {
    at::Tensor a = at::tanh(actor_.Forward(s));
    if (!deterministic && td3_.exploration_noise > 0.0) {
      a = at::clamp(a + td3_.exploration_noise * Noise(s.size(0)), -1.0, 1.0);
    }
    return a;
  }

  at::Tensor CriticTarget(const detail::BatchTensors& b) override {
    const at::Tensor noise =
        at::clamp(td3_.target_noise * Noise(o_.batch_size), -td3_.target_noise_clip, td3_.target_noise_clip);
    const at::Tensor next_a = at::clamp(at::tanh(actor_targ_.Forward(b.next_states)) + noise, -1.0, 1.0);
    const at::Tensor sa = nets::CriticInput(b.next_states, next_a);
    const at::Tensor q_targ = at::minimum(q1_targ_.Forward(sa), q2_targ_.Forward(sa));
    return b.rewards + o_.gamma * (1.0 - b.dones) * q_targ;
  }

  // Every policy_delay-th update: the actor, then the targets.
  bool ActorStep(const detail::BatchTensors& b, UpdateStats* stats) override {
    if (update_count() % td3_.policy_delay != 0) return true;
    if (!StepActor(nets::Td3ActorLoss(actor_, q1_, b.states), stats)) return false;
    UpdateTargets();
    return true;
  }

  void AddStateParts(detail::StateParts*) const override {}  // no state beyond the skeleton's

  const Td3Options td3_;  // its own fields; the shared ones are the skeleton's o_
};

}  // namespace

std::unique_ptr<Learner> MakeTd3(const Td3Options& options) { return std::make_unique<Td3>(options); }

}  // namespace vvc::agents
