"""vvc's vector environment in Stable-Baselines3's VecEnv form (docs/PYTHON.md, "SB3").

``vvc.sb3.VecEnv(venv)`` adapts a ``vvc.VecEnv`` (or a ``ResidualVecAction`` on one)
made with ``autoreset_mode="SameStep"`` to SB3's interface, as SB3's documentation
and ``stable_baselines3.common.vec_env.VecEnv`` define it:

- ``reset()`` returns the observations only; the reset's per-environment infos are
  ``reset_infos``; the seeds given by ``seed(s)`` (``s + i`` for environment i) and the
  options of ``set_options`` are used by the next ``reset()`` only.
- ``step_async(actions)`` then ``step_wait()`` (or ``step``) returns ``(obs, rewards,
  dones, infos)``: ``dones = terminated | truncated``, ``infos`` a list of one dict per
  environment (the single environment's info keys) with ``"TimeLimit.truncated"``
  (truncated and not terminated) and, where done, ``"terminal_observation"`` (the
  episode's last observation: ``obs`` already holds the next episode's first).
- ``get_attr``, ``env_method``, ``has_attr``, ``env_is_wrapped``, ``set_attr`` act on
  the vvc environment (its attributes are read-only: ``set_attr`` raises).

It subclasses ``stable_baselines3.common.vec_env.VecEnv`` when SB3 is importable and
otherwise a base class with the same contract (``_VecEnvContract``), so code written
against SB3's interface runs either way. ``vvc.sb3.make_vec_env(...)`` is
``VecEnv(vvc.make_vec_env(..., autoreset_mode="SameStep"))``.
"""

import copy

import numpy as np

from . import _vvc
from .envs import VecEnv as _VvcVecEnv
from .envs import _autoreset_value
from .envs import make_vec_env as _make_vec_env

__all__ = ["VecEnv", "make_vec_env", "HAVE_SB3"]

try:  # SB3 is optional (not a Debian package)
    from stable_baselines3.common.vec_env import VecEnv as _SB3VecEnv
except ImportError:  # pragma: no cover - depends on the machine
    _SB3VecEnv = None

HAVE_SB3 = _SB3VecEnv is not None


class _VecEnvContract:
    """SB3's VecEnv base as its documentation defines it, for when SB3 is not installed:
    the attributes its __init__ sets, ``step`` = ``step_async`` + ``step_wait``, ``seed``
    (seeds for the next reset, ``seed + i``), ``set_options``, ``has_attr``,
    ``unwrapped``, ``getattr_depth_check``, ``render`` (this environment draws nothing)."""

    def __init__(self, num_envs, observation_space, action_space):
        self.num_envs = num_envs
        self.observation_space = observation_space
        self.action_space = action_space
        self.reset_infos = [{} for _ in range(num_envs)]
        self._seeds = [None for _ in range(num_envs)]
        self._options = [{} for _ in range(num_envs)]
        render_modes = self.get_attr("render_mode")
        self.render_mode = render_modes[0]
        self.metadata = {"render_modes": []}

    def _reset_seeds(self):
        self._seeds = [None for _ in range(self.num_envs)]

    def _reset_options(self):
        self._options = [{} for _ in range(self.num_envs)]

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def seed(self, seed=None):
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def set_options(self, options=None):
        if options is None:
            options = {}
        self._options = copy.deepcopy([options] * self.num_envs if isinstance(options, dict) else options)

    def has_attr(self, attr_name):
        try:
            self.get_attr(attr_name)
            return True
        except AttributeError:
            return False

    def get_images(self):
        raise NotImplementedError

    def render(self, mode=None):
        return None

    @property
    def unwrapped(self):
        return self

    def getattr_depth_check(self, name, already_found):
        return f"{type(self).__module__}.{type(self).__name__}" if hasattr(self, name) and already_found else None

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices


_Base = _SB3VecEnv if _SB3VecEnv is not None else _VecEnvContract


def _row(info, i, skip=()):
    """Environment i's info from a vector info (gymnasium's layout: arrays with masks
    "_<key>", dicts recursively): the entries its masks give it, masks dropped."""
    out = {}
    for key, value in info.items():
        if key.startswith("_") or key in skip:
            continue
        mask = info.get("_" + key)
        if mask is not None and not mask[i]:
            continue
        if isinstance(value, dict):
            out[key] = _row(value, i)
        else:
            item = value[i]
            out[key] = item.item() if isinstance(item, np.generic) else item
    return out


def _rows(info, n, skip=()):
    return [_row(info, i, skip) for i in range(n)]


# Attributes every environment of the vector has alike (get_attr gives one per index).
_SHARED = ("render_mode", "spec", "metadata", "setup", "network", "state_names", "lam", "reference_table")
# Attributes with one value per environment (rows of the vector's).
_PER_ENV = {"state_step": "state_steps", "reference_mvar": "reference_mvar"}


class VecEnv(_Base):
    """SB3's VecEnv over a vvc vector environment (see the module's docstring)."""

    def __init__(self, venv):
        base = getattr(venv, "unwrapped", venv)
        if not isinstance(base, _VvcVecEnv):
            raise TypeError(f"vvc.sb3.VecEnv adapts a vvc.VecEnv (or a ResidualVecAction), got {type(venv).__name__}")
        if base.autoreset_mode != "SameStep":
            raise _vvc.InputError("vvc.sb3.VecEnv needs a vector environment made with autoreset_mode='SameStep' "
                                  "(SB3 resets within the step): use vvc.sb3.make_vec_env")
        self.venv = venv
        self._actions = None
        super().__init__(base.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self):
        given = [s for s in self._seeds if s is not None]
        if given and (len(given) != self.num_envs or any(s != self._seeds[0] + i for i, s in enumerate(self._seeds))):
            raise _vvc.InputError(f"vvc.sb3.VecEnv: the seeds of one reset are seed + i (VecEnv.seed), got {self._seeds}")
        if any(self._options):
            raise _vvc.InputError(f"vvc.sb3.VecEnv: the environments take no reset options, got {self._options}")
        obs, info = self.venv.reset(seed=given[0] if given else None)
        self.reset_infos = _rows(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.venv.step(actions)
        dones = np.logical_or(terminated, truncated)
        if dones.any():
            # The step's own info is final_info; the top level is the next episodes' reset.
            infos = _rows(info["final_info"], self.num_envs)
            self.reset_infos = _rows(info, self.num_envs, skip=("final_obs", "final_info", "final_observation"))
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
        else:
            infos = _rows(info, self.num_envs)
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, np.asarray(rewards, dtype=np.float32), dones, infos

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        idx = list(self._get_indices(indices))
        if attr_name in _PER_ENV:
            values = getattr(self.venv.unwrapped, _PER_ENV[attr_name])
            return [None if values is None else values[i] for i in idx]
        if attr_name in _SHARED:
            source = self.venv if attr_name == "lam" else self.venv.unwrapped
            return [getattr(source, attr_name, None) for _ in idx]
        raise AttributeError(f"vvc.sb3.VecEnv: the environments have no attribute {attr_name!r} "
                             f"(get_attr knows {', '.join(sorted(set(_SHARED) | set(_PER_ENV)))})")

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError(f"vvc.sb3.VecEnv.set_attr({attr_name!r}): vvc environments' attributes are "
                             "read-only; make the environments with the value instead")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        idx = list(self._get_indices(indices))
        if method_name == "baseline_action":
            rows = self.venv.unwrapped.baseline_action(*method_args, **method_kwargs)
            return [rows[i] for i in idx]
        if method_name == "render":
            return [None for _ in idx]
        raise AttributeError(f"vvc.sb3.VecEnv.env_method: no method {method_name!r} "
                             "(baseline_action and render are the environments')")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

    def __repr__(self):
        return f"<vvc.sb3.VecEnv of {self.venv!r}>"


def make_vec_env(*args, **kwargs):
    """vvc.make_vec_env(..., autoreset_mode="SameStep") as SB3's VecEnv (``lam`` gives the
    residual actions in [-1, 1])."""
    if _autoreset_value(kwargs.pop("autoreset_mode", "SameStep")) != "SameStep":
        raise _vvc.InputError("vvc.sb3.make_vec_env: SB3's environments reset within the step (SameStep)")
    return VecEnv(_make_vec_env(*args, autoreset_mode="SameStep", **kwargs))
