"""A random agent on the 33-bus feeder, beside the reference OPF's own actions.

    PYTHONPATH=build/python python3 examples/python/random_agent.py [--days 3]

Each day is an episode of 96 steps; the agent draws its reactive set-points (MVAr)
uniformly from the action space. For comparison the same states are also evaluated
with the reference OPF's action a_m (WMBO: the OPF on the model with line R and X
x 1.5), without advancing the environment (env.evaluate).
"""

import argparse
import time

import vvc


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--feeder", default="ieee33", choices=vvc.FEEDERS)
    parser.add_argument("--days", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = vvc.make_env(feeder=args.feeder, seed=args.seed, days=args.days, reference="reference")
    env.action_space.seed(args.seed)
    print(f"{env}; reference actions: {env.setup.cache_note}")
    obs, info = env.reset(seed=args.seed)
    steps, start = 0, time.perf_counter()
    for day in range(args.days):
        total = reference = 0.0
        violations = 0
        truncated = False
        while not truncated:
            reference += env.evaluate(info["reference_mvar"])[0]
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            total += reward
            violations += info["violated"]
            steps += 1
        print(f"day {day}: random agent reward {total:9.4f} ({violations} steps with a violation), "
              f"reference OPF {reference:8.4f}")
        obs, info = env.reset()
    seconds = time.perf_counter() - start
    print(f"{steps} steps (+ {steps} evaluations) in {seconds:.2f} s")


if __name__ == "__main__":
    main()
