"""Hard voltage limits from Python: vvc.SafetyLayer (deployment, against vvc.power_flow as the
oracle) and environments with safety.mode projection (info["cost"], the layer's info)."""

import numpy as np
import pytest

import vvc

CFG = {"safety": {"mode": "projection"}, "scenario": {"train_days": 1, "test_days": 1}}


def measured(net, load_scale, applied):
    """The operating point a deployed controller measures: each bus's net injection."""
    pf = vvc.power_flow(net, load_scale, q_mvar=applied)
    assert pf.converged
    return pf.p_mw, pf.q_mvar


def test_safety_layer_moves_an_unsafe_proposal_into_the_band_by_the_true_power_flow():
    net = vvc.Network.builtin("ieee33")
    applied = np.zeros(4)
    p, q = measured(net, 1.2, applied)
    layer = vvc.SafetyLayer(net)
    proposal = np.array([-2.0, -2.0, -2.0, 0.0])  # absorbing: deep under 0.95
    assert vvc.power_flow(net, 1.2, q_mvar=proposal).v_min_pu < 0.94
    safe, report = layer.project(proposal, p_mw=p, q_mvar=q, applied_mvar=applied)
    assert report["status"] == "corrected" and report["in_band"]
    check = vvc.power_flow(net, 1.2, q_mvar=safe)
    assert check.v_min_pu >= 0.95 - 1e-6 and check.v_max_pu <= 1.05 + 1e-6
    assert report["v_min_pu"] == pytest.approx(check.v_min_pu, abs=1e-7)
    assert report["correction_mvar"] == pytest.approx(np.linalg.norm(safe - proposal), abs=1e-12)
    assert report["proposal_violation_pu"] > 0.01
    # A safe proposal is returned unchanged, after one power flow.
    same, r = layer.project(safe, p_mw=p, q_mvar=q, applied_mvar=applied)
    assert r["status"] == "safe" and r["power_flows"] == 1
    np.testing.assert_array_equal(same, safe)
    # The operating point is the measurement's, whatever the devices were at.
    p2, q2 = measured(net, 1.2, np.array([0.5, -0.3, 0.2, 1.0]))
    moved, _ = layer.project(proposal, p_mw=p2, q_mvar=q2, applied_mvar=[0.5, -0.3, 0.2, 1.0])
    np.testing.assert_allclose(moved, safe, atol=1e-6)


def test_safety_layer_flags_what_cannot_be_made_safe_and_rejects_bad_input():
    net = vvc.Network.builtin("ieee33")
    p, q = measured(net, 2.5, np.zeros(4))  # no set-points hold 0.95 at these loads
    safe, report = vvc.SafetyLayer(net).project(np.zeros(4), p_mw=p, q_mvar=q, applied_mvar=np.zeros(4))
    assert report["status"] == "infeasible" and not report["in_band"]
    assert report["excursion_pu"] > 0 and np.all(np.isfinite(safe))
    with pytest.raises(vvc.InputError, match="proposal_mvar"):
        vvc.SafetyLayer(net).project([0.0, np.nan, 0.0, 0.0], p_mw=p, q_mvar=q, applied_mvar=np.zeros(4))
    with pytest.raises(vvc.InputError, match="margin_pu"):
        vvc.SafetyLayer(net, margin_pu=-1.0)


def test_an_environment_with_the_layer_never_leaves_the_band_and_reports_its_cost():
    env = vvc.make_env(reference=None, config=CFG, cache_dir="", quiet=True)
    plain = vvc.make_env(reference=None, config={"scenario": CFG["scenario"]}, cache_dir="", quiet=True)
    env.reset(seed=1)
    plain.reset(seed=1)
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(96):
        a = rng.uniform(env.action_space.low, env.action_space.high)
        unshielded = plain.evaluate(a)[1]
        _, reward, _, _, info = env.step(a)
        assert not info["violated"] and info["cost"] <= 1e-6 * 33
        assert info["proposal_violation_pu"] == pytest.approx(unshielded["violation_pu"], abs=1e-7)
        if info["safety_status"] == "safe":
            np.testing.assert_array_equal(info["action_mvar"], np.clip(a, env.action_space.low, env.action_space.high))
        else:
            moved += 1
            assert info["safety_status"] == "corrected" and info["correction_mvar"] > 0
            assert reward == pytest.approx(-info["loss_mw"] - 50 * info["proposal_violation_pu"], abs=1e-9)
        plain.step(info["action_mvar"])  # the plain twin follows the applied actions
    assert 5 < moved < 96
    # Without the layer: the cost is the violation, no safety keys.
    plain.reset(seed=1)
    _, _, _, _, info = plain.step(np.full(4, -2.0))
    assert info["cost"] == info["violation_pu"] and "safety_status" not in info


def test_a_vector_environment_reports_the_applied_actions_and_the_layers_info():
    venv = vvc.make_vec_env(num_envs=3, num_threads=2, reference=None, config=CFG, cache_dir="", quiet=True)
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.full((3, 4), -2.0))
    assert list(info["safety_status"]) == ["corrected"] * 3
    assert np.all(info["cost"] <= 1e-6 * 33)
    assert np.all(info["action_mvar"][:, :3] > -2.0)  # moved off the bound the proposal asked for
    assert np.all(info["correction_mvar"] > 0)
    venv.close()
