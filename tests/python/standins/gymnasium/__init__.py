"""A stand-in for gymnasium 1.x (tests/python/standins/README.md): Env, Wrapper,
ActionWrapper, spaces.Box, vector.VectorEnv / AutoresetMode, register / make / make_vec
/ registry, utils.env_checker.check_env."""

import importlib
from dataclasses import dataclass, field

import numpy as np

from . import spaces, vector  # noqa: F401  (gymnasium.spaces, gymnasium.vector)

__version__ = "1.0.0-standin"


def _np_random(seed=None):
    if seed is not None and not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"Seed must be a non-negative python integer, got {seed!r}")
    seed = int(np.random.SeedSequence().entropy) if seed is None else seed
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed))), seed


class Env:
    metadata = {"render_modes": []}
    render_mode = None
    spec = None
    action_space = None
    observation_space = None
    _np_random = None
    _np_random_seed = None

    def step(self, action):
        raise NotImplementedError

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._np_random, self._np_random_seed = _np_random(seed)

    def render(self):
        return None

    def close(self):
        pass

    @property
    def np_random(self):
        if self._np_random is None:
            self._np_random, self._np_random_seed = _np_random()
        return self._np_random

    @property
    def unwrapped(self):
        return self

    def get_wrapper_attr(self, name):
        return getattr(self, name)

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False


class Wrapper(Env):
    """gymnasium 1.x's Wrapper: no attribute forwarding (get_wrapper_attr instead)."""

    def __init__(self, env):
        assert isinstance(env, Env), f"Expected env to be a gymnasium.Env, got {type(env)}"
        self.env = env
        self._action_space = None
        self._observation_space = None
        self._metadata = None

    def step(self, action):
        return self.env.step(action)

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=seed, options=options)

    def close(self):
        return self.env.close()

    @property
    def action_space(self):
        return self.env.action_space if self._action_space is None else self._action_space

    @action_space.setter
    def action_space(self, space):
        self._action_space = space

    @property
    def observation_space(self):
        return self.env.observation_space if self._observation_space is None else self._observation_space

    @observation_space.setter
    def observation_space(self, space):
        self._observation_space = space

    @property
    def metadata(self):
        return self.env.metadata if self._metadata is None else self._metadata

    @property
    def spec(self):
        return self.env.spec

    @property
    def np_random(self):
        return self.env.np_random

    @property
    def unwrapped(self):
        return self.env.unwrapped

    def get_wrapper_attr(self, name):
        if hasattr(self, name):
            return getattr(self, name)
        return self.env.get_wrapper_attr(name)


class ActionWrapper(Wrapper):
    def step(self, action):
        return self.env.step(self.action(action))

    def action(self, action):
        raise NotImplementedError


@dataclass
class EnvSpec:
    id: str
    entry_point: object = None
    nondeterministic: bool = False
    max_episode_steps: int = None
    vector_entry_point: object = None
    kwargs: dict = field(default_factory=dict)


registry = {}


def register(id, entry_point=None, reward_threshold=None, nondeterministic=False, max_episode_steps=None,
             order_enforce=True, disable_env_checker=False, additional_wrappers=(), vector_entry_point=None,
             kwargs=None):
    if id in registry:
        raise ValueError(f"{id} is already registered")
    registry[id] = EnvSpec(id, entry_point, nondeterministic, max_episode_steps, vector_entry_point,
                           dict(kwargs or {}))


def _load(entry_point):
    if callable(entry_point):
        return entry_point
    module, name = entry_point.split(":")
    return getattr(importlib.import_module(module), name)


def make(id, **kwargs):
    """The registered creator called with the spec's kwargs updated by ``kwargs``; the spec
    set on env.unwrapped (gymnasium's PassiveEnvChecker / OrderEnforcing wrappers left out)."""
    spec = registry[id]
    env = _load(spec.entry_point)(**{**spec.kwargs, **kwargs})
    env.unwrapped.spec = spec
    return env


def make_vec(id, num_envs=1, vectorization_mode=None, vector_kwargs=None, wrappers=None, **kwargs):
    spec = registry[id]
    if vectorization_mode not in (None, "vector_entry_point") or spec.vector_entry_point is None:
        raise ValueError("this stand-in makes vector environments from vector entry points only")
    return _load(spec.vector_entry_point)(num_envs=num_envs, **{**spec.kwargs, **kwargs})
