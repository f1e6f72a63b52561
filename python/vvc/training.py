"""vvc.train: the experiment library (experiment/) in this process, and run directories read
by the trainer's own reader."""

import os
import warnings
from dataclasses import dataclass, field

from . import _vvc

__all__ = ["train", "TrainResult", "TrainingError", "load_config", "read_run", "read_summary", "final_means",
           "gap_closed_percent", "FINAL_DAYS"]

FINAL_DAYS = _vvc.FINAL_DAYS
gap_closed_percent = _vvc.gap_closed_percent


class TrainingError(RuntimeError):
    """A run that stopped on a numerical failure (NaN in training, a failed rollout); in a
    run directory its last good checkpoint is kept (trainer exit code 1)."""


@dataclass
class TrainResult:
    """What vvc.train measured. ``summary`` holds summary.yaml's keys (identity, counters,
    wall_seconds and the final-50-day means: final_test_reward, mbo_test_reward, ...,
    gap_closed_percent); ``days`` the per-day records, days.csv's columns as numpy arrays."""

    status: str  # "done"
    run_dir: str = None  # None when trained without a run directory
    summary: dict = field(default_factory=dict)
    days: dict = field(default_factory=dict)
    policy: str = None  # run_dir/policy.pt when exported


def load_config(config, overrides=None):
    """A configuration as the trainer reads it: ``config`` a YAML file's path or a dict with
    the YAML's keys ({"scenario": {"train_days": 5}, ...}), ``overrides`` a dict
    {"agent.batch_size": 64} or a list of "key=value" strings. Defaults, checks and messages
    are the trainer's (vvc.InputError naming the key)."""
    if config is None:
        raise _vvc.InputError("give config (a YAML file, configs/README.md, or a dict of its keys)")
    return _vvc.load_config(config, overrides)


def read_run(run_dir, with_days=True):
    """A run directory as the trainer reads it (experiment/run_directory.h): a dict of
    status (status.txt's line), state ("running" while a process holds it, "done", "failed",
    "interrupted" — a stop, or "running" that nobody holds —, "none"), holder (its pid),
    has_checkpoint, has_policy, resumable, summary (summary.yaml) and days (days.csv)."""
    return _vvc.read_run(os.fspath(run_dir), bool(with_days))


def read_summary(run_dir):
    """A run's summary.yaml as a dict ({} when missing): read_run(run_dir)["summary"]."""
    return read_run(run_dir, with_days=False)["summary"]


def final_means(days, final_days=FINAL_DAYS):
    """summary.yaml's result keys (final_test_reward, ..., gap_closed_percent) over the
    final ``final_days`` days of per-day records (a TrainResult's or read_run's ``days``)."""
    return _vvc.final_means(days, int(final_days))


def train(config=None, out=None, overrides=None, *, resume=None, overwrite=False, quiet=False,
          handle_signals=None, _test_nan_at_update=0):
    """Runs the experiment of ``config`` as ``trainer --config`` does, in this process.

    config: a YAML configuration's path (configs/README.md) or a dict with the YAML's keys.
    overrides: {"scenario.train_days": 5, ...} or ["key=value", ...]. out: a run directory
    (docs/RUN_DIRECTORY.md; one that already holds a run needs overwrite=True), or None to
    train without one (nothing is written but the reference-action cache). resume: a run
    directory to continue from its checkpoint (only run.* overrides).

    The GIL is released for the whole run. Ctrl-C (KeyboardInterrupt, or any Python signal
    handler that raises) stops the run after its current round, with a checkpoint when it
    has a directory, and raises KeyboardInterrupt; vvc.train installs no signal handler.
    Like the trainer, it sets the process-wide compute threads to the configuration's
    agent.threads (vvc.set_compute_threads), so that its results are the trainer's bit for
    bit. With run.portable (docs/REPRODUCTION.md), start Python with ATEN_CPU_CAPABILITY=avx2
    and OPENBLAS_CORETYPE=Haswell in its environment: both libraries choose their kernels
    when first used. ``_test_nan_at_update``: a testing hook (NaN rewards at that learner update).

    Returns a TrainResult; raises TrainingError when the run failed, vvc.InputError /
    vvc.IoError for bad input. (``handle_signals``, which installed the trainer's signal
    handling, is ignored with a DeprecationWarning: stopping works as above.)
    """
    if handle_signals is not None:
        warnings.warn("vvc.train(handle_signals=...) is ignored: vvc.train installs no signal handler and "
                      "stops on Ctrl-C or SIGTERM by itself", DeprecationWarning, stacklevel=2)
    if resume is not None:
        if config is not None:
            raise _vvc.InputError("resume continues a run with its own config.yaml: give no config")
        if overwrite:
            raise _vvc.InputError("overwrite replaces a run, resume continues one: give one of them")
        run_dir = os.fspath(resume)
        cfg = _vvc.load_resume_config(run_dir, overrides)
        mode = "resume"
    else:
        cfg = load_config(config, overrides)
        run_dir = os.fspath(out) if out is not None else ""
        mode = "overwrite" if overwrite else "new"
    result = _vvc.train(cfg, run_dir, mode, bool(quiet), int(_test_nan_at_update))
    status, run_dir = result["status"], result["run_dir"]
    if status == "interrupted":
        if run_dir:
            raise KeyboardInterrupt(f"training stopped with a checkpoint; continue with vvc.train(resume={run_dir!r})")
        raise KeyboardInterrupt("training stopped (no run directory: nothing to continue from)")
    if status == "failed":
        where = f"{run_dir}: " if run_dir else ""
        raise TrainingError(f"{where}{result['message']}")
    policy = os.path.join(run_dir, "policy.pt") if run_dir else None
    return TrainResult(status, run_dir, result["summary"], result["days"],
                       policy if policy and os.path.exists(policy) else None)
