// powerflow: solves the base case of a feeder and prints a one-line summary.
//
//   powerflow --case <file.m> | --builtin ieee33|ieee69|ieee118
//             [--load-scale X] [--out-csv <path>] [--verbose]
//             [--copies N [--tie-r R] [--tie-x X] [--ibers ..] [--svcs ..] --write-case <out.m>]
//
// With --copies the feeder is replicated (grid/replicate.h: N copies hung off
// the first copy's substation, the devices repeated in each: the paper's
// placement on a built-in feeder, or --ibers/--svcs) and solved; --write-case
// writes it as a MATPOWER case and prints the trainer's network keys for it.
//
// Output (last line): converged=<0|1> iterations=<n> loss_mw=<v> vmin=<pu> vmax=<pu>
// Exit codes: 0 converged, 2 bad input, 3 not converged.
#include <cmath>
#include <iostream>
#include <sstream>

#include "../common/cli.h"
#include "vvc/core/atomic_file.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/replicate.h"

using vvc::apps::FormatNumber;

int main(int argc, char** argv) {
  CLI::App app{"Solve the AC power flow of a distribution feeder (Newton-Raphson, KLU)"};
  vvc::apps::NetworkSource source;
  std::string out_csv;
  double load_scale = 1.0;
  bool verbose = false;
  std::string write_case;
  vvc::grid::ReplicateOptions copies;
  copies.copies = 1;
  source.AddOptions(app);
  source.AddDeviceOptions(app);
  app.add_option("--copies", copies.copies, "replicate the feeder N times (a synthetic large feeder)");
  app.add_option("--tie-r", copies.tie_r_pu, "R of each copy's tie line, pu (default 1e-3)");
  app.add_option("--tie-x", copies.tie_x_pu, "X of each copy's tie line, pu (default 1e-3)");
  app.add_option("--write-case", write_case, "write the (replicated) feeder as a MATPOWER case file");
  app.add_option("--load-scale", load_scale, "multiply every load (P and Q) by this factor");
  app.add_option("--out-csv", out_csv, "write bus,vm_pu,va_deg rows to this file");
  app.add_flag("--verbose,-v", verbose, "print every bus voltage");
  return vvc::apps::RunCommandLine(app, argc, argv, [&] {
    source.Check();
    vvc::apps::CheckFiniteAtLeast(load_scale, 0.0, "--load-scale");
    vvc::grid::Network net = vvc::grid::ReplicateFeeder(source.LoadWithDevices(), copies);
    if (!write_case.empty()) {
      vvc::grid::WriteMatpowerCase(net, write_case);
      std::string ibers, svcs;
      for (const vvc::grid::Device& d : net.devices) {
        std::string& list = d.kind == vvc::grid::DeviceKind::kIber ? ibers : svcs;
        list += (list.empty() ? "" : ", ") + std::to_string(d.bus);
      }
      std::cout << "wrote " << write_case << ": " << net.BusCount() << " buses, " << net.DeviceCount()
                << " devices. Trainer keys:\nnetwork:\n  feeder: \"\"\n  case_file: " << write_case
                << "\n  iber_buses: [" << ibers << "]\n  svc_buses: [" << svcs << "]\n";
    }
    vvc::grid::ScaleLoads(net, load_scale);
    vvc::grid::PowerFlow pf(net);
    const vvc::grid::PowerFlowResult& r = pf.Solve();
    if (verbose) {
      std::cout << "bus  vm_pu       va_deg\n";
      for (int i = 0; i < net.BusCount(); ++i) {
        std::cout << net.buses[i].number << "  " << FormatNumber("%.6f", r.vm_pu[i]) << "  "
                  << FormatNumber("%.6f", r.va_rad[i] * 180.0 / M_PI) << "\n";
      }
    }
    if (!out_csv.empty()) {
      std::ostringstream csv;
      csv << "bus,vm_pu,va_deg\n";
      for (int i = 0; i < net.BusCount(); ++i) {
        csv << net.buses[i].number << "," << FormatNumber("%.12f", r.vm_pu[i]) << ","
            << FormatNumber("%.12f", r.va_rad[i] * 180.0 / M_PI) << "\n";
      }
      vvc::core::WriteFileAtomically(out_csv, csv.str());
    }
    if (!r.converged()) {
      std::cerr << "power flow did not converge: " << vvc::grid::ToString(r.status) << " after "
                << r.iterations << " iterations (mismatch " << r.max_mismatch_pu << " pu)\n";
    }
    std::cout << "converged=" << (r.converged() ? 1 : 0) << " iterations=" << r.iterations
              << " loss_mw=" << FormatNumber("%.9f", r.loss_mw) << " vmin=" << FormatNumber("%.9f", r.vmin_pu)
              << " vmax=" << FormatNumber("%.9f", r.vmax_pu) << std::endl;
    return r.converged() ? 0 : vvc::apps::kExitNotSolved;
  });
}
