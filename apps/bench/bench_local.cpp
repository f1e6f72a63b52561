// bench local: a local controller's equilibrium (grid/local_control.h) per
// scenario step against its floor, one warm-started power flow of the same
// operating point (the devices at the equilibrium's q), both timed in the
// same run over the same days of the built-in scenario.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "bench_common.h"
#include "vvc/grid/local_control.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/profiles.h"

namespace vvc::bench {

void AddLocalControlBench(CLI::App& app) {
  auto* cmd = app.add_subcommand("local", "time a local controller's equilibrium against a power flow");
  auto feeder = std::make_shared<BenchFeeder>();
  auto kind = std::make_shared<std::string>("volt_var");
  auto days = std::make_shared<int>(10);
  feeder->AddOptions(cmd);
  cmd->add_option("--kind", *kind, "volt_var or droop")->check(CLI::IsMember({"volt_var", "droop"}));
  cmd->add_option("--days", *days, "scenario days timed")->check(CLI::PositiveNumber);
  cmd->callback([feeder, kind, days]() {
    PrintMachine();
    const grid::Network net = feeder->Load();
    grid::ScenarioOptions so;
    so.num_days = *days;
    const grid::Scenario scenario = grid::BuiltinScenario(net, so);
    grid::LocalControlOptions o;
    o.kind = *kind == "droop" ? grid::LocalControlKind::kDroop : grid::LocalControlKind::kVoltVar;
    grid::LocalController controller(net, o);
    grid::PowerFlow pf(net, o.power_flow);
    grid::Network step = net;
    double control_s = 0, floor_s = 0;
    int flows = 0, iterations = 0, failed = 0;
    for (int t = 0; t < scenario.num_steps; ++t) {
      grid::ApplyScenarioStep(net, scenario, t, step);
      auto t0 = std::chrono::steady_clock::now();
      const grid::LocalControlResult& r = controller.Solve(step);
      auto t1 = std::chrono::steady_clock::now();
      control_s += std::chrono::duration<double>(t1 - t0).count();
      flows += r.power_flows;
      iterations += r.iterations;
      failed += r.converged() ? 0 : 1;
      for (int d = 0; d < step.DeviceCount(); ++d) step.devices[d].q_mvar = r.q_mvar[d];
      const grid::BusInjections inj = grid::SpecifiedInjections(step);
      t0 = std::chrono::steady_clock::now();
      pf.Solve(inj.p_pu, inj.q_pu);
      t1 = std::chrono::steady_clock::now();
      floor_s += std::chrono::duration<double>(t1 - t0).count();
    }
    const double steps = scenario.num_steps;
    std::printf(
        "feeder=%s kind=%s buses=%d devices=%d steps=%d not_converged=%d mean_power_flows=%.2f "
        "mean_newton_iterations=%.2f\n",
        feeder->Name().c_str(), kind->c_str(), net.BusCount(), net.DeviceCount(), scenario.num_steps, failed,
        flows / steps, iterations / steps);
    std::printf("pf_us=%.2f local_us=%.2f\n", 1e6 * floor_s / steps, 1e6 * control_s / steps);
    std::printf("local_over_pf=%.2f\n", control_s / floor_s);
  });
}

}  // namespace vvc::bench
