"""The Volt-Var environments, Gymnasium-style (docs/PYTHON.md).

``VvcEnv`` is one C++ environment (grid/environment.h) stepped on the calling
thread; ``VecEnv`` is the C++ rollout pool (grid/rollout.h) stepping its
environments on a thread pool. Both release the GIL while C++ runs. When
gymnasium is importable, ``VvcEnv`` is a ``gymnasium.Env``, ``ResidualAction`` a
``gymnasium.ActionWrapper`` and the spaces are ``gymnasium.spaces.Box``.

An episode is one day (96 steps of 15 minutes): ``truncated`` is True on its last
step, ``terminated`` is always False (a single-period task), and the next
``reset()`` goes on to the next day of the scenario (``day_order="sequential"``,
the paper's pass over the days; ``"random"``: a day drawn from the environment's
own stream). When that day follows the one that just ended, the environment
continues where it stands, with the last action applied (as the trainer's
rollout pool does), so stepping a ``VvcEnv`` is exactly what the trainer steps.
"""

import numbers
import os

import numpy as np

from . import _vvc
from .spaces import _gymnasium, make_box

__all__ = ["VvcEnv", "VecEnv", "ResidualAction", "ResidualVecAction", "make_env", "make_vec_env"]


if _gymnasium is not None:
    _EnvBase = _gymnasium.Env
    _ActionWrapperBase = _gymnasium.ActionWrapper
else:

    class _EnvBase:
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

        @property
        def unwrapped(self):
            return self

        def __enter__(self):
            return self

        def __exit__(self, *args):
            self.close()
            return False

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

        def __getattr__(self, name):
            if name.startswith("_"):
                raise AttributeError(name)
            return getattr(self.env, name)


def _seed(value, name="seed"):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise _vvc.InputError(f"{name}: expected an integer >= 0, got {value!r}")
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


class VvcEnv(_SetupViews, _EnvBase):
    """One Volt-Var environment (make it with vvc.make_env).

    Observations: the C++ environment's state as float32, in ``state_names`` order
    (bus P in MW, Q in MVAr, V in pu, then the devices' Q in MVAr; normalised
    unless ``normalize_state=False``). Actions: the devices' reactive set-points in
    MVAr (IB-ERs, then SVCs), clipped to their bounds. ``info`` of a step:
    ``step`` (the scenario step the action met), ``loss_mw``, ``violation_pu``,
    ``violated``, ``vmin``, ``vmax`` (pu), ``pf_converged``, ``action_mvar`` (as
    applied, clipped), ``state_step`` (the scenario step of the returned
    observation) and, with a reference, ``reference_mvar`` (the reference OPF's
    action for the returned observation: what MBO/WMBO would apply next) and
    ``reference_fallback``.
    """

    metadata = {"render_modes": []}

    def __init__(self, setup, seed=0, day_order="sequential"):
        self._core = _vvc.Env(setup, _required_seed(seed), day_order)
        self.setup = setup
        self.observation_space = make_box(-np.inf, np.inf, (setup.state_dim,), np.float32)
        self.action_space = make_box(setup.action_low, setup.action_high, (setup.action_dim,), np.float64)

    def reset(self, *, seed=None, options=None):
        """Starts the next day's episode; ``seed`` restarts the schedule from its beginning with that seed."""
        _no_options(options)
        seed = _seed(seed)
        super().reset(seed=seed)
        return self._core.reset(seed)

    def step(self, action):
        return self._core.step(action)

    def evaluate(self, action):
        """(reward, info) of ``action`` on the current state, without advancing (the paper's testing)."""
        return self._core.evaluate(action)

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


class VecEnv(_SetupViews):
    """The C++ rollout pool as a vector environment (make it with vvc.make_vec_env).

    Environment i is seeded ``seed + i``; ``step(actions)`` steps all of them on the
    pool's threads with the GIL released and returns batched numpy arrays (obs
    ``(num_envs, state_dim)`` float32; rewards, terminated, truncated
    ``(num_envs,)``; ``info`` a dict of arrays with the single environment's keys).
    Auto-reset as gymnasium's vector environments (same step): an environment whose
    episode ended already holds its next episode's first observation; the state
    the episode ended in is ``info["final_observation"][i]`` where
    ``info["_final_observation"][i]`` (present only on steps where some episode
    ended). Results are bit-identical for any ``num_threads``.
    """

    def __init__(self, setup, num_envs=16, num_threads=2, seed=0, day_order="sequential"):
        self._core = _vvc.VecEnv(setup, _count(num_envs, "num_envs"), _count(num_threads, "num_threads"),
                                 _required_seed(seed), day_order)
        self.setup = setup
        self.num_envs = int(num_envs)
        self.single_observation_space = make_box(-np.inf, np.inf, (setup.state_dim,), np.float32)
        self.single_action_space = make_box(setup.action_low, setup.action_high, (setup.action_dim,), np.float64)
        self.observation_space = make_box(-np.inf, np.inf, (self.num_envs, setup.state_dim), np.float32)
        self.action_space = make_box(
            np.tile(setup.action_low, (self.num_envs, 1)),
            np.tile(setup.action_high, (self.num_envs, 1)),
            (self.num_envs, setup.action_dim),
            np.float64,
        )
        self.metadata = {"render_modes": [], "autoreset_mode": "same-step"}

    def reset(self, *, seed=None, options=None):
        """Starts every environment's next episode; ``seed`` rebuilds them with seeds seed + i."""
        _no_options(options)
        return self._core.reset(_seed(seed))

    def step(self, actions):
        return self._core.step(actions)

    def close(self):
        self._core.close()

    @property
    def num_threads(self):
        return self._core.num_threads

    @property
    def state_steps(self):
        return self._core.state_steps

    @property
    def unwrapped(self):
        return self

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False

    def __repr__(self):
        return f"<VecEnv {self.setup.network.name}: {self.num_envs} environments on {self.num_threads} threads>"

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
    wrapper._core = base._core
    wrapper.lam = float(lam)


class ResidualAction(_ActionWrapperBase):
    """The paper's residual action: actions in [-1, 1]^n mapped onto a_m + a_r with a_r in
    the dynamic residual space of half-width ``lam * (high - low) / 2`` around the reference
    OPF's action a_m, clipped to the device bounds (agents::ActionMap, kResidual). ``lam=0``
    applies a_m itself. On a VecEnv this gives a ResidualVecAction.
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
        return self._map.map(action, self._core.reference_mvar)


class ResidualVecAction:
    """ResidualAction for a VecEnv: actions (num_envs, devices) in [-1, 1]."""

    def __init__(self, venv, lam=0.3):
        base = getattr(venv, "unwrapped", venv)
        if not isinstance(base, VecEnv):
            raise TypeError(f"ResidualVecAction wraps a vvc.VecEnv, got {type(base).__name__}")
        self.venv = venv
        _init_residual(self, base, lam)
        self.num_envs = base.num_envs
        self.single_action_space = make_box(-1.0, 1.0, (base.setup.action_dim,), np.float32)
        self.action_space = make_box(-1.0, 1.0, (base.num_envs, base.setup.action_dim), np.float32)

    def action(self, actions):
        return self._map.map_batch(actions, self._core.reference_mvar)

    def reset(self, *, seed=None, options=None):
        return self.venv.reset(seed=seed, options=options)

    def step(self, actions):
        return self.venv.step(self.action(actions))

    def close(self):
        self.venv.close()

    @property
    def unwrapped(self):
        return self.venv.unwrapped

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.venv, name)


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
_SCENARIO_OPTIONS = ("noise", "seasonal_load_amplitude", "seasonal_peak_day", "cloudiness", "noisy_days")
# make_env's scenario options as the trainer's keys (scenario.<key>).
_SCENARIO_KEYS = {"seasonal_load_amplitude": "seasonal_amplitude"}
# The experiment method whose reference actions each reference kind is: so
# that the trainer's rule holds (a network that is not built in needs
# rx_scale for the reference model).
_REFERENCE_METHODS = {"reference": "wmbo", "accurate": "mbo", None: "sac"}


def _make_setup(feeder, network, seed, days, reference, scenario_seed, day_range, load_profile, gen_profile,
                rx_scale, opf_mode, cache_dir, cache_jobs, verbose, options, config=None):
    """The environments' set-up, through the trainer's configuration loader: make_env's
    arguments become the trainer's keys (env.*, scenario.*, algorithm.*), so that their
    defaults and checks are the trainer's. With ``config`` (a trainer configuration: a
    YAML file such as a run's config.yaml, or a dict), the environment is that
    configuration's, with the options given as overrides."""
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
    feeder = "ieee33" if feeder is None else feeder
    days = 300 if days is None else days
    if network is None:
        if not isinstance(feeder, str):
            raise _vvc.InputError(f"feeder: expected a built-in feeder name, got {feeder!r}")
    elif not isinstance(network, _vvc.Network):
        raise TypeError(f"network: expected a vvc.Network, got {type(network).__name__}")
    if reference is not None and reference not in _REFERENCE_METHODS:
        raise _vvc.InputError(f"reference must be 'reference', 'accurate' or None, got {reference!r}")
    if reference != "reference" and rx_scale is not None:
        raise _vvc.InputError("rx_scale needs reference='reference'" if reference is None else
                              "reference='accurate' is the accurate model (rx_scale 1); give no rx_scale")
    # The scenario's noise seed: the environment's seed unless given (the
    # trainer's scenario.seed and run.seed both default to 0).
    scenario = {"train_days": _count(days, "days"), "test_days": 0,
                "seed": _required_seed(seed if scenario_seed is None else scenario_seed,
                                       "seed" if scenario_seed is None else "scenario_seed")}
    for k, v in options.items():
        if k in _SCENARIO_OPTIONS and v is not None:
            scenario[_SCENARIO_KEYS.get(k, k)] = v
    env = {k: (list(map(float, v)) if k == "initial_action_mvar" else v)
           for k, v in options.items() if k in _ENV_OPTIONS and v is not None}
    algorithm = {"name": _REFERENCE_METHODS[reference], "cache_jobs": _count(cache_jobs, "cache_jobs")}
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
    if config is not None:
        overrides = {f"env.{k}": v for k, v in env.items()}
        overrides.update({f"algorithm.{k}": v for k, v in algorithm.items() if k != "name"})
        overrides.update({f"scenario.{k}": v for k, v in scenario.items()
                          if k not in ("train_days", "test_days") and (k != "seed" or scenario_seed is not None)})
        overrides["algorithm.name"] = _REFERENCE_METHODS[reference]
        overrides["run.baselines"] = False
        return _vvc.make_setup(config, overrides, None, None, None, reference, day_range, bool(verbose))
    config = {"network": {"feeder": feeder if network is None else ""}, "scenario": scenario, "env": env,
              "algorithm": algorithm, "run": {"baselines": False}}
    return _vvc.make_setup(config, None, network, load_profile, gen_profile, reference, day_range, bool(verbose))


def make_env(feeder=None, seed=0, days=None, reference="reference", lam=None, *, config=None, network=None,
             scenario_seed=None, day_range=None, day_order="sequential", load_profile=None, gen_profile=None,
             rx_scale=None, opf_mode=None, cache_dir=None, cache_jobs=2, verbose=False, **options):
    """A Volt-Var environment on a built-in feeder (or ``network``), Gymnasium-style.

    feeder: "ieee33" (the default), "ieee69" or "ieee118" (the paper's devices placed);
        ``network``: a vvc.Network instead (then ``rx_scale`` is needed for
        reference="reference": only a built-in feeder has a default reference model);
        ``config``: a trainer configuration instead (a YAML file such as a run's
        config.yaml, or a dict of its keys): its feeder, devices, scenario days and options,
        with the options given here as overrides.
    seed: the episode schedule's seed (reset(seed=...) restarts it) and, unless
        ``scenario_seed`` is given, the scenario noise's.
    days: days of the scenario (300; the built-in daily profiles with U(1 - noise, 1 + noise)
        noise per load and IB-ER, or ``load_profile``/``gen_profile`` arrays, see
        grid/profiles.h); ``day_range=(first_day, num_days)``: the days episodes use.
    reference: "reference" (the reference model, R and X times ``rx_scale``, by default
        the paper's 1.5 / 1.3: WM-SAC's a_m), "accurate" (MBO's), or None. The reference
        OPF's actions come from the trainer's cache (``cache_dir``, default
        ~/.cache/vvc/refcache; "" keeps them in memory only), solved once per scenario by
        ``cache_jobs`` worker processes.
    lam: None for actions in MVAr; a number in [0, 1]: the environment wrapped in
        ResidualAction(env, lam) (actions in [-1, 1]).
    options: environment options (cv, v_min_pu, v_max_pu, normalize_state, ...) and
        scenario options (noise, seasonal_load_amplitude, cloudiness, ...); unset ones keep
        the C++ defaults.
    """
    setup = _make_setup(feeder, network, seed, days, reference, scenario_seed, day_range, load_profile,
                        gen_profile, rx_scale, opf_mode, cache_dir, cache_jobs, verbose, options, config)
    env = VvcEnv(setup, seed=seed, day_order=day_order)
    return env if lam is None else ResidualAction(env, lam=lam)


def make_vec_env(num_envs=16, num_threads=2, seed=0, feeder=None, reference="reference", lam=None, *,
                 days=None, config=None, network=None, scenario_seed=None, day_range=None, day_order="sequential",
                 load_profile=None, gen_profile=None, rx_scale=None, opf_mode=None, cache_dir=None, cache_jobs=2,
                 verbose=False, **options):
    """``num_envs`` environments (make_env's arguments) on the C++ rollout pool with
    ``num_threads`` threads; environment i is seeded seed + i and, in sequential day
    order, starts on day i and then every num_envs-th day (the pool's strided schedule).
    """
    setup = _make_setup(feeder, network, seed, days, reference, scenario_seed, day_range, load_profile,
                        gen_profile, rx_scale, opf_mode, cache_dir, cache_jobs, verbose, options, config)
    venv = VecEnv(setup, num_envs=num_envs, num_threads=num_threads, seed=seed, day_order=day_order)
    return venv if lam is None else ResidualVecAction(venv, lam=lam)
