"""Your first WM-SAC in ~150 lines of PyTorch (docs/PYTHON.md, "Your first WM-SAC"): SAC
learning the residual over the reference OPF through vvc.ResidualAction on the 33-bus
feeder, with the trainer's hyper-parameters.

    PYTHONPATH=build/python python3 examples/python/sac_residual.py [--days 60] [--lam 0.1]

The paper's single-period SAC (gamma = 0: each critic regresses the immediate reward,
so no target networks), twin critics, a tanh-squashed Gaussian actor and a learned
temperature; the agent's actions in [-1, 1]^n are the residual a_r, mapped by
ResidualAction onto a_m + a_r inside the dynamic residual space of half-width
lam * (a_max - a_min) / 2 around the reference OPF's action a_m (WMBO: the OPF on the
model with line R and X x 1.5, which misjudges the feeder).

Every day is reported as the trainer's days.csv reports it: the daily sums of the
training rewards (``train``), of the deterministic action evaluated on the same states
(``test``, env.evaluate, which does not advance: the paper's testing) and of the two
baselines on those steps (info["baselines"]: WMBO, the reference OPF alone, and MBO, the
accurate model's OPF, the bound). ``--csv`` writes them (day,train_reward,test_reward,
wmbo_reward,mbo_reward); ``vvc.train`` with the same settings gives the same per-day
rewards up to the two implementations' random streams (tests/python/test_examples.py).
"""

import argparse
import time

import numpy as np
import torch
from torch import nn

import vvc


def mlp(inputs, outputs, hidden):
    layers, width = [], inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    return nn.Sequential(*layers, nn.Linear(width, outputs))


class Sac:
    def __init__(self, state_dim, action_dim, hidden, gamma=0.0, seed=0):
        torch.manual_seed(seed)
        self.actor = mlp(state_dim, 2 * action_dim, hidden)
        self.critics = nn.ModuleList([mlp(state_dim + action_dim, 1, hidden) for _ in range(2)])
        self.targets = None
        if gamma > 0:  # the multi-period form needs target critics
            self.targets = nn.ModuleList([mlp(state_dim + action_dim, 1, hidden) for _ in range(2)])
            self.targets.load_state_dict(self.critics.state_dict())
        self.log_alpha = torch.zeros(1, requires_grad=True)  # initial alpha 1
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-4)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=3e-4)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=3e-4)
        self.target_entropy = -float(action_dim)
        self.gamma, self.tau = gamma, 0.005

    def sample(self, obs, deterministic=False):
        mean, log_std = self.actor(obs).chunk(2, dim=-1)
        if deterministic:
            return torch.tanh(mean), None
        std = log_std.clamp(-20, 2).exp()
        u = mean + std * torch.randn_like(mean)
        a = torch.tanh(u)
        logp = (-0.5 * ((u - mean) / std) ** 2 - std.log() - 0.5 * np.log(2 * np.pi)).sum(-1)
        logp = logp - (2 * (np.log(2) - u - nn.functional.softplus(-2 * u))).sum(-1)  # tanh correction
        return a, logp

    def act(self, obs, deterministic=False):
        with torch.no_grad():
            return self.sample(torch.as_tensor(obs).unsqueeze(0), deterministic)[0][0].numpy()

    def q(self, nets, obs, act):
        x = torch.cat([obs, act], dim=-1)
        return torch.min(nets[0](x), nets[1](x)).squeeze(-1), [n(x).squeeze(-1) for n in nets]

    def update(self, obs, act, rew, next_obs, done):
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            target = rew
            if self.gamma > 0:
                next_a, next_logp = self.sample(next_obs)
                next_q, _ = self.q(self.targets, next_obs, next_a)
                target = rew + self.gamma * (1 - done) * (next_q - alpha * next_logp)
        _, qs = self.q(self.critics, obs, act)
        critic_loss = sum(((q - target) ** 2).mean() for q in qs)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        self.critics.requires_grad_(False)  # the actor's loss needs no critic gradients
        new_a, logp = self.sample(obs)
        q_new, _ = self.q(self.critics, obs, new_a)
        actor_loss = (alpha * logp - q_new).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        self.critics.requires_grad_(True)

        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()
        if self.targets is not None:
            with torch.no_grad():
                for p, t in zip(self.critics.parameters(), self.targets.parameters()):
                    t.mul_(1 - self.tau).add_(self.tau * p)


class Replay:
    def __init__(self, state_dim, action_dim, capacity, seed):
        self.obs = np.zeros((capacity, state_dim), np.float32)
        self.next_obs = np.zeros_like(self.obs)
        self.act = np.zeros((capacity, action_dim), np.float32)
        self.rew = np.zeros(capacity, np.float32)
        self.done = np.zeros(capacity, np.float32)
        self.size = self.next = 0
        self.rng = np.random.default_rng(seed)

    def add(self, obs, act, rew, next_obs, done):
        i = self.next
        self.obs[i], self.act[i], self.rew[i], self.next_obs[i], self.done[i] = obs, act, rew, next_obs, done
        self.next = (i + 1) % len(self.rew)
        self.size = min(self.size + 1, len(self.rew))

    def sample(self, n):
        i = self.rng.integers(0, self.size, n)
        return [torch.as_tensor(x[i]) for x in (self.obs, self.act, self.rew, self.next_obs, self.done)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The trainer's defaults (configs/README.md: agent.*).
    parser.add_argument("--days", type=int, default=60, help="days of training (one pass, as the paper)")
    parser.add_argument("--lam", type=float, default=0.1, help="residual half-width factor lambda")
    parser.add_argument("--hidden", type=int, nargs="+", default=[512, 512])
    parser.add_argument("--updates-per-step", type=int, default=4)
    parser.add_argument("--random-steps", type=int, default=960, help="uniform random actions first")
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--buffer", type=int, default=30000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--csv", help="write the per-day sums here")
    args = parser.parse_args()
    vvc.set_compute_threads(1)  # as the trainer: torch's threads, OpenBLAS's, glibc's heap kept

    # The residual environment, with the baselines on every step (from the trainer's caches).
    env = vvc.make_env(feeder="ieee33", seed=args.seed, days=args.days, lam=args.lam, baselines=True)
    base = env.unwrapped  # the environment in MVAr: evaluate()
    state_dim, action_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = Sac(state_dim, action_dim, args.hidden, seed=args.seed)
    replay = Replay(state_dim, action_dim, capacity=args.buffer, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    print(f"{base}, lambda {args.lam}; reference actions: {base.setup.cache_note}")

    obs, _ = env.reset(seed=args.seed)
    steps, wins, days, start = 0, 0, [], time.perf_counter()
    for day in range(args.days):
        train = test = wmbo = mbo = 0.0
        truncated = False
        while not truncated:
            test += env.evaluate(agent.act(obs, deterministic=True))[0]  # the paper's testing
            if steps < args.random_steps:
                a = rng.uniform(-1, 1, action_dim).astype(np.float32)
            else:
                a = agent.act(obs)
            next_obs, reward, terminated, truncated, info = env.step(a)
            wmbo += info["baselines"]["wmbo"]["reward"]
            mbo += info["baselines"]["mbo"]["reward"]
            replay.add(obs, a, reward, next_obs, terminated)  # a time limit is no terminal state
            obs, steps, train = next_obs, steps + 1, train + reward
            if steps >= args.random_steps and replay.size >= args.batch:
                for _ in range(args.updates_per_step):
                    agent.update(*replay.sample(args.batch))
        obs, _ = env.reset()
        wins += test > wmbo
        days.append((train, test, wmbo, mbo))
        print(f"day {day:3d}: train {train:8.4f}  test {test:8.4f}  WMBO {wmbo:8.4f}  MBO {mbo:8.4f}  "
              f"test - WMBO {test - wmbo:+.4f}  ({time.perf_counter() - start:.0f} s)", flush=True)
    if args.csv:
        with open(args.csv, "w") as f:
            f.write("day,train_reward,test_reward,wmbo_reward,mbo_reward\n")
            for d, row in enumerate(days):
                f.write(f"{d}," + ",".join("%.9g" % v for v in row) + "\n")
    _, test, wmbo, mbo = np.mean(days[-10:], axis=0)
    print(f"the learned residual beat the reference OPF on {wins} of {args.days} days; last "
          f"{min(10, args.days)} days: {test - wmbo:+.4f} reward/day, "
          f"{100 * (test - wmbo) / (mbo - wmbo):.1f} % of the gap to MBO closed")


if __name__ == "__main__":
    main()
