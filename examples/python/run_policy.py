"""Runs a trainer's exported policy (policy.pt, TorchScript) on the Python environment.

    build/bin/trainer --config configs/quickstart.yaml --out runs/quickstart   # or vvc.train(...)
    PYTHONPATH=build/python python3 examples/python/run_policy.py runs/quickstart [--days 2]

The policy takes the physical state (the environment's state with normalize_state=False;
the normalisation is inside the policy) and, for the residual methods, the reference
OPF's action a_m, and returns the devices' set-points in MVAr. It runs here on the test
days of the run's own scenario (the days after scenario.train_days), beside the
reference OPF alone (a_m on the same states, env.evaluate).
"""

import argparse
import os

import numpy as np
import torch

import vvc


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a trainer run directory with policy.pt and config.yaml")
    parser.add_argument("--days", type=int, default=None, help="test days to run (default: the run's test_days)")
    args = parser.parse_args()

    policy = torch.jit.load(os.path.join(args.run_dir, "policy.pt"))
    config_path = os.path.join(args.run_dir, "config.yaml")
    config = vvc.load_config(config_path)  # read as the trainer reads it
    residual = policy.action_map != "linear"
    train_days, test_days = config.train_days, config.test_days
    days = min(args.days or test_days, test_days)
    # The run's own feeder, devices, scenario and reference model (its config.yaml), on
    # its test days, with the physical state the policy takes.
    env = vvc.make_env(config=config_path, reference="reference", day_range=(train_days, days),
                       normalize_state=False)
    print(f"{policy.learner} policy ({policy.action_map}, lambda {policy.lambda_:.2f}) on {env}")
    obs, info = env.reset(seed=0)
    for day in range(days):
        total = reference = 0.0
        truncated = False
        while not truncated:
            state = torch.from_numpy(obs.astype(np.float64))
            with torch.no_grad():
                q = policy(state, torch.from_numpy(info["reference_mvar"])) if residual else policy(state)
            reference += env.evaluate(info["reference_mvar"])[0]
            obs, reward, terminated, truncated, info = env.step(q.numpy())
            total += reward
        print(f"test day {train_days + day}: policy reward {total:.4f}, reference OPF {reference:.4f}, "
              f"difference {total - reference:+.4f}")
        obs, info = env.reset()


if __name__ == "__main__":
    main()
