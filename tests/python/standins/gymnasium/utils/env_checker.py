"""gymnasium.utils.env_checker.check_env's checks of reset, seeding and stepping (1.x):
reset's return type, seed determinism (reset(seed=123) twice, reset(seed=456)), step
determinism, observations within the observation space. Failures raise AssertionError."""

import inspect
from copy import deepcopy

import numpy as np


def data_equivalence(a, b, exact=False):
    if type(a) is not type(b) and not (isinstance(a, (int, float, np.number)) and isinstance(b, (int, float, np.number))):
        return False
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(data_equivalence(a[k], b[k], exact) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(data_equivalence(x, y, exact) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        if a.shape != b.shape or a.dtype != b.dtype:
            return False
        if a.dtype == object:
            return all(data_equivalence(x, y, exact) for x, y in zip(a, b))
        return bool(np.array_equal(a, b, equal_nan=True) if exact else np.allclose(a, b, rtol=1e-5, atol=1e-8,
                                                                                    equal_nan=True))
    return a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b))


def check_reset_return_type(env):
    result = env.reset()
    assert isinstance(result, tuple) and len(result) == 2, "reset() must return (obs, info)"
    obs, info = result
    assert obs in env.observation_space, "reset()'s observation is not within the observation space"
    assert isinstance(info, dict), "reset()'s info must be a dict"


def check_reset_seed_determinism(env):
    signature = inspect.signature(env.reset)
    assert "seed" in signature.parameters, "reset() takes no seed"
    assert signature.parameters["seed"].default is None, "reset()'s seed should default to None"
    obs_1, _ = env.reset(seed=123)
    assert obs_1 in env.observation_space
    assert env.unwrapped._np_random is not None, "reset(seed=) must call super().reset(seed=seed)"
    rng_1 = deepcopy(env.unwrapped._np_random)
    obs_2, _ = env.reset()
    obs_3, _ = env.reset(seed=123)
    rng_3 = deepcopy(env.unwrapped._np_random)
    obs_4, _ = env.reset()
    assert data_equivalence(obs_1, obs_3), "reset(seed=123) is not deterministic"
    assert data_equivalence(obs_2, obs_4), "reset(seed=123) then reset() is not deterministic"
    assert rng_1.bit_generator.state == rng_3.bit_generator.state
    env.reset(seed=456)
    assert env.unwrapped._np_random.bit_generator.state != rng_1.bit_generator.state


def check_step_determinism(env, seed=123):
    env.action_space.seed(seed)
    action = env.action_space.sample()
    env.reset(seed=seed)
    step_0 = env.step(action)
    env.reset(seed=seed)
    step_1 = env.step(action)
    for name, a, b in zip(("obs", "reward", "terminated", "truncated", "info"), step_0, step_1):
        assert data_equivalence(a, b), f"step {name} differs for the same seed and action"
    assert step_0[3] is False, "the environment truncates after one step"
    assert step_0[0] in env.observation_space


def check_env(env, skip_render_check=True):
    assert hasattr(env, "action_space") and hasattr(env, "observation_space")
    check_reset_return_type(env)
    check_reset_seed_determinism(env)
    check_step_determinism(env)
