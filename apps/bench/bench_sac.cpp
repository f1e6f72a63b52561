// bench sac: one SAC update at the paper's sizes (33-bus state of 3*33+4 = 103
// values, 4 actions, batch 128, 2 x 512 hidden for actor and critics,
// single-period form), against the floor set by its matrix products.
//
// The floor: the GEMMs one update performs (forward and backward of the actor
// and both critics, listed in SacUpdateGemms with the operand layouts of a
// Linear layer), timed in this same run on the same threads through each
// GEMM library in the process: at::mm (LibTorch's BLAS, OpenBLAS) and
// oneDNN's dnnl_sgemm. The floor is the faster of the two: the update's FLOPs
// at the best rate this machine reaches on those shapes; everything else an
// update does (activations, losses, Adam, autograd bookkeeping) is overhead
// above it. --processes 2 runs two copies at once (a sweep's two trials).
#include <ATen/ATen.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/linear.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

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

// --processes N: N copies of this bench at once (one per core, as a sweep's
// trials run), each printing its own figures; returns their sac_update_ms.
std::vector<double> RunCopies(int processes, const std::vector<std::string>& child_args) {
  // This very executable (readlink: a shell would resolve /proc/self/exe to itself).
  char self[4096];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (len <= 0) throw std::runtime_error("bench sac: cannot find its own executable");
  self[len] = '\0';
  std::string command = std::string("'") + self + "' sac";
  for (const std::string& a : child_args) command += " " + a;
  std::vector<FILE*> pipes;
  for (int i = 0; i < processes; ++i) {
    FILE* p = popen(command.c_str(), "r");
    if (!p) throw std::runtime_error("bench sac: cannot start " + command);
    pipes.push_back(p);
  }
  std::vector<double> update_ms;
  for (FILE* p : pipes) {
    char line[512];
    double ms = -1.0;
    while (std::fgets(line, sizeof(line), p)) std::sscanf(line, "sac_update_ms=%lf", &ms);
    if (pclose(p) != 0 || ms < 0.0) throw std::runtime_error("bench sac: a copy failed: " + command);
    update_ms.push_back(ms);
  }
  return update_ms;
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
    std::string gemm = "auto";
    int processes = 1;
    std::string allocator = "caching";
    BenchFeeder feeder;  // with --case or --builtin: the dimensions of that feeder's environment
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--threads", args->threads, "LibTorch threads (OpenBLAS is always 1)");
  args->feeder.AddOptions(cmd);
  cmd->add_option("--updates", args->updates, "timed updates (median reported; at least 4)")
      ->check(CLI::Range(4, 100000000));
  cmd->add_option("--warmup", args->warmup, "untimed updates first")->check(CLI::NonNegativeNumber);
  cmd->add_option("--state-dim", args->state_dim, "state values (33-bus: 103)");
  cmd->add_option("--action-dim", args->action_dim, "action values (33-bus: 4)");
  cmd->add_option("--hidden", args->hidden, "hidden layer width (2 layers)");
  cmd->add_option("--batch", args->batch, "batch size");
  cmd->add_option("--gemm", args->gemm, "the learner's GEMM library: auto, blas or onednn")
      ->check(CLI::IsMember({"auto", "blas", "onednn"}));
  cmd->add_option("--allocator", args->allocator,
                  "LibTorch's CPU allocator: caching (the trainer's), torch (LibTorch's own), or ab: "
                  "blocks of updates with each in turn (sac_update_torch_allocator_ms beside)")
      ->check(CLI::IsMember({"caching", "torch", "ab"}));
  cmd->add_option(
         "--processes", args->processes,
         "run this many copies at once and report each one's update time (a sweep's parallel trials)")
      ->check(CLI::Range(1, 64));
  cmd->callback([args, cmd]() {
    PrintMachine();
    if (cmd->count("--case") + cmd->count("--builtin") > 0) {  // the state of that feeder's environment
      const grid::Network net = args->feeder.Load();
      grid::ScenarioOptions so;
      so.num_days = 1;
      const grid::Environment env(net,
                                  std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, so)));
      args->state_dim = env.StateDim();
      args->action_dim = env.ActionDim();
    }
    const Args& a = *args;
    if (a.processes > 1) {
      const std::vector<std::string> child = {"--threads",    std::to_string(a.threads),
                                              "--updates",    std::to_string(a.updates),
                                              "--warmup",     std::to_string(a.warmup),
                                              "--state-dim",  std::to_string(a.state_dim),
                                              "--action-dim", std::to_string(a.action_dim),
                                              "--hidden",     std::to_string(a.hidden),
                                              "--batch",      std::to_string(a.batch),
                                              "--gemm",       a.gemm,
                                              "--allocator",  a.allocator};
      const std::vector<double> ms = RunCopies(a.processes, child);
      for (size_t i = 0; i < ms.size(); ++i) std::printf("copy%zu_sac_update_ms=%.3f\n", i, ms[i]);
      std::printf("processes=%d\n", a.processes);
      std::printf("sac_update_ms=%.3f\n", *std::max_element(ms.begin(), ms.end()));
      return;
    }
    agents::SacOptions options;
    options.state_dim = a.state_dim;
    options.action_dim = a.action_dim;
    options.actor_hidden = {a.hidden, a.hidden};
    options.critic_hidden = {a.hidden, a.hidden};
    options.batch_size = a.batch;
    agents::SetComputeThreads(a.threads);  // process-wide: this program's choice
    if (a.allocator != "torch") agents::UseCachingTensorAllocator();
    options.seed = 1;
    options.gemm = agents::ParseGemmBackend(a.gemm);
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
    // The floor: the same GEMMs on fixed operands, through each library.
    const std::vector<Gemm> gemms = SacUpdateGemms(a.batch, a.state_dim, a.action_dim, a.hidden);
    double flops = 0.0;
    struct Operands {
      at::Tensor lhs, rhs, out;  // lhs/rhs contiguous as stored; out [m, n]
    };
    std::vector<Operands> operands;
    for (const Gemm& g : gemms) {
      flops += g.Flops();
      Operands o;
      o.lhs = g.a_t ? at::randn({g.k, g.m}) : at::randn({g.m, g.k});
      o.rhs = g.b_t ? at::randn({g.n, g.k}) : at::randn({g.k, g.n});
      o.out = at::empty({g.m, g.n});
      operands.push_back(o);
    }
    auto run_blas = [&] {
      for (size_t i = 0; i < gemms.size(); ++i) {
        const Operands& o = operands[i];
        at::mm_out(operands[i].out, gemms[i].a_t ? o.lhs.t() : o.lhs, gemms[i].b_t ? o.rhs.t() : o.rhs);
      }
    };
    const bool onednn = agents::nets::CheckOneDnn().onednn_ok;
    auto run_onednn = [&] {
      for (size_t i = 0; i < gemms.size(); ++i) {
        const Gemm& g = gemms[i];
        agents::nets::OneDnnGemm(g.a_t, g.b_t, g.m, g.n, g.k, operands[i].lhs.data_ptr<float>(),
                                 operands[i].rhs.data_ptr<float>(), operands[i].out.data_ptr<float>());
      }
    };

    // Sampling as a training step does before each update: `batch` rows of
    // a full buffer of the paper's size (30,000 transitions), the learner's
    // single-period rows (no next states) and, beside, whole rows.
    core::ReplayBufferOptions bo;
    bo.capacity = 30000;
    bo.obs_dim = a.state_dim;
    bo.action_dim = a.action_dim;
    core::ReplayBuffer buffer(bo);
    {
      std::vector<double> obs(a.state_dim), act(a.action_dim);
      for (std::int64_t i = 0; i < bo.capacity; ++i) {
        for (double& x : obs) x = normal(rng);
        for (double& x : act) x = uniform(rng);
        core::TransitionIn t{obs.data(), act.data(), -0.1, obs.data(), false};
        buffer.Insert(t);
      }
    }
    std::vector<float> so(static_cast<size_t>(a.batch) * a.state_dim),
        sa(static_cast<size_t>(a.batch) * a.action_dim), sr(a.batch), sn(so.size()), sd(a.batch);
    core::Rng sample_rng(11);
    const core::BatchOut single{so.data(), sa.data(), sr.data(), nullptr, nullptr, nullptr};
    const core::BatchOut whole{so.data(), sa.data(), sr.data(), sn.data(), sd.data(), nullptr};

    // Blocks of updates and of GEMM lists alternate, so all see the same
    // machine (the other core may be busy); each median is over its own
    // samples. A block is kBlock of a kind in a row, as a training step runs
    // its updates_per_step (4) updates back to back: each kind then meets
    // the caches its own previous work left, not the other kinds'.
    constexpr int kBlock = 4;
    int k = 0, failures = 0;
    double critic_loss = 0.0;
    std::vector<double> torch_alloc_samples;  // --allocator ab: the updates with LibTorch's allocator
    std::vector<double> update_samples, blas_samples, onednn_samples, sample_samples, whole_samples;
    using Clock = std::chrono::steady_clock;
    auto ms_since = [](Clock::time_point t0) {
      return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    };
    agents::TensorAllocatorStats at_timed_start;
    bool timing = false;
    for (int rep = 0; rep < a.warmup + a.updates; rep += kBlock) {
      const bool timed = rep >= a.warmup;
      if (timed && !timing) at_timed_start = agents::TensorAllocator();
      timing = timed;
      for (int alloc = 0; alloc < (a.allocator == "ab" ? 2 : 1); ++alloc) {
        if (a.allocator == "ab") {
          if (alloc == 0) agents::UseCachingTensorAllocator();
          if (alloc == 1) agents::UseTorchTensorAllocator();
        }
        for (int i = 0; i < kBlock; ++i) {
          agents::TransitionBatch<float> b;
          b.size = a.batch;
          b.states = s[k].data();
          b.pre_actions = ap[k].data();
          b.rewards = r[k].data();
          const auto t0 = Clock::now();
          const agents::UpdateStats st = sac->Update(b);
          if (timed) (alloc == 0 ? update_samples : torch_alloc_samples).push_back(ms_since(t0));
          failures += st.ok() ? 0 : 1;
          critic_loss = st.critic_loss;
          k = (k + 1) % kBatches;
        }
      }
      if (a.allocator == "ab") agents::UseCachingTensorAllocator();
      for (int i = 0; i < kBlock; ++i) {  // after the updates, as in a training step
        const auto t0 = Clock::now();
        buffer.Sample(a.batch, sample_rng, i % 2 == 0 ? single : whole);
        if (timed) (i % 2 == 0 ? sample_samples : whole_samples).push_back(ms_since(t0));
      }
      for (int i = 0; i < kBlock; ++i) {
        const auto t0 = Clock::now();
        run_blas();
        if (timed) blas_samples.push_back(ms_since(t0));
      }
      for (int i = 0; onednn && i < kBlock; ++i) {
        const auto t0 = Clock::now();
        run_onednn();
        if (timed) onednn_samples.push_back(ms_since(t0));
      }
    }
    // Acting as a training step does between its updates: one state, the
    // exploration action and the deterministic (test) action.
    std::vector<double> act_samples;
    {
      std::vector<double> state(static_cast<size_t>(a.state_dim)), sampled(a.action_dim),
          greedy(a.action_dim);
      for (int j = 0; j < a.state_dim; ++j) state[j] = s[0][j];
      for (int rep = 0; rep < 20 + a.updates; ++rep) {
        const auto t0 = Clock::now();
        sac->Act(1, state.data(), /*deterministic=*/false, sampled.data());
        sac->Act(1, state.data(), /*deterministic=*/true, greedy.data());
        if (rep >= 20) act_samples.push_back(ms_since(t0));
      }
    }
    const double act_ms = MedianOf(act_samples);
    const agents::TensorAllocatorStats at_end = agents::TensorAllocator();
    const double update_ms = MedianOf(update_samples);
    const double blas_ms = MedianOf(blas_samples);
    const double onednn_ms = onednn ? MedianOf(onednn_samples) : 0.0;
    const double floor_ms = onednn ? std::min(blas_ms, onednn_ms) : blas_ms;
    auto gflops = [&](double ms) { return ms > 0.0 ? flops / 1e9 / (ms / 1e3) : 0.0; };
    std::printf("blas=%s\n", core::BlasDescription().c_str());
    std::printf("compute:");
    for (const auto& [key, value] : agents::ComputeProvenance(options.gemm, options.precision)) {
      std::printf(" %s=%s", key.c_str(), value.c_str());
    }
    std::printf("\n");
    std::printf("%s\n", agents::GemmCheckMessage().c_str());
    std::printf(
        "threads=%d state_dim=%d action_dim=%d hidden=%d batch=%d updates=%d failures=%d critic_loss=%.4g "
        "gemm=%s\n",
        a.threads, a.state_dim, a.action_dim, a.hidden, a.batch, a.updates, failures, critic_loss,
        sac->gemm());
    std::printf(
        "update_gemms=%zu update_gflop=%.4f blas_gemm_ms=%.3f blas_gflops=%.2f onednn_gemm_ms=%.3f "
        "onednn_gflops=%.2f\n",
        gemms.size(), flops / 1e9, blas_ms, gflops(blas_ms), onednn_ms, gflops(onednn_ms));
    std::printf("gemm_gflops=%.2f ratio=%.3f\n", gflops(floor_ms), update_ms / floor_ms);
    std::printf("act_pair_ms=%.4f\n", act_ms);
    if (agents::CachingTensorAllocatorInUse()) {  // over the timed blocks (updates, samples and acting after
                                                  // them)
      std::printf("allocator=caching tensor_allocations=%lld system_allocations=%lld cached_mb=%.1f\n",
                  static_cast<long long>(at_end.allocations - at_timed_start.allocations),
                  static_cast<long long>(at_end.system_allocations - at_timed_start.system_allocations),
                  at_end.cached_bytes / 1048576.0);
    } else {
      std::printf("allocator=torch\n");
    }
    std::printf("sample_ms=%.4f sample_whole_rows_ms=%.4f\n", MedianOf(sample_samples),
                MedianOf(whole_samples));
    if (!torch_alloc_samples.empty()) {
      std::printf("sac_update_torch_allocator_ms=%.3f ratio_torch_allocator=%.3f\n",
                  MedianOf(torch_alloc_samples), MedianOf(torch_alloc_samples) / floor_ms);
    }
    std::printf("sac_update_ms=%.3f\n", update_ms);
    std::printf("flop_floor_ms=%.3f\n", floor_ms);
  });
}

}  // namespace vvc::bench
