"""The vector environment (the C++ rollout pool): shapes, seeds, auto-reset, thread
counts, thread release and errors."""

import threading

import numpy as np
import pytest

import vvc
from conftest import python_progress_during

DAYS = 3


@pytest.fixture(scope="module")
def args(cache_dir):
    return dict(feeder="ieee33", days=DAYS, reference="reference", cache_dir=cache_dir)


def actions_for(obs, k, low, high):
    """A deterministic state-dependent batch of actions."""
    n, m = obs.shape[0], low.shape[-1]
    base = np.sin(0.37 * k + np.arange(m))[None, :] * 1.5 + 0.1 * obs[:, 70:71].astype(np.float64)
    return np.clip(base + 0.05 * np.arange(n)[:, None], low, high)


def step_info(info):
    """A step's own info: at the step that ends the episodes (SameStep) it is final_info
    (the top level is the next episodes' reset)."""
    return info["final_info"] if "final_info" in info else info


def test_shapes_dtypes_and_spaces(args):
    venv = vvc.make_vec_env(num_envs=4, num_threads=2, seed=0, **args)
    assert venv.num_envs == 4 and venv.num_threads == 2
    assert venv.single_observation_space.shape == (103,) and venv.observation_space.shape == (4, 103)
    assert venv.single_action_space.shape == (4,) and venv.action_space.shape == (4, 4)
    assert venv.action_space.contains(venv.action_space.sample())
    obs, info = venv.reset(seed=0)
    assert obs.shape == (4, 103) and obs.dtype == np.float32 and obs.flags.c_contiguous
    assert info["reference_mvar"].shape == (4, 4)
    # Sequential order: environment i starts on day i (strided over the 3 days).
    np.testing.assert_array_equal(info["state_step"], [0, 96, 192, 0])
    obs, rew, term, trunc, info = venv.step(np.zeros((4, 4)))
    assert rew.shape == (4,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and not term.any() and trunc.dtype == np.bool_ and not trunc.any()
    for key in ("loss_mw", "violation_pu", "v_min_pu", "v_max_pu", "violated", "pf_converged", "step", "state_step"):
        assert info[key].shape == (4,), key
    np.testing.assert_allclose(rew, -info["loss_mw"] - 50.0 * info["violation_pu"])
    np.testing.assert_array_equal(info["step"], [0, 96, 192, 0])
    assert "final_obs" not in info and "final_observation" not in info


def test_environment_i_is_seeded_seed_plus_i(args):
    # Random day order: environment i's days and trajectory are those of a
    # single environment with seed seed + i, given the same actions.
    venv = vvc.make_vec_env(num_envs=3, num_threads=2, seed=10, day_order="random", autoreset_mode="SameStep",
                            **args)
    # (The vector environment's scenario is seeded by `seed`: one scenario for all.)
    singles = [vvc.make_env(seed=10 + i, scenario_seed=10, day_order="random", **args) for i in range(3)]
    obs, _ = venv.reset()
    single_obs = [s.reset()[0] for s in singles]
    low, high = venv.single_action_space.low, venv.single_action_space.high
    for k in range(200):
        np.testing.assert_array_equal(obs, np.stack(single_obs))
        a = actions_for(obs, k, low, high)
        obs, rew, _, trunc, info = venv.step(a)
        for i, s in enumerate(singles):
            o, r, _, t, _ = s.step(a[i])
            assert r == rew[i] and t == trunc[i]
            single_obs[i] = s.reset()[0] if t else o


def test_same_step_auto_reset_as_gymnasium_vector_envs(args):
    venv = vvc.make_vec_env(num_envs=2, num_threads=1, seed=0, autoreset_mode="SameStep", **args)
    obs, info = venv.reset(seed=0)
    single = vvc.make_env(seed=0, **args)  # environment 0: days 0, 2, 1, ...
    s_obs, _ = single.reset(seed=0)
    a = np.zeros((2, 4))
    for k in range(96):
        prev = obs
        obs, rew, term, trunc, info = venv.step(a)
        s_obs, s_rew, _, s_trunc, _ = single.step(a[0])
        assert trunc.tolist() == [k == 95, k == 95] and not term.any()
    assert info["_final_obs"].tolist() == [True, True] and info["_final_info"].tolist() == [True, True]
    assert info["final_obs"].dtype == object and info["final_obs"].shape == (2,)  # gymnasium 1.x's layout
    final = np.stack(info["final_obs"])
    assert final.shape == (2, 103) and final.dtype == np.float32
    np.testing.assert_array_equal(info["final_observation"], final)  # gymnasium 0.29's name, for one release
    assert info["final_info"]["step"].tolist() == [95, 96 + 95]
    np.testing.assert_array_equal(final[0], s_obs)  # where day 0 ended
    # Environment 0 goes on to day 2 and environment 1 (day 1) to day 0: fresh starts.
    np.testing.assert_array_equal(info["state_step"], [192, 0])
    assert not np.array_equal(obs[0], final[0])
    fresh = vvc.make_env(seed=0, day_range=(2, 1), **args).reset(seed=0)[0]
    np.testing.assert_allclose(obs[0], fresh, atol=1e-6)
    assert prev.shape == obs.shape
    # One environment over consecutive days continues where it stands.
    one = vvc.make_vec_env(num_envs=1, num_threads=1, seed=0, autoreset_mode="SameStep", **args)
    one.reset()
    for _ in range(96):
        obs1, _, _, trunc1, info1 = one.step(np.zeros((1, 4)))
    assert trunc1[0] and info1["state_step"][0] == 96
    np.testing.assert_array_equal(info1["final_observation"], obs1)
    # reset() without a seed starts every environment's next episode.
    obs, info = venv.reset()
    np.testing.assert_array_equal(info["state_step"], [96, 192])  # episode 2: days (0 + 4) % 3, (1 + 4) % 3


def test_bit_identical_for_any_thread_count(args):
    runs = []
    for threads in (1, 2, 4):
        venv = vvc.make_vec_env(num_envs=4, num_threads=threads, seed=3, autoreset_mode="SameStep", **args)
        obs, _ = venv.reset(seed=3)
        low, high = venv.single_action_space.low, venv.single_action_space.high
        out = []
        for k in range(130):
            obs, rew, _, _, info = venv.step(actions_for(obs, k, low, high))
            out += [obs.ravel(), rew, step_info(info)["loss_mw"]]
        runs.append(np.concatenate(out))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    # reset(seed) rebuilds: the same run again (on the same scenario).
    venv = vvc.make_vec_env(num_envs=4, num_threads=2, seed=0, scenario_seed=3, autoreset_mode="SameStep", **args)
    venv.reset()
    venv.step(np.zeros((4, 4)))
    obs, _ = venv.reset(seed=3)
    out = []
    for k in range(130):
        obs, rew, _, _, info = venv.step(actions_for(obs, k, low, high))
        out += [obs.ravel(), rew, step_info(info)["loss_mw"]]
    np.testing.assert_array_equal(np.concatenate(out), runs[0])


def test_a_vector_step_runs_while_another_python_thread_does(args):
    venv = vvc.make_vec_env(num_envs=16, num_threads=2, seed=0, **{**args, "feeder": "ieee118", "reference": None,
                                                                   "days": 1})
    venv.reset()
    a = np.zeros((16, 10))
    assert python_progress_during(lambda: [venv.step(a) for _ in range(300)]) > 20
    # Two threads on one vector environment: the second is refused, not raced.
    errors, stop = [], threading.Event()

    def hammer():
        while not stop.is_set():
            try:
                venv.step(a)
            except RuntimeError as e:
                errors.append(str(e))

    t = threading.Thread(target=hammer)
    t.start()
    try:
        for _ in range(300):
            try:
                venv.step(a)
            except RuntimeError as e:
                errors.append(str(e))
            if errors:
                break
    finally:
        stop.set()
        t.join()
    assert errors and "in use by another thread" in errors[0]


def test_residual_action_on_a_vector_env(args):
    venv = vvc.make_vec_env(num_envs=3, num_threads=1, seed=0, lam=0.0, **args)
    assert isinstance(venv, vvc.ResidualVecAction)
    assert venv.action_space.shape == (3, 4) and venv.single_action_space.shape == (4,)
    assert isinstance(vvc.ResidualAction(venv.unwrapped, lam=0.2), vvc.ResidualVecAction)
    _, info = venv.reset(seed=0)
    for _ in range(5):
        a_m = info["reference_mvar"]
        _, _, _, _, info = venv.step(np.full((3, 4), 0.7))
        np.testing.assert_array_equal(venv.unwrapped.reference_mvar, info["reference_mvar"])
    np.testing.assert_array_equal(a_m.shape, (3, 4))


def test_bad_input_is_a_clear_exception(args):
    venv = vvc.make_vec_env(num_envs=2, num_threads=1, **args)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 4)))
    venv.reset()
    with pytest.raises(vvc.InputError, match=r"expected shape \(2, 4\)"):
        venv.step(np.zeros((2, 3)))
    with pytest.raises(vvc.InputError, match=r"expected shape \(2, 4\)"):
        venv.step(np.zeros(8))
    bad = np.zeros((2, 4))
    bad[1, 2] = np.nan
    with pytest.raises(vvc.InputError, match="environment 1, device 2 is not finite"):
        venv.step(bad)
    venv.step(np.zeros((2, 4)))  # the pool was not touched by the bad batch
    with pytest.raises(vvc.InputError, match="num_threads"):
        vvc.make_vec_env(num_envs=2, num_threads=3, **args)
    with pytest.raises(vvc.InputError, match="num_envs"):
        vvc.make_vec_env(num_envs=0, **args)
    venv.close()
    with pytest.raises(RuntimeError, match="closed"):
        venv.step(np.zeros((2, 4)))
