"""Plain Stable-Baselines3, as the lab ran it: the reference for rllab3's PPO/SAC overhead.

No rllab3 code is involved in training: the env comes from ``gymnasium.make`` (importing rllab3
only registers it), the hyperparameters are the lab's, written out below (a test checks they
build the same model as ``conf/algo/{ppo,sac}.yaml``). Prints the wall time of ``model.learn``;
compare it with ``train_time_s`` in a run's ``summary.json`` (learning alone) or, with
``--eval-freq 10000``, with ``learn_time_s`` (learn including the lab's ``EvalCallback``)::

    python benchmarks/plain_sb3.py --algo ppo --timesteps 100000 --seed 0 --threads 1
    python -m rllab3 algo=ppo seed=0 threads=1
"""

from __future__ import annotations

import argparse
import csv
import os
import time


def lab_hyperparameters(algo: str) -> dict:
    """The lab's arguments (Tables 3 and 4 and its code); everything else SB3's default."""
    if algo == "ppo":
        return dict(
            learning_rate=3e-4,
            n_steps=2048,
            batch_size=64,
            n_epochs=10,
            gae_lambda=0.95,
            clip_range=0.2,
        )
    return dict(
        learning_rate=3e-4,
        batch_size=64,
        buffer_size=1_000_000,
        learning_starts=100,
        train_freq=1,
        gradient_steps=-1,
        tau=0.005,
        gamma=0.99,
        ent_coef="auto",
        target_update_interval=1,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=("ppo", "sac"), required=True)
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--eval-freq", type=int, default=0, help="add the lab's EvalCallback (0: none)"
    )
    parser.add_argument(
        "--test-episodes", type=int, default=0, help="evaluate_policy afterwards (lab: 100)"
    )
    parser.add_argument("--episodes-csv", help="write the training episodes (return, length)")
    args = parser.parse_args()

    # Threads before torch is imported (as rllab3's CLI pins them per run).
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(args.threads)
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(args.threads)
    env = Monitor(gym.make("rllab3:ContinuousCartPole-v0"))
    cls = PPO if args.algo == "ppo" else SAC
    model = cls(
        "MlpPolicy", env, seed=args.seed, device="cpu", verbose=0, **lab_hyperparameters(args.algo)
    )
    callback = None
    if args.eval_freq:
        eval_env = Monitor(gym.make("rllab3:ContinuousCartPole-v0"))
        callback = EvalCallback(
            eval_env, eval_freq=args.eval_freq, n_eval_episodes=5, deterministic=True, verbose=0
        )

    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=callback)
    learn_time = time.perf_counter() - t0
    print(
        f"plain SB3 {args.algo} seed {args.seed} threads {args.threads}: "
        f"{model.num_timesteps} steps, learn {learn_time:.2f} s "
        f"({model.num_timesteps / learn_time:,.0f} steps/s)",
        flush=True,
    )
    if args.episodes_csv:
        with open(args.episodes_csv, "w", newline="") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(["episode", "return", "length"])
            for i, (r, n) in enumerate(
                zip(env.get_episode_rewards(), env.get_episode_lengths(), strict=True)
            ):
                writer.writerow([i, r, n])
    if args.test_episodes:
        test_env = Monitor(gym.make("rllab3:ContinuousCartPole-v0"))
        mean, std = evaluate_policy(model, test_env, n_eval_episodes=args.test_episodes)
        print(f"test return {mean:.2f} +- {std:.2f} over {args.test_episodes} episodes")


if __name__ == "__main__":
    main()
