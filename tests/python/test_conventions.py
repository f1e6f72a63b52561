"""Python that behaves as Gymnasium and SB3 users expect (issue 28): each trap a new user
met is a test here. The wrappers' methods act in their own action space; the baselines
in one call, equal to the trainer's; the vector environment in gymnasium 1.x's autoreset
modes and in SB3's VecEnv form, both giving the single environments' transitions;
float32 spaces, seeds that matter in every day order, close, copies and pickles,
registration; validation; one naming scheme; progress.

gymnasium and SB3 cannot be installed here: the tests that need them run in a subprocess
against faithful stand-ins of their documented contracts (tests/python/standins/)."""

import copy
import csv
import os
import pathlib
import pickle
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import vvc

DAYS = 2
STANDINS = pathlib.Path(__file__).resolve().parent / "standins"


@pytest.fixture(scope="module")
def args(cache_dir):
    return dict(feeder="ieee33", days=DAYS, reference="reference", cache_dir=cache_dir)


def with_standins(code, timeout=300):
    """Runs ``code`` in a Python whose gymnasium and stable_baselines3 are the stand-ins."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(STANDINS), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         timeout=timeout, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().endswith("ok"), out.stdout
    return out


def wavy(obs, k, m=4):
    """A deterministic state-dependent action (so mixed-up states would show)."""
    return np.clip(np.sin(0.37 * k + np.arange(m)) * 1.5 + 0.1 * float(obs[70]), -2.0, 2.0)


# ---- the residual wrapper's methods -------------------------------------------------


def test_a_residual_wrapper_acts_in_its_own_action_space(args):
    res = vvc.make_env(**args, lam=0.3)
    base = res.unwrapped
    res.reset(seed=0)
    p = np.array([0.8, -0.5, 0.3, 1.0])
    reward, info = res.evaluate(p)
    # The trap: evaluate(p) was forwarded and read p as MVAr (-0.02412 against -0.01340 here).
    expected, _ = base.evaluate(res.action(p))
    assert reward == expected
    assert reward != base.evaluate(p)[0]
    np.testing.assert_array_equal(res.action(p), res.step(p)[4]["action_mvar"])
    with pytest.raises(AttributeError, match="MVAr"):
        res.baseline_action("mbo")
    with pytest.raises(AttributeError, match="unwrapped.evaluate_many"):
        res.evaluate_many
    # Read-only views are shown.
    np.testing.assert_array_equal(res.reference_mvar, base.reference_mvar)
    assert res.state_step == base.state_step and res.state_names == base.state_names
    venv = vvc.make_vec_env(num_envs=2, num_threads=1, **args, lam=0.3)
    with pytest.raises(AttributeError, match="unwrapped"):
        venv.step_wait


# ---- the baselines -------------------------------------------------------------------


def test_the_baselines_in_one_call_are_the_trainers(tmp_path, cache_dir):
    config = {"run": {"name": "b", "checkpoint_every_days": 0}, "scenario": {"train_days": DAYS, "test_days": 1},
              "algorithm": {"name": "wmbo", "cache_dir": cache_dir}}
    vvc.train(config, out=tmp_path / "wmbo", quiet=True)
    with open(tmp_path / "wmbo" / "days.csv") as f:
        days = list(csv.DictReader(f))
    env = vvc.make_env(feeder="ieee33", seed=0, days=DAYS + 1, cache_dir=cache_dir, baselines=True)
    accurate = vvc.make_env(feeder="ieee33", seed=0, days=DAYS + 1, reference="accurate", cache_dir=cache_dir)
    obs, info = env.reset(seed=0)
    for d in range(DAYS):
        sums = {"mbo": 0.0, "wmbo": 0.0, "volt_var": 0.0, "droop": 0.0}
        for k in range(96):
            t = env.state_step
            np.testing.assert_array_equal(env.baseline_action("mbo"), accurate.reference_table[t])
            np.testing.assert_array_equal(env.baseline_action("wmbo"), env.reference_table[t])
            obs, reward, _, truncated, info = env.step(wavy(obs, k))
            for kind in sums:
                b = info["baselines"][kind]
                assert set(b) == {"reward", "loss_mw", "violation_pu", "violated", "pf_converged"}
                sums[kind] += b["reward"]
        for kind, total in sums.items():
            assert "%.9g" % total == days[d][f"{kind}_reward"], (d, kind)
        env.reset()
    without = vvc.make_env(feeder="ieee33", seed=0, days=DAYS, cache_dir=cache_dir)
    without.reset()
    with pytest.raises(vvc.InputError, match="baselines=True"):
        without.baseline_action("mbo")
    with pytest.raises(vvc.InputError, match="'mbo', 'wmbo', 'volt_var' or 'droop'"):
        env.baseline_action("sac")
    venv = vvc.make_vec_env(num_envs=2, num_threads=1, feeder="ieee33", days=DAYS, cache_dir=cache_dir,
                            baselines=True)
    venv.reset(seed=0)
    assert venv.baseline_action("mbo").shape == (2, 4)
    _, _, _, _, vinfo = venv.step(np.zeros((2, 4)))
    assert vinfo["baselines"]["mbo"]["reward"].shape == (2,) and vinfo["_baselines"].all()


# ---- the vector environment's conventions ----------------------------------------------


def transitions_next_step(venv, steps, policy):
    """(obs, action, reward, next_obs) per environment as gymnasium's NEXT_STEP documentation
    says to collect them: the step after an episode's end starts the next one and is no
    transition."""
    out = [[] for _ in range(venv.num_envs)]
    obs, _ = venv.reset(seed=0)
    ended = np.zeros(venv.num_envs, bool)
    for _ in range(steps):
        k = len(out[0])  # the transitions so far: the reset step takes no action
        a = np.stack([policy(o, k) for o in obs])
        nxt, r, term, trunc, info = venv.step(a)
        for i in range(venv.num_envs):
            if not ended[i]:
                out[i].append((obs[i], info["action_mvar"][i], r[i], nxt[i]))
            else:
                assert r[i] == 0.0 and not term[i] and not trunc[i]
        ended = term | trunc
        obs = nxt
    return out


def transitions_same_step(venv, steps, policy):
    """The same from SAME_STEP: next_obs is final_obs where the episode ended."""
    out = [[] for _ in range(venv.num_envs)]
    obs, _ = venv.reset(seed=0)
    for k in range(steps):
        a = np.stack([policy(o, k) for o in obs])
        nxt, r, term, trunc, info = venv.step(a)
        done = term | trunc
        applied = info["final_info"]["action_mvar"] if done.any() else info["action_mvar"]
        for i in range(venv.num_envs):
            last = info["final_obs"][i] if done[i] else nxt[i]
            out[i].append((obs[i], applied[i], r[i], last))
        obs = nxt
    return out


def same_transitions(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        for u, v in zip(x, y):
            np.testing.assert_array_equal(u, v)


def test_the_autoreset_modes_give_the_single_environments_transitions(args):
    nxt = vvc.make_vec_env(num_envs=2, num_threads=1, seed=0, **args)
    assert nxt.metadata["autoreset_mode"] == "NextStep" and nxt.autoreset_mode == "NextStep"
    same = vvc.make_vec_env(num_envs=2, num_threads=1, seed=0, autoreset_mode="SameStep", **args)
    steps = 96 * DAYS + 1  # NextStep's reset step included
    policy = lambda o, k: wavy(o, k)  # noqa: E731
    a = transitions_next_step(nxt, steps, policy)
    b = transitions_same_step(same, 96 * DAYS, policy)
    for i in range(2):
        same_transitions(a[i], b[i])
    # Environment 0 is the single environment of its seed for its first day (day 0).
    single = vvc.make_env(seed=0, **args)
    obs, _ = single.reset(seed=0)
    for k, (o, act, r, n) in enumerate(a[0][:96]):
        np.testing.assert_array_equal(o, obs)
        obs, reward, _, _, info = single.step(wavy(obs, k))
        assert reward == r
        np.testing.assert_array_equal(info["action_mvar"], act)
        np.testing.assert_array_equal(obs, n)
    # Every info entry carries its mask; a reset's info has the step; steps have action_mvar.
    obs, info = nxt.reset(seed=0)
    assert info["step"].tolist() == [0, 96] and info["_step"].all()
    _, _, _, _, info = nxt.step(np.zeros((2, 4)))
    for key in ("step", "loss_mw", "v_min_pu", "v_max_pu", "action_mvar", "state_step", "reference_mvar"):
        assert key in info and info["_" + key].all(), key
    assert info["action_mvar"].shape == (2, 4)
    with pytest.raises(vvc.InputError, match="autoreset_mode"):
        vvc.make_vec_env(num_envs=2, autoreset_mode="Disabled", **args)


# ---- gymnasium's details -------------------------------------------------------------


def test_float32_spaces_and_seeds_that_matter(args):
    env = vvc.make_env(**args)
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float32
    net = env.network
    assert np.all(env.action_space.low.astype(np.float64) <= net.q_min_mvar)
    assert np.all(env.action_space.high.astype(np.float64) >= net.q_max_mvar)
    np.testing.assert_allclose(env.action_space.low, net.q_min_mvar, rtol=1e-6)
    venv = vvc.make_vec_env(num_envs=2, num_threads=1, **args)
    assert venv.single_action_space.dtype == np.float32 and venv.action_space.dtype == np.float32
    # In sequential day order reset(seed=5) and reset(seed=6) gave identical episodes.
    five, _ = env.reset(seed=5)
    six, _ = env.reset(seed=6)
    assert not np.array_equal(five, six)
    np.testing.assert_array_equal(six, vvc.make_env(**{**args, "seed": 6}).reset()[0])
    np.testing.assert_array_equal(env.reset(seed=5)[0], five)
    # A fixed scenario_seed keeps the scenario: the seed drives the schedule only.
    fixed = vvc.make_env(**args, scenario_seed=3)
    np.testing.assert_array_equal(fixed.reset(seed=5)[0], fixed.reset(seed=6)[0])
    with pytest.raises(vvc.InputError, match=r"\[0, 2\*\*64\)"):
        env.reset(seed=2**70)
    obs, _ = venv.reset(seed=6)
    np.testing.assert_array_equal(obs[0], six)


def test_close_copies_and_pickles(args):
    env = vvc.make_env(**args, seed=2)
    env.reset()
    env.step(np.zeros(4))
    for twin in (copy.deepcopy(env), copy.copy(env), pickle.loads(pickle.dumps(env))):
        assert isinstance(twin, vvc.VvcEnv) and twin is not env
        fresh = vvc.make_env(**args, seed=2)
        a, _ = twin.reset()
        b, _ = fresh.reset()
        np.testing.assert_array_equal(a, b)
        for k in range(5):
            x, y = twin.step(wavy(a, k)), fresh.step(wavy(b, k))
            np.testing.assert_array_equal(x[0], y[0])
            assert x[1] == y[1]
            a, b = x[0], y[0]
    res = pickle.loads(pickle.dumps(vvc.make_env(**args, lam=0.3)))
    assert isinstance(res, vvc.ResidualAction) and res.lam == 0.3
    venv = pickle.loads(pickle.dumps(vvc.make_vec_env(num_envs=2, num_threads=1, autoreset_mode="SameStep",
                                                      **args)))
    assert venv.num_envs == 2 and venv.autoreset_mode == "SameStep"
    with pytest.raises(TypeError, match="vvc.Network"):
        pickle.dumps(vvc.make_env(network=vvc.Network.builtin("ieee33"), days=1, reference=None))
    env.close()
    assert env.closed
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(4))
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()
    venv.close()
    with pytest.raises(RuntimeError, match="closed"):
        venv.reset()


def test_with_gymnasium_registration_checker_and_vector_base(cache_dir):
    with_standins(f"""
        import numpy as np
        import gymnasium
        from gymnasium.utils.env_checker import check_env
        import vvc
        assert vvc.HAVE_GYMNASIUM
        env = gymnasium.make("vvc/IEEE33-v0", days=2, cache_dir={cache_dir!r})
        assert isinstance(env, gymnasium.Env) and env.spec.id == "vvc/IEEE33-v0"
        assert env.network.name == "ieee33"
        assert isinstance(env.action_space, gymnasium.spaces.Box) and env.action_space.dtype == np.float32
        check_env(env)  # reset(seed=123), reset(seed=456), step determinism
        res = vvc.make_env(days=2, cache_dir={cache_dir!r}, lam=0.3)
        assert isinstance(res, gymnasium.ActionWrapper)
        res.reset(seed=0)
        p = np.full(4, 0.5, np.float32)
        assert res.evaluate(p)[0] == res.unwrapped.evaluate(res.action(p))[0]
        check_env(res)
        venv = gymnasium.make_vec("vvc/IEEE69-v0", num_envs=2, days=1, reference=None)
        assert isinstance(venv, gymnasium.vector.VectorEnv) and venv.num_envs == 2
        assert venv.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.NEXT_STEP
        same = vvc.make_vec_env(num_envs=2, days=1, reference=None,
                                autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
        assert same.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.SAME_STEP
        same.close()
        assert same.closed
        print("ok")
        """)


# ---- SB3's VecEnv ------------------------------------------------------------------------


def test_sb3_vec_env_gives_the_gymnasium_transitions(args):
    # Without SB3: the adapter stands on vvc's copy of its base contract.
    assert not vvc.sb3.HAVE_SB3
    sb3 = vvc.sb3.make_vec_env(num_envs=2, num_threads=1, **args)
    check_sb3(sb3, args)
    with pytest.raises(vvc.InputError, match="SameStep"):
        vvc.sb3.VecEnv(vvc.make_vec_env(num_envs=2, num_threads=1, **args))


def check_sb3(sb3, args):
    """SB3's reading of a step (next_obs from terminal_observation where done) gives the
    gymnasium vector environment's transitions."""
    assert sb3.observation_space.shape == (103,) and sb3.action_space.shape == (4,)
    assert sb3.render_mode is None and sb3.get_attr("render_mode") == [None, None]
    assert sb3.has_attr("state_names") and not sb3.has_attr("no_such_attribute")
    assert sb3.env_is_wrapped(object) == [False, False]
    with pytest.raises(AttributeError, match="read-only"):
        sb3.set_attr("cv", 10.0)
    assert sb3.seed(0) == [0, 1]
    obs = sb3.reset()
    assert obs.shape == (2, 103) and sb3.reset_infos[1]["state_step"] == 96
    got = [[], []]
    for k in range(96 * DAYS):
        actions = np.stack([wavy(o, k) for o in obs])
        new_obs, rewards, dones, infos = sb3.step(actions)
        assert len(infos) == 2 and all(isinstance(i, dict) for i in infos)
        assert dones.tolist() == [k % 96 == 95] * 2
        for i in range(2):
            assert infos[i]["TimeLimit.truncated"] == bool(dones[i])
            last = infos[i]["terminal_observation"] if dones[i] else new_obs[i]
            got[i].append((obs[i], infos[i]["action_mvar"], np.float32(rewards[i]), last))
        obs = new_obs
    want = transitions_next_step(vvc.make_vec_env(num_envs=2, num_threads=1, seed=0, **args), 96 * DAYS + 1,
                                 lambda o, k: wavy(o, k))
    for i in range(2):
        same_transitions(got[i], [(o, a, np.float32(r), n) for o, a, r, n in want[i]])


def test_with_sb3_the_adapter_is_an_sb3_vec_env(cache_dir):
    with_standins(f"""
        import numpy as np
        from stable_baselines3.common.vec_env import VecEnv, transitions
        import vvc
        assert vvc.sb3.HAVE_SB3
        venv = vvc.sb3.make_vec_env(num_envs=2, num_threads=1, days=2, cache_dir={cache_dir!r}, baselines=True)
        assert isinstance(venv, VecEnv)
        venv.seed(4)
        obs = venv.reset()
        np.testing.assert_array_equal(obs, vvc.make_vec_env(num_envs=2, seed=4, days=2, cache_dir={cache_dir!r})
                                      .reset()[0])
        a = venv.env_method("baseline_action", "mbo")
        assert len(a) == 2 and a[0].shape == (4,)
        for k in range(96):
            actions = np.stack(a)
            new_obs, rewards, dones, infos = venv.step(actions)
            stored = transitions(obs, actions, rewards, new_obs, dones, infos)
            assert all(s[4] is False for s in stored)  # a time limit, not a terminal state
            obs = new_obs
            a = venv.env_method("baseline_action", "mbo")
        assert dones.all() and "terminal_observation" in infos[0]
        mbo = infos[0]["baselines"]["mbo"]["reward"]
        assert abs(mbo - rewards[0]) <= 1e-6 * abs(mbo)  # the action was MBO's
        print("ok")
        """)


# ---- validation ------------------------------------------------------------------------


def test_inputs_out_of_range_and_diverged_power_flows(shared_data):
    net = vvc.Network.builtin("ieee33")
    with pytest.raises(vvc.InputError, match=r"pv_mw: IB-ER 0 .* outside its range \[0, 1.5"):
        vvc.power_flow(net, pv_mw=5.0)
    with pytest.raises(vvc.InputError, match="outside its range"):
        vvc.power_flow(net, pv_mw=-1.0)
    with pytest.raises(vvc.InputError, match="outside its range"):
        vvc.opf(net, pv_mw=[0.5, 0.5, 2.0])
    assert vvc.power_flow(net, pv_mw=1.5).converged
    with pytest.raises(vvc.InputError, match="bus 5 is given twice"):
        net.with_devices(iber_buses=[5, 5], svc_buses=[9])
    with pytest.raises(vvc.InputError, match="bus 9 is given twice"):
        net.with_devices(iber_buses=[9], svc_buses=[9])
    with pytest.raises(vvc.InputError, match="given twice"):
        vvc.make_env(config={"network": {"iber_buses": [17, 17], "svc_buses": [32]}}, reference=None)
    diverged = vvc.power_flow(net, load_scale=12.0)
    assert not diverged.converged
    assert np.isnan(diverged.loss_mw) and np.isnan(diverged.v_min_pu) and np.isnan(diverged.v_max_pu)
    assert np.isnan(diverged.vm_pu).all() and np.isnan(diverged.branch_loss_mw).all()
    assert "nan" in repr(diverged)
    env = vvc.make_env(days=1, reference=None, load_profile=np.full(96, 12.0), gen_profile=np.zeros(96), noise=0.0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(4))
    assert not info["pf_converged"] and np.isnan(info["loss_mw"]) and np.isnan(info["v_min_pu"])
    assert np.isfinite(reward)  # the failure penalty
    with pytest.raises(vvc.InputError, match="network="):
        vvc.make_env(feeder=net, days=1, reference=None)


# ---- names -----------------------------------------------------------------------------


def test_one_naming_scheme_and_the_old_names_warn(args):
    net = vvc.Network.builtin("ieee33")
    new = vvc.power_flow(net, pf_tolerance_pu=1e-10, pf_max_iterations=30)
    with pytest.warns(DeprecationWarning, match="pf_tolerance_pu"):
        old = vvc.power_flow(net, tolerance_pu=1e-10, max_iterations=30)
    assert old.loss_mw == new.loss_mw
    with pytest.warns(DeprecationWarning, match="v_min_pu"):
        assert old.vmin_pu == new.v_min_pu
    with pytest.raises(TypeError, match="twice"):
        vvc.power_flow(net, pf_tolerance_pu=1e-10, tolerance_pu=1e-10)
    with pytest.raises(TypeError, match="unexpected keyword argument 'tol'"):
        vvc.power_flow(net, tol=1e-10)
    r = vvc.opf(net, v_min_pu=0.96, v_max_pu=1.04, opf_tolerance=1e-8)
    with pytest.warns(DeprecationWarning, match="opf_tolerance"):
        s = vvc.opf(net, vmin_pu=0.96, vmax_pu=1.04, tolerance=1e-8)
    assert r.loss_mw == s.loss_mw
    with pytest.warns(DeprecationWarning):
        assert s.vmin_pu == r.v_min_pu
    env = vvc.make_env(**args)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(4))
    assert "vmin" not in info and "v_min_pu" in info
    with pytest.warns(DeprecationWarning, match="v_min_pu"):
        assert info["vmin"] == info["v_min_pu"]
    with pytest.warns(DeprecationWarning, match="seasonal_amplitude"):
        old_env = vvc.make_env(**args, seasonal_load_amplitude=0.1)
    np.testing.assert_array_equal(old_env.setup.load_multiplier,
                                  vvc.make_env(**args, seasonal_amplitude=0.1).setup.load_multiplier)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        vvc.make_env(**args, seasonal_amplitude=0.1, v_min_pu=0.95, pf_tolerance_pu=1e-8)  # no warning


# ---- progress ----------------------------------------------------------------------------


def test_cache_builds_report_progress(tmp_path, capsys):
    calls = []
    vvc.make_env(days=1, cache_dir=tmp_path / "a", progress=lambda *a: calls.append(a))
    assert calls and all(len(c) == 3 for c in calls)
    label, done, total = calls[-1]
    assert done == total == 96 and label == "OPF, reference model (R, X x 1.5)"
    assert [c[1] for c in calls] == sorted(c[1] for c in calls)
    vvc.make_env(days=1, cache_dir=tmp_path / "b", progress=True)
    assert "vvc: " in capsys.readouterr().err  # lines: stderr is not a terminal here
    vvc.make_env(days=1, cache_dir=tmp_path / "c", progress=True, quiet=True)
    vvc.make_env(days=1, cache_dir=tmp_path / "d")
    assert capsys.readouterr().err == ""
    with pytest.raises(TypeError, match="progress"):
        vvc.make_env(days=1, cache_dir=tmp_path / "e", progress="bar")
    with pytest.warns(DeprecationWarning, match="verbose"):
        vvc.make_env(days=1, cache_dir=tmp_path / "f", verbose=True)
