#!/usr/bin/python3
"""The Python package's two speed goals (docs/BENCHMARKS.md, "Python package").

    PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python.py [--build build] [--repeat 5]

1. One environment stepped from Python (vvc.make_env, 33-bus, the built-in 30-day scenario
   of `bench env`): random set-points over the whole range every step (the worst case for
   warm starts, as `bench env`), drawn beforehand; the loop is env.step plus the reset
   at each day's end. Goal: >= 40,000 steps/s.
2. The vector environment with 16 environments on 2 threads (vvc.make_vec_env) against
   the C++ rollout pool doing the same work (`bench env --builtin ieee33 --threads 2
   --envs 16`: the same scenario and seeds, random pre-actions drawn by the caller every
   round and mapped linearly; the C++ run also inserts into a replay buffer, the Python
   one has none). The two alternate, `--repeat` times each. Goal: >= 80 % of the C++ rate.
3. The single Python environment of 1. against one C++ environment doing the same loop on
   its thread (`bench env --single`: the same scenario, random actions over the whole
   range, the reset at each day's end, no pool, no buffer), alternating with 1. Goal
   (issue 29): >= 70 % of the C++ rate.

Prints key=value lines; the last ones are the medians and the ratio.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import vvc

DAYS, SCENARIO_SEED, BASE_SEED = 30, 1, 7  # as apps/bench/bench_env.cpp


def single_env(steps):
    env = vvc.make_env(feeder="ieee33", seed=BASE_SEED, scenario_seed=SCENARIO_SEED, days=DAYS, reference=None)
    rng = np.random.default_rng(BASE_SEED)
    actions = rng.uniform(env.action_space.low, env.action_space.high, size=(steps, env.action_space.shape[0]))
    env.reset(seed=BASE_SEED)
    step = env.step
    cpu0, t0 = time.process_time(), time.perf_counter()
    for a in actions:
        truncated = step(a)[3]
        if truncated:
            env.reset()
    seconds, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    return steps / seconds, 1e6 * cpu / steps


def vec_env(steps, num_envs, num_threads):
    # SameStep: every call steps every environment, as the C++ pool does (NextStep's call
    # after a day's end steps none).
    venv = vvc.make_vec_env(num_envs=num_envs, num_threads=num_threads, seed=BASE_SEED, feeder="ieee33",
                            reference=None, days=DAYS, scenario_seed=SCENARIO_SEED, autoreset_mode="SameStep")
    rng = np.random.default_rng(BASE_SEED)
    low, high = venv.single_action_space.low, venv.single_action_space.high
    venv.reset(seed=BASE_SEED)
    rounds = -(-steps // num_envs)
    cpu0, t0 = time.process_time(), time.perf_counter()
    for _ in range(rounds):
        venv.step(rng.uniform(low, high, size=(num_envs, low.shape[0])))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    venv.close()
    return rounds * num_envs / seconds, 1e6 * cpu / (rounds * num_envs)


def cpp_env(bench, steps, num_envs, num_threads, single=False):
    out = subprocess.run([bench, "env", "--builtin", "ieee33", "--threads", str(num_threads), "--envs",
                          str(num_envs), "--steps", str(steps), "--days", str(DAYS)] + (["--single"] if single else []),
                         capture_output=True, text=True, check=True).stdout
    machine, rest = out.split("\n", 1)  # "machine: cpu=... isa=... cores=..." first
    fields = dict(kv.split("=", 1) for kv in rest.split() if "=" in kv)
    return float(fields["env_steps_per_s"]), float(fields["cpu_us_per_step"]), machine


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default="build", help="build directory with bin/bench")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--single-steps", type=int, default=200000)
    parser.add_argument("--vec-steps", type=int, default=400000)
    args = parser.parse_args()
    bench = os.path.join(args.build, "bin", "bench")
    if not os.access(bench, os.X_OK):
        sys.exit(f"bench_python: {bench} not found; run scripts/build.sh first")
    print(f"load_before={os.getloadavg()[0]:.2f} vvc={vvc.__version__} blas_threads={vvc.blas_threads()}", flush=True)
    single, cpp_single, py_vec, cpp_vec = [], [], [], []
    for i in range(args.repeat):
        rate, cpu = single_env(args.single_steps)
        single.append(rate)
        print(f"run={i} single_env_steps_per_s={rate:.0f} single_cpu_us_per_step={cpu:.2f}", flush=True)
        rate, cpu, machine = cpp_env(bench, args.single_steps, 1, 1, single=True)
        cpp_single.append(rate)
        if i == 0:
            print(machine, flush=True)
        print(f"run={i} cpp_single_env_steps_per_s={rate:.0f} cpp_single_cpu_us_per_step={cpu:.2f}", flush=True)
        rate, cpu, _ = cpp_env(bench, args.vec_steps, 16, 2)
        cpp_vec.append(rate)
        print(f"run={i} cpp_pool_steps_per_s={rate:.0f} cpp_cpu_us_per_step={cpu:.2f}", flush=True)
        rate, cpu = vec_env(args.vec_steps, 16, 2)
        py_vec.append(rate)
        print(f"run={i} vec_env_steps_per_s={rate:.0f} vec_cpu_us_per_step={cpu:.2f}", flush=True)
    ratios = [p / c for p, c in zip(py_vec, cpp_vec)]
    single_ratios = [p / c for p, c in zip(single, cpp_single)]
    print(f"load_after={os.getloadavg()[0]:.2f}")
    print(f"single_env_steps_per_s={statistics.median(single):.0f} (min {min(single):.0f}, max {max(single):.0f})")
    print(f"cpp_pool_steps_per_s={statistics.median(cpp_vec):.0f} (min {min(cpp_vec):.0f}, max {max(cpp_vec):.0f})")
    print(f"vec_env_steps_per_s={statistics.median(py_vec):.0f} (min {min(py_vec):.0f}, max {max(py_vec):.0f})")
    print(f"cpp_single_env_steps_per_s={statistics.median(cpp_single):.0f} (min {min(cpp_single):.0f}, "
          f"max {max(cpp_single):.0f})")
    print(f"single_to_cpp_ratio={statistics.median(single_ratios):.3f} (min {min(single_ratios):.3f}, "
          f"max {max(single_ratios):.3f})")
    print(f"vec_to_cpp_ratio={statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})")


if __name__ == "__main__":
    main()
