// opf: solves the loss-minimising AC OPF of a feeder and prints a one-line summary.
//
//   opf --case <file.m> | --builtin ieee33|ieee69|ieee118
//       [--ibers i,j,...] [--svcs k,...] [--load-scale X] [--pv-mw P]
//       [--rx-scale F] [--mode hard|soft] [--cv C]
//
// Devices go at the given 0-based bus indices (IB-ERs: q in [-2, 2] MVAr, SVCs:
// [0, 2] MVAr); without --ibers and --svcs a built-in feeder gets the paper's
// placement and a case file none. Every load is scaled by X and every IB-ER
// injects P MW. With --rx-scale the OPF is solved on the model with R and X
// scaled by F and its optimum is then applied to the accurate network by the
// power flow.
//
// Output (last line):
//   status=<optimal|infeasible|failed> loss_mw=<v> vmin=<pu> vmax=<pu> q_mvar=<q1;q2;...>
//   [true_loss_mw=<v> true_vmin=<pu> true_vmax=<pu>]    (with --rx-scale)
// q_mvar lists IB-ERs first, then SVCs.
// Exit codes: 0 optimal (and, with --rx-scale, the power flow converged),
// 2 bad input, 3 not optimal or power flow not converged.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/powerflow.h"
#include "vvc/opf/ipopt_solver.h"

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitNotSolved = 3;

std::string Format(const char* fmt, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), fmt, value);
  return buffer;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Loss-minimising AC optimal power flow of a distribution feeder (Ipopt)"};
  std::string case_path, builtin, mode = "soft";
  std::vector<int> ibers, svcs;
  double load_scale = 1.0, pv_mw = 0.0, rx_scale = 0.0, cv = 50.0;
  auto* case_opt = app.add_option("--case", case_path, "MATPOWER case file (version 2)");
  auto* builtin_opt = app.add_option("--builtin", builtin, "built-in feeder: ieee33, ieee69, ieee118");
  case_opt->excludes(builtin_opt);
  auto* ibers_opt =
      app.add_option("--ibers", ibers, "0-based buses of the IB-ERs, comma-separated")->delimiter(',');
  auto* svcs_opt =
      app.add_option("--svcs", svcs, "0-based buses of the SVCs, comma-separated")->delimiter(',');
  app.add_option("--load-scale", load_scale, "multiply every load (P and Q) by this factor");
  app.add_option("--pv-mw", pv_mw, "active power of every IB-ER, MW");
  auto* rx_opt = app.add_option("--rx-scale", rx_scale,
                                "solve on the model with R and X times this factor, then apply the optimum "
                                "to the accurate network");
  app.add_option("--mode", mode,
                 "voltage limits [0.95, 1.05] pu: hard (constraints) or soft (penalty cv per pu)");
  app.add_option("--cv", cv, "soft mode: cost of one pu of voltage violation, MW");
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
  if (!std::isfinite(pv_mw)) {
    std::cerr << "error: --pv-mw must be a finite number\n";
    return kExitBadInput;
  }
  try {
    vvc::opf::OpfOptions options;
    options.mode = vvc::opf::ParseVoltageMode(mode, "--mode");
    options.cv = cv;
    options.Validate();
    vvc::grid::Network net =
        builtin.empty() ? vvc::grid::ReadMatpowerCase(case_path) : vvc::grid::BuiltinNetwork(builtin);
    if (ibers_opt->count() > 0 || svcs_opt->count() > 0 || builtin.empty()) {
      vvc::grid::PlaceDevices(net, ibers, svcs, vvc::grid::DeviceOptions{});
    } else {
      const vvc::grid::DevicePlacement paper = vvc::grid::PaperPlacement(builtin);
      vvc::grid::PlaceDevices(net, paper.iber_buses, paper.svc_buses, vvc::grid::DeviceOptions{});
    }
    vvc::grid::ScaleLoads(net, load_scale);
    for (vvc::grid::Device& d : net.devices) {
      if (d.kind == vvc::grid::DeviceKind::kIber) d.p_mw = pv_mw;
    }
    const bool use_model = rx_opt->count() > 0;
    const vvc::grid::Network model = use_model ? vvc::grid::WithScaledImpedance(net, rx_scale) : net;
    const vvc::opf::OpfSummary s = vvc::opf::SolveOpf(model, options);
    if (!s.optimal()) {
      std::cerr << "OPF not optimal: " << s.message << " after " << s.iterations << " iterations\n";
    }
    std::ostringstream line;
    line << "status=" << vvc::opf::ToString(s.status) << " loss_mw=" << Format("%.9f", s.loss_mw)
         << " vmin=" << Format("%.9f", s.vmin_pu) << " vmax=" << Format("%.9f", s.vmax_pu) << " q_mvar=";
    for (size_t d = 0; d < s.q_mvar.size(); ++d) line << (d ? ";" : "") << Format("%.6f", s.q_mvar[d]);
    bool ok = s.optimal();
    if (use_model) {
      vvc::grid::Network accurate = net;
      for (int d = 0; d < accurate.DeviceCount(); ++d) accurate.devices[d].q_mvar = s.q_mvar[d];
      vvc::grid::PowerFlow pf(accurate);
      const vvc::grid::PowerFlowResult& r = pf.Solve();
      if (!r.converged()) {
        std::cerr << "power flow of the accurate network did not converge: " << vvc::grid::ToString(r.status)
                  << "\n";
        ok = false;
      }
      const double nan = std::nan("");
      line << " true_loss_mw=" << Format("%.9f", r.converged() ? r.loss_mw : nan)
           << " true_vmin=" << Format("%.9f", r.converged() ? r.vmin_pu : nan)
           << " true_vmax=" << Format("%.9f", r.converged() ? r.vmax_pu : nan);
    }
    std::cout << line.str() << std::endl;
    return ok ? 0 : kExitNotSolved;
  } catch (const vvc::core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const vvc::core::IoError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
}
