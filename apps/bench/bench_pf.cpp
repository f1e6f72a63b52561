// bench pf: one warm-started power flow on a feeder (bench_common.h) with its
// devices, loads and device set-points perturbed between calls as in an
// environment step (so the warm start is realistic, not a no-op).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <random>

#include "bench_common.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/powerflow.h"

namespace vvc::bench {

// kVariants copies of the network's specified injections, each bus's P and
// Q times U(0.8, 1.2) (drawn before timing).
constexpr int kVariants = 64;
void PerturbedInjections(const grid::Network& net, std::mt19937_64& rng, std::vector<Eigen::VectorXd>& p,
                         std::vector<Eigen::VectorXd>& q) {
  const grid::BusInjections base = grid::SpecifiedInjections(net);
  std::uniform_real_distribution<double> noise(0.8, 1.2);
  p.assign(kVariants, base.p_pu);
  q.assign(kVariants, base.q_pu);
  for (int k = 0; k < kVariants; ++k) {
    for (int i = 0; i < net.BusCount(); ++i) {
      p[k][i] *= noise(rng);
      q[k][i] *= noise(rng);
    }
  }
}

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
    // Pre-draw perturbed injections (+-20 % per bus) so drawing is not timed.
    std::mt19937_64 rng(7);
    std::vector<Eigen::VectorXd> p, q;
    PerturbedInjections(net, rng, p, q);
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

// bench pf3: one warm-started multiphase power flow of an OpenDSS script
// (taps fixed where the script leaves them, loads perturbed +-20 % between
// calls), and in the same run the balanced solver on a built-in feeder with
// the same perturbation: each per node (bus), and their ratio.
void AddMultiphasePowerFlowBench(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("pf3", "time one warm-started multiphase power flow against the balanced one");
  auto script = std::make_shared<std::string>();
  auto balanced = std::make_shared<std::string>("ieee118");
  auto reps = std::make_shared<int>(5000);
  cmd->add_option("--opendss", *script,
                  "an OpenDSS script (e.g. tests/data/opendss/ieee123/IEEE123Master.dss)")
      ->required();
  cmd->add_option("--balanced", *balanced, "the built-in feeder timed beside it");
  cmd->add_option("--repetitions", *reps, "timed repetitions (median reported)");
  auto tolerance = std::make_shared<double>(grid::MultiphasePowerFlowOptions{}.tolerance_amps);
  cmd->add_option(
         "--tolerance", *tolerance,
         "the multiphase power flow's tolerance (default: the library's, 1e-10; 1e-8 until 2026-12-18)")
      ->check(CLI::Range(1e-14, 1e-2));
  cmd->callback([script, balanced, reps, tolerance]() {
    PrintMachine();
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> noise(0.8, 1.2);

    const grid::OpenDssCircuit circuit = grid::ReadOpenDss(*script);
    grid::MultiphasePowerFlowOptions mo;
    mo.tolerance_amps = *tolerance;
    grid::MultiphasePowerFlow mpf(circuit.network, mo);
    std::vector<std::vector<double>> multipliers(kVariants,
                                                 std::vector<double>(circuit.network.loads.size()));
    for (auto& m : multipliers) {
      for (double& v : m) v = noise(rng);
    }
    int k = 0, iterations = 0, calls = 0, failures = 0;
    const double mp_us = MedianMicros(
        [&]() {
          mpf.SetLoadMultipliers(multipliers[k]);
          const grid::MultiphaseResult& r = mpf.Solve();
          k = (k + 1) % kVariants;
          iterations += r.iterations;
          ++calls;
          failures += r.converged() ? 0 : 1;
        },
        /*warmup=*/200, *reps);
    const int nodes = mpf.NodeCount();

    const grid::Network net = grid::BuiltinNetwork(*balanced);
    grid::PowerFlowOptions options;
    options.compute_branch_flows = false;
    options.tolerance_pu = 1e-8;
    grid::PowerFlow pf(net, options);
    std::vector<Eigen::VectorXd> p, q;
    PerturbedInjections(net, rng, p, q);
    k = 0;
    const double bal_us = MedianMicros(
        [&]() {
          pf.Solve(p[k], q[k]);
          k = (k + 1) % kVariants;
        },
        /*warmup=*/200, *reps);
    const double per_node = mp_us / nodes, per_bus = bal_us / net.BusCount();
    std::printf("tolerance=%g\n", mo.tolerance_amps);
    std::printf("script=%s nodes=%d mean_iterations=%.2f failures=%d multiphase_us=%.3f per_node_us=%.5f\n",
                script->c_str(), nodes, static_cast<double>(iterations) / calls, failures, mp_us, per_node);
    std::printf("balanced=%s buses=%d balanced_us=%.3f per_bus_us=%.5f\n", balanced->c_str(), net.BusCount(),
                bal_us, per_bus);
    std::printf("per_node_over_per_bus=%.3f\n", per_node / per_bus);
  });
}

}  // namespace vvc::bench
