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


def run_settings(run_dir):
    """The few keys of the run's config.yaml that decide its scenario (flat YAML lines)."""
    settings, section = {}, None
    with open(os.path.join(run_dir, "config.yaml")) as f:
        for line in f:
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            if not line.startswith(" "):
                section = line.split(":")[0].strip()
                continue
            key, _, value = line.strip().partition(":")
            settings[f"{section}.{key}"] = value.strip().strip('"')
    return settings


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a trainer run directory with policy.pt and config.yaml")
    parser.add_argument("--days", type=int, default=None, help="test days to run (default: the run's test_days)")
    args = parser.parse_args()

    policy = torch.jit.load(os.path.join(args.run_dir, "policy.pt"))
    c = run_settings(args.run_dir)

    def opt(key, convert=float):  # a key of the run's config.yaml, None (the default) when absent
        return convert(c[key]) if c.get(key, "") != "" else None

    residual = policy.action_map != "linear"
    train_days, test_days = int(c["scenario.train_days"]), int(c["scenario.test_days"])
    days = min(args.days or test_days, test_days)
    if c.get("scenario.source", "builtin") != "builtin" or c.get("network.case_file"):
        raise SystemExit("this example rebuilds built-in feeders and scenarios only")
    rx_scale = opt("algorithm.rx_scale")
    network = vvc.Network.builtin(
        c["network.feeder"], iber_p_max_mw=opt("network.iber_p_max_mw"),
        iber_q_max_mvar=opt("network.iber_q_max_mvar"), svc_q_min_mvar=opt("network.svc_q_min_mvar"),
        svc_q_max_mvar=opt("network.svc_q_max_mvar"),
    )
    env = vvc.make_env(
        network=network, seed=int(c.get("scenario.seed", 0)), days=train_days + test_days, reference="reference",
        rx_scale=rx_scale if rx_scale else None, opf_mode=opt("algorithm.opf_mode", str),
        cache_dir=opt("algorithm.cache_dir", str), day_range=(train_days, days), normalize_state=False,
        noise=opt("scenario.noise"), seasonal_load_amplitude=opt("scenario.seasonal_amplitude"),
        cloudiness=opt("scenario.cloudiness"), cv=opt("env.cv"), v_min_pu=opt("env.v_min_pu"),
        v_max_pu=opt("env.v_max_pu"), state_power_scale_mva=opt("env.state_power_scale_mva"),
    )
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
