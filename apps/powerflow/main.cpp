// powerflow: solves the base case of a feeder and prints a one-line summary.
//
//   powerflow --case <file.m> | --builtin ieee33|ieee69|ieee118
//             [--load-scale X] [--out-csv <path>] [--verbose]
//
// Output (last line): converged=<0|1> iterations=<n> loss_mw=<v> vmin=<pu> vmax=<pu>
// Exit codes: 0 converged, 2 bad input, 3 not converged.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/powerflow.h"

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitNotConverged = 3;

std::string Format(const char* fmt, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), fmt, value);
  return buffer;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Solve the AC power flow of a distribution feeder (Newton-Raphson, KLU)"};
  std::string case_path, builtin, out_csv;
  double load_scale = 1.0;
  bool verbose = false;
  auto* case_opt = app.add_option("--case", case_path, "MATPOWER case file (version 2)");
  auto* builtin_opt = app.add_option("--builtin", builtin, "built-in feeder: ieee33, ieee69, ieee118");
  case_opt->excludes(builtin_opt);
  app.add_option("--load-scale", load_scale, "multiply every load (P and Q) by this factor");
  app.add_option("--out-csv", out_csv, "write bus,vm_pu,va_deg rows to this file");
  app.add_flag("--verbose,-v", verbose, "print every bus voltage");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }
  if (case_path.empty() == builtin.empty()) {
    std::cerr << "error: give exactly one of --case <file.m> or --builtin <name>\n";
    return kExitBadInput;
  }
  if (!(load_scale >= 0.0) || !std::isfinite(load_scale)) {
    std::cerr << "error: --load-scale must be a finite number >= 0\n";
    return kExitBadInput;
  }
  try {
    vvc::grid::Network net =
        builtin.empty() ? vvc::grid::ReadMatpowerCase(case_path) : vvc::grid::BuiltinNetwork(builtin);
    vvc::grid::ScaleLoads(net, load_scale);
    vvc::grid::PowerFlow pf(net);
    const vvc::grid::PowerFlowResult& r = pf.Solve();
    if (verbose) {
      std::cout << "bus  vm_pu       va_deg\n";
      for (int i = 0; i < net.BusCount(); ++i) {
        std::cout << net.buses[i].number << "  " << Format("%.6f", r.vm_pu[i]) << "  "
                  << Format("%.6f", r.va_rad[i] * 180.0 / M_PI) << "\n";
      }
    }
    if (!out_csv.empty()) {
      std::ostringstream csv;
      csv << "bus,vm_pu,va_deg\n";
      for (int i = 0; i < net.BusCount(); ++i) {
        csv << net.buses[i].number << "," << Format("%.12f", r.vm_pu[i]) << ","
            << Format("%.12f", r.va_rad[i] * 180.0 / M_PI) << "\n";
      }
      vvc::core::WriteFileAtomically(out_csv, csv.str());
    }
    if (!r.converged()) {
      std::cerr << "power flow did not converge: " << vvc::grid::ToString(r.status) << " after "
                << r.iterations << " iterations (mismatch " << r.max_mismatch_pu << " pu)\n";
    }
    std::cout << "converged=" << (r.converged() ? 1 : 0) << " iterations=" << r.iterations
              << " loss_mw=" << Format("%.9f", r.loss_mw) << " vmin=" << Format("%.9f", r.vmin_pu)
              << " vmax=" << Format("%.9f", r.vmax_pu) << std::endl;
    return r.converged() ? 0 : kExitNotConverged;
  } catch (const vvc::core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const vvc::core::IoError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
}
