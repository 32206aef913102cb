"""REINFORCE trainer throughput against a naive per-step-autograd implementation.

Both train the same policy with the same maths (lab settings, constant baseline b = 20) on the
same env, in this process, one torch thread each, alternating rounds so that machine noise hits
both alike. The naive reference is how the lab's code (and most tutorials) does it: a torch
forward with autograd for every env step, the log-probs collected one by one, then
``stack(log_probs)`` for the update. rllab3's trainer is the registry's REINFORCE learner
(``Reinforce`` with ``algo.update=compiled``: the episode played and the update computed in
compiled kernels, as a vectorized group of one seed), run through the Runner with its CSV logs
and checkpoints.

    python benchmarks/reinforce_throughput.py [--episodes 200] [--rounds 3] [--warmup 3000]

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

from rllab3.algorithms.reinforce import Policy, reinforce_loss, returns_to_go
from rllab3.envs.cartpole import ContinuousCartPoleEnv
from rllab3.launch.compose import conf_dir
from rllab3.registry import ALGORITHMS, validate
from rllab3.rundir import RunDir
from rllab3.runner import Runner


def naive_reinforce(episodes: int, seed: int, weights: dict | None = None) -> tuple[int, float]:
    """The per-step-autograd reference (from ``weights`` if given). Returns (steps, seconds)."""
    torch.manual_seed(seed)
    env = ContinuousCartPoleEnv()
    policy = Policy(4, None, hidden_size=64, init="normal", std=5.0)
    if weights is not None:
        policy.load_state_dict(weights)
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


def _run_config(episodes: int, seed: int, checkpoint_every: int) -> object:
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="bench"):
        cfg = compose(
            "config",
            overrides=[
                f"algo.episodes={episodes}",
                f"seed={seed}",
                "eval.episodes=1",
                "progress=off",
                f"checkpoint.every_episodes={checkpoint_every}",
            ],
        )
    return validate(cfg)


def train(run: object, rundir: RunDir, resume: bool = False) -> dict:
    """The real trainer (the registry's learner) through the Runner, as the CLI runs it."""
    learner = ALGORITHMS["reinforce"].make_learner(run)
    return Runner(run, rundir, learner, resume=resume).train()


def rllab3_reinforce(episodes: int, seed: int, warmup: int = 0) -> tuple[int, float, dict]:
    """The real trainer (CSV logging and checkpoints included, evaluation excluded).

    With ``warmup``, first trains ``warmup`` episodes, then times ``episodes`` more (resumed
    from the warm-up's checkpoint): the long episodes of later training. Returns (steps,
    seconds, the policy weights the timed part started from).
    """
    from rllab3.algorithms.reinforce_checkpoint import load_reinforce_checkpoint

    with tempfile.TemporaryDirectory() as tmp:
        rundir = RunDir(Path(tmp))
        steps0, time0, start_weights = 0, 0.0, None
        if warmup:
            warm = train(_run_config(warmup, seed, checkpoint_every=warmup), rundir)
            steps0, time0 = warm["train_timesteps"], warm["train_time_s"]
            start_weights = load_reinforce_checkpoint(rundir)["policy"]
        run = _run_config(warmup + episodes, seed, checkpoint_every=500)
        summary = train(run, rundir, resume=bool(warmup))
    return summary["train_timesteps"] - steps0, summary["train_time_s"] - time0, start_weights


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="timed episodes per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--warmup",
        type=int,
        default=0,
        help="first train this many episodes (untimed), then time both from "
        "the same weights: the long episodes of later training",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    ours, naive = [], []
    for r in range(args.rounds):
        steps, seconds, weights = rllab3_reinforce(args.episodes, seed=r, warmup=args.warmup)
        ours.append(steps / seconds)
        steps_naive, seconds = naive_reinforce(args.episodes, seed=r, weights=weights)
        naive.append(steps_naive / seconds)
        print(
            f"round {r}: rllab3 {ours[-1]:,.0f} steps/s ({steps / args.episodes:.0f} steps/"
            f"episode), naive {naive[-1]:,.0f} steps/s ({steps_naive / args.episodes:.0f} "
            "steps/episode)",
            file=sys.stderr,
        )
    result = {
        "rllab3_steps_per_s": statistics.median(ours),
        "naive_steps_per_s": statistics.median(naive),
    }
    result["ratio"] = result["rllab3_steps_per_s"] / result["naive_steps_per_s"]
    regime = f"after {args.warmup} warm-up episodes" if args.warmup else "from scratch"
    print(
        f"REINFORCE throughput ({args.episodes} episodes {regime} x {args.rounds} rounds, "
        f"1 thread): rllab3 {result['rllab3_steps_per_s']:,.0f} env steps/s, naive per-step "
        f"autograd {result['naive_steps_per_s']:,.0f} env steps/s, ratio {result['ratio']:.1f}x"
    )
    return result


if __name__ == "__main__":
    main()
