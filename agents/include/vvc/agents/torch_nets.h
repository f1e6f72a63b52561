// LibTorch building blocks of the learners: the MLP, the tanh-squashed
// Gaussian, the SAC/TD3 losses and a fused Adam. Public so tests can check
// each piece (gradients, densities) in double precision on tiny networks; the
// trainer needs only learner.h. Everything here runs on the CPU.
#pragma once

#include <ATen/ATen.h>

#include <cstdint>
#include <string>
#include <vector>

#include "vvc/agents/linear.h"

namespace torch::serialize {
class InputArchive;
class OutputArchive;
}  // namespace torch::serialize

namespace vvc::agents::nets {

// Fully connected network: Linear-ReLU-...-Linear (ReLU after every hidden
// layer, none after the output). Weights are [out, in] as in torch.nn.Linear,
// initialised like it (uniform +-1/sqrt(in) for weights and biases) from the
// given generator. Parameters require grad. `gemm` picks the library of the
// layers' matrix products (linear.h); Clone copies it.
struct Mlp {
  std::vector<at::Tensor> weights;
  std::vector<at::Tensor> biases;
  Gemm gemm = Gemm::kBlas;

  static Mlp Create(int in, const std::vector<int>& hidden, int out, at::ScalarType dtype,
                    at::Generator& gen);
  int in_features() const { return static_cast<int>(weights.front().size(1)); }
  int out_features() const { return static_cast<int>(weights.back().size(0)); }
  at::Tensor Forward(const at::Tensor& x) const;  // x: [batch, in] -> [batch, out]
  std::vector<at::Tensor> Parameters() const;     // w0, b0, w1, b1, ...
  Mlp Clone() const;                              // deep copy of the values, same requires_grad
  // Polyak averaging target <- (1 - tau) target + tau source (no grad).
  void PolyakFrom(const Mlp& source, double tau);
};

// log(1 - tanh(u)^2) computed as 2 (log 2 - u - softplus(-2u)): exact algebra,
// finite for any finite u (the naive form is -inf for |u| > ~9 in float).
at::Tensor LogOneMinusTanhSquared(const at::Tensor& u);

// Log density of a = tanh(u), u ~ N(mean, exp(log_std)^2), per row (summed
// over the last dimension): sum_i [log N(u_i; mean_i, std_i) - log(1 - tanh(u_i)^2)].
at::Tensor TanhGaussianLogProb(const at::Tensor& u, const at::Tensor& mean, const at::Tensor& log_std);

// The SAC actor's head: the network's output [batch, 2A] split into the mean
// (first A columns) and the log std (last A, clamped to [log_std_min, log_std_max]).
struct GaussianHead {
  at::Tensor mean;
  at::Tensor log_std;
};
GaussianHead SplitGaussian(const at::Tensor& actor_out, double log_std_min, double log_std_max);

// Reparameterised sample a = tanh(mean + std * eps) and its log density,
// composed of tensor operations: the reference the learners' fused head
// (SampleSquashedFused, below) is tested against.
struct SquashedSample {
  at::Tensor action;    // [batch, A]
  at::Tensor log_prob;  // [batch]
};
SquashedSample SampleSquashed(const GaussianHead& head, const at::Tensor& eps);

// SplitGaussian then SampleSquashed as one autograd node: the same values
// (to float rounding) and gradients in actor_out, with the backward written
// out (du = da (1 - a^2) + dlogp 2a; dmean = du; dlog_std = (du std eps -
// dlogp) where the clamp is inactive), so the update's head costs two passes
// over [batch, A] instead of ~20 small operations each way. The learners'
// one implementation of the head: the actor loss, acting and the gamma > 0
// target all use it. actor_out:
// [batch, 2A] float32 or float64; eps [batch, A] a constant.
SquashedSample SampleSquashedFused(const at::Tensor& actor_out, const at::Tensor& eps, double log_std_min,
                                   double log_std_max);

// Critic input: [states, pre_actions] concatenated along columns.
at::Tensor CriticInput(const at::Tensor& states, const at::Tensor& pre_actions);

// Mean squared error of q [batch, 1] against the target y [batch, 1].
at::Tensor CriticLoss(const at::Tensor& q, const at::Tensor& y);

// SAC actor loss (negated paper eq. loss_actor, minimised):
//   mean(alpha * log pi(a~|s) - min(Q1(s, a~), Q2(s, a~))), a~ = tanh(mean + std eps).
// log_prob_out receives log pi(a~|s) [batch] (attached to the graph).
at::Tensor SacActorLoss(const Mlp& actor, const Mlp& q1, const Mlp& q2, const at::Tensor& states,
                        const at::Tensor& eps, double alpha, double log_std_min, double log_std_max,
                        at::Tensor* log_prob_out);

// Temperature loss (paper eq. entropy_adjust): mean(-alpha (log pi + target_entropy)),
// alpha = exp(log_alpha), log pi treated as a constant.
at::Tensor TemperatureLoss(const at::Tensor& log_alpha, const at::Tensor& log_prob, double target_entropy);

// d TemperatureLoss / d log_alpha in closed form: -alpha (mean_log_prob +
// target_entropy), alpha = exp(log_alpha); what the update steps with.
double TemperatureGradient(double log_alpha, double mean_log_prob, double target_entropy);

// TD3 actor loss: -mean(Q1(s, tanh(actor(s)))).
at::Tensor Td3ActorLoss(const Mlp& actor, const Mlp& q1, const at::Tensor& states);

// Adam as torch.optim.Adam (no weight decay, no amsgrad), one fused loop per
// parameter: m = b1 m + (1-b1) g; v = b2 v + (1-b2) g^2;
// p -= lr/(1-b1^t) * m / (sqrt(v)/sqrt(1-b2^t) + eps).
struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};
enum class StepResult {
  kOk,
  kNonFiniteGradient,   // nothing was changed
  kNonFiniteParameter,  // the step was applied and produced a NaN/Inf parameter
};
class Adam {
 public:
  // The parameters must be contiguous; moments start at zero.
  Adam(std::vector<at::Tensor> params, AdamOptions options);
  // Applies one step with these gradients (one per parameter, same shapes).
  StepResult Step(const std::vector<at::Tensor>& grads);
  std::int64_t steps() const { return step_; }
  void Save(torch::serialize::OutputArchive& archive, const std::string& prefix) const;
  void Load(torch::serialize::InputArchive& archive, const std::string& prefix);

 private:
  std::vector<at::Tensor> params_, m_, v_;
  AdamOptions options_;
  std::int64_t step_ = 0;
};

// True when every element of every tensor is finite.
bool AllFinite(const std::vector<at::Tensor>& tensors);

// Archive helpers: write under `prefix + i`; read back checking shape and
// dtype (core::InputError naming the key on mismatch), copying into `into`.
void SaveTensors(torch::serialize::OutputArchive& archive, const std::string& prefix,
                 const std::vector<at::Tensor>& tensors);
void LoadTensors(torch::serialize::InputArchive& archive, const std::string& prefix,
                 const std::vector<at::Tensor>& into);

}  // namespace vvc::agents::nets
