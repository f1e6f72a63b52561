// bench: times the project's hot paths.
//
//   bench pf  --builtin ieee33|ieee69|ieee118   -> pf_us=<median>
//   bench opf --builtin ieee33|ieee69|ieee118   -> opf_ms=<median>
//   bench pf3 --opendss <script> [--balanced ieee118] -> per_node_over_per_bus=<ratio>
//   bench env --builtin ieee33 --threads N --steps S -> env_steps_per_s=<value>
//   bench sac --threads 1                       -> sac_update_ms=, flop_floor_ms=
//   bench safety --builtin ieee33 --copies N    -> shielded_over_plain_step=<ratio>
//   bench local --builtin ieee33 --kind volt_var -> local_over_pf=<ratio>
//
// The last line of each subcommand is <name>=<value>; see docs/BENCHMARKS.md.
#include <CLI/CLI.hpp>
#include <iostream>

namespace vvc::bench {
void AddPowerFlowBench(CLI::App& app);
void AddSafetyBench(CLI::App& app);
void AddLocalControlBench(CLI::App& app);
#ifdef VVC_BENCH_OPF
void AddOpfBench(CLI::App& app);
void AddMultiphasePowerFlowBench(CLI::App& app);
#endif
#ifdef VVC_BENCH_ENV
void AddEnvBench(CLI::App& app);
#endif
#ifdef VVC_BENCH_SAC
void AddSacBench(CLI::App& app);
#endif
}  // namespace vvc::bench

int main(int argc, char** argv) {
  CLI::App app{"vvc benchmarks"};
  app.require_subcommand(1);
  vvc::bench::AddPowerFlowBench(app);
  vvc::bench::AddSafetyBench(app);
  vvc::bench::AddLocalControlBench(app);
#ifdef VVC_BENCH_OPF
  vvc::bench::AddOpfBench(app);
  vvc::bench::AddMultiphasePowerFlowBench(app);
#endif
#ifdef VVC_BENCH_ENV
  vvc::bench::AddEnvBench(app);
#endif
#ifdef VVC_BENCH_SAC
  vvc::bench::AddSacBench(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
