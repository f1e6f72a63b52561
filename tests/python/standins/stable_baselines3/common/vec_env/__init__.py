"""SB3's VecEnv contract (2.x): the abstract interface and the behaviour its base class
gives (seeds and options for the next reset, step = step_async + step_wait), and
``transitions``: the (obs, action, reward, next_obs, done) an off-policy algorithm stores
from one step, taking next_obs from infos[i]["terminal_observation"] where done (as
OffPolicyAlgorithm._store_transition does)."""

import copy
from abc import ABC, abstractmethod

import numpy as np


class VecEnv(ABC):
    def __init__(self, num_envs, observation_space, action_space):
        self.num_envs = num_envs
        self.observation_space = observation_space
        self.action_space = action_space
        self.reset_infos = [{} for _ in range(num_envs)]
        self._seeds = [None for _ in range(num_envs)]
        self._options = [{} for _ in range(num_envs)]
        try:
            render_modes = self.get_attr("render_mode")
        except AttributeError:
            render_modes = [None for _ in range(num_envs)]
        assert all(m == render_modes[0] for m in render_modes)
        self.render_mode = render_modes[0]
        self.metadata = {"render_modes": [] if self.render_mode is None else [self.render_mode]}

    def _reset_seeds(self):
        self._seeds = [None for _ in range(self.num_envs)]

    def _reset_options(self):
        self._options = [{} for _ in range(self.num_envs)]

    @abstractmethod
    def reset(self):
        ...

    @abstractmethod
    def step_async(self, actions):
        ...

    @abstractmethod
    def step_wait(self):
        ...

    @abstractmethod
    def close(self):
        ...

    @abstractmethod
    def get_attr(self, attr_name, indices=None):
        ...

    @abstractmethod
    def set_attr(self, attr_name, value, indices=None):
        ...

    @abstractmethod
    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        ...

    @abstractmethod
    def env_is_wrapped(self, wrapper_class, indices=None):
        ...

    def has_attr(self, attr_name):
        try:
            self.get_attr(attr_name)
            return True
        except AttributeError:
            return False

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def seed(self, seed=None):
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def set_options(self, options=None):
        options = {} if options is None else options
        self._options = copy.deepcopy([options] * self.num_envs if isinstance(options, dict) else options)

    @property
    def unwrapped(self):
        return self

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices


def transitions(obs, actions, rewards, new_obs, dones, infos):
    """What an off-policy algorithm stores from one VecEnv step: per environment
    (obs, action, reward, next_obs, done), next_obs the terminal observation where done."""
    out = []
    for i in range(len(dones)):
        next_obs = infos[i]["terminal_observation"] if dones[i] else new_obs[i]
        timeout = infos[i].get("TimeLimit.truncated", False)
        out.append((obs[i], actions[i], rewards[i], next_obs, bool(dones[i]) and not timeout))
    return out
