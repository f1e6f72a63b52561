"""vvc.train (the trainer's run in this process) and the environment against it: the
Python environment stepped with the reference actions gives exactly the MBO rows the
trainer writes; a trained policy.pt runs on the Python environment."""

import csv
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vvc
from conftest import python_progress_during

TRAIN_DAYS, TEST_DAYS = 2, 1


def write_config(path, cache_dir, method):
    path.write_text(
        textwrap.dedent(
            f"""\
            run:
              name: {method}
              checkpoint_every_days: 0
            network:
              feeder: ieee33
            scenario:
              train_days: {TRAIN_DAYS}
              test_days: {TEST_DAYS}
            algorithm:
              name: {method}
              cache_dir: {cache_dir}
            agent:
              hidden: [32, 32]
              initial_random_steps: 96
              updates_per_step: 1
            """
        )
    )
    return path


def test_the_python_environment_gives_the_trainers_mbo_rows(tmp_path, cache_dir):
    config = write_config(tmp_path / "mbo.yaml", cache_dir, "mbo")
    result = vvc.train(config=config, out=tmp_path / "mbo", quiet=True)
    assert result.status == "done" and result.policy is None
    assert result.summary["algorithm"] == "mbo" and result.summary["steps"] == TRAIN_DAYS * 96
    with open(tmp_path / "mbo" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == TRAIN_DAYS * 96

    env = vvc.make_env(feeder="ieee33", seed=0, days=TRAIN_DAYS + TEST_DAYS, reference="accurate",
                       cache_dir=cache_dir)
    assert env.setup.cache_note.startswith("loaded "), env.setup.cache_note  # the trainer's cache file
    obs, info = env.reset(seed=0)
    for k, row in enumerate(rows):
        obs, reward, terminated, truncated, info = env.step(info["reference_mvar"])
        got = {
            "train_reward": "%.9g" % reward,
            "loss_mw": "%.9g" % info["loss_mw"],
            "violation": "%.9g" % info["violation_pu"],
            "violated": str(int(info["violated"])),
            "vmin": "%.9g" % info["v_min_pu"],
            "vmax": "%.9g" % info["v_max_pu"],
        }
        assert got == {key: row[key] for key in got}, f"row {k}"
        if truncated:
            obs, info = env.reset()


def test_train_a_learner_and_run_its_policy_on_the_python_environment(tmp_path, cache_dir):
    torch = pytest.importorskip("torch")  # Debian's python3-torch
    config = write_config(tmp_path / "wm.yaml", cache_dir, "wm_sac")
    result = vvc.train(config=config, out=tmp_path / "wm", overrides={"run.max_steps": 192, "algorithm.lambda": 0.3},
                       quiet=True)
    assert result.status == "done" and result.summary["steps"] == 192
    policy = torch.jit.load(result.policy)
    assert policy.action_map == "residual" and policy.lambda_ == pytest.approx(0.3)
    env = vvc.make_env(seed=0, days=TRAIN_DAYS + TEST_DAYS, cache_dir=cache_dir, normalize_state=False)
    assert policy.state_dim == env.observation_space.shape[0]
    obs, info = env.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    for _ in range(20):
        with torch.no_grad():
            q = policy(torch.from_numpy(obs.astype(np.float64)), torch.from_numpy(info["reference_mvar"])).numpy()
        assert q.shape == (4,) and np.all(q >= low) and np.all(q <= high)
        # WM-SAC's action stays within lambda of a_m's dynamic residual space.
        assert np.all(np.abs(q - info["reference_mvar"]) <= 0.3 * (high - low) / 2 + 1e-9)
        obs, reward, _, _, info = env.step(q)


def test_train_releases_the_gil_and_sets_the_trainers_threads(tmp_path, cache_dir):
    torch = pytest.importorskip("torch")
    config = write_config(tmp_path / "mbo.yaml", cache_dir, "mbo")
    out = tmp_path / "mbo"
    assert python_progress_during(lambda: vvc.train(config=config, out=out, quiet=True)) > 20
    vvc.set_compute_threads(2)  # the same LibTorch as the torch module's
    assert torch.get_num_threads() == 2 and vvc.blas_threads() in (0, 1)
    vvc.set_compute_threads(1)
    assert torch.get_num_threads() == 1


def test_bad_input_and_failures(tmp_path, cache_dir):
    config = write_config(tmp_path / "mbo.yaml", cache_dir, "mbo")
    with pytest.raises(vvc.InputError, match="agent.batch_sise"):
        vvc.train(config=config, out=tmp_path / "a", overrides={"agent.batch_sise": 3}, quiet=True)
    with pytest.raises(vvc.InputError, match="missing.yaml"):
        vvc.train(config=tmp_path / "missing.yaml", out=tmp_path / "a", quiet=True)
    with pytest.raises(vvc.InputError, match="config"):
        vvc.train(quiet=True)
    with pytest.raises(vvc.InputError, match="scenario.train_days"):
        vvc.train(config=config, out=tmp_path / "a", overrides=["scenario.train_days=-4"], quiet=True)
    with pytest.raises(vvc.InputError, match="key=value"):
        vvc.train(config=config, overrides=["scenario.train_days"], quiet=True)
    vvc.train(config=config, out=tmp_path / "b", overrides={"run.max_steps": 10}, quiet=True)
    with pytest.raises(vvc.InputError, match="already holds a run"):
        vvc.train(config=config, out=tmp_path / "b", quiet=True)
    assert vvc.train(config=config, out=tmp_path / "b", overrides={"run.max_steps": 10}, overwrite=True,
                     quiet=True).status == "done"
    with pytest.raises(vvc.InputError, match="only run"):
        vvc.train(resume=tmp_path / "b", overrides={"agent.batch_size": 3}, quiet=True)
    # A numerical failure (the testing hook: NaN rewards at update 3) is a
    # TrainingError saying why, with or without a run directory.
    wm = write_config(tmp_path / "wm.yaml", cache_dir, "wm_sac")
    with pytest.raises(vvc.TrainingError, match="non-finite|NaN|nan"):
        vvc.train(config=wm, out=tmp_path / "nan", overrides={"run.max_steps": 150}, quiet=True,
                  _test_nan_at_update=3)
    with pytest.raises(vvc.TrainingError, match="non-finite|NaN|nan"):
        vvc.train(config=wm, overrides={"run.max_steps": 150}, quiet=True, _test_nan_at_update=3)


def test_ctrl_c_stops_the_run_with_a_checkpoint_and_python_gets_it_back(tmp_path, cache_dir):
    # In a subprocess: SIGINT to itself while training, then again afterwards.
    config = write_config(tmp_path / "wm.yaml", cache_dir, "wm_sac")
    script = textwrap.dedent(
        f"""
        import os, signal, threading, time
        import vvc
        threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            vvc.train(config={str(config)!r}, out={str(tmp_path / 'run')!r},
                      overrides={{"agent.hidden": [512, 512], "agent.updates_per_step": 8}}, quiet=True)
            print("not interrupted")
        except KeyboardInterrupt as e:
            print("interrupted:", e)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(2)
            print("signal lost")
        except KeyboardInterrupt:
            print("python got it")
        # To the run's end (both training days): the stop's step depends on the
        # machine's speed, so no smaller max_steps is safe.
        r = vvc.train(resume={str(tmp_path / 'run')!r}, quiet=True)
        print("resumed", r.status, r.summary["steps"])
        """
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("interrupted:") and "resume=" in lines[0], out.stdout
    assert lines[1] == "python got it", out.stdout
    assert open(tmp_path / "run" / "status.txt").read().strip() in ("done",)
    assert lines[2] == f"resumed done {TRAIN_DAYS * 96}", out.stdout
