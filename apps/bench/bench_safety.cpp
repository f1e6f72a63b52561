// bench safety: the safety layer alone (grid/safety_layer.h) on a feeder of
// --copies copies of a built-in one (33 to 3,300 buses from ieee33), against
// its floor, one warm-started power flow of the same operating points, both
// timed in the same run; and an environment's step with and without the layer
// over the same random actions (alternating days), the layer's share of an
// environment step.
//
// Operating points: loads times U(0.6, 1.4) per bus, IB-ERs at U(0, p_max);
// proposals uniform within the device bounds, so that a share of them leaves
// the band and is corrected (the share is printed: it is the workload).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "bench_common.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/replicate.h"
#include "vvc/grid/safety_layer.h"

namespace vvc::bench {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

grid::Network Feeder(const BenchFeeder& feeder, int copies) {
  const grid::Network base = feeder.Load();
  if (copies <= 1) return base;
  grid::ReplicateOptions o;
  o.copies = copies;
  return grid::ReplicateFeeder(base, o);
}

}  // namespace

void AddSafetyBench(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("safety", "time the safety layer against a power flow, and its share of a step");
  auto feeder = std::make_shared<BenchFeeder>();
  auto copies = std::make_shared<int>(1);
  auto points = std::make_shared<int>(400);
  auto days = std::make_shared<int>(4);
  feeder->AddOptions(cmd);
  cmd->add_option("--copies", *copies,
                  "copies of the feeder (grid/replicate.h): 10 and 100 give 330 and 3,300 buses");
  cmd->add_option("--points", *points, "operating points (one proposal each) timed");
  cmd->add_option("--days", *days, "environment days timed with and without the layer (each)");
  cmd->callback([feeder, copies, points, days]() {
    PrintMachine();
    const grid::Network net = Feeder(*feeder, *copies);
    const int n = net.BusCount(), m = net.DeviceCount();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> unit(0.0, 1.0);

    // The layer and its floor on the same operating points and proposals.
    grid::SafetyLayer layer(net);
    grid::PowerFlow pf(net, grid::SafetyLayerOptions::DefaultPowerFlowOptions());
    double layer_s = 0, corrected_s = 0, floor_s = 0;
    int corrected = 0, unresolved = 0, infeasible = 0, flows = 0;
    std::vector<double> proposal(m), safe(m);
    for (int k = 0; k < *points; ++k) {
      grid::Network point = net;
      for (grid::Bus& b : point.buses) {
        const double s = 0.6 + 0.8 * unit(rng);
        b.pd_mw *= s;
        b.qd_mvar *= s;
      }
      for (int d = 0; d < m; ++d) {
        grid::Device& dev = point.devices[d];
        if (dev.kind == grid::DeviceKind::kIber) dev.p_mw = dev.p_max_mw * unit(rng);
        dev.q_mvar = 0.0;
        proposal[d] = dev.q_min_mvar + (dev.q_max_mvar - dev.q_min_mvar) * unit(rng);
      }
      const grid::BusInjections inj = grid::SpecifiedInjections(point);
      Eigen::VectorXd q = inj.q_pu;
      for (int d = 0; d < m; ++d) q[net.devices[d].bus] += proposal[d] / net.base_mva;
      auto t0 = std::chrono::steady_clock::now();
      pf.Solve(inj.p_pu, q);
      auto t1 = std::chrono::steady_clock::now();
      floor_s += Seconds(t0, t1);
      layer.SetOperatingPoint(inj.p_pu, inj.q_pu);
      t0 = std::chrono::steady_clock::now();
      const grid::SafetyReport r = layer.Project(proposal.data(), safe.data());
      t1 = std::chrono::steady_clock::now();
      layer_s += Seconds(t0, t1);
      flows += r.power_flows;
      if (r.status != grid::SafetyStatus::kSafe) {
        ++corrected;
        corrected_s += Seconds(t0, t1);
      }
      if (r.status == grid::SafetyStatus::kInfeasible) ++infeasible;
      if (r.status == grid::SafetyStatus::kUnresolved || r.status == grid::SafetyStatus::kPowerFlowFailed)
        ++unresolved;
    }
    const double pf_us = 1e6 * floor_s / *points, layer_us = 1e6 * layer_s / *points;
    std::printf(
        "feeder=%s copies=%d buses=%d devices=%d points=%d corrected=%.1f%% infeasible=%d unresolved=%d "
        "mean_power_flows=%.2f\n",
        feeder->Name().c_str(), *copies, n, m, *points, 100.0 * corrected / *points, infeasible, unresolved,
        static_cast<double>(flows) / *points);
    std::printf("pf_us=%.2f layer_us=%.2f corrected_layer_us=%.2f layer_over_pf=%.2f\n", pf_us, layer_us,
                corrected ? 1e6 * corrected_s / corrected : 0.0, layer_us / pf_us);

    if (*days < 1) return;
    // An environment's step with and without the layer, alternating days.
    grid::ScenarioOptions so;
    so.num_days = *days;
    const auto scenario = std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, so));
    grid::EnvironmentOptions with;
    with.safety_projection = true;
    grid::Environment shielded(net, scenario, with), plain(net, scenario);
    double shielded_s = 0, plain_s = 0;
    std::vector<double> a(m);
    for (int day = 0; day < *days; ++day) {
      for (grid::Environment* env : {&plain, &shielded}) {
        env->Reset(day * grid::kStepsPerDay);
        std::mt19937_64 actions(100 + day);  // the same actions for both
        double& total = env == &plain ? plain_s : shielded_s;
        for (int t = 0; t < grid::kStepsPerDay; ++t) {
          for (int d = 0; d < m; ++d) {
            a[d] = env->action_low_mvar()[d] + (env->action_high_mvar()[d] - env->action_low_mvar()[d]) *
                                                   std::uniform_real_distribution<double>(0, 1)(actions);
          }
          const auto t0 = std::chrono::steady_clock::now();
          env->Step(a.data());
          total += Seconds(t0, std::chrono::steady_clock::now());
        }
      }
    }
    const double steps = static_cast<double>(*days) * grid::kStepsPerDay;
    std::printf("env_step_us=%.2f shielded_step_us=%.2f\n", 1e6 * plain_s / steps, 1e6 * shielded_s / steps);
    std::printf("shielded_over_plain_step=%.3f\n", shielded_s / plain_s);
  });
}

}  // namespace vvc::bench
