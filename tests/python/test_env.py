"""The single environment: spaces, episodes, determinism, the residual action, errors,
and the package without gymnasium (with it: test_conventions.py, against stand-ins)."""

import os
import tempfile

import numpy as np
import pytest

import vvc
from conftest import python_progress_during

DAYS = 3


@pytest.fixture(scope="module")
def env_args(cache_dir):
    return dict(feeder="ieee33", days=DAYS, reference="reference", cache_dir=cache_dir)


def policy(obs, k, low, high):
    """A deterministic state-dependent action (so mixed-up states would show)."""
    return np.clip(np.sin(0.37 * k + np.arange(len(low))) * 1.5 + 0.1 * float(obs[70]), low, high)


def run(env, steps, seed=None):
    obs, info = env.reset(seed=seed)
    out = [obs]
    low, high = env.action_space.low, env.action_space.high
    for k in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs, k, low, high))
        out.append(obs)
        out.append(np.array([reward]))
        if truncated:
            obs, info = env.reset()
            out.append(obs)
    return np.concatenate(out)


def test_spaces_and_observations(env_args):
    env = vvc.make_env(**env_args)
    net = vvc.Network.builtin("ieee33")
    assert not vvc.HAVE_GYMNASIUM  # not installable here; stand-ins in test_conventions.py
    assert isinstance(env.observation_space, vvc.Box) and isinstance(env.action_space, vvc.Box)
    assert env.observation_space.shape == (3 * 33 + 4,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (4,) and env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, net.q_min_mvar.astype(np.float32))  # exact in float32
    np.testing.assert_array_equal(env.action_space.high, net.q_max_mvar.astype(np.float32))
    env.action_space.seed(3)
    for _ in range(50):
        a = env.action_space.sample()
        assert a.shape == (4,) and env.action_space.contains(a) and a in env.action_space
    assert not env.action_space.contains(np.array([3.0, 0, 0, 0]))
    assert not env.action_space.contains(np.zeros(5))
    assert env.observation_space.contains(env.observation_space.sample())
    names = env.state_names
    assert len(names) == 103 and names[0] == "p_mw[0]" and names[33] == "q_mvar[0]" and names[66] == "vm_pu[0]"
    assert names[-1] == "qc_mvar[3]"
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (103,) and env.observation_space.contains(obs)
    assert info["state_step"] == 0 and info["reference_mvar"].shape == (4,)
    raw = vvc.make_env(**env_args, normalize_state=False)
    raw_obs, _ = raw.reset(seed=0)
    # The normalisation of environment.h: V -> (V - 1) / 0.05, Qc / max(|q_min|, |q_max|).
    np.testing.assert_allclose(obs[66:99], (raw_obs[66:99].astype(np.float64) - 1.0) / 0.05, atol=1e-4)
    assert raw_obs[66] == pytest.approx(1.0)  # the slack
    res = vvc.make_env(**env_args, lam=0.3)
    assert isinstance(res, vvc.ResidualAction) and res.lam == 0.3
    assert res.action_space.shape == (4,) and res.action_space.dtype == np.float32
    assert np.all(res.action_space.low == -1) and np.all(res.action_space.high == 1)
    assert res.observation_space == env.observation_space and res.unwrapped.state_names == names


def test_an_episode_is_a_day_and_reset_goes_on_to_the_next(env_args):
    env = vvc.make_env(**env_args)
    obs, info = env.reset(seed=0)
    a = np.zeros(4)
    for k in range(96):
        obs, reward, terminated, truncated, info = env.step(a)
        assert terminated is False and truncated == (k == 95)
        assert info["step"] == k and info["state_step"] == k + 1
        assert reward == pytest.approx(-info["loss_mw"] - 50.0 * info["violation_pu"])
        assert set(info) >= {"reference_mvar", "loss_mw", "violated", "v_min_pu", "v_max_pu", "step", "action_mvar"}
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step(a)
    # Day 1 follows day 0: the environment continues where it stands.
    obs2, info2 = env.reset()
    np.testing.assert_array_equal(obs2, obs)
    assert info2["state_step"] == 96
    for _ in range(96):
        env.step(a)
    # Reset in the middle of a day starts the next day afresh.
    env.reset()  # day 2
    env.step(a)
    obs3, info3 = env.reset()  # day 0 again (3 days), a fresh start
    assert info3["state_step"] == 0
    first, _ = vvc.make_env(**env_args).reset(seed=0)
    # The same state; the power flows' warm starts differ, so within their tolerance.
    np.testing.assert_allclose(obs3, first, rtol=0, atol=1e-6)
    # The scenario's last step ends the episode too; the next reset wraps to day 0.
    env.reset(seed=0)
    for _ in range(96 * DAYS):
        _, _, _, truncated, info = env.step(a)
        if truncated and info["step"] < 96 * DAYS - 1:
            env.reset()
    assert truncated and info["step"] == 96 * DAYS - 1
    assert env.reset()[1]["state_step"] == 0


def test_same_seed_and_actions_give_the_same_observations(env_args):
    a = run(vvc.make_env(**env_args, seed=4), 150)
    b = run(vvc.make_env(**env_args, seed=4), 150)
    np.testing.assert_array_equal(a, b)
    env = vvc.make_env(**env_args, seed=4)
    run(env, 40)
    np.testing.assert_array_equal(run(env, 150, seed=4), a)  # reset(seed) repeats bit for bit
    # Random day order: the seed picks the days.
    days = {}
    for seed in range(4):
        env = vvc.make_env(**env_args, seed=seed, day_order="random")
        days[seed] = [env.reset()[1]["state_step"] // 96 for _ in range(6)]
        again = vvc.make_env(**env_args, seed=seed, day_order="random")
        assert [again.reset()[1]["state_step"] // 96 for _ in range(6)] == days[seed]
    assert len({tuple(v) for v in days.values()}) > 1


def test_actions_are_clipped_and_evaluate_does_not_advance(env_args):
    env = vvc.make_env(**env_args)
    twin = vvc.make_env(**env_args)
    env.reset(seed=0)
    twin.reset(seed=0)
    r_eval, info_eval = env.evaluate([5.0, -5.0, 5.0, -1.0])
    assert env.state_step == 0
    obs, r, _, _, info = env.step([5.0, -5.0, 5.0, -1.0])
    np.testing.assert_array_equal(info["action_mvar"], [2.0, -2.0, 2.0, 0.0])
    assert r == pytest.approx(r_eval, abs=1e-9) and info_eval["step"] == 0
    obs_twin, r_twin, _, _, _ = twin.step(np.array([2.0, -2.0, 2.0, 0.0]))
    np.testing.assert_array_equal(obs, obs_twin)
    assert r == r_twin
    env.step([1, 0, 0, 1])  # ints and lists are numbers too
    env.step(np.zeros(4, dtype=np.float32))


def test_residual_action_is_the_papers_dynamic_map(env_args):
    env = vvc.make_env(**env_args)
    res = vvc.ResidualAction(env, lam=0.3)
    obs, info = res.reset(seed=0)
    low, high = env.network.q_min_mvar, env.network.q_max_mvar  # the float64 bounds the map uses
    rng = np.random.default_rng(1)
    for _ in range(30):
        p = rng.uniform(-1, 1, 4)
        a_m = env.reference_mvar
        np.testing.assert_array_equal(a_m, info["reference_mvar"])
        delta = 0.3 * (high - low) / 2
        lo = -delta - np.minimum(a_m - delta - low, 0)
        hi = delta - np.maximum(a_m + delta - high, 0)
        expected = np.clip(a_m + (hi - lo) / 2 * p + (hi + lo) / 2, low, high)
        obs, _, _, _, info = res.step(p)
        np.testing.assert_allclose(info["action_mvar"], expected, rtol=0, atol=1e-12)
    # lam = 0 is the reference OPF itself.
    zero = vvc.ResidualAction(vvc.make_env(**env_args), lam=0.0)
    _, info = zero.reset(seed=0)
    for _ in range(5):
        a_m = info["reference_mvar"]
        _, _, _, _, info = zero.step(np.array([0.9, -0.9, 0.5, 1.0]))
        np.testing.assert_array_equal(info["action_mvar"], a_m)
    with pytest.raises(vvc.InputError, match="reference"):
        vvc.ResidualAction(vvc.make_env(**{**env_args, "reference": None}), lam=0.3)
    with pytest.raises(vvc.InputError, match="lambda"):
        vvc.ResidualAction(env, lam=1.5)
    with pytest.raises(vvc.InputError, match="non-finite action for device 0"):
        res.step([np.nan, 0, 0, 0])
    m = vvc.ActionMap(low, high)  # the linear map of SAC
    np.testing.assert_allclose(m.map([1, -1, 0, 1]), [2, -2, 0, 2])
    np.testing.assert_allclose(m.linear_pre_action([2, -2, 0, 2]), [1, -1, 0, 1])


def test_a_reference_model_error_from_the_trainers_keys():
    # The trainer's algorithm.reference_error keys through a configuration: the
    # model's label, its own reference actions, and an island named as an error.
    config = {"scenario": {"train_days": 1, "test_days": 0},
              "algorithm": {"reference_error": "per_line", "per_line_spread": 0.3, "rx_scale": 1.0,
                            "disk_cache": False}}
    per_line = vvc.make_env(config=config, quiet=True)
    assert per_line.setup.reference_model == "per-line R, X (lognormal, sigma 0.3, seed 0)"
    config["algorithm"].update(reference_error="uniform", rx_scale=1.5)
    uniform = vvc.make_env(config=config, quiet=True)
    assert uniform.setup.reference_model == "R, X x 1.5"
    assert not np.array_equal(per_line.reference_table, uniform.reference_table)
    config["algorithm"]["switched_lines"] = [16]  # bus 18's only line
    with pytest.raises(vvc.InputError, match="not connected to the slack bus"):
        vvc.make_env(config=config, quiet=True)


def test_topology_switching_from_the_trainers_keys():
    # topology.* through a configuration: the observation ends with the
    # switched lines' statuses (tie 34 closed, line 9 open from day 1 on), and
    # a baseline's reward on a switched day is the environment's for its action.
    config = {"scenario": {"train_days": 2, "test_days": 0},
              "algorithm": {"disk_cache": False},
              "topology": {"mode": "schedule", "schedule": [[1, 34, 9]]}}
    env = vvc.make_env(config=config, baselines=True, quiet=True)
    plain = 3 * 33 + 4
    assert env.observation_space.shape == (plain + 2,)
    obs, info = env.reset()
    np.testing.assert_array_equal(obs[plain:], [1.0, 0.0])  # day 0: the case file's
    for _ in range(96):
        env.step(env.baseline_action("mbo"))
    obs, info = env.reset()  # the next day
    assert info["step"] == 96
    np.testing.assert_array_equal(obs[plain:], [0.0, 1.0])  # day 1: switched
    _, reward, _, _, info = env.step(env.baseline_action("mbo"))
    assert info["baselines"]["mbo"]["reward"] == pytest.approx(reward, abs=1e-7)
    config["topology"]["schedule"] = [[1, 0]]  # opening the substation's line
    with pytest.raises(vvc.InputError, match="not connected to the slack bus"):
        vvc.make_env(config=config, quiet=True)


def test_local_controllers_as_the_residual_base_and_as_baselines():
    # reference="volt_var": the curve's equilibria are the reference table; with
    # baselines, each step's info carries the four baselines, and a baseline's
    # reward is the environment's own for that baseline's action.
    env = vvc.make_env(days=1, reference="volt_var", cache_dir="", baselines=True, quiet=True)
    assert env.setup.reference_model == "volt_var"
    _, info = env.reset()
    for _ in range(3):
        action = env.baseline_action("volt_var")
        np.testing.assert_array_equal(action, env.reference_table[info["step"]])
        _, reward, _, _, info = env.step(action)
        assert set(info["baselines"]) == {"mbo", "wmbo", "volt_var", "droop"}
        # The same action on the same loads (to the power flow's tolerance: its warm start differs).
        assert info["baselines"]["volt_var"]["reward"] == pytest.approx(reward, abs=1e-7)
        info["step"] = info["state_step"]
    with pytest.raises(vvc.InputError, match="expected 'mbo', 'wmbo', 'volt_var' or 'droop'"):
        env.baseline_action("curve")
    with pytest.raises(vvc.InputError, match="rx_scale needs reference='reference'"):
        vvc.make_env(days=1, reference="droop", rx_scale=1.2)


def test_reference_actions_come_from_the_cache(env_args, cache_dir):
    a = vvc.make_env(**env_args)
    b = vvc.make_env(**env_args)
    assert b.setup.cache_note.startswith("loaded " + cache_dir)
    np.testing.assert_array_equal(a.reference_table, b.reference_table)
    acc = vvc.make_env(**{**env_args, "reference": "accurate"})
    assert acc.setup.rx_scale == 1.0 and a.setup.rx_scale == 1.5
    assert acc.reference_table.shape == (96 * DAYS, 4)
    assert not np.array_equal(acc.reference_table, a.reference_table)
    # The accurate model's a_m is the OPF of that step's operating point.
    loads = a.setup.load_multiplier
    assert loads.shape == (96 * DAYS, 33) and a.setup.iber_p_mw.shape == (96 * DAYS, 3)
    memory = vvc.make_env(**{**env_args, "cache_dir": ""})
    assert memory.setup.cache_note == "computed, not cached"
    np.testing.assert_array_equal(memory.reference_table, a.reference_table)


def test_bad_input_is_a_clear_exception(env_args):
    env = vvc.make_env(**env_args)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(vvc.InputError, match=r"expected shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(vvc.InputError, match=r"expected shape \(4,\)"):
        env.step(np.zeros((1, 4)))
    with pytest.raises(vvc.InputError, match="non-finite action for device 2"):
        env.step([0, 0, np.inf, 0])
    with pytest.raises(vvc.InputError, match="numbers"):
        env.step(None)
    with pytest.raises(vvc.InputError, match="numbers"):
        env.step("ab")
    assert env.state_step == 0  # nothing happened
    with pytest.raises(vvc.InputError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(vvc.InputError, match="seed"):
        env.reset(seed=1.5)
    with pytest.raises(vvc.InputError, match="no options"):
        env.reset(options={"day": 3})
    env.reset(seed=0, options={})
    with pytest.raises(vvc.InputError, match="seed"):
        vvc.make_env(days=1, reference=None, seed=None)
    with pytest.raises(vvc.InputError, match="network.feeder: 'ieee14' is not one of"):  # the trainer's words
        vvc.make_env(feeder="ieee14", days=1, reference=None)
    with pytest.raises(vvc.InputError, match="days"):
        vvc.make_env(days=0, reference=None)
    with pytest.raises(vvc.InputError, match="reference must be"):
        vvc.make_env(days=1, reference="exact")
    with pytest.raises(vvc.InputError, match="rx_scale"):
        vvc.make_env(days=1, reference=None, rx_scale=1.2)
    with pytest.raises(vvc.InputError, match="no default"):
        vvc.make_env(network=_renamed_case(), days=1, reference="reference", cache_dir="")
    assert vvc.make_env(network=_renamed_case(), days=1, rx_scale=1.5, cache_dir="").setup.rx_scale == 1.5
    with pytest.raises(TypeError, match="unknown option"):
        vvc.make_env(days=1, reference=None, c_v=3)
    with pytest.raises(vvc.InputError, match="v_min_pu"):
        vvc.make_env(days=1, reference=None, v_min_pu=1.2)
    with pytest.raises(vvc.InputError, match="noise"):
        vvc.make_env(days=1, reference=None, noise=1.5)
    with pytest.raises(vvc.InputError, match="day_order"):
        vvc.make_env(days=1, reference=None, day_order="shuffled")
    with pytest.raises(vvc.InputError, match="day_range"):
        vvc.make_env(days=2, reference=None, day_range=(1, 2))
    with pytest.raises(vvc.InputError, match="day_range"):
        vvc.make_env(days=2, reference=None, day_range=("a", 2))
    with pytest.raises(vvc.InputError, match="opf_mode"):
        vvc.make_env(days=1, opf_mode="tight", cache_dir="")
    with pytest.raises(vvc.InputError, match="load_profile"):
        vvc.make_env(days=1, reference=None, load_profile=np.ones(96))
    with pytest.raises(vvc.InputError, match="whole number of 96-step days|days"):
        vvc.make_env(days=1, reference=None, load_profile=np.ones(95), gen_profile=np.ones(95))
    with pytest.raises(vvc.InputError, match="no controllable devices"):
        vvc.make_env(network=vvc.Network.builtin("ieee33").with_devices(), days=1, reference=None)
    with pytest.raises(TypeError, match="vvc.Network"):
        vvc.make_env(network="ieee33", days=1, reference=None)


def _renamed_case():
    # A MATPOWER case keeps its file's name ('case33bw', which has the paper's
    # default rx_scale); a feeder of another name needs rx_scale.
    path = os.path.join(os.environ["VVC_SHARED_DATA"], "cases", "case33bw.m")
    with open(path) as f:
        text = f.read().replace("function mpc = case33bw", "function mpc = mine")
    with tempfile.NamedTemporaryFile("w", suffix=".m", delete=False) as f:
        f.write(text)
    try:
        return vvc.Network.from_matpower(f.name, iber_buses=[5], svc_buses=[9])
    finally:
        os.unlink(f.name)


def test_profiles_from_arrays(env_args):
    load = np.full(96, 0.5)
    gen = np.linspace(0, 1, 96)
    env = vvc.make_env(days=2, reference=None, load_profile=load, gen_profile=gen, noise=0.0)
    np.testing.assert_array_equal(env.setup.load_multiplier, 0.5)
    np.testing.assert_allclose(env.setup.iber_p_mw[:96, 0], 1.5 * gen)  # p_max 1.5 MW
    np.testing.assert_array_equal(env.setup.iber_p_mw[96:], env.setup.iber_p_mw[:96])


def test_a_step_releases_the_gil(env_args):
    env = vvc.make_env(**{**env_args, "feeder": "ieee118", "reference": None, "days": 1})
    env.reset(seed=0)
    a = np.zeros(10)
    assert python_progress_during(lambda: [env.step(a) if env.state_step < 95 else env.reset(seed=0)
                                           for _ in range(3000)]) > 20


def test_a_three_phase_feeder_is_one_more_feeder():
    # make_env(feeder="ieee13"): the state has P, Q and V of every phase node
    # (named "671.1": bus 671, phase a) and the devices' set-points; the
    # reference (reference="auto") is the three-phase OPF's on the reference
    # model, within the devices' bounds. The reward is the
    # loss plus c_v times the band violation over every phase node, checked
    # here from the info and the next state's voltages; the state's P sum to
    # the loss (energy balance: the source's phase powers are in it).
    env = vvc.make_env(feeder="ieee13", days=2, normalize_state=False, cache_dir="", baselines=True, quiet=True)
    names = env.state_names
    n = sum(1 for x in names if x.startswith("vm_pu["))
    m = sum(1 for x in names if x.startswith("qc_mvar["))
    assert env.observation_space.shape == (3 * n + m,) and env.action_space.shape == (m,)
    assert "vm_pu[671.1]" in names and "vm_pu[611.3]" in names and "vm_pu[611.1]" not in names
    assert env.setup.reference_kind == "reference"
    obs, info = env.reset(seed=0)
    assert info["reference_mvar"].shape == (m,) and np.all(np.isfinite(info["reference_mvar"]))
    assert np.all(info["reference_mvar"] >= env.action_space.low - 1e-9)
    assert np.all(info["reference_mvar"] <= env.action_space.high + 1e-9)
    low, high = env.action_space.low, env.action_space.high
    for k in range(5):
        action = low + (0.3 + 0.1 * k) * (high - low)
        obs, reward, terminated, truncated, info = env.step(action)
        assert info["pf_converged"]
        assert reward == pytest.approx(-info["loss_mw"] - 50.0 * info["violation_pu"], abs=1e-9)
        assert info["v_min_pu"] <= info["v_max_pu"]
    # Energy balance of the state solve (float32 observation): the same loads
    # and set-points evaluated give the same loss.
    _, same = env.evaluate(obs[3 * n:].astype(np.float64))
    assert float(np.sum(obs[:n].astype(np.float64))) == pytest.approx(same["loss_mw"], rel=1e-4, abs=1e-6)
    # A local controller's actions as the reference (the volt-var curve's
    # equilibria on the multiphase power flow), within the devices' bounds.
    local = vvc.make_env(feeder="ieee13", days=2, reference="volt_var", cache_dir="", quiet=True)
    _, local_info = local.reset(seed=0)
    assert np.all(local_info["reference_mvar"] >= local.action_space.low - 1e-9)
    assert np.all(local_info["reference_mvar"] <= local.action_space.high + 1e-9)
    # The baselines are the OPF's on the accurate feeder (MBO) and on the
    # reference model (WMBO, the reference table): MBO's reward is the
    # environment's for its action, to the multiphase power flow's precision
    # (a solve stops at its tolerance, a backward-error test: two solves of one
    # point warm-started from different points differ by about 1e-6 MW here).
    _, info = env.reset(seed=0)
    for _ in range(3):
        mbo, wmbo = env.baseline_action("mbo"), env.baseline_action("wmbo")
        np.testing.assert_array_equal(wmbo, env.reference_table[info["step"]])
        assert np.max(np.abs(mbo - wmbo)) > 1e-4  # two models, two actions
        _, reward, _, _, info = env.step(mbo)
        assert set(info["baselines"]) == {"mbo", "wmbo", "volt_var", "droop"}
        assert info["baselines"]["mbo"]["reward"] == pytest.approx(reward, abs=2e-5)
        for local_law in ("volt_var", "droop"):  # no local law beats the accurate OPF
            assert info["baselines"][local_law]["reward"] <= info["baselines"]["mbo"]["reward"] + 1e-6
        info["step"] = info["state_step"]
    assert "ieee123" in vvc.THREE_PHASE_FEEDERS
