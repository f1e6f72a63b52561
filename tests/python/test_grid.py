"""vvc.Network, vvc.power_flow and vvc.opf against MATPOWER's results (../shared/data)."""

import csv

import numpy as np
import pytest

import vvc
from conftest import python_progress_during

CASES = {"case33bw": "ieee33", "case69": "ieee69", "case118zh": "ieee118"}
# Base-case losses of shared/data/README.md (MATPOWER runpf), kW.
BASE_LOSS_KW = {"case33bw": 202.677, "case69": 224.992, "case118zh": 1298.092}
PAPER_PLACEMENT = {"case33bw": ([17, 21, 24], [32]), "case69": ([5, 22, 44, 63], [13])}


def read_pf(shared_data, case):
    with open(shared_data / "reference" / f"pf_{case}.csv") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["vm_pu"]) for r in rows]), np.array([float(r["va_deg"]) for r in rows])


@pytest.mark.parametrize("case", sorted(CASES))
def test_power_flow_matches_matpower(shared_data, case):
    net = vvc.Network.from_matpower(shared_data / "cases" / f"{case}.m")
    assert net.device_count == 0
    pf = vvc.power_flow(net)
    assert pf.converged and pf.status == "converged"
    assert 1 <= pf.iterations <= 10
    vm, va = read_pf(shared_data, case)
    assert pf.vm_pu.shape == (net.bus_count,) and pf.vm_pu.dtype == np.float64
    np.testing.assert_allclose(pf.vm_pu, vm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pf.va_deg, va, rtol=0, atol=1e-8)
    assert pf.loss_mw * 1000 == pytest.approx(BASE_LOSS_KW[case], abs=1e-3)
    assert pf.v_min_pu == pytest.approx(vm.min(), abs=1e-9) and pf.v_max_pu == pytest.approx(vm.max(), abs=1e-9)
    assert pf.branch_loss_mw.sum() == pytest.approx(pf.loss_mw, rel=1e-9)


@pytest.mark.parametrize("case", sorted(CASES))
def test_builtin_feeder_is_the_matpower_case_with_the_papers_devices(shared_data, case):
    builtin = vvc.Network.builtin(CASES[case])
    assert builtin.bus_count == vvc.Network.from_matpower(shared_data / "cases" / f"{case}.m").bus_count
    assert builtin.device_kinds.count("iber") >= 3 and builtin.device_kinds[-1] == "svc"
    np.testing.assert_allclose(vvc.power_flow(builtin).vm_pu, read_pf(shared_data, case)[0], atol=1e-9)
    assert builtin.device_buses == sorted(builtin.device_buses[: builtin.device_kinds.count("iber")]) + [
        b for b, k in zip(builtin.device_buses, builtin.device_kinds) if k == "svc"
    ]
    if case in PAPER_PLACEMENT:
        ibers, svcs = PAPER_PLACEMENT[case]
        assert builtin.device_buses == ibers + svcs
        np.testing.assert_array_equal(builtin.q_min_mvar, [-2.0] * len(ibers) + [0.0] * len(svcs))
        np.testing.assert_array_equal(builtin.q_max_mvar, [2.0] * (len(ibers) + len(svcs)))


def opf_points(shared_data):
    with open(shared_data / "reference" / "opf_points.csv") as f:
        return list(csv.DictReader(f))


def test_opf_matches_matpower_runopf(shared_data):
    rows = opf_points(shared_data)
    assert len(rows) == 18
    for row in rows:
        ibers, svcs = PAPER_PLACEMENT[row["case"]]
        net = vvc.Network.from_matpower(shared_data / "cases" / f"{row['case']}.m", iber_buses=ibers, svc_buses=svcs)
        r = vvc.opf(net, load_scale=float(row["load_scale"]), mode="hard", pv_mw=float(row["pv_mw"]))
        if row["success"] == "1":
            assert r.status == "optimal" and r.optimal, row
            assert r.loss_mw == pytest.approx(float(row["loss_mw"]), abs=1e-6), row
            assert r.v_min_pu == pytest.approx(float(row["vmin"]), abs=1e-6)
            assert r.v_max_pu == pytest.approx(float(row["vmax"]), abs=1e-6)
            assert r.q_mvar.shape == (len(ibers) + len(svcs),)
            # At the optimum the power flow with its set-points gives the same loss.
            pf = vvc.power_flow(net, load_scale=float(row["load_scale"]), q_mvar=r.q_mvar, pv_mw=float(row["pv_mw"]))
            assert pf.loss_mw == pytest.approx(r.loss_mw, abs=1e-7)
            np.testing.assert_allclose(pf.vm_pu, r.vm_pu, atol=1e-6)
        else:
            assert r.status != "optimal", row
            soft = vvc.opf(net, load_scale=float(row["load_scale"]), mode="soft", pv_mw=float(row["pv_mw"]))
            assert soft.status == "optimal" and soft.violation_pu > 0


def test_opf_on_the_reference_model_reports_the_accurate_network():
    net = vvc.Network.builtin("ieee33")
    exact = vvc.opf(net)
    assert exact.rx_scale == 1.0 and exact.true_loss_mw is None and exact.true_converged is None
    model = vvc.opf(net, rx_scale=1.5)
    assert model.status == "optimal" and model.true_converged
    pf = vvc.power_flow(net, q_mvar=model.q_mvar)
    assert model.true_loss_mw == pytest.approx(pf.loss_mw, abs=1e-12)
    assert model.loss_mw > model.true_loss_mw  # the model's branches are 1.5x as resistive
    assert model.true_loss_mw >= exact.loss_mw - 1e-9  # the accurate optimum is no worse


def test_set_points_are_clipped_and_ib_er_power_is_injected():
    net = vvc.Network.builtin("ieee33")
    far = vvc.power_flow(net, q_mvar=[9.0, -9.0, 9.0, -9.0])
    clipped = vvc.power_flow(net, q_mvar=np.array([2.0, -2.0, 2.0, 0.0]))
    np.testing.assert_array_equal(far.vm_pu, clipped.vm_pu)
    base = vvc.power_flow(net)
    pv = vvc.power_flow(net, pv_mw=1.0)
    assert pv.loss_mw != base.loss_mw
    np.testing.assert_array_equal(vvc.power_flow(net, pv_mw=[1.0, 1.0, 1.0]).vm_pu, pv.vm_pu)
    np.testing.assert_array_equal(vvc.power_flow(net, pv_mw=np.int64(1)).vm_pu, pv.vm_pu)
    assert vvc.power_flow(net, load_scale=0.0).loss_mw == pytest.approx(0.0, abs=1e-12)


def test_network_properties_and_copies(shared_data):
    net = vvc.Network.builtin("ieee33")
    assert (net.bus_count, net.device_count, net.slack_bus, net.base_mva) == (33, 4, 0, 10.0)
    assert net.total_load_mw == pytest.approx(3.715) and net.load_p_mw.sum() == pytest.approx(3.715)
    assert list(net.bus_numbers[:3]) == [1, 2, 3]
    assert set(vvc.FEEDERS) == {"ieee33", "ieee69", "ieee118"}
    scaled = net.with_scaled_impedance(1.5)
    assert 1.5 < vvc.power_flow(scaled).loss_mw / vvc.power_flow(net).loss_mw < 1.8  # and deeper voltage drops
    moved = net.with_devices(iber_buses=[5], svc_buses=[], iber_q_max_mvar=1.0)
    assert moved.device_buses == [5] and list(moved.q_max_mvar) == [1.0] and net.device_count == 4
    big = vvc.Network.builtin("ieee118", iber_p_max_mw=2.0)
    assert set(big.p_max_mw) == {2.0, 0.0}
    assert "33 buses" in repr(net)


def test_bad_input_is_a_clear_exception(tmp_path, shared_data):
    with pytest.raises(vvc.InputError, match="unknown built-in feeder 'ieee8500'.*ieee123"):
        vvc.Network.builtin("ieee8500")
    assert issubclass(vvc.InputError, ValueError) and issubclass(vvc.IoError, OSError)
    with pytest.raises(vvc.IoError):
        vvc.Network.from_matpower(tmp_path / "missing.m")
    bad = tmp_path / "bad.m"
    bad.write_text(
        "function mpc = bad\nmpc.version = '2';\nmpc.baseMVA = 10;\nmpc.bus = [\n"
        " 1 3 0 0 0 0 1 1 0 12.66 1 1.1 0.9;\n"
        " 2 1 x 0 0 0 1 1 0 12.66 1 1.1 0.9;\n];\n"  # line 6: a non-numeric entry
    )
    with pytest.raises(vvc.InputError, match="bad.m:6"):
        vvc.Network.from_matpower(bad)
    case = shared_data / "cases" / "case33bw.m"
    with pytest.raises(vvc.InputError, match="out of range"):
        vvc.Network.from_matpower(case, iber_buses=[40])
    with pytest.raises(vvc.InputError, match="slack"):
        vvc.Network.from_matpower(case, iber_buses=[0])
    with pytest.raises(vvc.InputError, match="integers"):
        vvc.Network.from_matpower(case, iber_buses=[1.5])
    net = vvc.Network.builtin("ieee33")
    with pytest.raises(vvc.InputError, match=r"expected shape \(4,\)"):
        vvc.power_flow(net, q_mvar=[1.0, 2.0])
    with pytest.raises(vvc.InputError, match="not finite"):
        vvc.power_flow(net, q_mvar=[0.0, np.nan, 0.0, 0.0])
    with pytest.raises(vvc.InputError, match="load_scale"):
        vvc.power_flow(net, load_scale=-1.0)
    with pytest.raises(vvc.InputError, match="expected an array of numbers"):
        vvc.power_flow(net, q_mvar="abc")
    with pytest.raises(vvc.InputError, match="one value per IB-ER"):
        vvc.power_flow(net, pv_mw=[1.0, 2.0])
    with pytest.raises(vvc.InputError, match="mode"):
        vvc.opf(net, mode="medium")
    with pytest.raises(vvc.InputError, match="rx_scale"):
        vvc.opf(net, rx_scale=0.0)
    with pytest.raises(vvc.InputError, match="no devices"):
        vvc.opf(vvc.Network.from_matpower(case))
    with pytest.raises(vvc.InputError, match="factor"):
        net.with_scaled_impedance(-1)
    with pytest.raises(vvc.InputError):
        vvc.power_flow(net, pf_tolerance_pu=-1.0)


def test_a_diverging_power_flow_is_a_status():
    pf = vvc.power_flow(vvc.Network.builtin("ieee33"), load_scale=40.0)
    assert not pf.converged and pf.status != "converged"
    assert np.isnan(pf.loss_mw) and np.isnan(pf.vm_pu).all()  # the last iterate means nothing


def test_opf_and_power_flow_release_the_gil():
    net = vvc.Network.builtin("ieee118")
    assert python_progress_during(lambda: [vvc.opf(net) for _ in range(8)]) > 20
    assert python_progress_during(lambda: [vvc.power_flow(net) for _ in range(2500)]) > 20


@pytest.mark.parametrize("kind", ["volt_var", "droop"])
def test_local_control_is_the_curves_equilibrium_in_an_independent_power_flow(kind):
    # The law written here from IEEE 1547-2018's Category B points (and the droop's
    # line), in per unit of each device's reactive limit; the equilibrium's q set on
    # the devices in vvc.power_flow gives back voltages at which the law is that q.
    net = vvc.Network.builtin("ieee33")
    lo, hi = np.asarray(net.q_min_mvar), np.asarray(net.q_max_mvar)

    def law(v):
        if kind == "volt_var":
            q_pu = np.interp(v, [0.92, 0.98, 1.02, 1.08], [0.44, 0.0, 0.0, -0.44])
        else:
            q_pu = np.clip(20.0 * (1.0 - v), -1.0, 1.0)
        return np.clip(np.where(q_pu >= 0, q_pu * np.maximum(hi, 0), q_pu * np.maximum(-lo, 0)), lo, hi)

    for load in (1.6, 1.0, 0.3):
        r = vvc.local_control(net, kind, load, pv_mw=0.5)
        assert r.converged and r.status == "converged", r
        pf = vvc.power_flow(net, load, r.q_mvar, pv_mw=0.5)
        v = np.asarray(pf.vm_pu)[np.asarray(net.device_buses)]
        np.testing.assert_allclose(r.v_pu, v, atol=1e-8)
        np.testing.assert_allclose(r.q_mvar, law(v), atol=1e-5)
    with pytest.raises(vvc.InputError, match="'volt_var' or 'droop'"):
        vvc.local_control(net, "curve")
    with pytest.raises(vvc.InputError, match="V1 < V2"):
        vvc.local_control(net, volt_var_v_pu=[1.0, 0.9, 1.02, 1.08])


def test_an_opendss_script_reads_and_solves_as_opendss(source_dir, tmp_path):
    # IEEE 13 from its published script: node names in OpenDSS's bus.node
    # notation; under the script's own regulator control (taps 9/6/9, as
    # OpenDSS's), every node's voltage is OpenDSS's solution to 1e-4 pu and
    # 0.01 degrees (tests/data/opendss/ieee13/ref_opendss_dsscapi.csv).
    data = source_dir / "tests" / "data" / "opendss" / "ieee13"
    net = vvc.Network.from_opendss(data / "IEEE13Nodeckt.dss")
    assert isinstance(net, vvc.MultiphaseNetwork)
    assert net.name == "ieee13nodeckt" and net.regulate and net.regulator_count == 3
    assert "671" in net.bus_names and net.load_count == 15
    result = vvc.power_flow(net)
    assert result.converged and result.control_iterations > 0
    np.testing.assert_allclose(result.taps, [1.05625, 1.0375, 1.05625], atol=1e-12)
    with open(data / "ref_opendss_dsscapi.csv", newline="") as f:
        reference = {f"{row['bus']}.{row['node']}": row for row in csv.DictReader(f)}
    assert sorted(result.node_names) == sorted(reference)
    for name, vm, va in zip(result.node_names, result.node_vm_pu, result.node_va_deg):
        assert vm == pytest.approx(float(reference[name]["vm_pu"]), abs=1e-4), name
        assert (va - float(reference[name]["va_deg"]) + 180) % 360 - 180 == pytest.approx(0, abs=0.01), name
    assert "671.1" in result.node_names and all(n == n.lower() for n in result.node_names)
    assert 0 < result.loss_mw < 0.2 * result.source_mw
    assert result.v_min_pu <= result.node_vm_pu.min() + 1e-12
    # Without control, the taps stay at 1 and the far end is lower.
    fixed = vvc.power_flow(net, regulate=False)
    np.testing.assert_array_equal(fixed.taps, [1.0, 1.0, 1.0])
    assert fixed.node_vm_pu[result.node_names.index("675.1")] < result.node_vm_pu[result.node_names.index("675.1")]
    # Heavier loads, more loss.
    assert vvc.power_flow(net, 1.2).loss_mw > result.loss_mw
    with pytest.raises(vvc.InputError, match="q_mvar and pv_mw must be None"):
        vvc.power_flow(net, q_mvar=[0.0])
    # The built-in ieee13 is the published script: the same solution.
    assert vvc.Network.builtin_three_phase_names() == ["ieee13", "ieee34", "ieee37", "ieee123"]
    built_in = vvc.Network.builtin("ieee13")
    assert isinstance(built_in, vvc.MultiphaseNetwork)
    np.testing.assert_array_equal(vvc.power_flow(built_in).node_vm_pu, result.node_vm_pu)
    assert vvc.power_flow(vvc.Network.builtin("ieee123")).converged
    # A mistake in a script names its file, line and element.
    bad = tmp_path / "bad.dss"
    bad.write_text("new circuit.x basekv=4.16 bus1=s\nnew load.l1 bus1=s kw=1\n~ kwh=3\n")
    with pytest.raises(vvc.InputError, match=r"bad\.dss:2 \(load\.l1\).*kwh"):
        vvc.Network.from_opendss(bad)
