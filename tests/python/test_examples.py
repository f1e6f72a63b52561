"""examples/python/ run (shortened) as a user would run them."""

import csv
import os
import subprocess
import sys

import pytest

import vvc


@pytest.fixture(scope="module")
def user_env(tmp_path_factory, cache_dir):
    """The examples' environment: the package on PYTHONPATH, caches in a temporary home."""
    env = dict(os.environ)
    env["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg"))
    return env


def run_example(source_dir, name, args, env):
    out = subprocess.run([sys.executable, str(source_dir / "examples" / "python" / name), *args], env=env,
                         capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout.splitlines()


def test_random_agent(source_dir, user_env):
    lines = run_example(source_dir, "random_agent.py", ["--days", "2"], user_env)
    assert lines[1].startswith("day 0: random agent reward") and "reference OPF" in lines[1]
    assert lines[-1].startswith("192 steps")


def test_your_first_wm_sac_learns_as_the_trainer_does(source_dir, user_env, tmp_path):
    """docs/PYTHON.md's "your first WM-SAC" (examples/python/sac_residual.py: SAC written
    in PyTorch from the docs alone, on make_env with ResidualAction and the baselines)
    against vvc.train with the same settings, at a small size. The two share no random
    stream, so the day of random actions differs; from the first learning day on their
    per-day rewards agree (measured 2026-12-17: train within 1.2 %, test within 0.5 %);
    the baselines are the same numbers (the same caches)."""
    days, lam = 8, 0.3
    lines = run_example(source_dir, "sac_residual.py",
                        ["--days", str(days), "--lam", str(lam), "--hidden", "64", "64", "--random-steps", "96",
                         "--updates-per-step", "2", "--batch", "64", "--csv", str(tmp_path / "py.csv")], user_env)
    assert [line.split(":")[0] for line in lines[1:4]] == ["day   0", "day   1", "day   2"]
    assert lines[-1].startswith("the learned residual beat the reference OPF on")
    with open(tmp_path / "py.csv") as f:
        py = list(csv.DictReader(f))
    config = {"run": {"name": "first", "checkpoint_every_days": 0, "export_policy": False},
              "scenario": {"train_days": days, "test_days": 0},
              "algorithm": {"name": "wm_sac", "lambda": lam,
                            "cache_dir": os.path.join(user_env["XDG_CACHE_HOME"], "vvc", "refcache")},
              "agent": {"hidden": [64, 64], "initial_random_steps": 96, "updates_per_step": 2, "batch_size": 64}}
    trainer = vvc.train(config, quiet=True).days
    assert len(py) == days == len(trainer["day"])
    for d, row in enumerate(py):
        for kind in ("wmbo", "mbo"):
            assert row[f"{kind}_reward"] == "%.9g" % trainer[f"{kind}_reward"][d], (d, kind)
        if d == 0:
            continue  # random actions from two different streams
        assert float(row["train_reward"]) == pytest.approx(trainer["train_reward"][d], rel=0.05), d
        assert float(row["test_reward"]) == pytest.approx(trainer["test_reward"][d], rel=0.02), d
    # The band can fail: the random day's rewards are far outside it.
    assert float(py[0]["train_reward"]) < 1.2 * trainer["train_reward"][days - 1]


def test_run_a_trainers_policy(source_dir, user_env, tmp_path):
    config = tmp_path / "wm.yaml"
    config.write_text(
        "run: {name: wm, checkpoint_every_days: 0}\nscenario: {train_days: 1, test_days: 1}\n"
        f"algorithm: {{name: wm_sac, cache_dir: {user_env['XDG_CACHE_HOME']}/vvc/refcache}}\n"
        "agent: {hidden: [32, 32], initial_random_steps: 48, updates_per_step: 1}\n"
    )
    run = vvc.train(config=config, out=tmp_path / "run", quiet=True)
    lines = run_example(source_dir, "run_policy.py", [run.run_dir], user_env)
    assert lines[0].startswith("sac policy (residual, lambda 0.30)")
    assert lines[1].startswith("test day 1: policy reward")
