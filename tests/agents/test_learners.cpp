// The learners end to end: option checks, learning a single-period bandit,
// bit-identical checkpoint round trips, non-finite handling and the
// TorchScript export against the C++ policy.
#include <ATen/ATen.h>
#include <gtest/gtest.h>
#include <torch/csrc/jit/api/module.h>
#include <torch/csrc/jit/serialization/import.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "vvc/agents/action_map.h"
#include "vvc/agents/learner.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

namespace vvc::agents {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Options, ValidateNamesTheField) {
  SacOptions ok;
  ok.state_dim = 3;
  ok.action_dim = 2;
  EXPECT_NO_THROW(ok.Validate());
  auto sac_error = [&](const std::function<void(SacOptions&)>& edit) {
    SacOptions o = ok;
    edit(o);
    return ErrorOf([&] { o.Validate(); });
  };
  EXPECT_NE(sac_error([](SacOptions& o) { o.state_dim = 0; }).find("state_dim"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) {
              o.actor_hidden = {64, 0};
            }).find("actor_hidden[1]"),
            std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.critic_lr = -1.0; }).find("critic_lr"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.gamma = 1.0; }).find("gamma"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.tau = 0.0; }).find("tau"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.initial_alpha = 0.0; }).find("initial_alpha"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.log_std_min = 3.0; }).find("log_std_min"), std::string::npos);
  EXPECT_NE(sac_error([](SacOptions& o) { o.batch_size = 0; }).find("batch_size"), std::string::npos);
  Td3Options td3;
  td3.state_dim = 3;
  td3.action_dim = 2;
  td3.policy_delay = 0;
  EXPECT_NE(ErrorOf([&] { td3.Validate(); }).find("policy_delay"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { MakeSac(SacOptions{}); }).find("state_dim"), std::string::npos);
}

TEST(Options, DefaultsAreThePapers) {
  const SacOptions o;
  EXPECT_EQ(o.actor_hidden, std::vector<int>({512, 512}));
  EXPECT_EQ(o.critic_hidden, std::vector<int>({512, 512}));
  EXPECT_EQ(o.batch_size, 128);
  EXPECT_DOUBLE_EQ(o.critic_lr, 3e-4);
  EXPECT_DOUBLE_EQ(o.actor_lr, 1e-4);
  EXPECT_DOUBLE_EQ(o.alpha_lr, 3e-4);
  EXPECT_DOUBLE_EQ(o.gamma, 0.0);
  EXPECT_FALSE(o.target_entropy.has_value());  // -dim(A)
}

// A single-period bandit: s ~ N(0, I_3), the best pre-action a*(s) =
// 0.6 tanh(M s), reward -||a - a*||^2.
struct Bandit {
  static constexpr int kS = 3, kA = 2;
  double m[kA][kS] = {{0.9, -0.5, 0.3}, {-0.4, 0.2, 1.1}};
  std::mt19937_64 rng{123};
  std::normal_distribution<double> normal{0.0, 1.0};

  void Best(const double* s, double* a) const {
    for (int i = 0; i < kA; ++i) {
      double z = 0.0;
      for (int j = 0; j < kS; ++j) z += m[i][j] * s[j];
      a[i] = 0.6 * std::tanh(z);
    }
  }
  double Reward(const double* s, const double* a) const {
    double best[kA], r = 0.0;
    Best(s, best);
    for (int i = 0; i < kA; ++i) r -= (a[i] - best[i]) * (a[i] - best[i]);
    return r;
  }
  std::vector<double> States(int n) {
    std::vector<double> s(static_cast<size_t>(n) * kS);
    for (double& x : s) x = normal(rng);
    return s;
  }
};

// Replay of the bandit: `steps` environment steps, the first `random_steps`
// with uniform pre-actions, then one update per step on a uniform batch.
// Returns the mean squared error of the deterministic policy on fresh states.
double TrainOnBandit(Learner& learner, int steps, int random_steps, double* random_policy_error) {
  Bandit env;
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> buf_s, buf_a, buf_r;
  const int batch = learner.batch_size();
  std::vector<double> bs(batch * Bandit::kS), ba(batch * Bandit::kA), br(batch);
  for (int t = 0; t < steps; ++t) {
    const std::vector<double> s = env.States(1);
    double a[Bandit::kA];
    if (t < random_steps) {
      for (double& x : a) x = uniform(rng);
    } else {
      learner.Act(1, s.data(), /*deterministic=*/false, a);
    }
    buf_s.insert(buf_s.end(), s.begin(), s.end());
    buf_a.insert(buf_a.end(), a, a + Bandit::kA);
    buf_r.push_back(env.Reward(s.data(), a));
    if (t + 1 < random_steps) continue;
    std::uniform_int_distribution<int> pick(0, static_cast<int>(buf_r.size()) - 1);
    for (int j = 0; j < batch; ++j) {
      const int k = pick(rng);
      std::copy_n(&buf_s[k * Bandit::kS], Bandit::kS, &bs[j * Bandit::kS]);
      std::copy_n(&buf_a[k * Bandit::kA], Bandit::kA, &ba[j * Bandit::kA]);
      br[j] = buf_r[k];
    }
    TransitionBatch<double> b;
    b.size = batch;
    b.states = bs.data();
    b.pre_actions = ba.data();
    b.rewards = br.data();
    const UpdateStats st = learner.Update(b);
    EXPECT_TRUE(st.ok()) << st.message;
  }
  const int n = 1000;
  const std::vector<double> s = env.States(n);
  std::vector<double> a(n * Bandit::kA);
  learner.Act(n, s.data(), /*deterministic=*/true, a.data());
  double err = 0.0, random_err = 0.0;
  for (int j = 0; j < n; ++j) {
    err -= env.Reward(&s[j * Bandit::kS], &a[j * Bandit::kA]);
    double best[Bandit::kA];
    env.Best(&s[j * Bandit::kS], best);
    for (double b : best) random_err += 1.0 / 3.0 + b * b;  // E (U(-1,1) - b)^2
  }
  *random_policy_error = random_err / n;
  return err / n;
}

SacOptions SmallSac(std::uint64_t seed) {
  SacOptions o;
  o.state_dim = Bandit::kS;
  o.action_dim = Bandit::kA;
  o.actor_hidden = {64, 64};
  o.critic_hidden = {64, 64};
  o.batch_size = 64;
  o.actor_lr = 1e-3;
  o.critic_lr = 1e-3;
  o.alpha_lr = 1e-3;
  o.initial_alpha = 0.1;
  o.seed = seed;
  return o;
}

TEST(Sac, LearnsASinglePeriodBandit) {
  auto sac = MakeSac(SmallSac(1));
  double random_error = 0.0;
  const double error = TrainOnBandit(*sac, /*steps=*/600, /*random_steps=*/200, &random_error);
  std::printf("bandit: sac error %.4f, random policy %.4f\n", error, random_error);
  EXPECT_LT(error, 0.1 * random_error);
}

TEST(Td3, LearnsASinglePeriodBandit) {
  Td3Options o;
  o.state_dim = Bandit::kS;
  o.action_dim = Bandit::kA;
  o.actor_hidden = {64, 64};
  o.critic_hidden = {64, 64};
  o.batch_size = 64;
  o.actor_lr = 1e-3;
  o.critic_lr = 1e-3;
  o.seed = 2;
  auto td3 = MakeTd3(o);
  double random_error = 0.0;
  const double error = TrainOnBandit(*td3, 600, 200, &random_error);
  std::printf("bandit: td3 error %.4f, random policy %.4f\n", error, random_error);
  EXPECT_LT(error, 0.1 * random_error);
}

}  // namespace
}  // namespace vvc::agents

namespace vvc::agents {
namespace {

// Deterministic batches for the round-trip tests.
struct Batches {
  int s_dim, a_dim, batch;
  std::vector<std::vector<float>> s, a, r, s2, d;
  Batches(int s_dim_, int a_dim_, int batch_, int count) : s_dim(s_dim_), a_dim(a_dim_), batch(batch_) {
    std::mt19937_64 rng(99);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
    for (int k = 0; k < count; ++k) {
      s.emplace_back(batch * s_dim);
      a.emplace_back(batch * a_dim);
      r.emplace_back(batch);
      s2.emplace_back(batch * s_dim);
      d.emplace_back(batch);
      for (float& x : s.back()) x = normal(rng);
      for (float& x : a.back()) x = uniform(rng);
      for (float& x : r.back()) x = normal(rng);
      for (float& x : s2.back()) x = normal(rng);
      for (float& x : d.back()) x = uniform(rng) > 0.8f ? 1.0f : 0.0f;
    }
  }
  TransitionBatch<float> operator[](int k) const {
    TransitionBatch<float> b;
    b.size = batch;
    b.states = s[k].data();
    b.pre_actions = a[k].data();
    b.rewards = r[k].data();
    b.next_states = s2[k].data();
    b.dones = d[k].data();
    return b;
  }
};

// k updates, each followed by a stochastic Act (which consumes the generator);
// returns every number produced.
std::vector<double> Run(Learner& l, const Batches& batches, int from, int k) {
  std::vector<double> out;
  std::vector<float> act(4 * l.action_dim());
  for (int i = from; i < from + k; ++i) {
    const UpdateStats st = l.Update(batches[i % static_cast<int>(batches.s.size())]);
    EXPECT_TRUE(st.ok()) << st.message;
    out.insert(out.end(), {st.critic_loss, st.actor_loss, st.alpha, st.entropy, st.q_mean});
    l.Act(4, batches.s[0].data(), /*deterministic=*/false, act.data());
    out.insert(out.end(), act.begin(), act.end());
  }
  l.Act(4, batches.s[1].data(), /*deterministic=*/true, act.data());
  out.insert(out.end(), act.begin(), act.end());
  return out;
}

void ExpectBitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::isnan(a[i]) && std::isnan(b[i])) continue;
    ASSERT_EQ(a[i], b[i]) << "value " << i;
  }
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("vvc_agents_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

void CheckRoundTrip(const std::function<std::unique_ptr<Learner>(std::uint64_t seed)>& make) {
  const int k = 6;
  auto probe = make(1);
  const Batches batches(probe->state_dim(), probe->action_dim(), probe->batch_size(), 5);

  auto straight = make(1);
  std::vector<double> all = Run(*straight, batches, 0, k);
  const std::vector<double> second_half = Run(*straight, batches, k, k);

  auto first = make(1);
  const std::vector<double> first_half = Run(*first, batches, 0, k);
  ExpectBitIdentical(first_half, all);  // same seed, same calls
  const std::string path = TempPath(std::string(first->name()) + ".ckpt");
  first->SaveCheckpoint(path);
  auto resumed = make(/*seed=*/12345);  // a different seed: everything must come from the checkpoint
  resumed->LoadCheckpoint(path);
  std::filesystem::remove(path);
  EXPECT_EQ(resumed->update_count(), k);
  ExpectBitIdentical(Run(*resumed, batches, k, k), second_half);
  EXPECT_EQ(resumed->SaveState(), straight->SaveState());
}

SacOptions RoundTripSac(std::uint64_t seed, double gamma) {
  SacOptions o;
  o.state_dim = 5;
  o.action_dim = 2;
  o.actor_hidden = {16, 16};
  o.critic_hidden = {16, 16};
  o.batch_size = 8;
  o.gamma = gamma;
  o.seed = seed;
  return o;
}

TEST(Checkpoint, SacSinglePeriodResumesBitIdentically) {
  CheckRoundTrip([](std::uint64_t seed) { return MakeSac(RoundTripSac(seed, 0.0)); });
}

TEST(Checkpoint, SacWithTargetNetworksResumesBitIdentically) {
  CheckRoundTrip([](std::uint64_t seed) { return MakeSac(RoundTripSac(seed, 0.9)); });
}

TEST(Checkpoint, SacInDoublePrecisionResumesBitIdentically) {
  CheckRoundTrip([](std::uint64_t seed) {
    SacOptions o = RoundTripSac(seed, 0.5);
    o.precision = Precision::kFloat64;
    return MakeSac(o);
  });
}

TEST(Checkpoint, Td3ResumesBitIdentically) {
  for (double gamma : {0.0, 0.9}) {
    CheckRoundTrip([gamma](std::uint64_t seed) {
      Td3Options o;
      o.state_dim = 5;
      o.action_dim = 2;
      o.actor_hidden = {16, 16};
      o.critic_hidden = {16, 16};
      o.batch_size = 8;
      o.gamma = gamma;
      o.seed = seed;
      return MakeTd3(o);
    });
  }
}

TEST(Checkpoint, MismatchesAreInputErrors) {
  auto sac = MakeSac(RoundTripSac(1, 0.0));
  const std::string state = sac->SaveState();
  SacOptions other = RoundTripSac(1, 0.0);
  other.state_dim = 6;
  EXPECT_NE(ErrorOf([&] { MakeSac(other)->LoadState(state); }).find("state_dim=5"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { MakeSac(RoundTripSac(1, 0.9))->LoadState(state); }).find("targets"),
            std::string::npos);
  Td3Options td3;
  td3.state_dim = 5;
  td3.action_dim = 2;
  td3.batch_size = 8;
  EXPECT_NE(ErrorOf([&] { MakeTd3(td3)->LoadState(state); }).find("sac"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { sac->LoadState("not an archive"); }).find("archive"), std::string::npos);
  const std::string path = TempPath("missing.ckpt");
  EXPECT_THROW(sac->LoadCheckpoint(path), core::IoError);
}

TEST(Update, DoubleAndFloatBatchesAgree) {
  const Batches batches(5, 2, 8, 3);
  auto a = MakeSac(RoundTripSac(4, 0.0));
  auto b = MakeSac(RoundTripSac(4, 0.0));
  for (int k = 0; k < 3; ++k) {
    const UpdateStats sa = a->Update(batches[k]);
    std::vector<double> s(batches.s[k].begin(), batches.s[k].end()),
        ap(batches.a[k].begin(), batches.a[k].end()), r(batches.r[k].begin(), batches.r[k].end());
    TransitionBatch<double> db;
    db.size = 8;
    db.states = s.data();
    db.pre_actions = ap.data();
    db.rewards = r.data();
    const UpdateStats sb = b->Update(db);
    EXPECT_EQ(sa.critic_loss, sb.critic_loss);
    EXPECT_EQ(sa.actor_loss, sb.actor_loss);
  }
  EXPECT_EQ(a->SaveState(), b->SaveState());
}

// The caching tensor allocator (learner.h): once warm, updates and acting
// take every tensor's memory from blocks freed before (none from the
// system), and a learner's results are those of LibTorch's own allocator,
// bit for bit (the same run before and after it is installed).
TEST(Allocator, WarmUpdatesTakeNoMemoryFromTheSystemAndChangeNothing) {
  const Batches batches(5, 2, 8, 6);
  const std::vector<double> gammas = {0.0, 0.9};
  // LibTorch's own allocator's runs first (unless a test before installed it).
  const bool compare = !CachingTensorAllocatorInUse();
  std::vector<std::vector<double>> own(gammas.size());
  std::vector<std::string> own_state(gammas.size());
  for (size_t g = 0; compare && g < gammas.size(); ++g) {
    auto before = MakeSac(RoundTripSac(3, gammas[g]));
    own[g] = agents::Run(*before, batches, 0, 30);
    own_state[g] = before->SaveState();
  }
  UseCachingTensorAllocator();
  ASSERT_TRUE(CachingTensorAllocatorInUse());
  for (size_t g = 0; g < gammas.size(); ++g) {
    auto sac = MakeSac(RoundTripSac(3, gammas[g]));
    const std::vector<double> warm = agents::Run(*sac, batches, 0, 10);
    const TensorAllocatorStats start = TensorAllocator();
    const std::vector<double> rest = agents::Run(*sac, batches, 10, 20);
    const TensorAllocatorStats end = TensorAllocator();
    EXPECT_GT(end.allocations - start.allocations, 20 * 10) << "updates allocate tensors";
    EXPECT_EQ(end.system_allocations, start.system_allocations) << "gamma " << gammas[g];
    if (compare) {
      // Run ends with 4 deterministic actions (which draw nothing): the
      // two parts without the first part's are the one run of 30.
      std::vector<double> cached(warm.begin(), warm.end() - 4 * 2);
      cached.insert(cached.end(), rest.begin(), rest.end());
      ExpectBitIdentical(cached, own[g]);
      EXPECT_EQ(sac->SaveState(), own_state[g]);
    }
  }
}

TEST(Update, WrongBatchesAreInputErrors) {
  auto sac = MakeSac(RoundTripSac(1, 0.9));
  const Batches batches(5, 2, 8, 1);
  TransitionBatch<float> b = batches[0];
  b.size = 7;
  EXPECT_NE(ErrorOf([&] { sac->Update(b); }).find("batch_size"), std::string::npos);
  b = batches[0];
  b.next_states = nullptr;
  EXPECT_NE(ErrorOf([&] { sac->Update(b); }).find("gamma > 0"), std::string::npos);
}

TEST(Update, NonFiniteInputsAndLossesAreReportedNotTrained) {
  for (bool td3 : {false, true}) {
    std::unique_ptr<Learner> l;
    if (td3) {
      Td3Options o;
      o.state_dim = 5;
      o.action_dim = 2;
      o.actor_hidden = {16, 16};
      o.critic_hidden = {16, 16};
      o.batch_size = 8;
      l = MakeTd3(o);
    } else {
      l = MakeSac(RoundTripSac(1, 0.0));
    }
    Batches batches(5, 2, 8, 1);
    const std::string before = l->SaveState();
    batches.r[0][3] = NAN;
    UpdateStats st = l->Update(batches[0]);
    EXPECT_EQ(st.status, UpdateStatus::kNonFiniteInput);
    EXPECT_NE(st.message.find("rewards"), std::string::npos);
    EXPECT_EQ(l->update_count(), 0);
    EXPECT_EQ(l->SaveState(), before);  // nothing changed

    // A finite reward whose square overflows float: the critic loss is Inf.
    batches.r[0][3] = 3e38f;
    std::vector<float> a_before(2), a_after(2);
    l->Act(1, batches.s[0].data(), true, a_before.data());
    st = l->Update(batches[0]);
    EXPECT_EQ(st.status, UpdateStatus::kNonFiniteLoss) << st.message;
    EXPECT_NE(st.message.find("critic loss"), std::string::npos);
    l->Act(1, batches.s[0].data(), true, a_after.data());
    EXPECT_EQ(a_before, a_after);  // the step was not applied
  }
}

// The exported TorchScript policy against the C++ policy (deterministic Act +
// ActionMap) on random states and references.
void CheckExport(Learner& learner, const ActionMap& map, const StateTransform& transform) {
  const std::string path = TempPath(std::string(learner.name()) + "_" + ToString(map.options().kind) + ".pt");
  learner.ExportPolicy(path, map, transform);
  torch::jit::Module module = torch::jit::load(path);
  std::filesystem::remove(path);
  const int n = 32, s_dim = learner.state_dim(), a_dim = learner.action_dim();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 2.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<double> s(n * s_dim), a_m(n * a_dim), x(n * s_dim);
  for (double& v : s) v = normal(rng);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < a_dim; ++i) {
      a_m[j * a_dim + i] = map.a_min()[i] + (map.a_max()[i] - map.a_min()[i]) * u01(rng);
    }
    for (int i = 0; i < s_dim; ++i) {
      x[j * s_dim + i] = transform.shift.empty()
                             ? s[j * s_dim + i]
                             : (s[j * s_dim + i] - transform.shift[i]) / transform.scale[i];
    }
  }
  std::vector<double> p(n * a_dim), expected(n * a_dim);
  learner.Act(n, x.data(), /*deterministic=*/true, p.data());
  map.MapBatch(n, p.data(), map.NeedsReference() ? a_m.data() : nullptr, expected.data());

  const auto f64 = at::TensorOptions().dtype(at::kDouble);
  const at::Tensor states = at::from_blob(s.data(), {n, s_dim}, f64).clone();
  const at::Tensor refs = at::from_blob(a_m.data(), {n, a_dim}, f64).clone();
  std::vector<c10::IValue> inputs{states};
  if (map.NeedsReference()) inputs.push_back(refs);
  const at::Tensor got = module.forward(inputs).toTensor();
  ASSERT_EQ(got.sizes(), (std::vector<int64_t>{n, a_dim}));
  ASSERT_EQ(got.scalar_type(), at::kDouble);
  double worst = 0.0;
  for (int j = 0; j < n * a_dim; ++j)
    worst = std::max(worst, std::abs(got.data_ptr<double>()[j] - expected[j]));
  EXPECT_LT(worst, 1e-6) << learner.name() << " " << ToString(map.options().kind);

  // One state as a 1-D float32 tensor.
  std::vector<c10::IValue> one{states[3].to(at::kFloat)};
  if (map.NeedsReference()) one.push_back(refs[3]);
  const at::Tensor single = module.forward(one).toTensor();
  ASSERT_EQ(single.dim(), 1);
  if (transform.shift.empty()) {  // float32 input == the float32 cast the C++ policy does
    for (int i = 0; i < a_dim; ++i) EXPECT_NEAR(single[i].item<double>(), expected[3 * a_dim + i], 1e-6);
  }
  EXPECT_EQ(module.attr("action_map").toStringRef(), ToString(map.options().kind));
}

TEST(Export, SacAndTd3PoliciesMatchTheCppPolicy) {
  SacOptions so = RoundTripSac(3, 0.0);
  so.state_dim = 7;
  so.action_dim = 3;
  auto sac = MakeSac(so);
  Td3Options to;
  to.state_dim = 7;
  to.action_dim = 3;
  to.actor_hidden = {16, 8};
  to.critic_hidden = {16, 16};
  to.batch_size = 8;
  auto td3 = MakeTd3(to);
  // Train a little so the weights are not the initial ones.
  const Batches b7(7, 3, 8, 3);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(sac->Update(b7[k]).ok());
    ASSERT_TRUE(td3->Update(b7[k]).ok());
  }
  const std::vector<double> lo = {-2.0, -2.0, 0.0}, hi = {2.0, 2.0, 2.0};
  const StateTransform none;
  StateTransform norm;
  norm.shift = {0.1, -0.2, 0.3, 0.0, 1.0, -1.0, 0.5};
  norm.scale = {2.0, 0.5, 1.0, 3.0, 1.5, 0.25, 1.0};
  for (Learner* l : {sac.get(), td3.get()}) {
    CheckExport(*l, ActionMap(lo, hi, {}), none);
    CheckExport(*l, ActionMap(lo, hi, {ActionMapKind::kResidual, 0.3}), none);
    CheckExport(*l, ActionMap(lo, hi, {ActionMapKind::kResidualWide, 1.0}), none);
    CheckExport(*l, ActionMap(lo, hi, {ActionMapKind::kResidual, 0.7}), norm);
  }
  EXPECT_THROW(sac->ExportPolicy(TempPath("bad.pt"), ActionMap({-1.0}, {1.0}, {})), core::InputError);
}

}  // namespace
}  // namespace vvc::agents

// LibTorch brings OpenBLAS into the process (Debian's libblas.so.3); the
// learners' thread setting pins it to one thread, and the setter reaches it.
TEST(ComputeThreads, PinOpenBlasToOneThread) {
  vvc::agents::SetComputeThreads(1);
  if (vvc::core::BlasThreads() == 0)
    GTEST_SKIP() << "no OpenBLAS in this process: " << vvc::core::BlasDescription();
  EXPECT_NE(vvc::core::BlasDescription().find("openblas"), std::string::npos);
  EXPECT_EQ(vvc::core::BlasThreads(), 1);
  ASSERT_TRUE(vvc::core::SetBlasThreads(2));
  EXPECT_EQ(vvc::core::BlasThreads(), 2);
  vvc::agents::SetComputeThreads(1);
  EXPECT_EQ(vvc::core::BlasThreads(), 1);
  EXPECT_THROW(vvc::core::SetBlasThreads(0), vvc::core::InputError);
  EXPECT_THROW(vvc::agents::SetComputeThreads(0), vvc::core::InputError);
}
