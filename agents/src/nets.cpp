// LibTorch building blocks (torch_nets.h) and the process-wide thread setting.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <malloc.h>
#include <torch/csrc/autograd/custom_function.h>
#include <torch/serialize/archive.h>

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "vvc/agents/learner.h"
#include "vvc/agents/torch_nets.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

namespace vvc::agents {

void SetComputeThreads(int threads) {
  if (threads < 1) throw core::InputError("compute threads must be >= 1, got " + std::to_string(threads));
  at::set_num_threads(threads);
  core::SetBlasThreads(1);
  // glibc serves blocks above M_MMAP_THRESHOLD (128 KiB at first) with fresh
  // mmaps and returns heap tops above M_TRIM_THRESHOLD to the kernel, so every
  // 256 KiB activation of an update page-faulted on first touch: twice the
  // update's time. Keep such blocks in the heap and the heap in the process.
  static const bool malloc_tuned = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }();
  (void)malloc_tuned;
}

namespace nets {

Mlp Mlp::Create(int in, const std::vector<int>& hidden, int out, at::ScalarType dtype, at::Generator& gen) {
  Mlp mlp;
  std::vector<int> sizes;
  sizes.push_back(in);
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(out);
  const auto options = at::TensorOptions().dtype(dtype);
  for (size_t i = 0; i + 1 < sizes.size(); ++i) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(sizes[i]));
    at::Tensor w = at::empty({sizes[i + 1], sizes[i]}, options);
    at::Tensor b = at::empty({sizes[i + 1]}, options);
    w.uniform_(-bound, bound, gen);
    b.uniform_(-bound, bound, gen);
    mlp.weights.push_back(w.requires_grad_(true));
    mlp.biases.push_back(b.requires_grad_(true));
  }
  return mlp;
}

at::Tensor Mlp::Forward(const at::Tensor& x) const {
  at::Tensor h = x;
  const size_t n = weights.size();
  for (size_t i = 0; i < n; ++i) h = Linear(h, weights[i], biases[i], /*relu=*/i + 1 < n, gemm);
  return h;
}

std::vector<at::Tensor> Mlp::Parameters() const {
  std::vector<at::Tensor> p;
  for (size_t i = 0; i < weights.size(); ++i) {
    p.push_back(weights[i]);
    p.push_back(biases[i]);
  }
  return p;
}

Mlp Mlp::Clone() const {
  Mlp c;
  c.gemm = gemm;
  for (size_t i = 0; i < weights.size(); ++i) {
    c.weights.push_back(weights[i].detach().clone().requires_grad_(weights[i].requires_grad()));
    c.biases.push_back(biases[i].detach().clone().requires_grad_(biases[i].requires_grad()));
  }
  return c;
}

void Mlp::PolyakFrom(const Mlp& source, double tau) {
  at::NoGradGuard no_grad;
  const std::vector<at::Tensor> dst = Parameters(), src = source.Parameters();
  for (size_t i = 0; i < dst.size(); ++i) dst[i].mul_(1.0 - tau).add_(src[i], tau);
}

at::Tensor LogOneMinusTanhSquared(const at::Tensor& u) {
  return 2.0 * (std::log(2.0) - u - at::softplus(-2.0 * u));
}

namespace {
const double kHalfLog2Pi = 0.5 * std::log(2.0 * M_PI);
}  // namespace

at::Tensor TanhGaussianLogProb(const at::Tensor& u, const at::Tensor& mean, const at::Tensor& log_std) {
  const at::Tensor z = (u - mean) * at::exp(-log_std);
  const at::Tensor log_normal = -0.5 * z * z - log_std - kHalfLog2Pi;
  return (log_normal - LogOneMinusTanhSquared(u)).sum(-1);
}

GaussianHead SplitGaussian(const at::Tensor& actor_out, double log_std_min, double log_std_max) {
  const int64_t a = actor_out.size(1) / 2;
  GaussianHead h;
  h.mean = actor_out.narrow(1, 0, a);
  h.log_std = at::clamp(actor_out.narrow(1, a, a), log_std_min, log_std_max);
  return h;
}

SquashedSample SampleSquashed(const GaussianHead& head, const at::Tensor& eps) {
  // u = mean + std * eps; log N(u; mean, std) = -eps^2/2 - log std - log(2 pi)/2
  // (eps is the standardised u, a constant of the parameters).
  const at::Tensor u = head.mean + at::exp(head.log_std) * eps;
  SquashedSample s;
  s.action = at::tanh(u);
  s.log_prob = (-0.5 * eps * eps - head.log_std - kHalfLog2Pi - LogOneMinusTanhSquared(u)).sum(-1);
  return s;
}

namespace {

// Forward of the fused head for one dtype: action, log_prob, and what the
// backward needs (std, the clamp's pass-through mask).
template <typename T>
void SquashedForward(const T* out, const T* eps, int64_t batch, int64_t a_dim, T lo, T hi, T* action,
                     T* log_prob, T* std_dev, uint8_t* pass) {
  const T half_log_2pi = static_cast<T>(kHalfLog2Pi);
  const T log2 = static_cast<T>(std::log(2.0));
  for (int64_t r = 0; r < batch; ++r) {
    T sum = 0;
    for (int64_t j = 0; j < a_dim; ++j) {
      const int64_t i = r * a_dim + j;
      const T mean = out[r * 2 * a_dim + j];
      const T raw = out[r * 2 * a_dim + a_dim + j];
      const T ls = raw < lo ? lo : (raw > hi ? hi : raw);
      pass[i] = raw >= lo && raw <= hi;  // torch's clamp passes the gradient at the bounds too
      const T s = std::exp(ls);
      const T u = mean + s * eps[i];
      std_dev[i] = s;
      action[i] = std::tanh(u);
      // log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), softplus(x) = log1p(exp(x)) stably.
      const T x = -2 * u;
      const T softplus = x > 0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
      const T log_jac = 2 * (log2 - u - softplus);
      sum += -T(0.5) * eps[i] * eps[i] - ls - half_log_2pi - log_jac;
    }
    log_prob[r] = sum;
  }
}

template <typename T>
void SquashedBackward(const T* g_action, const T* g_log_prob, const T* action, const T* std_dev, const T* eps,
                      const uint8_t* pass, int64_t batch, int64_t a_dim, T* g_out) {
  for (int64_t r = 0; r < batch; ++r) {
    const T glp = g_log_prob ? g_log_prob[r] : T(0);
    for (int64_t j = 0; j < a_dim; ++j) {
      const int64_t i = r * a_dim + j;
      const T a = action[i];
      const T ga = g_action ? g_action[i] : T(0);
      // d log_prob / du = -d log(1 - tanh^2 u)/du = 2 tanh(u).
      const T gu = ga * (1 - a * a) + glp * 2 * a;
      g_out[r * 2 * a_dim + j] = gu;
      g_out[r * 2 * a_dim + a_dim + j] = pass[i] ? gu * std_dev[i] * eps[i] - glp : T(0);
    }
  }
}

struct SquashedGaussianFunction : public torch::autograd::Function<SquashedGaussianFunction> {
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, const at::Tensor& out,
                                                const at::Tensor& eps, double lo, double hi) {
    const at::Tensor o = out.contiguous();
    const at::Tensor e = eps.to(o.scalar_type()).contiguous();
    const int64_t batch = o.size(0), a_dim = o.size(1) / 2;
    at::Tensor action = at::empty({batch, a_dim}, o.options());
    at::Tensor log_prob = at::empty({batch}, o.options());
    at::Tensor std_dev = at::empty({batch, a_dim}, o.options());
    at::Tensor pass = at::empty({batch, a_dim}, o.options().dtype(at::kByte));
    AT_DISPATCH_FLOATING_TYPES(o.scalar_type(), "SquashedForward", [&] {
      SquashedForward<scalar_t>(o.data_ptr<scalar_t>(), e.data_ptr<scalar_t>(), batch, a_dim,
                                static_cast<scalar_t>(lo), static_cast<scalar_t>(hi),
                                action.data_ptr<scalar_t>(), log_prob.data_ptr<scalar_t>(),
                                std_dev.data_ptr<scalar_t>(), pass.data_ptr<uint8_t>());
    });
    ctx->save_for_backward({action, std_dev, e, pass});
    return {action, log_prob};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list saved = ctx->get_saved_variables();
    const at::Tensor& action = saved[0];
    const int64_t batch = action.size(0), a_dim = action.size(1);
    const at::Tensor ga = grads[0].defined() ? grads[0].contiguous() : at::Tensor();
    const at::Tensor glp = grads[1].defined() ? grads[1].contiguous() : at::Tensor();
    at::Tensor g_out = at::empty({batch, 2 * a_dim}, action.options());
    AT_DISPATCH_FLOATING_TYPES(action.scalar_type(), "SquashedBackward", [&] {
      SquashedBackward<scalar_t>(ga.defined() ? ga.data_ptr<scalar_t>() : nullptr,
                                 glp.defined() ? glp.data_ptr<scalar_t>() : nullptr,
                                 action.data_ptr<scalar_t>(), saved[1].data_ptr<scalar_t>(),
                                 saved[2].data_ptr<scalar_t>(), saved[3].data_ptr<uint8_t>(), batch, a_dim,
                                 g_out.data_ptr<scalar_t>());
    });
    return {g_out, at::Tensor(), at::Tensor(), at::Tensor()};
  }
};

}  // namespace

SquashedSample SampleSquashedFused(const at::Tensor& actor_out, const at::Tensor& eps, double log_std_min,
                                   double log_std_max) {
  const torch::autograd::variable_list r =
      SquashedGaussianFunction::apply(actor_out, eps, log_std_min, log_std_max);
  SquashedSample s;
  s.action = r[0];
  s.log_prob = r[1];
  return s;
}

double TemperatureGradient(double log_alpha, double mean_log_prob, double target_entropy) {
  return -std::exp(log_alpha) * (mean_log_prob + target_entropy);
}

at::Tensor CriticInput(const at::Tensor& states, const at::Tensor& pre_actions) {
  return at::cat({states, pre_actions}, 1);
}

at::Tensor CriticLoss(const at::Tensor& q, const at::Tensor& y) { return (q - y).pow(2).mean(); }

at::Tensor SacActorLoss(const Mlp& actor, const Mlp& q1, const Mlp& q2, const at::Tensor& states,
                        const at::Tensor& eps, double alpha, double log_std_min, double log_std_max,
                        at::Tensor* log_prob_out) {
  const SquashedSample sample = SampleSquashedFused(actor.Forward(states), eps, log_std_min, log_std_max);
  const at::Tensor sa = CriticInput(states, sample.action);
  const at::Tensor q = at::minimum(q1.Forward(sa), q2.Forward(sa)).squeeze(1);
  if (log_prob_out) *log_prob_out = sample.log_prob;
  return (alpha * sample.log_prob - q).mean();
}

at::Tensor TemperatureLoss(const at::Tensor& log_alpha, const at::Tensor& log_prob, double target_entropy) {
  return (-at::exp(log_alpha) * (log_prob.detach() + target_entropy)).mean();
}

at::Tensor Td3ActorLoss(const Mlp& actor, const Mlp& q1, const at::Tensor& states) {
  const at::Tensor a = at::tanh(actor.Forward(states));
  return -q1.Forward(CriticInput(states, a)).mean();
}

namespace {

#define VVC_FINITE_KERNEL(NAME, T)                                                               \
  __attribute__((target_clones("avx512f", "avx2", "default"))) int NAME(const T* x, int64_t n) { \
    const T max = std::numeric_limits<T>::max();                                                 \
    int bad = 0;                                                                                 \
    for (int64_t i = 0; i < n; ++i) bad |= !(std::fabs(x[i]) <= max);                            \
    return bad;                                                                                  \
  }
VVC_FINITE_KERNEL(NonFiniteF32, float)
VVC_FINITE_KERNEL(NonFiniteF64, double)
#undef VVC_FINITE_KERNEL

bool FiniteData(const float* x, int64_t n) { return NonFiniteF32(x, n) == 0; }
bool FiniteData(const double* x, int64_t n) { return NonFiniteF64(x, n) == 0; }

bool FiniteTensor(const at::Tensor& t) {
  const at::Tensor c = t.contiguous();
  if (c.scalar_type() == at::kFloat) return FiniteData(c.data_ptr<float>(), c.numel());
  if (c.scalar_type() == at::kDouble) return FiniteData(c.data_ptr<double>(), c.numel());
  return at::isfinite(c).all().item<bool>();
}

// One Adam step on contiguous arrays; returns false when a new value is not
// finite. The per-element operations (IEEE mul, add, sqrt, div; no FMA: the
// file is built with -ffp-contract=off, as AVX-512 brings FMA with it) are
// the same in every clone, so the AVX-512, AVX2 and baseline builds give
// identical bits. The loop is bound by its divider (two divisions and a
// square root per element): 16 lanes at a time take a third less time than 8.
#define VVC_ADAM_KERNEL(NAME, T)                                                                         \
  __attribute__((target_clones("avx512f", "avx2", "default"))) int NAME(                                 \
      T* p, const T* g, T* m, T* v, int64_t n, T b1, T b2, T c1, T c2, T step_size, T sqrt_bc2, T eps) { \
    const T max = std::numeric_limits<T>::max();                                                         \
    int bad = 0;                                                                                         \
    for (int64_t i = 0; i < n; ++i) {                                                                    \
      const T gi = g[i];                                                                                 \
      const T mi = b1 * m[i] + c1 * gi;                                                                  \
      const T vi = b2 * v[i] + c2 * (gi * gi);                                                           \
      const T pi = p[i] - step_size * (mi / (std::sqrt(vi) / sqrt_bc2 + eps));                           \
      m[i] = mi;                                                                                         \
      v[i] = vi;                                                                                         \
      p[i] = pi;                                                                                         \
      bad |= !(std::fabs(pi) <= max);                                                                    \
    }                                                                                                    \
    return bad;                                                                                          \
  }
VVC_ADAM_KERNEL(AdamKernelF32, float)
VVC_ADAM_KERNEL(AdamKernelF64, double)
#undef VVC_ADAM_KERNEL

template <typename T>
bool AdamKernel(T* p, const T* g, T* m, T* v, int64_t n, const AdamOptions& o, std::int64_t step) {
  const double bc1 = 1.0 - std::pow(o.beta1, static_cast<double>(step));
  const double bc2 = 1.0 - std::pow(o.beta2, static_cast<double>(step));
  const T b1 = static_cast<T>(o.beta1), b2 = static_cast<T>(o.beta2);
  const T c1 = static_cast<T>(1.0 - o.beta1), c2 = static_cast<T>(1.0 - o.beta2);
  const T step_size = static_cast<T>(o.lr / bc1);
  const T sqrt_bc2 = static_cast<T>(std::sqrt(bc2));
  const T eps = static_cast<T>(o.eps);
  int bad = 0;
  if constexpr (std::is_same<T, float>::value) {
    bad = AdamKernelF32(p, g, m, v, n, b1, b2, c1, c2, step_size, sqrt_bc2, eps);
  } else {
    bad = AdamKernelF64(p, g, m, v, n, b1, b2, c1, c2, step_size, sqrt_bc2, eps);
  }
  return bad == 0;
}

}  // namespace

bool AllFinite(const std::vector<at::Tensor>& tensors) {
  for (const at::Tensor& t : tensors) {
    if (!FiniteTensor(t)) return false;
  }
  return true;
}

Adam::Adam(std::vector<at::Tensor> params, AdamOptions options)
    : params_(std::move(params)), options_(options) {
  for (const at::Tensor& p : params_) {
    m_.push_back(at::zeros_like(p, at::MemoryFormat::Contiguous).detach());
    v_.push_back(at::zeros_like(p, at::MemoryFormat::Contiguous).detach());
  }
}

StepResult Adam::Step(const std::vector<at::Tensor>& grads) {
  if (grads.size() != params_.size()) {
    throw core::InputError("Adam: " + std::to_string(grads.size()) + " gradients for " +
                           std::to_string(params_.size()) + " parameters");
  }
  std::vector<at::Tensor> g(grads.size());
  for (size_t i = 0; i < grads.size(); ++i) g[i] = grads[i].contiguous();
  if (!AllFinite(g)) return StepResult::kNonFiniteGradient;
  ++step_;
  bool finite = true;
  at::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    at::Tensor& p = params_[i];
    const int64_t n = p.numel();
    if (p.scalar_type() == at::kFloat) {
      finite &= AdamKernel(p.data_ptr<float>(), g[i].data_ptr<float>(), m_[i].data_ptr<float>(),
                           v_[i].data_ptr<float>(), n, options_, step_);
    } else {
      finite &= AdamKernel(p.data_ptr<double>(), g[i].data_ptr<double>(), m_[i].data_ptr<double>(),
                           v_[i].data_ptr<double>(), n, options_, step_);
    }
  }
  return finite ? StepResult::kOk : StepResult::kNonFiniteParameter;
}

void Adam::Save(torch::serialize::OutputArchive& archive, const std::string& prefix) const {
  SaveTensors(archive, prefix + "m", m_);
  SaveTensors(archive, prefix + "v", v_);
  archive.write(prefix + "step", at::full({1}, step_, at::kLong));
}

void Adam::Load(torch::serialize::InputArchive& archive, const std::string& prefix) {
  LoadTensors(archive, prefix + "m", m_);
  LoadTensors(archive, prefix + "v", v_);
  at::Tensor step;
  archive.read(prefix + "step", step);
  step_ = step.item<int64_t>();
}

void SaveTensors(torch::serialize::OutputArchive& archive, const std::string& prefix,
                 const std::vector<at::Tensor>& tensors) {
  for (size_t i = 0; i < tensors.size(); ++i) archive.write(prefix + std::to_string(i), tensors[i].detach());
}

void LoadTensors(torch::serialize::InputArchive& archive, const std::string& prefix,
                 const std::vector<at::Tensor>& into) {
  at::NoGradGuard no_grad;
  for (size_t i = 0; i < into.size(); ++i) {
    const std::string key = prefix + std::to_string(i);
    at::Tensor t;
    if (!archive.try_read(key, t)) throw core::InputError("learner state: missing tensor '" + key + "'");
    if (t.sizes() != into[i].sizes() || t.scalar_type() != into[i].scalar_type()) {
      throw core::InputError("learner state: tensor '" + key + "' has shape " + c10::str(t.sizes()) + " " +
                             c10::toString(t.scalar_type()) + ", expected " + c10::str(into[i].sizes()) +
                             " " + c10::toString(into[i].scalar_type()));
    }
    into[i].detach().copy_(t);
  }
}

}  // namespace nets
}  // namespace vvc::agents
