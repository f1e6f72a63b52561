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
#include <cmath>
#include <iostream>
#include <sstream>

#include "../common/cli.h"
#include "vvc/grid/powerflow.h"
#include "vvc/opf/ipopt_solver.h"

using vvc::apps::FormatNumber;

int main(int argc, char** argv) {
  CLI::App app{"Loss-minimising AC optimal power flow of a distribution feeder (Ipopt)"};
  vvc::apps::NetworkSource source;
  std::string mode = "soft";
  double load_scale = 1.0, pv_mw = 0.0, rx_scale = 0.0, cv = 50.0;
  source.AddOptions(app);
  source.AddDeviceOptions(app);
  app.add_option("--load-scale", load_scale, "multiply every load (P and Q) by this factor");
  app.add_option("--pv-mw", pv_mw, "active power of every IB-ER, MW");
  auto* rx_opt = app.add_option("--rx-scale", rx_scale,
                                "solve on the model with R and X times this factor, then apply the optimum "
                                "to the accurate network");
  app.add_option("--mode", mode,
                 "voltage limits [0.95, 1.05] pu: hard (constraints) or soft (penalty cv per pu)");
  app.add_option("--cv", cv, "soft mode: cost of one pu of voltage violation, MW");
  return vvc::apps::RunCommandLine(app, argc, argv, [&] {
    source.Check();
    vvc::apps::CheckFiniteAtLeast(load_scale, 0.0, "--load-scale");
    vvc::apps::CheckFinite(pv_mw, "--pv-mw");
    vvc::opf::OpfOptions options;
    options.mode = vvc::opf::ParseVoltageMode(mode, "--mode");
    options.cv = cv;
    options.Validate();
    vvc::grid::Network net = source.LoadWithDevices();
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
    line << "status=" << vvc::opf::ToString(s.status) << " loss_mw=" << FormatNumber("%.9f", s.loss_mw)
         << " vmin=" << FormatNumber("%.9f", s.vmin_pu) << " vmax=" << FormatNumber("%.9f", s.vmax_pu)
         << " q_mvar=";
    for (size_t d = 0; d < s.q_mvar.size(); ++d) line << (d ? ";" : "") << FormatNumber("%.6f", s.q_mvar[d]);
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
      line << " true_loss_mw=" << FormatNumber("%.9f", r.converged() ? r.loss_mw : nan)
           << " true_vmin=" << FormatNumber("%.9f", r.converged() ? r.vmin_pu : nan)
           << " true_vmax=" << FormatNumber("%.9f", r.converged() ? r.vmax_pu : nan);
    }
    std::cout << line.str() << std::endl;
    return ok ? 0 : vvc::apps::kExitNotSolved;
  });
}
