"""vvc.train: the trainer's run (apps/trainer/run.h) in this process."""

import math
import os
from dataclasses import dataclass, field

from . import _vvc

__all__ = ["train", "TrainResult", "TrainingError", "read_summary"]


class TrainingError(RuntimeError):
    """A run that stopped on a numerical failure (NaN in training, a failed rollout); its
    last good checkpoint is kept (trainer exit code 1)."""


@dataclass
class TrainResult:
    status: str  # "done"
    run_dir: str
    summary: dict = field(default_factory=dict)  # summary.yaml
    policy: str = None  # run_dir/policy.pt when exported


def _yaml_value(value, key):
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise _vvc.InputError(f"overrides[{key!r}]: {value} is not a finite number")
        return repr(value)
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml_value(v, key) for v in value) + "]"
    raise _vvc.InputError(f"overrides[{key!r}]: cannot pass a {type(value).__name__} as a configuration value")


def _assignments(overrides):
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        out = []
        for key, value in overrides.items():
            if not isinstance(key, str) or not key:
                raise _vvc.InputError(f"overrides: keys are dotted configuration keys, got {key!r}")
            out.append(f"{key}={_yaml_value(value, key)}")
        return out
    if isinstance(overrides, str):
        raise _vvc.InputError("overrides: a dict {'key': value} or a list of 'key=value' strings, not one string")
    out = []
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise _vvc.InputError(f"overrides: expected 'key=value', got {item!r}")
        out.append(item)
    return out


def _scalar(text):
    text = text.strip()
    if text in (".nan", "nan"):
        return math.nan
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


def read_summary(run_dir):
    """A run's summary.yaml (flat key: value lines) as a dict ({} when missing)."""
    path = os.path.join(run_dir, "summary.yaml")
    if not os.path.exists(path):
        return {}
    out = {}
    with open(path) as f:
        for line in f:
            if ":" in line and not line.startswith("#"):
                key, value = line.split(":", 1)
                out[key.strip()] = _scalar(value)
    return out


def _status_line(run_dir):
    try:
        with open(os.path.join(run_dir, "status.txt")) as f:
            return f.readline().strip()
    except OSError:
        return ""


def train(config=None, out=None, overrides=None, *, resume=None, overwrite=False, quiet=False,
          handle_signals=True):
    """Trains as ``trainer --config <config> --set k=v ... --out <out>`` does, in this process.

    config: a YAML configuration (configs/README.md). overrides: {"scenario.train_days": 5,
    ...} or ["key=value", ...]. out: the run directory (default runs/<run.name>); one that
    already holds a run needs overwrite=True. resume: a run directory to continue from its
    checkpoint (only run.* overrides). The GIL is released for the whole run. With
    handle_signals, Ctrl-C (SIGINT) or SIGTERM stops the run after its current step with a
    checkpoint and raises KeyboardInterrupt (a second one ends the process, as the trainer).

    Returns a TrainResult (status "done"); raises TrainingError when the run failed
    (status.txt says why), vvc.InputError / vvc.IoError for bad input.
    """
    if config is not None:
        config = os.fspath(config)
    if resume is not None:
        resume = os.fspath(resume)
    status, run_dir = _vvc.train(
        config or "", os.fspath(out) if out is not None else "", _assignments(overrides), resume or "",
        bool(overwrite), bool(quiet), bool(handle_signals),
    )
    if status == "interrupted":
        raise KeyboardInterrupt(f"training stopped with a checkpoint; continue with vvc.train(resume={run_dir!r})")
    if status == "failed":
        raise TrainingError(f"{run_dir}: {_status_line(run_dir) or 'failed'}")
    policy = os.path.join(run_dir, "policy.pt")
    return TrainResult(status, run_dir, read_summary(run_dir), policy if os.path.exists(policy) else None)
