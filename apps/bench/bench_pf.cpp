// bench pf: one warm-started power flow on a feeder (bench_common.h) with its
// devices, loads and device set-points perturbed between calls as in an
// environment step (so the warm start is realistic, not a no-op).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <random>

#include "bench_common.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/powerflow.h"

namespace vvc::bench {

void AddPowerFlowBench(CLI::App& app) {
  auto* cmd = app.add_subcommand("pf", "time one warm-started Newton power flow");
  auto feeder = std::make_shared<BenchFeeder>();
  auto reps = std::make_shared<int>(20000);
  feeder->AddOptions(cmd);
  cmd->add_option("--repetitions", *reps, "timed repetitions (median reported)");
  cmd->callback([feeder, reps]() {
    PrintMachine();
    grid::Network net = feeder->Load();
    grid::PowerFlowOptions options;
    options.compute_branch_flows = false;
    options.tolerance_pu = 1e-8;
    grid::PowerFlow pf(net, options);
    const grid::BusInjections base = grid::SpecifiedInjections(net);
    // Pre-draw perturbed injections (+-20 % per bus) so drawing is not timed.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> noise(0.8, 1.2);
    constexpr int kVariants = 64;
    std::vector<Eigen::VectorXd> p(kVariants), q(kVariants);
    for (int k = 0; k < kVariants; ++k) {
      p[k] = base.p_pu;
      q[k] = base.q_pu;
      for (int i = 0; i < net.BusCount(); ++i) {
        p[k][i] *= noise(rng);
        q[k][i] *= noise(rng);
      }
    }
    int k = 0;
    int iterations = 0, calls = 0, failures = 0;
    const double us = MedianMicros(
        [&]() {
          const grid::PowerFlowResult& r = pf.Solve(p[k], q[k]);
          k = (k + 1) % kVariants;
          iterations += r.iterations;
          ++calls;
          failures += r.converged() ? 0 : 1;
        },
        /*warmup=*/1000, *reps);
    std::printf("feeder=%s buses=%d tolerance_pu=%g mean_iterations=%.2f failures=%d\n",
                feeder->Name().c_str(), net.BusCount(), options.tolerance_pu,
                static_cast<double>(iterations) / calls, failures);
    std::printf("pf_us=%.3f\n", us);
  });
}

}  // namespace vvc::bench
