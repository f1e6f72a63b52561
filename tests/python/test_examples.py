"""examples/python/ run (shortened) as a user would run them."""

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


def test_sac_on_the_residual(source_dir, user_env):
    lines = run_example(source_dir, "sac_residual.py",
                        ["--days", "3", "--random-steps", "96", "--hidden", "32", "32", "--updates-per-step", "1"],
                        user_env)
    assert [line.split(":")[0] for line in lines[1:4]] == ["day   0", "day   1", "day   2"]
    assert lines[-1].startswith("the learned residual beat the reference OPF on")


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
