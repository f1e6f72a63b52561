// bench: times the project's hot paths.
//
//   bench pf  --builtin ieee33|ieee69|ieee118   -> pf_us=<median>
//
// The last line of each subcommand is <name>=<value>; see docs/BENCHMARKS.md.
#include <CLI/CLI.hpp>
#include <iostream>

#include "vvc/core/error.h"

namespace vvc::bench {
void AddPowerFlowBench(CLI::App& app);
}

int main(int argc, char** argv) {
  CLI::App app{"vvc benchmarks"};
  app.require_subcommand(1);
  vvc::bench::AddPowerFlowBench(app);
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
