"""One experiment, every door (STYLE.md principle 13): the trainer's YAML and Python's dict
go through the same loader and the same experiment library, so the same experiment gives
the same days bit for bit, and every rule that once drifted between the trainer and the
bindings is one rule, reported the same from both doors. (The installed C++ package is the
third door: scripts/ci_install.sh.)"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import vvc
from vvc.envs import _ENV_OPTIONS

# configs/example_short.yaml as a dict.
SHORT = {
    "run": {"name": "example_short", "checkpoint_every_days": 0, "export_policy": False},
    "scenario": {"train_days": 2, "test_days": 1},
    "agent": {"hidden": [32, 32], "initial_random_steps": 96, "updates_per_step": 1},
}


def trainer(*args):
    exe = os.path.join(os.environ["VVC_BIN_DIR"], "trainer")
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, timeout=600)


def same_days(a, b):
    """Every days.csv column equal, NaN where the other is NaN."""
    assert sorted(a) == sorted(b)
    for column in a:
        x, y = np.asarray(a[column], dtype=float), np.asarray(b[column], dtype=float)
        assert x.shape == y.shape, column
        assert np.array_equal(x, y, equal_nan=True), column


def as_csv(days):
    """Per-day records as days.csv writes them (9 significant digits, empty for NaN)."""
    def cell(column, v):
        if column in ("day", "pf_failures"):
            return str(int(v))
        return "" if not math.isfinite(v) else "%.9g" % v
    rows = [",".join(days)]
    for i in range(len(days["day"])):
        rows.append(",".join(cell(c, days[c][i]) for c in days))
    return "\n".join(rows) + "\n"


def test_the_trainer_and_vvc_train_with_a_dict_give_the_same_days(tmp_path, source_dir, cache_dir):
    run = trainer("--config", source_dir / "configs" / "example_short.yaml", "--set",
                  f"algorithm.cache_dir={cache_dir}", "--out", tmp_path / "trainer", "-q")
    assert run.returncode == 0, run.stderr
    from_trainer = vvc.read_run(tmp_path / "trainer")
    assert from_trainer["state"] == "done" and len(from_trainer["days"]["day"]) == 2

    config = {**SHORT, "algorithm": {"cache_dir": cache_dir}}
    in_dir = vvc.train(config, out=tmp_path / "python", quiet=True)
    trainer_csv = (tmp_path / "trainer" / "days.csv").read_text()
    assert as_csv(in_dir.days) == trainer_csv
    # Its run directory is the trainer's, file for file where no clock is involved.
    for name in ("days.csv", "config.yaml"):
        mine = (tmp_path / "python" / name).read_text().split("\n", 1)[1]  # config.yaml: minus its source line
        theirs = (tmp_path / "trainer" / name).read_text().split("\n", 1)[1]
        assert mine == theirs, name
    # Without a run directory: the same days, and the same summary's figures.
    no_dir = vvc.train(config, quiet=True)
    assert no_dir.run_dir is None
    assert as_csv(no_dir.days) == trainer_csv
    same_days(no_dir.days, in_dir.days)  # in memory: the same doubles
    for key, value in in_dir.summary.items():
        if key in ("wall_seconds",):
            continue
        got = no_dir.summary[key]
        assert got == value or (isinstance(value, float) and math.isnan(value) and math.isnan(got)), key
    assert from_trainer["summary"]["final_test_reward"] == pytest.approx(in_dir.summary["final_test_reward"],
                                                                         rel=1e-8)  # summary.yaml: 9 digits
    # The one definition of the final means and the gap closed.
    means = vvc.final_means(no_dir.days)
    assert means["final_test_reward"] == no_dir.summary["final_test_reward"]
    gap = vvc.gap_closed_percent(means["final_test_reward"], means["wmbo_test_reward"], means["mbo_test_reward"])
    assert (math.isnan(gap) and math.isnan(no_dir.summary["gap_closed_percent"])) or \
        gap == no_dir.summary["gap_closed_percent"]


def test_a_case_file_without_rx_scale_has_no_reference_model_from_either_door(tmp_path, shared_data):
    case = shared_data / "cases" / "case33bw.m"  # named like a built-in feeder: no default for it either
    network = {"feeder": "", "case_file": str(case), "iber_buses": [17, 21, 24], "svc_buses": [32]}
    run = trainer("--config", _write(tmp_path, network), "--out", tmp_path / "t", "-q")
    assert run.returncode == 2 and "algorithm.rx_scale" in run.stderr, run.stderr
    with pytest.raises(vvc.InputError, match="algorithm.rx_scale"):
        vvc.train({"network": network}, quiet=True)
    net = vvc.Network.from_matpower(str(case), iber_buses=[17, 21, 24], svc_buses=[32])
    with pytest.raises(vvc.InputError, match="algorithm.rx_scale"):
        vvc.make_env(network=net, days=1, reference="reference", cache_dir="")
    # With rx_scale both accept it.
    assert vvc.load_config({"network": network, "algorithm": {"rx_scale": 1.5}}).feeder == ""
    assert vvc.make_env(network=net, days=1, rx_scale=1.5, cache_dir="").setup.rx_scale == 1.5


def _write(tmp_path, network):
    path = tmp_path / "case.yaml"
    buses = lambda v: "[" + ", ".join(map(str, v)) + "]"  # noqa: E731
    path.write_text(f"network:\n  feeder: \"\"\n  case_file: {network['case_file']}\n"
                    f"  iber_buses: {buses(network['iber_buses'])}\n  svc_buses: {buses(network['svc_buses'])}\n")
    return path


def test_the_noise_range_is_one_rule(tmp_path):
    for noise, ok in ((0.99, True), (0.995, False), (-0.1, False)):
        path = tmp_path / f"noise{noise}.yaml"
        path.write_text(f"scenario:\n  noise: {noise}\n")
        if ok:
            vvc.load_config(path)
            vvc.load_config({"scenario": {"noise": noise}})
            vvc.make_env(days=1, reference=None, noise=noise)
            continue
        with pytest.raises(vvc.InputError, match="scenario.noise"):
            vvc.load_config(path)
        with pytest.raises(vvc.InputError, match="scenario.noise"):
            vvc.load_config({"scenario": {"noise": noise}})
        with pytest.raises(vvc.InputError, match="scenario.noise"):
            vvc.make_env(days=1, reference=None, noise=noise)


def test_make_env_takes_exactly_the_trainers_environment_keys():
    yaml_text = vvc.load_config({}).to_yaml()
    section, env_keys = None, set()
    for line in yaml_text.splitlines():
        if line and not line.startswith(" ") and not line.startswith("#"):
            section = line.rstrip(":")
        elif section == "env":
            env_keys.add(line.strip().split(":")[0])
    assert env_keys == set(_ENV_OPTIONS)
    # And its defaults are the trainer's: an environment built by make_env and one
    # from the trainer's default configuration are the same.
    a = vvc.make_env(days=1, reference=None)
    b = vvc.make_env(config={"scenario": {"train_days": 1, "test_days": 0}}, reference=None)
    obs_a, _ = a.reset(seed=0)
    obs_b, _ = b.reset(seed=0)
    assert np.array_equal(obs_a, obs_b)
    assert a.setup.cv == b.setup.cv


def _python(code, env):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                          env={**os.environ, **env})


def test_a_portable_run_from_python_gives_the_committed_portable_days(tmp_path, source_dir, cache_dir):
    """run.portable from Python: LibTorch chooses its kernels at its first use, so the
    program must start with ATEN_CPU_CAPABILITY=avx2 (the trainer restarts itself so);
    with it, the committed record of tests/golden/portable (made by the trainer)."""
    golden = source_dir / "tests" / "golden" / "portable"
    train = (f"import vvc; vvc.train({str(golden / 'config.yaml')!r}, out={str(tmp_path / 'run')!r}, "
             f"quiet=True, overrides=['algorithm.cache_dir={cache_dir}'])")
    without = _python(train, {"ATEN_CPU_CAPABILITY": ""})
    assert without.returncode != 0 and "ATEN_CPU_CAPABILITY=avx2" in without.stderr, without.stderr
    assert not (tmp_path / "run").exists()
    with_it = _python(train, {"ATEN_CPU_CAPABILITY": "avx2"})
    assert with_it.returncode == 0, with_it.stderr
    assert (tmp_path / "run" / "days.csv").read_text() == (golden / "days.csv").read_text()
