// vvc.opf: the loss-minimising AC OPF (Ipopt). Ipopt calls are serialised
// process-wide by the opf library (Debian's sequential MUMPS); the GIL is
// released meanwhile, so other Python threads run.
#include <pybind11/stl.h>

#include <cmath>
#include <optional>

#include "bindings.h"
#include "vvc/core/error.h"
#include "vvc/grid/powerflow.h"
#include "vvc/opf/ipopt_solver.h"

namespace vvc::python {

namespace {

using core::InputError;
constexpr double kDegPerRad = 180.0 / M_PI;

struct OpfResult {
  opf::OpfSummary summary;
  double rx_scale = 1.0;
  // rx_scale != 1: the optimum applied to the accurate network by a power flow.
  std::optional<grid::PowerFlowResult> accurate;
};

py::array_t<double> EigenToArray(const Eigen::VectorXd& v, double factor = 1.0) {
  py::array_t<double> a(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) a.mutable_data()[i] = v[i] * factor;
  return a;
}

py::object AccurateValue(const OpfResult& r, double grid::PowerFlowResult::*field) {
  if (!r.accurate || !r.accurate->converged()) return py::none();
  return py::float_((*r.accurate).*field);
}

}  // namespace

void BindOpf(py::module_& m) {
  py::class_<OpfResult>(m, "OpfResult",
                        "The outcome of vvc.opf; with rx_scale != 1 the values are the model's and the "
                        "true_* ones the accurate network's at the model's optimum.")
      .def_property_readonly("status", [](const OpfResult& r) { return opf::ToString(r.summary.status); })
      .def_property_readonly("optimal", [](const OpfResult& r) { return r.summary.optimal(); })
      .def_property_readonly("message", [](const OpfResult& r) { return r.summary.message; })
      .def_property_readonly("objective", [](const OpfResult& r) { return r.summary.objective; })
      .def_property_readonly("loss_mw", [](const OpfResult& r) { return r.summary.loss_mw; })
      .def_property_readonly("violation_pu", [](const OpfResult& r) { return r.summary.violation_pu; })
      .def_property_readonly("v_min_pu", [](const OpfResult& r) { return r.summary.vmin_pu; })
      .def_property_readonly("v_max_pu", [](const OpfResult& r) { return r.summary.vmax_pu; })
      .def_property_readonly("vmin_pu",
                             [](const OpfResult& r) {
                               Deprecated("OpfResult.vmin_pu", "v_min_pu");
                               return r.summary.vmin_pu;
                             })
      .def_property_readonly("vmax_pu",
                             [](const OpfResult& r) {
                               Deprecated("OpfResult.vmax_pu", "v_max_pu");
                               return r.summary.vmax_pu;
                             })
      .def_property_readonly("iterations", [](const OpfResult& r) { return r.summary.iterations; })
      .def_property_readonly("solve_seconds", [](const OpfResult& r) { return r.summary.solve_seconds; })
      .def_property_readonly("slack_p_mw", [](const OpfResult& r) { return r.summary.slack_p_mw; })
      .def_property_readonly("slack_q_mvar", [](const OpfResult& r) { return r.summary.slack_q_mvar; })
      .def_property_readonly("q_mvar", [](const OpfResult& r) { return CopyToArray(r.summary.q_mvar); })
      .def_property_readonly("vm_pu", [](const OpfResult& r) { return EigenToArray(r.summary.vm_pu); })
      .def_property_readonly("va_deg",
                             [](const OpfResult& r) { return EigenToArray(r.summary.va_rad, kDegPerRad); })
      .def_readonly("rx_scale", &OpfResult::rx_scale)
      .def_property_readonly(
          "true_converged",
          [](const OpfResult& r) -> py::object {
            if (!r.accurate) return py::none();
            return py::bool_(r.accurate->converged());
          },
          "rx_scale != 1: whether the accurate network's power flow converged (else None).")
      .def_property_readonly(
          "true_loss_mw",
          [](const OpfResult& r) { return AccurateValue(r, &grid::PowerFlowResult::loss_mw); })
      .def_property_readonly(
          "true_v_min_pu",
          [](const OpfResult& r) { return AccurateValue(r, &grid::PowerFlowResult::vmin_pu); })
      .def_property_readonly(
          "true_v_max_pu",
          [](const OpfResult& r) { return AccurateValue(r, &grid::PowerFlowResult::vmax_pu); })
      .def_property_readonly("true_vmin_pu",
                             [](const OpfResult& r) {
                               Deprecated("OpfResult.true_vmin_pu", "true_v_min_pu");
                               return AccurateValue(r, &grid::PowerFlowResult::vmin_pu);
                             })
      .def_property_readonly("true_vmax_pu",
                             [](const OpfResult& r) {
                               Deprecated("OpfResult.true_vmax_pu", "true_v_max_pu");
                               return AccurateValue(r, &grid::PowerFlowResult::vmax_pu);
                             })
      .def("__repr__", [](const OpfResult& r) {
        return "<vvc.OpfResult " + std::string(opf::ToString(r.summary.status)) +
               ", loss_mw=" + std::to_string(r.summary.loss_mw) + ">";
      });

  m.def(
      "opf",
      [](const grid::Network& network, double load_scale, double rx_scale, const std::string& mode,
         const py::object& pv_mw, std::optional<double> cv, std::optional<double> v_min_pu,
         std::optional<double> v_max_pu, std::optional<double> opf_tolerance,
         std::optional<int> opf_max_iterations) {
        opf::OpfOptions o;
        o.mode = opf::ParseVoltageMode(mode, "mode");
        if (cv) o.cv = *cv;
        if (v_min_pu) o.vmin_pu = *v_min_pu;
        if (v_max_pu) o.vmax_pu = *v_max_pu;
        if (opf_tolerance) o.tolerance = *opf_tolerance;
        if (opf_max_iterations) o.max_iterations = *opf_max_iterations;
        o.Validate();
        if (!(rx_scale > 0.0) || !std::isfinite(rx_scale))
          throw InputError("rx_scale must be a finite number > 0, got " + std::to_string(rx_scale));
        if (network.DeviceCount() == 0)
          throw InputError("opf: network '" + network.name + "' has no devices");
        grid::Network net = OperatingPoint(network, load_scale, pv_mw, py::none());
        py::gil_scoped_release release;
        OpfResult r;
        r.rx_scale = rx_scale;
        if (rx_scale == 1.0) {
          r.summary = opf::SolveOpf(net, o);
        } else {
          r.summary = opf::SolveOpf(grid::WithScaledImpedance(net, rx_scale), o);
          for (int d = 0; d < net.DeviceCount(); ++d) net.devices[d].q_mvar = r.summary.q_mvar[d];
          grid::PowerFlow pf(net);
          r.accurate = pf.Solve();
        }
        return r;
      },
      py::arg("net"), py::arg("load_scale") = 1.0, py::arg("rx_scale") = 1.0, py::arg("mode") = "soft",
      py::kw_only(), py::arg("pv_mw") = py::none(), py::arg("cv") = py::none(),
      py::arg("v_min_pu") = py::none(), py::arg("v_max_pu") = py::none(),
      py::arg("opf_tolerance") = py::none(), py::arg("opf_max_iterations") = py::none(),
      "Loss-minimising AC OPF (Ipopt) of `net` with every load times `load_scale` and the IB-ERs at `pv_mw` "
      "MW, solved on the model with R and X times `rx_scale`. mode='hard': voltage limits as bounds (may "
      "be infeasible); 'soft': violations cost cv MW per pu. Not solved is a status ('infeasible', "
      "'failed'), never an exception.");
}

}  // namespace vvc::python
