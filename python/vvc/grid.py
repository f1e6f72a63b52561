"""vvc.power_flow and vvc.opf: the C++ solvers (grid/powerflow.h, opf/ipopt_solver.h) with the
package's option names (the old ones accepted for one release, _names.py)."""

from . import _vvc
from ._names import merge, renamed

__all__ = ["power_flow", "opf"]

_POWER_FLOW_OLD = {"tolerance_pu": "pf_tolerance_pu", "max_iterations": "pf_max_iterations"}
_OPF_OLD = {"vmin_pu": "v_min_pu", "vmax_pu": "v_max_pu", "tolerance": "opf_tolerance",
            "max_iterations": "opf_max_iterations"}


def power_flow(net, load_scale=1.0, q_mvar=None, *, pv_mw=None, pf_tolerance_pu=None, pf_max_iterations=None,
               **deprecated):
    """AC power flow (Newton-Raphson on KLU) of ``net`` with every load times ``load_scale``.

    q_mvar: the devices' set-points (MVAr, device order, clipped to their bounds; None: the
    network's). pv_mw: every IB-ER's active power (a number or one per IB-ER, within [0, its
    capacity]; None: as the network holds). pf_tolerance_pu, pf_max_iterations: Newton's
    mismatch tolerance and iteration limit (the trainer's env.pf_*). A diverging case is
    ``converged == False`` with NaN values, never an exception. Returns a PowerFlowResult.

    A vvc.MultiphaseNetwork (``vvc.Network.from_opendss``) returns a MultiphaseResult instead:
    ``node_names`` ("671.1": bus 671, phase a), ``node_vm_pu``, ``node_va_deg`` in that order,
    ``converged``, ``loss_mw``, ``v_min_pu``, ``v_max_pu`` and the regulators' ``taps``
    (``regulate=`` overrides the script's control).
    """
    if isinstance(net, _vvc.MultiphaseNetwork):
        return _multiphase_power_flow(net, load_scale, q_mvar, pv_mw, pf_tolerance_pu, pf_max_iterations,
                                      deprecated)
    options = merge({"pf_tolerance_pu": pf_tolerance_pu, "pf_max_iterations": pf_max_iterations},
                    renamed(deprecated, _POWER_FLOW_OLD, "power_flow"), "power_flow")
    return _vvc.power_flow(net, load_scale, q_mvar, pv_mw=pv_mw, **options)


def _multiphase_power_flow(net, load_scale, q_mvar, pv_mw, pf_tolerance_pu, pf_max_iterations, options):
    """A three-phase network's power flow (grid/multiphase.h): per node in OpenDSS's bus.node
    names, the regulators under control as the script set them (``regulate=True/False``
    overrides). It has no devices yet, so q_mvar and pv_mw must be None."""
    if q_mvar is not None or pv_mw is not None:
        raise _vvc.InputError("power_flow: a MultiphaseNetwork from an OpenDSS script has no IB-ERs or SVCs "
                              "to set (q_mvar and pv_mw must be None)")
    if pf_max_iterations is not None:
        raise _vvc.InputError("power_flow: pf_max_iterations is not an option of the multiphase power flow")
    regulate = options.pop("regulate", None)
    if options:
        raise TypeError(f"power_flow() got unexpected keyword arguments {sorted(options)}")
    return _vvc.multiphase_power_flow(net, load_scale, regulate=regulate, tolerance=pf_tolerance_pu)


def opf(net, load_scale=1.0, rx_scale=1.0, mode="soft", *, pv_mw=None, cv=None, v_min_pu=None, v_max_pu=None,
        opf_tolerance=None, opf_max_iterations=None, **deprecated):
    """Loss-minimising AC OPF (Ipopt) of ``net`` with every load times ``load_scale`` and the
    IB-ERs at ``pv_mw`` MW, solved on the model with R and X times ``rx_scale``.

    mode: "soft" (violations of [v_min_pu, v_max_pu] cost ``cv`` MW per pu, the paper's
    reference OPF) or "hard" (the band as bounds; may be infeasible). opf_tolerance,
    opf_max_iterations: Ipopt's. Not solved is a status ("infeasible", "failed"), never an
    exception. Returns an OpfResult (with rx_scale != 1 its true_* values are the accurate
    network's at the model's optimum).
    """
    options = merge({"v_min_pu": v_min_pu, "v_max_pu": v_max_pu, "opf_tolerance": opf_tolerance,
                     "opf_max_iterations": opf_max_iterations},
                    renamed(deprecated, _OPF_OLD, "opf"), "opf")
    return _vvc.opf(net, load_scale, rx_scale, mode, pv_mw=pv_mw, cv=cv, **options)
