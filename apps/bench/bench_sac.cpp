// bench sac: one SAC update at the paper's sizes (33-bus state of 3*33+4 = 103
// values, 4 actions, batch 128, 2 x 512 hidden for actor and critics,
// single-period form), against the floor set by its matrix products.
//
// The floor: the GEMMs one update performs (forward and backward of the actor
// and both critics, listed in SacUpdateGemms with the operand layouts LibTorch
// uses for Linear), timed as plain at::mm calls in this same run on the same
// threads. Their total time is the update's FLOPs divided by the machine's
// measured GEMM rate on those shapes; everything else an update does
// (activations, losses, Adam, autograd bookkeeping) is overhead above it.
#include <ATen/ATen.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "vvc/agents/learner.h"

namespace vvc::bench {

namespace {

// One product C[m, n] = A[m, k] B[k, n]; a_t / b_t: the operand is the
// transpose view of a contiguous tensor (as W.t() in a Linear's forward).
struct Gemm {
  int m, k, n;
  bool a_t, b_t;
  double Flops() const { return 2.0 * m * k * n; }
};

// Forward/backward GEMMs of y = x W^T + b (W: [out, in]) on a batch:
// forward x[B,in] @ W^T; input gradient g[B,out] @ W; weight gradient g^T @ x.
void AddLinear(std::vector<Gemm>* g, int batch, int in, int out, bool forward, bool input_grad,
               bool weight_grad) {
  if (forward) g->push_back({batch, in, out, false, true});
  if (input_grad) g->push_back({batch, out, in, false, false});
  if (weight_grad) g->push_back({out, batch, in, true, false});
}

void AddMlp(std::vector<Gemm>* g, int batch, const std::vector<int>& sizes, bool forward,
            bool input_grad_first, bool backward_inputs, bool weight_grads) {
  for (size_t i = 0; i + 1 < sizes.size(); ++i) {
    const bool first = i == 0;
    AddLinear(g, batch, sizes[i], sizes[i + 1], forward, backward_inputs && (!first || input_grad_first),
              weight_grads);
  }
}

std::vector<Gemm> SacUpdateGemms(int batch, int state_dim, int action_dim, int hidden) {
  const std::vector<int> critic = {state_dim + action_dim, hidden, hidden, 1};
  const std::vector<int> actor = {state_dim, hidden, hidden, 2 * action_dim};
  std::vector<Gemm> g;
  // Critic step: both critics forward on (s, a), backward to their weights.
  for (int c = 0; c < 2; ++c) AddMlp(&g, batch, critic, true, false, true, true);
  // Actor step: actor forward, both critics forward on (s, a~) and backward
  // to their input only, actor backward to its weights.
  AddMlp(&g, batch, actor, true, false, false, false);
  for (int c = 0; c < 2; ++c) AddMlp(&g, batch, critic, true, true, true, false);
  AddMlp(&g, batch, actor, false, false, true, true);
  return g;
}

double MedianOf(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

void AddSacBench(CLI::App& app) {
  auto* cmd = app.add_subcommand("sac", "time one SAC update at the paper's sizes against its GEMM floor");
  struct Args {
    int threads = 1;
    int updates = 300;
    int warmup = 30;
    int state_dim = 103;
    int action_dim = 4;
    int hidden = 512;
    int batch = 128;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--threads", args->threads, "LibTorch threads (OpenBLAS is always 1)");
  cmd->add_option("--updates", args->updates, "timed updates (median reported)");
  cmd->add_option("--warmup", args->warmup, "untimed updates first");
  cmd->add_option("--state-dim", args->state_dim, "state values (33-bus: 103)");
  cmd->add_option("--action-dim", args->action_dim, "action values (33-bus: 4)");
  cmd->add_option("--hidden", args->hidden, "hidden layer width (2 layers)");
  cmd->add_option("--batch", args->batch, "batch size");
  cmd->callback([args]() {
    const Args& a = *args;
    agents::SacOptions options;
    options.state_dim = a.state_dim;
    options.action_dim = a.action_dim;
    options.actor_hidden = {a.hidden, a.hidden};
    options.critic_hidden = {a.hidden, a.hidden};
    options.batch_size = a.batch;
    options.threads = a.threads;
    options.seed = 1;
    std::unique_ptr<agents::Learner> sac = agents::MakeSac(options);

    // Pre-drawn batches in rotation (drawing is not timed).
    constexpr int kBatches = 8;
    std::mt19937_64 rng(3);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
    std::vector<std::vector<float>> s(kBatches), ap(kBatches), r(kBatches);
    for (int i = 0; i < kBatches; ++i) {
      for (int j = 0; j < a.batch * a.state_dim; ++j) s[i].push_back(normal(rng));
      for (int j = 0; j < a.batch * a.action_dim; ++j) ap[i].push_back(uniform(rng));
      for (int j = 0; j < a.batch; ++j) r[i].push_back(-0.1f * std::abs(normal(rng)));
    }
    // The floor: the same GEMMs as plain at::mm calls on fixed operands.
    const std::vector<Gemm> gemms = SacUpdateGemms(a.batch, a.state_dim, a.action_dim, a.hidden);
    double flops = 0.0;
    std::vector<std::pair<at::Tensor, at::Tensor>> operands;
    for (const Gemm& g : gemms) {
      flops += g.Flops();
      at::Tensor lhs = g.a_t ? at::randn({g.k, g.m}).t() : at::randn({g.m, g.k});
      at::Tensor rhs = g.b_t ? at::randn({g.n, g.k}).t() : at::randn({g.k, g.n});
      operands.emplace_back(lhs, rhs);
    }

    // Updates and GEMM lists alternate, so both see the same machine (the
    // other core may be busy); each median is over its own samples.
    int k = 0, failures = 0;
    double critic_loss = 0.0;
    std::vector<double> update_samples, floor_samples;
    using Clock = std::chrono::steady_clock;
    for (int rep = 0; rep < a.warmup + a.updates; ++rep) {
      agents::TransitionBatch<float> b;
      b.size = a.batch;
      b.states = s[k].data();
      b.pre_actions = ap[k].data();
      b.rewards = r[k].data();
      const auto t0 = Clock::now();
      const agents::UpdateStats st = sac->Update(b);
      const auto t1 = Clock::now();
      for (const auto& [lhs, rhs] : operands) {
        at::Tensor c = at::mm(lhs, rhs);
      }
      const auto t2 = Clock::now();
      failures += st.ok() ? 0 : 1;
      critic_loss = st.critic_loss;
      k = (k + 1) % kBatches;
      if (rep < a.warmup) continue;
      update_samples.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      floor_samples.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    }
    const double floor_ms = MedianOf(floor_samples);
    const double update_ms = MedianOf(update_samples);
    std::printf("blas=%s\n", agents::BlasDescription().c_str());
    std::printf(
        "threads=%d state_dim=%d action_dim=%d hidden=%d batch=%d updates=%d failures=%d critic_loss=%.4g\n",
        a.threads, a.state_dim, a.action_dim, a.hidden, a.batch, a.updates, failures, critic_loss);
    std::printf("update_gemms=%zu update_gflop=%.4f gemm_gflops=%.2f ratio=%.3f\n", gemms.size(), flops / 1e9,
                flops / 1e9 / (floor_ms / 1e3), update_ms / floor_ms);
    std::printf("sac_update_ms=%.3f\n", update_ms);
    std::printf("flop_floor_ms=%.3f\n", floor_ms);
  });
}

}  // namespace vvc::bench
