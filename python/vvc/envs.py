"""The Volt-Var environments, Gymnasium-style (docs/PYTHON.md).

``VvcEnv`` is one C++ environment (grid/environment.h) stepped on the calling
thread; ``VecEnv`` is the C++ rollout pool (grid/rollout.h) stepping its
environments on a thread pool. Both release the GIL while C++ runs. When
gymnasium is importable, ``VvcEnv`` is a ``gymnasium.Env``, ``ResidualAction`` a
``gymnasium.ActionWrapper``, ``VecEnv`` a ``gymnasium.vector.VectorEnv``, the
spaces are ``gymnasium.spaces.Box`` and the feeders are registered
(``gymnasium.make("vvc/IEEE33-v0")``).

An episode is one day (96 steps of 15 minutes): ``truncated`` is True on its last
step, ``terminated`` is always False (a single-period task), and the next
``reset()`` goes on to the next day of the scenario (``day_order="sequential"``,
the paper's pass over the days; ``"random"``: a day drawn from the environment's
own stream). When that day follows the one that just ended, the environment
continues where it stands, with the last action applied (as the trainer's
rollout pool does), so stepping a ``VvcEnv`` is exactly what the trainer steps.

Seeding: ``make_env(seed=s)`` seeds the episode schedule and (unless
``scenario_seed`` is given) the scenario's noise; ``reset(seed=s)`` gives the
episodes of ``make_env(seed=s, <the same arguments>)``, building that scenario
(and its reference actions, through the cache) the first time.
"""

import numbers
import os
import sys

import numpy as np

from . import _vvc
from ._names import Info, merge, renamed
from .spaces import _gymnasium, make_box

__all__ = ["VvcEnv", "VecEnv", "ResidualAction", "ResidualVecAction", "make_env", "make_vec_env", "AUTORESET_MODES"]

_gym_vector = getattr(_gymnasium, "vector", None) if _gymnasium is not None else None
_AutoresetMode = getattr(_gym_vector, "AutoresetMode", None) if _gym_vector is not None else None

class _ClosesOnExit:
    """`with env:` closes it, and `unwrapped` is the object itself: what gymnasium's Env
    and VectorEnv give, for the classes that do without them."""

    @property
    def unwrapped(self):
        return self

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False


if _gymnasium is not None:
    _EnvBase = _gymnasium.Env
    _ActionWrapperBase = _gymnasium.ActionWrapper
else:

    class _EnvBase(_ClosesOnExit):
        """gymnasium.Env's interface, for when gymnasium is not installed."""

        metadata = {"render_modes": []}
        render_mode = None
        spec = None

        @property
        def np_random(self):
            if getattr(self, "_np_random", None) is None:
                self._np_random = np.random.default_rng()
            return self._np_random

        def reset(self, *, seed=None, options=None):
            if seed is not None:
                self._np_random = np.random.default_rng(seed)

        def render(self):
            return None

        def close(self):
            pass

        def __str__(self):
            return f"<{type(self).__name__} instance>"

    class _ActionWrapperBase(_EnvBase):
        """gymnasium.ActionWrapper's interface, for when gymnasium is not installed."""

        def __init__(self, env):
            self.env = env
            self._action_space = None
            self._observation_space = None

        @property
        def action_space(self):
            return self._action_space if self._action_space is not None else self.env.action_space

        @action_space.setter
        def action_space(self, space):
            self._action_space = space

        @property
        def observation_space(self):
            return self._observation_space if self._observation_space is not None else self.env.observation_space

        @observation_space.setter
        def observation_space(self, space):
            self._observation_space = space

        def reset(self, *, seed=None, options=None):
            return self.env.reset(seed=seed, options=options)

        def step(self, action):
            return self.env.step(self.action(action))

        def action(self, action):
            raise NotImplementedError

        def close(self):
            return self.env.close()

        @property
        def unwrapped(self):
            return self.env.unwrapped


if _gym_vector is not None and hasattr(_gym_vector, "VectorEnv"):
    _VectorEnvBase = _gym_vector.VectorEnv
else:

    class _VectorEnvBase(_ClosesOnExit):
        """gymnasium.vector.VectorEnv's interface, for when gymnasium (1.x) is not installed."""

        metadata = {"render_modes": []}
        render_mode = None
        spec = None
        closed = False


# gymnasium.vector.AutoresetMode's values (its enum when gymnasium 1.x is there).
AUTORESET_MODES = ("NextStep", "SameStep")


def _autoreset_value(mode):
    """'NextStep' or 'SameStep' from an AutoresetMode, its value or its name."""
    value = getattr(mode, "value", mode)
    if isinstance(value, str):
        by_name = {"NEXT_STEP": "NextStep", "SAME_STEP": "SameStep"}
        value = by_name.get(value, value)
    if value not in AUTORESET_MODES:
        raise _vvc.InputError(f"autoreset_mode must be gymnasium.vector.AutoresetMode.NEXT_STEP or SAME_STEP "
                              f"(or 'NextStep' / 'SameStep'), got {mode!r}; DISABLED is not supported")
    return value


def _seed(value, name="seed"):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= value < 2**64:
        raise _vvc.InputError(f"{name}: expected an integer in [0, 2**64), got {value!r}")
    return int(value)


def _required_seed(value, name="seed"):
    if value is None:
        raise _vvc.InputError(f"{name}: expected an integer >= 0, got None (the scenario and the reference "
                              "actions are made for one seed)")
    return _seed(value, name)


def _no_options(options):
    if options:
        raise _vvc.InputError(f"reset: this environment takes no options, got {options!r}")


def _count(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise _vvc.InputError(f"{name}: expected an integer >= 1, got {value!r}")
    return int(value)


def _action_box(setup, tile=0):
    """The MVAr action space: float32 (gymnasium's and SB3's convention) with the devices'
    bounds (asymmetric for the SVCs), rounded outwards to float32, so that every action
    the environment takes lies within it (the environment clips to its float64 bounds).
    ``tile``: rows of a vector environment's space."""
    low = setup.action_low.astype(np.float32)
    high = setup.action_high.astype(np.float32)
    low = np.where(low.astype(np.float64) > setup.action_low, np.nextafter(low, np.float32(-np.inf)), low)
    high = np.where(high.astype(np.float64) < setup.action_high, np.nextafter(high, np.float32(np.inf)), high)
    if tile:
        low, high = np.tile(low, (tile, 1)), np.tile(high, (tile, 1))
    return make_box(low, high, low.shape, np.float32)


class _SetupViews:
    """What a single and a vector environment both show of their setup."""

    @property
    def state_names(self):
        return self.setup.state_names

    @property
    def network(self):
        return self.setup.network

    @property
    def reference_mvar(self):
        """The reference OPF's action(s) for the current observation(s) in MVAr: (devices,) for
        one environment, (num_envs, devices) for a vector of them; None without a reference."""
        return self._core.reference_mvar

    def baseline_action(self, kind):
        """The model-based baseline's action for the current observation(s), MVAr: "mbo" (the
        OPF on the accurate model) or "wmbo" (on the reference model), from the trainer's
        reference caches (make the environment with baselines=True). (devices,) for one
        environment, (num_envs, devices) for a vector."""
        return self._core.baseline_action(kind)

    def _rebuilt_setup(self, seed):
        """The setup for ``reset(seed=seed)``: this one unless the scenario follows the seed."""
        if self._make is None or self._make["scenario_seed"] is not None or seed == self.setup.scenario_seed:
            return self.setup
        return _make_setup(seed=seed, **self._make)

    def __reduce__(self):
        if self._make is None:
            raise TypeError(f"this {type(self).__name__} cannot be copied or pickled: make it with vvc.make_env / "
                            "vvc.make_vec_env, whose copies are rebuilt from their arguments")
        if self._make["network"] is not None:
            raise TypeError(f"a {type(self).__name__} of a vvc.Network cannot be copied or pickled: give the "
                            "network as config= (a trainer configuration naming its case file) or feeder=")
        # The progress callable stays behind (it may not pickle): a copy shows the default.
        return (_rebuild, (type(self), {**self._make, "progress": None}, self._make_kwargs()))


def _rebuild(cls, make, kwargs):
    """A copy of an environment: rebuilt from its make_env / make_vec_env arguments."""
    return cls(_make_setup(seed=kwargs["seed"], **make), _make=make, **kwargs)


class VvcEnv(_SetupViews, _EnvBase):
    """One Volt-Var environment (make it with vvc.make_env).

    Observations: the C++ environment's state as float32, in ``state_names`` order
    (bus P in MW, Q in MVAr, V in pu, then the devices' Q in MVAr; normalised
    unless ``normalize_state=False``). Actions: the devices' reactive set-points in
    MVAr (IB-ERs, then SVCs), clipped to their bounds; ``action_space`` is float32
    with the devices' bounds (asymmetric for SVCs). ``info`` of a step: ``step``
    (the scenario step the action met), ``loss_mw``, ``violation_pu``, ``violated``,
    ``v_min_pu``, ``v_max_pu`` (NaN, like the loss, when ``pf_converged`` is False),
    ``pf_converged``, ``action_mvar`` (as applied, clipped), ``state_step`` (the
    scenario step of the returned observation) and, with a reference,
    ``reference_mvar`` (the reference OPF's action for the returned observation:
    what MBO/WMBO would apply next) and ``reference_fallback``; with baselines,
    ``baselines``: {"mbo": {...}, "wmbo": {...}} with each baseline's ``reward``,
    ``loss_mw``, ``violation_pu``, ``violated``, ``pf_converged`` on the same step.
    ``reset`` gives ``step`` and the state entries.
    """

    metadata = {"render_modes": []}

    def __init__(self, setup, seed=0, day_order="sequential", *, _make=None):
        self._core = _vvc.Env(setup, _required_seed(seed), day_order)
        self.setup = setup
        self._make = _make  # make_env's arguments but the seed (copies, reset(seed=))
        self._day_order = day_order
        self._seed_now = int(seed)
        self.observation_space = make_box(-np.inf, np.inf, (setup.state_dim,), np.float32)
        self.action_space = _action_box(setup)

    def _make_kwargs(self):
        return {"seed": self._seed_now, "day_order": self._day_order}

    def reset(self, *, seed=None, options=None):
        """Starts the next day's episode; ``seed``: the episodes of make_env(seed=seed), from
        the schedule's beginning (the scenario's noise too, unless make_env fixed
        scenario_seed)."""
        _no_options(options)
        seed = _seed(seed)
        if seed is not None:
            setup = self._rebuilt_setup(seed)
            if setup is not self.setup:
                self._core.close()
                self._core = _vvc.Env(setup, seed, self._day_order)
                self.setup = setup
            self._seed_now = seed
        super().reset(seed=seed)
        obs, info = self._core.reset(seed)
        return obs, Info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self._core.step(action)
        return obs, reward, terminated, truncated, Info(info)

    def evaluate(self, action):
        """(reward, info) of ``action`` (MVAr) on the current state, without advancing (the
        paper's testing)."""
        reward, info = self._core.evaluate(action)
        return reward, Info(info)

    def close(self):
        """Frees the C++ environment; stepping it afterwards raises RuntimeError."""
        self._core.close()

    @property
    def closed(self):
        return self._core.closed

    @property
    def state_step(self):
        """The scenario step of the current observation."""
        return self._core.state_step

    @property
    def reference_table(self):
        """a_m of every scenario step, (steps, devices) MVAr, or None."""
        return self.setup.reference_table

    def __repr__(self):
        ref = self.setup.reference_kind or "none"
        return (
            f"<VvcEnv {self.setup.network.name}: state {self.setup.state_dim}, action {self.setup.action_dim}, "
            f"{self.setup.scenario_days} days, reference {ref}>"
        )

    __str__ = __repr__


class VecEnv(_SetupViews, _VectorEnvBase):
    """The C++ rollout pool as a vector environment (make it with vvc.make_vec_env), in
    gymnasium 1.x's conventions.

    Environment i is seeded ``seed + i``; ``step(actions)`` steps all of them on the
    pool's threads with the GIL released and returns batched numpy arrays (obs
    ``(num_envs, state_dim)`` float32; rewards, terminated, truncated ``(num_envs,)``;
    ``info`` a dict of arrays with the single environment's keys, each with its mask
    ``_<key>``). Every episode is a day, so all of them end on the same step; what
    follows is ``metadata["autoreset_mode"]``:

    - ``NextStep`` (the default, gymnasium's): the step that ends the episodes returns
      their final observations; the next ``step`` call ignores its actions and returns
      the next episodes' first observations with reward 0 and the reset's info.
    - ``SameStep``: the ending step returns the next episodes' first observations and
      the reset's info, with ``info["final_obs"]`` (an object array of the final
      observations) and ``info["final_info"]`` (the step's info), masks ``_final_obs``
      and ``_final_info``.

    Results are bit-identical for any ``num_threads``.
    """

    def __init__(self, setup, num_envs=16, num_threads=2, seed=0, day_order="sequential",
                 autoreset_mode="NextStep", *, _make=None):
        mode = _autoreset_value(autoreset_mode)
        self._core = _vvc.VecEnv(setup, _count(num_envs, "num_envs"), _count(num_threads, "num_threads"),
                                 _required_seed(seed), day_order, mode)
        self.setup = setup
        self._make = _make
        self._day_order = day_order
        self._seed_now = int(seed)
        self._threads = int(num_threads)
        self.num_envs = int(num_envs)
        self.single_observation_space = make_box(-np.inf, np.inf, (setup.state_dim,), np.float32)
        self.single_action_space = _action_box(setup)
        self.observation_space = make_box(-np.inf, np.inf, (self.num_envs, setup.state_dim), np.float32)
        self.action_space = _action_box(setup, tile=self.num_envs)
        self.metadata = {"render_modes": [],
                         "autoreset_mode": _AutoresetMode(mode) if _AutoresetMode is not None else mode}
        self.render_mode = None

    def _make_kwargs(self):
        return {"num_envs": self.num_envs, "num_threads": self._threads, "seed": self._seed_now,
                "day_order": self._day_order, "autoreset_mode": self.autoreset_mode}

    @property
    def autoreset_mode(self):
        """'NextStep' or 'SameStep' (gymnasium.vector.AutoresetMode's value)."""
        return self._core.autoreset_mode

    def reset(self, *, seed=None, options=None):
        """Starts every environment's next episode; ``seed``: the episodes of
        make_vec_env(seed=seed) (environment i seeded seed + i)."""
        _no_options(options)
        seed = _seed(seed)
        if seed is not None:
            setup = self._rebuilt_setup(seed)
            if setup is not self.setup:
                self._core.close()
                self._core = _vvc.VecEnv(setup, self.num_envs, self._threads, seed, self._day_order,
                                         self.autoreset_mode)
                self.setup = setup
            self._seed_now = seed
        obs, info = self._core.reset(seed)
        return obs, Info(info)

    def step(self, actions):
        obs, reward, terminated, truncated, info = self._core.step(actions)
        return obs, reward, terminated, truncated, Info(info)

    def close(self, **kwargs):
        self._core.close()

    @property
    def closed(self):
        return self._core.closed

    @property
    def num_threads(self):
        return self._core.num_threads

    @property
    def state_steps(self):
        return self._core.state_steps

    @property
    def unwrapped(self):
        return self

    def __repr__(self):
        return (f"<VecEnv {self.setup.network.name}: {self.num_envs} environments on {self.num_threads} threads, "
                f"autoreset {self.autoreset_mode}>")

    __str__ = __repr__


def _init_residual(wrapper, base, lam):
    """The residual map of ``base``'s setup on ``wrapper`` (both residual wrappers)."""
    setup = base.setup
    if not setup.has_reference:
        raise _vvc.InputError(
            "ResidualAction needs reference actions: make the environment with reference='reference' "
            "(WM-SAC's reference model) or 'accurate'"
        )
    wrapper._map = _vvc.ActionMap(setup.action_low, setup.action_high, "residual", lam)
    wrapper.lam = float(lam)


# What the residual wrappers show of the environment they wrap: read-only views that
# take no action. Anything else is refused, never forwarded: an inner method that takes
# an action would read the wrapper's action as MVAr.
_FORWARDED = ("setup", "network", "state_names", "reference_mvar", "state_step", "state_steps",
              "reference_table", "num_threads", "closed", "autoreset_mode", "render_mode", "spec")


def _refuse(wrapper, name):
    if name.startswith("_") or name not in _FORWARDED:
        raise AttributeError(
            f"{type(wrapper).__name__} has no attribute {name!r} (it does not forward the environment's "
            f"attributes: one that takes an action would take it in MVAr; use .unwrapped.{name} for the "
            f"environment's own)")
    return getattr(wrapper.unwrapped, name)


class ResidualAction(_ActionWrapperBase):
    """The paper's residual action: actions in [-1, 1]^n mapped onto a_m + a_r with a_r in
    the dynamic residual space of half-width ``lam * (high - low) / 2`` around the reference
    OPF's action a_m, clipped to the device bounds (agents::ActionMap, kResidual). ``lam=0``
    applies a_m itself. On a VecEnv this gives a ResidualVecAction.

    Every method acts in the wrapper's action space: ``step(a)``, ``evaluate(a)`` (reward
    and info of ``action(a)`` on the current state), ``action(a)`` (the MVAr set-points
    ``a`` maps to). ``baseline_action`` raises (a baseline is an MVAr action: use
    ``env.unwrapped.baseline_action``). Read-only views of the environment (``setup``,
    ``network``, ``state_names``, ``reference_mvar``, ``state_step``, ``reference_table``)
    are shown; any other attribute is an AttributeError naming ``.unwrapped``.
    """

    def __new__(cls, env, lam=0.3):
        if isinstance(getattr(env, "unwrapped", env), VecEnv):
            return ResidualVecAction(env, lam)
        return super().__new__(cls)

    def __init__(self, env, lam=0.3):
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, VvcEnv):
            raise TypeError(f"ResidualAction wraps a vvc environment, got {type(base).__name__}")
        _init_residual(self, base, lam)
        self.action_space = make_box(-1.0, 1.0, (base.setup.action_dim,), np.float32)

    def action(self, action):
        return self._map.map(action, self.unwrapped.reference_mvar)

    def evaluate(self, action):
        """(reward, info) of the residual action ``action`` on the current state, without
        advancing: the base environment's evaluate(self.action(action))."""
        return self.env.evaluate(self.action(action))

    def baseline_action(self, kind):
        raise AttributeError(
            "ResidualAction.baseline_action: a baseline is an MVAr action, which this wrapper's "
            "[-1, 1] actions may not reach; use env.unwrapped.baseline_action(kind) with "
            "env.unwrapped.step / evaluate")

    def __reduce__(self):
        return (ResidualAction, (self.env, self.lam))

    def __getattr__(self, name):
        return _refuse(self, name)


class ResidualVecAction(_ClosesOnExit):
    """ResidualAction for a VecEnv: actions (num_envs, devices) in [-1, 1]; the same
    rules (its methods act in its action space; no other attribute is forwarded)."""

    def __init__(self, venv, lam=0.3):
        base = getattr(venv, "unwrapped", venv)
        if not isinstance(base, VecEnv):
            raise TypeError(f"ResidualVecAction wraps a vvc.VecEnv, got {type(base).__name__}")
        self.venv = venv
        _init_residual(self, base, lam)
        self.num_envs = base.num_envs
        self.metadata = base.metadata
        self.single_observation_space = base.single_observation_space
        self.observation_space = base.observation_space
        self.single_action_space = make_box(-1.0, 1.0, (base.setup.action_dim,), np.float32)
        self.action_space = make_box(-1.0, 1.0, (base.num_envs, base.setup.action_dim), np.float32)

    def action(self, actions):
        return self._map.map_batch(actions, self.unwrapped.reference_mvar)

    def reset(self, *, seed=None, options=None):
        return self.venv.reset(seed=seed, options=options)

    def step(self, actions):
        return self.venv.step(self.action(actions))

    def baseline_action(self, kind):
        raise AttributeError(
            "ResidualVecAction.baseline_action: a baseline is an MVAr action; use "
            "venv.unwrapped.baseline_action(kind)")

    def close(self):
        self.venv.close()

    @property
    def unwrapped(self):
        return self.venv.unwrapped

    def __reduce__(self):
        return (ResidualVecAction, (self.venv, self.lam))

    def __getattr__(self, name):
        return _refuse(self, name)


_ENV_OPTIONS = (
    "cv",
    "v_min_pu",
    "v_max_pu",
    "violation_tolerance_pu",
    "normalize_state",
    "state_power_scale_mva",
    "failure_violation_pu_per_bus",
    "initial_action_mvar",
    "pf_tolerance_pu",
    "pf_max_iterations",
)
_SCENARIO_OPTIONS = ("noise", "seasonal_amplitude", "seasonal_peak_day", "cloudiness", "noisy_days", "load_scale",
                     "pv_scale")
# The names of before (_names.py).
_OLD_OPTIONS = {"seasonal_load_amplitude": "seasonal_amplitude"}
# The experiment method whose reference actions each reference kind is: so
# that the trainer's rule holds (a network that is not built in needs
# rx_scale for the reference model).
_REFERENCE_METHODS = {"reference": "wmbo", "accurate": "mbo", None: "sac", "volt_var": "wm_sac", "droop": "wm_sac"}
# The residual base of each reference kind (the trainer's algorithm.base).
_REFERENCE_BASES = {"volt_var": "volt_var", "droop": "droop"}


class _Progress:
    """make_env's default progress: a one-line bar on stderr, redrawn in place when stderr
    is a terminal, else a line at every tenth (``always``) or nothing."""

    def __init__(self, always):
        self._tty = sys.stderr.isatty()
        self._always = always
        self._shown = {}

    def __call__(self, label, done, total):
        share = done / total if total > 0 else 1.0
        if self._tty:
            width = 30
            bar = "#" * int(width * share)
            end = "\n" if done >= total else ""
            sys.stderr.write(f"\rvvc: {label} [{bar:<{width}}] {done}/{total} steps{end}")
            sys.stderr.flush()
        elif self._always:
            tenth = int(10 * share)
            if self._shown.get(label) != tenth:
                self._shown[label] = tenth
                sys.stderr.write(f"vvc: {label} {done}/{total} steps\n")


def _progress_callable(progress, quiet):
    if quiet or progress is False:
        return None
    if callable(progress):
        return progress
    if progress is None or progress is True:
        return _Progress(always=progress is True)
    raise TypeError(f"progress: expected None, True, False or a callable(label, done, total), got {progress!r}")


def _resolved_reference(reference, feeder, config):
    """reference="auto": "reference" (WM-SAC's a_m, the reference model's OPF), on a
    balanced feeder as on a three-phase one (opf/multiphase_opf.h)."""
    del feeder, config
    return "reference" if reference == "auto" else reference


def _make_setup(feeder=None, network=None, seed=0, days=None, reference="auto", scenario_seed=None,
                day_range=None, load_profile=None, gen_profile=None, rx_scale=None, opf_mode=None, cache_dir=None,
                cache_jobs=2, baselines=False, progress=None, quiet=False, options=None, config=None):
    """The environments' set-up, through the trainer's configuration loader: make_env's
    arguments become the trainer's keys (env.*, scenario.*, algorithm.*), so that their
    defaults and checks are the trainer's. With ``config`` (a trainer configuration: a
    YAML file such as a run's config.yaml, or a dict), the environment is that
    configuration's, with the options given as overrides."""
    options = dict(options or {})
    reference = _resolved_reference(reference, feeder, config)
    unknown = sorted(set(options) - set(_ENV_OPTIONS) - set(_SCENARIO_OPTIONS))
    if unknown:
        raise TypeError(
            f"unknown option(s) {', '.join(unknown)}; environment options: {', '.join(_ENV_OPTIONS)}; "
            f"scenario options: {', '.join(_SCENARIO_OPTIONS)}"
        )
    if config is not None:
        given = [n for n, v in (("feeder", feeder), ("network", network), ("days", days),
                                ("load_profile", load_profile), ("gen_profile", gen_profile)) if v is not None]
        if given:
            raise _vvc.InputError(f"config gives the feeder, its devices and the days: give no {', '.join(given)}")
    if isinstance(feeder, _vvc.Network):
        raise _vvc.InputError("feeder: expected a built-in feeder name (vvc.FEEDERS), got a vvc.Network: pass it "
                              "as network=")
    feeder = "ieee33" if feeder is None else feeder
    days = 300 if days is None else days
    if network is None:
        if not isinstance(feeder, str):
            raise _vvc.InputError(f"feeder: expected a built-in feeder name, got {feeder!r}")
    elif not isinstance(network, _vvc.Network):
        raise TypeError(f"network: expected a vvc.Network, got {type(network).__name__}")
    if reference is not None and reference not in _REFERENCE_METHODS:
        raise _vvc.InputError(f"reference must be 'reference', 'accurate', 'volt_var', 'droop' or None, "
                              f"got {reference!r}")
    if reference != "reference" and rx_scale is not None:
        raise _vvc.InputError("rx_scale needs reference='reference'" if reference in (None, "volt_var", "droop")
                              else "reference='accurate' is the accurate model (rx_scale 1); give no rx_scale")
    if not isinstance(baselines, bool):
        raise _vvc.InputError(f"baselines: expected True or False, got {baselines!r}")
    # The scenario's noise seed: the environment's seed unless given (the
    # trainer's scenario.seed and run.seed both default to 0).
    scenario = {"train_days": _count(days, "days"), "test_days": 0,
                "seed": _required_seed(seed if scenario_seed is None else scenario_seed,
                                       "seed" if scenario_seed is None else "scenario_seed")}
    for k, v in options.items():
        if k in _SCENARIO_OPTIONS and v is not None:
            scenario[k] = v
    env = {k: (list(map(float, v)) if k == "initial_action_mvar" else v)
           for k, v in options.items() if k in _ENV_OPTIONS and v is not None}
    algorithm = {"name": _REFERENCE_METHODS[reference], "cache_jobs": _count(cache_jobs, "cache_jobs")}
    if reference in _REFERENCE_BASES:
        algorithm["base"] = _REFERENCE_BASES[reference]
    if rx_scale is not None:
        algorithm["rx_scale"] = rx_scale
    if opf_mode:
        algorithm["opf_mode"] = opf_mode
    if cache_dir is not None:
        cache_dir = os.fspath(cache_dir)
        if cache_dir == "":
            algorithm["disk_cache"] = False  # in memory only
        else:
            algorithm["cache_dir"] = cache_dir
    if day_range is not None:
        day_range = tuple(day_range)
    progress = _progress_callable(progress, quiet)
    if config is not None:
        overrides = {f"env.{k}": v for k, v in env.items()}
        overrides.update({f"algorithm.{k}": v for k, v in algorithm.items() if k != "name"})
        overrides.update({f"scenario.{k}": v for k, v in scenario.items()
                          if k not in ("train_days", "test_days") and (k != "seed" or scenario_seed is not None)})
        overrides["algorithm.name"] = _REFERENCE_METHODS[reference]
        overrides["algorithm.base"] = _REFERENCE_BASES.get(reference, "wmbo")
        overrides["run.baselines"] = baselines
        return _vvc.make_setup(config, overrides, None, None, None, reference, day_range, progress)
    config = {"network": {"feeder": feeder if network is None else ""}, "scenario": scenario, "env": env,
              "algorithm": algorithm, "run": {"baselines": baselines}}
    return _vvc.make_setup(config, None, network, load_profile, gen_profile, reference, day_range, progress)


def _make_arguments(feeder, network, days, reference, scenario_seed, day_range, load_profile, gen_profile,
                    rx_scale, opf_mode, cache_dir, cache_jobs, baselines, progress, quiet, verbose, options, config,
                    where):
    """make_env's / make_vec_env's set-up arguments (all but the seed), the old option names
    renamed; kept by the environments for reset(seed=) and copies."""
    new = {k: v for k, v in options.items() if k not in _OLD_OPTIONS}
    old = {k: v for k, v in options.items() if k in _OLD_OPTIONS}
    options = merge(new, renamed(old, _OLD_OPTIONS, where, stacklevel=4), where)
    if verbose is not None:
        import warnings

        warnings.warn(f"{where}(verbose=...) is deprecated: use progress=True (or a callable) or quiet=True",
                      DeprecationWarning, stacklevel=3)
        if progress is None:
            progress = bool(verbose)
    return {"feeder": feeder, "network": network, "days": days, "reference": reference,
            "scenario_seed": scenario_seed, "day_range": day_range, "load_profile": load_profile,
            "gen_profile": gen_profile, "rx_scale": rx_scale, "opf_mode": opf_mode, "cache_dir": cache_dir,
            "cache_jobs": cache_jobs, "baselines": baselines, "progress": progress, "quiet": quiet,
            "options": options, "config": config}


def make_env(feeder=None, seed=0, days=None, reference="auto", lam=None, *, config=None, network=None,
             scenario_seed=None, day_range=None, day_order="sequential", load_profile=None, gen_profile=None,
             rx_scale=None, opf_mode=None, cache_dir=None, cache_jobs=2, baselines=False, progress=None,
             quiet=False, verbose=None, **options):
    """A Volt-Var environment on a built-in feeder (or ``network``), Gymnasium-style.

    feeder: "ieee33" (the default), "ieee69" or "ieee118" (the paper's devices placed), or
        a three-phase feeder "ieee13", "ieee34", "ieee37" or "ieee123" (vvc's default
        devices, grid/three_phase.h: the state has every phase node; the reference is
        the three-phase OPF's; every baseline, the local controllers' included);
        ``network``: a vvc.Network instead (then ``rx_scale`` is needed for
        reference="reference": only a built-in feeder has a default reference model);
        ``config``: a trainer configuration instead (a YAML file such as a run's
        config.yaml, or a dict of its keys): its feeder, devices, scenario days and options,
        with the options given here as overrides.
    seed: the episode schedule's seed and, unless ``scenario_seed`` is given, the scenario
        noise's; ``reset(seed=s)`` gives the episodes of make_env(seed=s, ...).
    days: days of the scenario (300; the built-in daily profiles with U(1 - noise, 1 + noise)
        noise per load and IB-ER, or ``load_profile``/``gen_profile`` arrays, see
        grid/profiles.h); ``day_range=(first_day, num_days)``: the days episodes use.
    reference: "auto" (the default: "reference"), "reference" (the reference model, R and X
        times ``rx_scale``, by default the paper's 1.5 / 1.3, 1.5 on the three-phase built-ins:
        WM-SAC's a_m; the three-phase OPF on a three-phase feeder), "accurate" (MBO's), or None. The reference
        OPF's actions come from the trainer's cache (``cache_dir``, default
        ~/.cache/vvc/refcache; "" keeps them in memory only), solved once per scenario by
        ``cache_jobs`` worker processes. "volt_var" or "droop": a local controller's
        equilibrium actions instead (the trainer's algorithm.base; no network model needed).
    baselines: True: also the baselines MBO and WMBO, from the same caches, and the
        volt-var curve and the droop (``baseline_action(kind)``, ``info["baselines"]``:
        kind "mbo", "wmbo", "volt_var" or "droop").
    progress: the cache builds' progress: None (a bar on stderr when it is a terminal),
        True (also lines when it is not), False, or a callable(label, done, total);
        ``quiet=True`` is progress=False.
    lam: None for actions in MVAr; a number in [0, 1]: the environment wrapped in
        ResidualAction(env, lam) (actions in [-1, 1]).
    options: environment options (cv, v_min_pu, v_max_pu, normalize_state, ...) and
        scenario options (noise, seasonal_amplitude, cloudiness, ...), named as the
        trainer's env.* and scenario.* keys; unset ones keep the trainer's defaults.
    """
    make = _make_arguments(feeder, network, days, reference, scenario_seed, day_range, load_profile, gen_profile,
                           rx_scale, opf_mode, cache_dir, cache_jobs, baselines, progress, quiet, verbose, options,
                           config, "make_env")
    setup = _make_setup(seed=seed, **make)
    env = VvcEnv(setup, seed=seed, day_order=day_order, _make=make)
    return env if lam is None else ResidualAction(env, lam=lam)


def make_vec_env(num_envs=16, num_threads=2, seed=0, feeder=None, reference="auto", lam=None, *,
                 days=None, config=None, network=None, scenario_seed=None, day_range=None, day_order="sequential",
                 autoreset_mode="NextStep", load_profile=None, gen_profile=None, rx_scale=None, opf_mode=None,
                 cache_dir=None, cache_jobs=2, baselines=False, progress=None, quiet=False, verbose=None,
                 **options):
    """``num_envs`` environments (make_env's arguments) on the C++ rollout pool with
    ``num_threads`` threads; environment i is seeded seed + i and, in sequential day
    order, starts on day i and then every num_envs-th day (the pool's strided schedule).
    ``autoreset_mode``: gymnasium.vector.AutoresetMode.NEXT_STEP (the default) or SAME_STEP
    (or their values, "NextStep" / "SameStep"); see VecEnv.
    """
    make = _make_arguments(feeder, network, days, reference, scenario_seed, day_range, load_profile, gen_profile,
                           rx_scale, opf_mode, cache_dir, cache_jobs, baselines, progress, quiet, verbose, options,
                           config, "make_vec_env")
    setup = _make_setup(seed=seed, **make)
    venv = VecEnv(setup, num_envs=num_envs, num_threads=num_threads, seed=seed, day_order=day_order,
                  autoreset_mode=autoreset_mode, _make=make)
    return venv if lam is None else ResidualVecAction(venv, lam=lam)


# gymnasium.make ids: "vvc/IEEE33-v0", "vvc/IEEE69-v0", "vvc/IEEE118-v0" (make_env's
# arguments as gymnasium.make's keyword arguments; gymnasium.make_vec builds a VecEnv).
REGISTERED_IDS = {"ieee33": "vvc/IEEE33-v0", "ieee69": "vvc/IEEE69-v0", "ieee118": "vvc/IEEE118-v0",
                  "ieee13": "vvc/IEEE13-v0", "ieee34": "vvc/IEEE34-v0", "ieee37": "vvc/IEEE37-v0",
                  "ieee123": "vvc/IEEE123-v0"}


def _register():
    register = getattr(_gymnasium, "register", None)
    registry = getattr(_gymnasium, "registry", None)
    if register is None:
        return
    for feeder, env_id in REGISTERED_IDS.items():
        if registry is not None and env_id in registry:
            continue
        try:
            register(id=env_id, entry_point="vvc.envs:make_env", vector_entry_point="vvc.envs:make_vec_env",
                     kwargs={"feeder": feeder})
        except TypeError:  # gymnasium before 1.0: no vector entry points
            register(id=env_id, entry_point="vvc.envs:make_env", kwargs={"feeder": feeder})


if _gymnasium is not None:
    _register()
