"""REINFORCE trainer throughput against a naive per-step-autograd implementation.

Both train the same policy with the same maths (lab settings, constant baseline b = 20) on the
same env, in this process, one torch thread each, alternating rounds so that machine noise hits
both alike. The naive reference is how the lab's code (and most tutorials) does it: a torch
forward with autograd for every env step, the log-probs collected one by one, then
``stack(log_probs)`` for the update. rllab3's trainer acts in numpy without autograd and
computes the episode's log-probs in one batched forward.

    python benchmarks/reinforce_throughput.py [--episodes 200] [--rounds 3]

Prints env steps/s of each and the ratio (median over rounds).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from rllab3.algorithms.reinforce import Policy, reinforce_loss, returns_to_go, train
from rllab3.cli import conf_dir
from rllab3.config import validate
from rllab3.envs.cartpole import ContinuousCartPoleEnv
from rllab3.rundir import RunDir


def naive_reinforce(episodes: int, seed: int) -> tuple[int, float]:
    """The per-step-autograd reference. Returns (env steps, seconds)."""
    torch.manual_seed(seed)
    env = ContinuousCartPoleEnv()
    policy = Policy(4, None, hidden_size=64, init="normal", std=5.0)
    optimizer = torch.optim.Adam(policy.parameters(), lr=5e-3)
    env.reset(seed=seed)
    steps = 0
    t0 = time.perf_counter()
    for _ in range(episodes):
        obs, _ = env.reset()
        log_probs, rewards, done = [], [], False
        while not done:
            dist = policy.distribution(torch.as_tensor(obs))
            action = dist.sample()
            log_probs.append(dist.log_prob(action))
            obs, reward, terminated, truncated, _ = env.step(action.numpy())
            rewards.append(reward)
            done = terminated or truncated
        weights = torch.as_tensor(
            returns_to_go(np.array(rewards), 0.98) - 20.0, dtype=torch.float32
        )
        loss = reinforce_loss(torch.stack(log_probs).squeeze(-1), weights)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        steps += len(rewards)
    return steps, time.perf_counter() - t0


def rllab3_reinforce(episodes: int, seed: int) -> tuple[int, float]:
    """The real trainer (CSV logging included), evaluation excluded."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="bench"):
        cfg = compose(
            "config",
            overrides=[
                f"algo.episodes={episodes}",
                f"seed={seed}",
                "eval.episodes=1",
                "progress=off",
            ],
        )
    run = validate(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        summary = train(run, RunDir(Path(tmp)))
    return summary["train_timesteps"], summary["train_time_s"]


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    ours, naive = [], []
    for r in range(args.rounds):
        s, t = rllab3_reinforce(args.episodes, seed=r)
        ours.append(s / t)
        s, t = naive_reinforce(args.episodes, seed=r)
        naive.append(s / t)
        print(
            f"round {r}: rllab3 {ours[-1]:,.0f} steps/s, naive {naive[-1]:,.0f} steps/s",
            file=sys.stderr,
        )
    result = {
        "rllab3_steps_per_s": statistics.median(ours),
        "naive_steps_per_s": statistics.median(naive),
    }
    result["ratio"] = result["rllab3_steps_per_s"] / result["naive_steps_per_s"]
    print(
        f"REINFORCE throughput ({args.episodes} episodes x {args.rounds} rounds, 1 thread): "
        f"rllab3 {result['rllab3_steps_per_s']:,.0f} env steps/s, naive per-step autograd "
        f"{result['naive_steps_per_s']:,.0f} env steps/s, ratio {result['ratio']:.1f}x"
    )
    return result


if __name__ == "__main__":
    main()
