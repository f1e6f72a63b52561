// LibTorch building blocks in double precision: the tanh-Gaussian density
// against a numerical density, the losses' autograd gradients against central
// finite differences and closed forms, Adam against its closed form.
#include <ATen/ATen.h>
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>
#include <torch/csrc/autograd/autograd.h>
#include <torch/serialize/archive.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "vvc/agents/torch_nets.h"
#include "vvc/core/error.h"

namespace vvc::agents::nets {
namespace {

const auto kF64 = at::TensorOptions().dtype(at::kDouble);

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Density of a = tanh(u), u ~ N(mean, std^2), from our log-probability.
double Density(double a, double mean, double log_std) {
  const at::Tensor u = at::full({1, 1}, std::atanh(a), kF64);
  return std::exp(
      TanhGaussianLogProb(u, at::full({1, 1}, mean, kF64), at::full({1, 1}, log_std, kF64)).item<double>());
}

// Composite Simpson rule of our density over [lo, hi] in a.
double IntegrateDensity(double lo, double hi, double mean, double log_std, int intervals = 2000) {
  const double h = (hi - lo) / intervals;
  double s = Density(lo, mean, log_std) + Density(hi, mean, log_std);
  for (int i = 1; i < intervals; ++i) s += (i % 2 ? 4.0 : 2.0) * Density(lo + i * h, mean, log_std);
  return s * h / 3.0;
}

TEST(TanhGaussian, StableLogOneMinusTanhSquared) {
  const at::Tensor u = at::linspace(-5.0, 5.0, 101, kF64);
  const at::Tensor naive = at::log(1.0 - at::tanh(u).pow(2));
  EXPECT_LT((LogOneMinusTanhSquared(u) - naive).abs().max().item<double>(), 1e-10);
  // Far in the tails the naive form is -inf; sech^2 u = 4 / (e^u + e^-u)^2 ~ 4 e^{-2|u|}.
  for (double x : {-40.0, 25.0, 60.0}) {
    const double v = LogOneMinusTanhSquared(at::full({1}, x, kF64)).item<double>();
    EXPECT_NEAR(v, std::log(4.0) - 2.0 * std::abs(x), 1e-8) << x;
    const float f = LogOneMinusTanhSquared(at::full({1}, static_cast<float>(x))).item<float>();
    EXPECT_TRUE(std::isfinite(f));
  }
}

TEST(TanhGaussian, DensityMatchesChangeOfVariables) {
  // P(lo < a < hi) = Phi((atanh(hi) - mean)/std) - Phi((atanh(lo) - mean)/std).
  for (const auto& [mean, log_std] :
       std::vector<std::pair<double, double>>{{0.3, -0.2}, {-1.2, 0.4}, {0.0, -1.5}}) {
    const double std_dev = std::exp(log_std);
    for (int bin = 0; bin < 19; ++bin) {
      const double lo = -0.95 + 0.1 * bin, hi = lo + 0.1;
      const double exact =
          NormalCdf((std::atanh(hi) - mean) / std_dev) - NormalCdf((std::atanh(lo) - mean) / std_dev);
      EXPECT_NEAR(IntegrateDensity(lo, hi, mean, log_std, 200), exact, 1e-9) << mean << " " << lo;
    }
  }
}

TEST(TanhGaussian, DensityMatchesMonteCarloHistogram) {
  const double mean = 0.4, log_std = 0.1;
  constexpr int kSamples = 400000, kBins = 20;
  at::Generator gen = at::detail::createCPUGenerator(17);
  const at::Tensor eps = at::randn({kSamples, 1}, gen, kF64);
  GaussianHead head{at::full({kSamples, 1}, mean, kF64), at::full({kSamples, 1}, log_std, kF64)};
  const at::Tensor a = SampleSquashed(head, eps).action.flatten();
  const double* x = a.data_ptr<double>();
  std::vector<int> counts(kBins, 0);
  for (int i = 0; i < kSamples; ++i)
    counts[std::min(kBins - 1, static_cast<int>((x[i] + 1.0) / 2.0 * kBins))]++;
  for (int b = 0; b < kBins; ++b) {
    const double lo = -1.0 + 2.0 * b / kBins, hi = lo + 2.0 / kBins;
    const double p =
        IntegrateDensity(std::max(lo, -1.0 + 1e-12), std::min(hi, 1.0 - 1e-12), mean, log_std, 400);
    const double sigma = std::sqrt(p * (1.0 - p) / kSamples);
    EXPECT_NEAR(static_cast<double>(counts[b]) / kSamples, p, 5.0 * sigma + 1e-6) << "bin " << b;
  }
}

TEST(TanhGaussian, SampleLogProbIsTheDensityOfTheSample) {
  at::Generator gen = at::detail::createCPUGenerator(3);
  const at::Tensor mean = at::randn({6, 3}, gen, kF64);
  const at::Tensor log_std = at::randn({6, 3}, gen, kF64) * 0.5;
  const at::Tensor eps = at::randn({6, 3}, gen, kF64);
  const SquashedSample s = SampleSquashed({mean, log_std}, eps);
  const at::Tensor u = mean + at::exp(log_std) * eps;
  EXPECT_LT((s.log_prob - TanhGaussianLogProb(u, mean, log_std)).abs().max().item<double>(), 1e-12);
  EXPECT_LT((s.action - at::tanh(u)).abs().max().item<double>(), 1e-15);
  EXPECT_EQ(s.log_prob.dim(), 1);
}

TEST(TanhGaussian, LogStdIsClamped) {
  const at::Tensor out = at::tensor({0.1, -0.2, -30.0, 5.0}, kF64).reshape({1, 4});
  const GaussianHead h = SplitGaussian(out, -20.0, 2.0);
  EXPECT_DOUBLE_EQ(h.mean[0][0].item<double>(), 0.1);
  EXPECT_DOUBLE_EQ(h.mean[0][1].item<double>(), -0.2);
  EXPECT_DOUBLE_EQ(h.log_std[0][0].item<double>(), -20.0);
  EXPECT_DOUBLE_EQ(h.log_std[0][1].item<double>(), 2.0);
}

// Central finite differences of `loss` with respect to every element of
// every parameter, compared with autograd.
void ExpectGradientsMatch(const std::function<at::Tensor()>& loss, const std::vector<at::Tensor>& params,
                          double tolerance) {
  const std::vector<at::Tensor> grads = torch::autograd::grad({loss()}, params);
  const double h = 1e-6;
  for (size_t k = 0; k < params.size(); ++k) {
    at::Tensor p = params[k];
    double* x = p.data_ptr<double>();
    const double* g = grads[k].contiguous().data_ptr<double>();
    for (int64_t i = 0; i < p.numel(); ++i) {
      const double keep = x[i];
      double plus, minus;
      {
        at::NoGradGuard no_grad;
        x[i] = keep + h;
        plus = loss().item<double>();
        x[i] = keep - h;
        minus = loss().item<double>();
        x[i] = keep;
      }
      const double fd = (plus - minus) / (2.0 * h);
      ASSERT_NEAR(g[i], fd, tolerance * (1.0 + std::abs(fd))) << "parameter " << k << " element " << i;
    }
  }
}

struct Tiny {
  at::Generator gen = at::detail::createCPUGenerator(21);
  Mlp actor = Mlp::Create(3, {5}, 4, at::kDouble, gen);  // 2 actions: mean and log std
  Mlp q1 = Mlp::Create(5, {6}, 1, at::kDouble, gen);
  Mlp q2 = Mlp::Create(5, {6}, 1, at::kDouble, gen);
  at::Tensor s = at::randn({7, 3}, gen, kF64);
  at::Tensor a = at::rand({7, 2}, gen, kF64) * 2.0 - 1.0;
  at::Tensor r = at::randn({7, 1}, gen, kF64);
  at::Tensor eps = at::randn({7, 2}, gen, kF64);
};

TEST(Gradients, CriticLossOfALinearCriticHasTheClosedForm) {
  // q = w . x + b with no hidden layer: dL/dw = 2/B sum (q - y) x, dL/db = 2/B sum (q - y).
  at::Generator gen = at::detail::createCPUGenerator(2);
  Mlp q = Mlp::Create(5, {}, 1, at::kDouble, gen);
  const at::Tensor x = at::randn({9, 5}, gen, kF64), y = at::randn({9, 1}, gen, kF64);
  const std::vector<at::Tensor> g = torch::autograd::grad({CriticLoss(q.Forward(x), y)}, q.Parameters());
  at::NoGradGuard no_grad;
  const at::Tensor residual = x.matmul(q.weights[0].t()) + q.biases[0] - y;  // [9, 1]
  const at::Tensor gw = 2.0 / 9.0 * residual.t().matmul(x);
  const at::Tensor gb = 2.0 / 9.0 * residual.sum(0);
  EXPECT_LT((g[0] - gw).abs().max().item<double>(), 1e-13);
  EXPECT_LT((g[1] - gb).abs().max().item<double>(), 1e-13);
}

TEST(Gradients, CriticLossMatchesFiniteDifferences) {
  Tiny t;
  const at::Tensor sa = CriticInput(t.s, t.a);
  std::vector<at::Tensor> params = t.q1.Parameters();
  for (const at::Tensor& p : t.q2.Parameters()) params.push_back(p);
  ExpectGradientsMatch([&] { return CriticLoss(t.q1.Forward(sa), t.r) + CriticLoss(t.q2.Forward(sa), t.r); },
                       params, 1e-7);
}

TEST(Gradients, SacActorLossMatchesFiniteDifferences) {
  Tiny t;
  ExpectGradientsMatch(
      [&] { return SacActorLoss(t.actor, t.q1, t.q2, t.s, t.eps, /*alpha=*/0.3, -20.0, 2.0, nullptr); },
      t.actor.Parameters(), 1e-7);
}

TEST(Gradients, SacActorLossValueByHand) {
  // The loss is mean(alpha log pi - min(Q1, Q2)) at a~ = tanh(mean + std eps).
  Tiny t;
  at::Tensor log_prob;
  const double loss =
      SacActorLoss(t.actor, t.q1, t.q2, t.s, t.eps, 0.3, -20.0, 2.0, &log_prob).item<double>();
  at::NoGradGuard no_grad;
  const at::Tensor out = t.actor.Forward(t.s);
  const at::Tensor mean = out.narrow(1, 0, 2), log_std = out.narrow(1, 2, 2).clamp(-20.0, 2.0);
  const at::Tensor u = mean + log_std.exp() * t.eps;
  const at::Tensor a = u.tanh();
  const at::Tensor lp = TanhGaussianLogProb(u, mean, log_std);
  const at::Tensor sa = at::cat({t.s, a}, 1);
  const at::Tensor q = at::minimum(t.q1.Forward(sa), t.q2.Forward(sa)).squeeze(1);
  EXPECT_NEAR(loss, (0.3 * lp - q).mean().item<double>(), 1e-12);
  EXPECT_LT((log_prob - lp).abs().max().item<double>(), 1e-12);
}

TEST(Gradients, TemperatureLossHasTheClosedForm) {
  // L = mean(-alpha (log pi + H)), alpha = exp(log alpha): dL/dlog alpha = -alpha mean(log pi + H).
  const at::Tensor log_alpha = at::full({1}, std::log(0.7), kF64).requires_grad_(true);
  const at::Tensor log_prob = at::tensor({-1.0, 0.5, 2.0, -3.5}, kF64);
  const double target_entropy = -2.0;
  const at::Tensor loss = TemperatureLoss(log_alpha, log_prob, target_entropy);
  const double mean_term = (-1.0 + 0.5 + 2.0 - 3.5) / 4.0 + target_entropy;
  EXPECT_NEAR(loss.item<double>(), -0.7 * mean_term, 1e-15);
  const at::Tensor g = torch::autograd::grad({loss}, {log_alpha})[0];
  EXPECT_NEAR(g.item<double>(), -0.7 * mean_term, 1e-15);
  ExpectGradientsMatch([&] { return TemperatureLoss(log_alpha, log_prob, target_entropy); }, {log_alpha},
                       1e-8);
}

TEST(Gradients, TemperatureGradientIsTheLossGradient) {
  const at::Tensor log_alpha = at::full({1}, std::log(0.7), kF64).requires_grad_(true);
  const at::Tensor log_prob = at::tensor({-1.0, 0.5, 2.0, -3.5}, kF64);
  const at::Tensor g = torch::autograd::grad({TemperatureLoss(log_alpha, log_prob, -2.0)}, {log_alpha})[0];
  EXPECT_NEAR(TemperatureGradient(std::log(0.7), log_prob.mean().item<double>(), -2.0), g.item<double>(),
              1e-15);
}

// The fused head against the composed one (SplitGaussian + SampleSquashed,
// themselves checked against densities above), with the log-std clamp active
// on some entries (beyond both bounds and at one bound exactly).
TEST(Gradients, FusedSquashedHeadEqualsTheComposedOne) {
  at::Generator gen = at::detail::createCPUGenerator(21);
  for (at::ScalarType dtype : {at::kDouble, at::kFloat}) {
    const auto opt = at::TensorOptions().dtype(dtype);
    at::Tensor out = at::randn({9, 6}, gen, opt) * 2.0;
    out[0][3] = -30.0;  // below log_std_min
    out[1][4] = 5.0;    // above log_std_max
    out[2][5] = 2.0;    // at log_std_max
    const at::Tensor eps = at::randn({9, 3}, gen, opt);
    const at::Tensor ga = at::randn({9, 3}, gen, opt), glp = at::randn({9}, gen, opt);
    const at::Tensor x1 = out.clone().requires_grad_(true), x2 = out.clone().requires_grad_(true);
    const SquashedSample fused = SampleSquashedFused(x1, eps, -20.0, 2.0);
    const SquashedSample composed = SampleSquashed(SplitGaussian(x2, -20.0, 2.0), eps);
    // (The composed backward differentiates softplus(-2u), the fused one uses
    // d log(1 - tanh^2 u)/du = -2 tanh u: equal up to rounding.)
    const double tol = dtype == at::kDouble ? 1e-10 : 1e-5;
    EXPECT_LT((fused.action - composed.action).abs().max().item<double>(), tol);
    EXPECT_LT(((fused.log_prob - composed.log_prob) / composed.log_prob.abs().clamp_min(1.0))
                  .abs()
                  .max()
                  .item<double>(),
              tol);
    const at::Tensor g1 =
        torch::autograd::grad({(fused.action * ga).sum() + (fused.log_prob * glp).sum()}, {x1})[0];
    const at::Tensor g2 =
        torch::autograd::grad({(composed.action * ga).sum() + (composed.log_prob * glp).sum()}, {x2})[0];
    EXPECT_LT((g1 - g2).abs().max().item<double>(), tol * g2.abs().max().item<double>()) << dtype;
    EXPECT_EQ(g1[0][3].item<double>(), 0.0);  // clamped: no gradient to the raw log std
    EXPECT_EQ(g1[1][4].item<double>(), 0.0);
    EXPECT_NE(g1[2][5].item<double>(), 0.0);  // at the bound the gradient passes, as torch's clamp
    // Only the log-probability asked for: the action's gradient is absent.
    const at::Tensor x3 = out.clone().requires_grad_(true);
    const at::Tensor g3 =
        torch::autograd::grad({SampleSquashedFused(x3, eps, -20.0, 2.0).log_prob.sum()}, {x3})[0];
    const at::Tensor x4 = out.clone().requires_grad_(true);
    const at::Tensor g4 =
        torch::autograd::grad({SampleSquashed(SplitGaussian(x4, -20.0, 2.0), eps).log_prob.sum()}, {x4})[0];
    EXPECT_LT((g3 - g4).abs().max().item<double>(), tol * (1.0 + g4.abs().max().item<double>()));
  }
}

TEST(Gradients, Td3ActorLossMatchesFiniteDifferences) {
  at::Generator gen = at::detail::createCPUGenerator(8);
  Mlp actor = Mlp::Create(3, {5}, 2, at::kDouble, gen);
  Mlp q1 = Mlp::Create(5, {6}, 1, at::kDouble, gen);
  const at::Tensor s = at::randn({7, 3}, gen, kF64);
  ExpectGradientsMatch([&] { return Td3ActorLoss(actor, q1, s); }, actor.Parameters(), 1e-7);
}

TEST(Adam, FirstTwoStepsMatchTheClosedForm) {
  const at::Tensor p = at::tensor({1.0, -2.0, 0.5}, kF64);
  const AdamOptions o{/*lr=*/0.1, /*beta1=*/0.9, /*beta2=*/0.999, /*eps=*/1e-8};
  Adam adam({p}, o);
  const double g1[3] = {0.5, -4.0, 0.0}, g2[3] = {-1.0, 2.0, 3.0};
  double expect[3] = {1.0, -2.0, 0.5};
  double m[3] = {0, 0, 0}, v[3] = {0, 0, 0};
  const double* gs[2] = {g1, g2};
  for (int t = 1; t <= 2; ++t) {
    ASSERT_EQ(adam.Step({at::tensor({gs[t - 1][0], gs[t - 1][1], gs[t - 1][2]}, kF64)}), StepResult::kOk);
    for (int i = 0; i < 3; ++i) {
      m[i] = o.beta1 * m[i] + (1 - o.beta1) * gs[t - 1][i];
      v[i] = o.beta2 * v[i] + (1 - o.beta2) * gs[t - 1][i] * gs[t - 1][i];
      const double m_hat = m[i] / (1 - std::pow(o.beta1, t));
      const double v_hat = v[i] / (1 - std::pow(o.beta2, t));
      expect[i] -= o.lr * m_hat / (std::sqrt(v_hat) + o.eps * 1.0);
      EXPECT_NEAR(p[i].item<double>(), expect[i], 1e-9) << "step " << t << " element " << i;
    }
  }
  // Step 1 is lr * sign(g) (the eps aside).
  EXPECT_EQ(adam.steps(), 2);
}

// The float32 kernel runs as whichever clone the CPU takes (AVX-512, AVX2 or
// the baseline); each must give the scalar IEEE formula's bits exactly (no
// FMA, no reassociation), or runs would differ between machine kinds. The
// reference below is compiled for the baseline ISA, which has no FMA.
TEST(Adam, Float32StepsGiveTheScalarFormulasBitsOnThisCpu) {
  const int64_t n = 1000 + 13;  // whole vectors of every width and a tail
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> p(n), m(n, 0.0f), v(n, 0.0f);
  for (float& x : p) x = normal(rng) * 1e-3f;  // about the size of a step: a step's last bit shows
  const at::Tensor pt = at::from_blob(p.data(), {n}, at::kFloat).clone();
  const AdamOptions o{/*lr=*/1e-2, /*beta1=*/0.9, /*beta2=*/0.999, /*eps=*/1e-8};
  Adam adam({pt}, o);
  for (int t = 1; t <= 3; ++t) {
    std::vector<float> g(n);
    for (float& x : g) x = normal(rng) * 1e-2f;
    ASSERT_EQ(adam.Step({at::from_blob(g.data(), {n}, at::kFloat).clone()}), StepResult::kOk);
    const float b1 = static_cast<float>(o.beta1), b2 = static_cast<float>(o.beta2);
    const float c1 = static_cast<float>(1.0 - o.beta1), c2 = static_cast<float>(1.0 - o.beta2);
    const float step_size = static_cast<float>(o.lr / (1.0 - std::pow(o.beta1, t)));
    const float sqrt_bc2 = static_cast<float>(std::sqrt(1.0 - std::pow(o.beta2, t)));
    const float eps = static_cast<float>(o.eps);
    for (int64_t i = 0; i < n; ++i) {
      m[i] = b1 * m[i] + c1 * g[i];
      v[i] = b2 * v[i] + c2 * (g[i] * g[i]);
      p[i] = p[i] - step_size * (m[i] / (std::sqrt(v[i]) / sqrt_bc2 + eps));
    }
    const at::Tensor expect = at::from_blob(p.data(), {n}, at::kFloat);
    ASSERT_TRUE(at::equal(pt, expect))
        << "step " << t << ": largest difference " << (pt - expect).abs().max().item<float>();
  }
}

TEST(Adam, NonFiniteGradientChangesNothing) {
  const at::Tensor p = at::tensor({1.0, 2.0}, kF64);
  Adam adam({p}, AdamOptions{});
  EXPECT_EQ(adam.Step({at::tensor({0.1, NAN}, kF64)}), StepResult::kNonFiniteGradient);
  EXPECT_EQ(adam.steps(), 0);
  EXPECT_DOUBLE_EQ(p[0].item<double>(), 1.0);
  EXPECT_DOUBLE_EQ(p[1].item<double>(), 2.0);
  const at::Tensor big = at::tensor({1e308, 0.0}, kF64);
  Adam huge({big}, AdamOptions{/*lr=*/1e308, 0.9, 0.999, 1e-8});
  EXPECT_EQ(huge.Step({at::tensor({-1.0, 0.0}, kF64)}), StepResult::kNonFiniteParameter);
}

TEST(Archive, TensorsRoundTripAndShapesAreChecked) {
  at::Generator gen = at::detail::createCPUGenerator(4);
  Mlp a = Mlp::Create(3, {4}, 2, at::kFloat, gen);
  Mlp b = Mlp::Create(3, {4}, 2, at::kFloat, gen);
  torch::serialize::OutputArchive out;
  SaveTensors(out, "net/", a.Parameters());
  std::ostringstream bytes;
  out.save_to(bytes);
  const std::string s = bytes.str();
  torch::serialize::InputArchive in;
  in.load_from(s.data(), s.size());
  LoadTensors(in, "net/", b.Parameters());
  for (size_t i = 0; i < a.Parameters().size(); ++i)
    EXPECT_TRUE(at::equal(a.Parameters()[i], b.Parameters()[i]));
  Mlp c = Mlp::Create(3, {5}, 2, at::kFloat, gen);
  torch::serialize::InputArchive in2;
  in2.load_from(s.data(), s.size());
  EXPECT_THROW(LoadTensors(in2, "net/", c.Parameters()), core::InputError);
}

}  // namespace
}  // namespace vvc::agents::nets
