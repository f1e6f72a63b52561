// bench opf:       one warm-started OPF per 15-minute step of the built-in
//                  scenario (grid::BuiltinScenario: the daily load and
//                  generation shapes with +-20 % noise per load and per IB-ER,
//                  as the authors' scenarios), median time.
// bench opf-cache: time to build the reference-action cache (reference model,
//                  soft mode) for N such days with J worker processes.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>

#include "bench_common.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/model_error.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/ipopt_solver.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::bench {
namespace {

// The environment's scenario: the built-in daily load and generation shapes
// with the paper's U(0.8, 1.2) noise per load and per IB-ER at every step.
grid::Scenario DayScenario(const grid::Network& net, int days, unsigned seed) {
  grid::ScenarioOptions options;
  options.num_days = days;
  options.seed = seed;
  return grid::BuiltinScenario(net, options);
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// CPU time of the calling thread, seconds (less sensitive than wall time to
// other processes competing for the cores).
double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void AddOpfBench(CLI::App& app) {
  {
    auto* cmd = app.add_subcommand("opf", "time one warm-started OPF (median over a day of 15-minute steps)");
    auto feeder = std::make_shared<BenchFeeder>();
    auto mode = std::make_shared<std::string>("soft");
    auto days = std::make_shared<int>(3);
    auto rx = std::make_shared<double>(1.0);
    feeder->AddOptions(cmd);
    cmd->add_option("--mode", *mode, "voltage limits: soft (reference actions) or hard");
    cmd->add_option("--days", *days, "timed days (after one warm-up day)")->check(CLI::PositiveNumber);
    cmd->add_option("--rx-scale", *rx, "solve on the model with R and X scaled by this factor");
    cmd->callback([feeder, mode, days, rx]() {
      PrintMachine();
      const grid::Network accurate = feeder->Load();
      // (on a three-phase feeder: every line's impedance matrix, grid/model_error.h)
      const grid::Network model =
          *rx == 1.0 ? accurate : grid::ApplyModelError(accurate, grid::ModelError::Uniform(*rx));
      const grid::Scenario scenario = DayScenario(accurate, *days + 1, /*seed=*/7);
      opf::OpfOptions options;
      options.mode = opf::ParseVoltageMode(*mode, "--mode");
      opf::OpfSolver solver(options);
      grid::Network step = model;
      std::vector<double> warm_ms, warm_cpu_ms, cold_ms;
      int iterations = 0, failures = 0, solves = 0;
      for (int t = 0; t < scenario.num_steps; ++t) {
        grid::ApplyScenarioStep(model, scenario, t, step);
        const double c0 = ThreadCpuSeconds();
        const auto t0 = std::chrono::steady_clock::now();
        const opf::OpfSummary& s = solver.Solve(step);
        const double ms = 1e3 * Seconds(t0);
        const double cpu_ms = 1e3 * (ThreadCpuSeconds() - c0);
        if (t < grid::kStepsPerDay) continue;  // warm-up day
        warm_ms.push_back(ms);
        warm_cpu_ms.push_back(cpu_ms);
        iterations += s.iterations;
        failures += s.optimal() ? 0 : 1;
        ++solves;
      }
      for (int t = 0; t < grid::kStepsPerDay; t += 4) {  // cold solves, for comparison
        grid::ApplyScenarioStep(model, scenario, t, step);
        const auto t0 = std::chrono::steady_clock::now();
        opf::SolveOpf(step, options);
        cold_ms.push_back(1e3 * Seconds(t0));
      }
      std::printf(
          "feeder=%s positions=%d mode=%s rx_scale=%g steps=%d mean_iterations=%.2f failures=%d cold_ms=%.3f "
          "opf_cpu_ms=%.3f\n",
          feeder->Name().c_str(), accurate.BusCount(), mode->c_str(), *rx, solves,
          static_cast<double>(iterations) / solves, failures, Median(cold_ms), Median(warm_cpu_ms));
      std::printf("opf_ms=%.3f\n", Median(warm_ms));
    });
  }
  {
    auto* cmd = app.add_subcommand("opf-cache", "time building the reference-action cache of N days");
    auto feeder = std::make_shared<BenchFeeder>();
    auto days = std::make_shared<int>(300);
    auto jobs = std::make_shared<int>(1);
    auto rx = std::make_shared<double>(0.0);
    feeder->AddOptions(cmd);
    cmd->add_option("--rx-scale", *rx,
                    "reference model's R/X factor (default: the built-in feeder's; 1.5 for --case)");
    cmd->add_option("--days", *days, "days of 96 steps")->check(CLI::PositiveNumber);
    cmd->add_option("--jobs", *jobs, "worker processes")->check(CLI::PositiveNumber);
    cmd->callback([feeder, days, jobs, rx]() {
      PrintMachine();
      const grid::Network net = feeder->Load();
      const grid::Scenario scenario = DayScenario(net, *days, /*seed=*/11);
      opf::ReferenceCacheOptions options;
      options.model.rx_scale = *rx > 0.0                   ? *rx
                               : feeder->case_file.empty() ? opf::DefaultRxScale(feeder->builtin)
                                                           : 1.5;
      options.jobs = *jobs;
      const auto t0 = std::chrono::steady_clock::now();
      const opf::ReferenceActions actions = opf::ComputeReferenceActions(net, scenario, options);
      const double seconds = Seconds(t0);
      std::printf("feeder=%s days=%d steps=%d jobs=%d rx_scale=%g failed_steps=%d ms_per_step=%.3f\n",
                  feeder->Name().c_str(), *days, actions.num_steps, *jobs, options.model.rx_scale,
                  actions.failed_steps, 1e3 * seconds / actions.num_steps);
      std::printf("cache_s=%.2f\n", seconds);
    });
  }
}

}  // namespace vvc::bench
