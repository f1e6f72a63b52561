// The oneDNN linear layers against LibTorch's own (BLAS) and a float64
// oracle: every layer of the paper's networks, forward and all three
// gradients; then whole SAC learners on either library: losses that track,
// bit-identical repeats, and the option's rules.
#include <ATen/ATen.h>
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>
#include <torch/csrc/autograd/autograd.h>

#include <cmath>
#include <random>
#include <vector>

#include "vvc/agents/learner.h"
#include "vvc/agents/linear.h"
#include "vvc/agents/torch_nets.h"
#include "vvc/core/error.h"

namespace vvc::agents {
namespace {

using nets::Gemm;

// Largest |a - b| over the largest |b|.
double RelativeError(const at::Tensor& a, const at::Tensor& b) {
  const at::Tensor bd = b.to(at::kDouble);
  const double scale = bd.abs().max().item<double>();
  return (a.to(at::kDouble) - bd).abs().max().item<double>() / (scale > 0.0 ? scale : 1.0);
}

TEST(OneDnn, PassesItsStartUpCheckOnThisMachine) {
  const nets::GemmCheck& check = nets::CheckOneDnn();
  EXPECT_TRUE(check.onednn_ok) << check.message;
  EXPECT_NE(check.message.find("oneDNN"), std::string::npos);
  EXPECT_EQ(&check, &nets::CheckOneDnn());  // once per process
}

struct LayerResult {
  at::Tensor y, gx, gw, gb;
};

LayerResult RunLayer(const at::Tensor& x, const at::Tensor& w, const at::Tensor& b,
                     const at::Tensor& upstream, bool relu, Gemm gemm) {
  const at::Tensor xv = x.detach().clone().requires_grad_(true);
  const at::Tensor wv = w.detach().clone().requires_grad_(true);
  const at::Tensor bv = b.detach().clone().requires_grad_(true);
  LayerResult r;
  r.y = nets::Linear(xv, wv, bv, relu, gemm);
  const std::vector<at::Tensor> g = torch::autograd::grad({(r.y * upstream).sum()}, {xv, wv, bv});
  r.gx = g[0];
  r.gw = g[1];
  r.gb = g[2];
  return r;
}

struct Shape {
  int in, out;
  bool relu;
};

class PaperLayer : public ::testing::TestWithParam<Shape> {};

// Every layer of the paper's 33-bus networks at batch 128: the actor
// 103-512-512-8, the critics 107-512-512-1.
TEST_P(PaperLayer, OneDnnEqualsBlasAndTheFloat64OracleToRounding) {
  const Shape s = GetParam();
  constexpr int kBatch = 128;
  at::Generator gen = at::detail::createCPUGenerator(s.in * 1000 + s.out);
  const at::Tensor x = at::randn({kBatch, s.in}, gen);
  const at::Tensor w = at::randn({s.out, s.in}, gen) / std::sqrt(static_cast<double>(s.in));
  const at::Tensor b = at::randn({s.out}, gen);
  const at::Tensor upstream = at::randn({kBatch, s.out}, gen);
  const LayerResult fast = RunLayer(x, w, b, upstream, s.relu, Gemm::kOneDnn);
  const LayerResult plain = RunLayer(x, w, b, upstream, s.relu, Gemm::kBlas);
  const LayerResult exact = RunLayer(x.to(at::kDouble), w.to(at::kDouble), b.to(at::kDouble),
                                     upstream.to(at::kDouble), s.relu, Gemm::kBlas);
  const std::pair<const char*, at::Tensor LayerResult::*> parts[] = {
      {"y", &LayerResult::y}, {"dx", &LayerResult::gx}, {"dW", &LayerResult::gw}, {"db", &LayerResult::gb}};
  for (const auto& [name, member] : parts) {
    EXPECT_LE(RelativeError(fast.*member, plain.*member), 1e-5) << name;
    EXPECT_LE(RelativeError(fast.*member, exact.*member), 1e-5) << name;
    EXPECT_LE(RelativeError(plain.*member, exact.*member), 1e-5) << name;
    EXPECT_EQ((fast.*member).scalar_type(), at::kFloat) << name;
  }
  if (s.relu) {
    // The ReLU mask is the same: zero outputs in the same places.
    EXPECT_TRUE(at::equal(fast.y == 0, plain.y == 0));
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, PaperLayer,
                         ::testing::Values(Shape{103, 512, true}, Shape{512, 512, true}, Shape{512, 8, false},
                                           Shape{107, 512, true}, Shape{512, 1, false}),
                         [](const ::testing::TestParamInfo<Shape>& p) {
                           return std::to_string(p.param.in) + "x" + std::to_string(p.param.out) +
                                  (p.param.relu ? "_relu" : "");
                         });

TEST(OneDnnLinear, GradientOfTheInputOnlyAndNoGradMode) {
  at::Generator gen = at::detail::createCPUGenerator(7);
  const at::Tensor x = at::randn({5, 6}, gen).requires_grad_(true);
  const at::Tensor w = at::randn({3, 6}, gen);  // constants: only dx is asked for
  const at::Tensor b = at::randn({3}, gen);
  const at::Tensor y = nets::Linear(x, w, b, /*relu=*/true, Gemm::kOneDnn);
  const at::Tensor gx = torch::autograd::grad({y.sum()}, {x})[0];
  const at::Tensor xd = x.detach().to(at::kDouble).requires_grad_(true);
  const at::Tensor yd = at::relu(at::addmm(b.to(at::kDouble), xd, w.to(at::kDouble).t()));
  const at::Tensor gxd = torch::autograd::grad({yd.sum()}, {xd})[0];
  EXPECT_LE(RelativeError(gx, gxd), 1e-6);
  at::NoGradGuard no_grad;
  const at::Tensor y2 = nets::Linear(x, w, b, /*relu=*/true, Gemm::kOneDnn);
  EXPECT_FALSE(y2.requires_grad());
  EXPECT_TRUE(at::equal(y2, y.detach()));
}

TEST(OneDnnLinear, NanPassesThroughTheRelu) {
  at::Tensor x = at::ones({2, 3});
  x[1][2] = NAN;
  const at::Tensor y = nets::Linear(x, at::ones({4, 3}), at::zeros({4}), /*relu=*/true, Gemm::kOneDnn);
  EXPECT_FALSE(at::isfinite(y[1]).any().item<bool>());
  EXPECT_TRUE(at::isfinite(y[0]).all().item<bool>());
}

TEST(OneDnnLinear, RejectsFloat64AndMismatchedShapes) {
  const at::Tensor xd = at::ones({2, 3}, at::kDouble);
  EXPECT_THROW(
      nets::Linear(xd, at::ones({4, 3}, at::kDouble), at::zeros({4}, at::kDouble), false, Gemm::kOneDnn),
      core::InputError);
  EXPECT_THROW(nets::Linear(at::ones({2, 3}), at::ones({4, 5}), at::zeros({4}), false, Gemm::kOneDnn),
               core::InputError);
}

SacOptions PaperSac(GemmBackend gemm) {
  SacOptions o;
  o.state_dim = 103;
  o.action_dim = 4;
  o.seed = 11;
  o.gemm = gemm;
  return o;
}

// Batches of a fixed bandit: r = -|a - 0.3 tanh(s_0)|^2 (deterministic in i).
struct Bandit {
  std::vector<float> s, a, r;
  TransitionBatch<float> Batch(int i, int batch, int state_dim, int action_dim) {
    std::mt19937 rng(1000 + i);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
    s.resize(batch * state_dim);
    a.resize(batch * action_dim);
    r.resize(batch);
    for (float& v : s) v = normal(rng);
    for (int k = 0; k < batch; ++k) {
      double reward = 0.0;
      for (int j = 0; j < action_dim; ++j) {
        a[k * action_dim + j] = uniform(rng);
        const double d = a[k * action_dim + j] - 0.3 * std::tanh(s[k * state_dim]);
        reward -= d * d;
      }
      r[k] = static_cast<float>(reward);
    }
    TransitionBatch<float> b;
    b.size = batch;
    b.states = s.data();
    b.pre_actions = a.data();
    b.rewards = r.data();
    return b;
  }
};

TEST(OneDnnSac, LossesTrackTheBlasLearnerAtThePapersSizes) {
  std::unique_ptr<Learner> fast = MakeSac(PaperSac(GemmBackend::kOneDnn));
  std::unique_ptr<Learner> plain = MakeSac(PaperSac(GemmBackend::kBlas));
  EXPECT_STREQ(fast->gemm(), "onednn");
  EXPECT_STREQ(plain->gemm(), "blas");
  Bandit bandit;
  double worst_critic = 0.0, worst_actor = 0.0;
  for (int i = 0; i < 60; ++i) {
    const UpdateStats f = fast->Update(bandit.Batch(i, 128, 103, 4));
    const UpdateStats p = plain->Update(bandit.Batch(i, 128, 103, 4));
    ASSERT_TRUE(f.ok() && p.ok()) << f.message << p.message;
    worst_critic = std::max(worst_critic, std::abs(f.critic_loss - p.critic_loss) / std::abs(p.critic_loss));
    worst_actor =
        std::max(worst_actor, std::abs(f.actor_loss - p.actor_loss) / (1.0 + std::abs(p.actor_loss)));
    EXPECT_NEAR(f.alpha, p.alpha, 1e-6 * p.alpha);
  }
  // Rounding differences compound through Adam, but stay far below the
  // losses' own change over these updates (tens of per cent).
  EXPECT_LE(worst_critic, 1e-3);
  EXPECT_LE(worst_actor, 1e-3);
  // And the learners act alike.
  std::vector<float> states(16 * 103, 0.5f), af(16 * 4), ap(16 * 4);
  fast->Act(16, states.data(), /*deterministic=*/true, af.data());
  plain->Act(16, states.data(), /*deterministic=*/true, ap.data());
  for (size_t j = 0; j < af.size(); ++j) EXPECT_NEAR(af[j], ap[j], 1e-4);
}

TEST(OneDnnSac, RepeatsAreBitIdentical) {
  std::string states[2];
  for (std::string& out : states) {
    std::unique_ptr<Learner> sac = MakeSac(PaperSac(GemmBackend::kOneDnn));
    Bandit bandit;
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(sac->Update(bandit.Batch(i, 128, 103, 4)).ok());
    out = sac->SaveState();
  }
  EXPECT_TRUE(states[0] == states[1]);
}

TEST(OneDnnSac, AutoPicksOneDnnAndFloat64PicksBlas) {
  EXPECT_STREQ(MakeSac(PaperSac(GemmBackend::kAuto))->gemm(), "onednn");
  SacOptions d = PaperSac(GemmBackend::kAuto);
  d.precision = Precision::kFloat64;
  EXPECT_STREQ(MakeSac(d)->gemm(), "blas");
  d.gemm = GemmBackend::kOneDnn;
  EXPECT_THROW(MakeSac(d), core::InputError);
  Td3Options t;
  t.state_dim = 3;
  t.action_dim = 2;
  EXPECT_STREQ(MakeTd3(t)->gemm(), "onednn");
}

}  // namespace
}  // namespace vvc::agents
