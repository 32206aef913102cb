"""Re-evaluate a saved run and watch it: ``python -m rllab3.evaluate <run dir> [options]``.

    python -m rllab3.evaluate outputs/runs/<run>                 # the run's own test again
    python -m rllab3.evaluate <run> --model final --episodes 20  # another model / budget
    python -m rllab3.evaluate <run> --gif cartpole.gif           # and an animated rollout

With the defaults (the run's selected model, its ``eval.episodes`` and test seed) the returns
are those of the run's ``eval.csv``. The GIF is rendered headless (no display needed).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.config import ConfigError, RunConfig
from rllab3.envs import make_env
from rllab3.envs.render import render_cartpole
from rllab3.evaluation import evaluate_policy

Actor = Callable[[np.ndarray], np.ndarray]


def load_actor(run: RunConfig, rundir: rd.RunDir, which: str, trust: bool = False) -> Actor:
    """The deterministic test-time policy ``obs_batch -> actions`` of a saved model."""
    from rllab3.algorithms import ALGORITHMS

    return ALGORITHMS[run.algo.name].load_actor(run, rundir, which, trust=trust)


def rollout_frames(
    act: Actor, run: RunConfig, seed: int, max_frames: int = 500
) -> tuple[list[np.ndarray], float]:
    """Frames (RGB arrays) of one deterministic episode, and its return."""
    env = make_env(run.env)
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    frames = [render_cartpole(base.state, step=0)]
    total, done, t = 0.0, False, 0
    while not done:
        action = np.asarray(act(obs[None]))[0]
        if run.env.name == "cartpole":
            action = int(action)
        else:
            action = np.atleast_1d(action).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        t += 1
        done = terminated or truncated
        if len(frames) < max_frames:
            frames.append(render_cartpole(base.state, step=t))
    env.close()
    return frames, total


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 50, every: int = 2) -> None:
    """Animated GIF of every ``every``-th frame (PIL; loops forever)."""
    from PIL import Image

    images = [Image.fromarray(f) for f in frames[::every]]
    if frames and (len(frames) - 1) % every:
        images.append(Image.fromarray(frames[-1]))
    path.parent.mkdir(parents=True, exist_ok=True)
    with rd.atomic_path(path) as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=int(1000 * every / fps),
            loop=0,
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rllab3.evaluate", description="Re-run the test of a saved rllab3 model."
    )
    parser.add_argument("run_dir", type=Path, help="a run directory (holds config.yaml)")
    parser.add_argument(
        "--model",
        choices=("best", "final"),
        default=None,
        help="which model (default: the run's eval.model)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="test episodes (default: the run's eval.episodes)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="test seed (default: the run's seed + eval.seed, as in training)",
    )
    parser.add_argument("--gif", type=Path, default=None, help="also write a rollout GIF here")
    parser.add_argument(
        "--write", action="store_true", help="overwrite the run's eval.csv with this evaluation"
    )
    parser.add_argument(
        "--trust",
        action="store_true",
        help="load an SB3 zip with SB3's own loader, which runs any code pickled in it "
        "(default: rebuild its pickled entries from config.yaml; refuse what cannot be)",
    )
    args = parser.parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        parser.error("--episodes must be a positive integer")

    from rllab3.cli import load_run_config

    rundir = rd.RunDir(args.run_dir)
    try:
        run = load_run_config(args.run_dir)
    except FileNotFoundError:
        print(
            f"rllab3.evaluate: error: {args.run_dir} is not a run directory (no config.yaml)",
            file=sys.stderr,
        )
        return 2
    except (ConfigError, ValueError, OSError) as err:
        print(f"rllab3.evaluate: error: {args.run_dir / rd.CONFIG}: {err}", file=sys.stderr)
        return 2
    which = args.model or run.eval.model.value
    episodes = args.episodes or run.eval.episodes
    seed = run.seed + run.eval.seed if args.seed is None else args.seed
    try:
        act = load_actor(run, rundir, which, trust=args.trust)
    except CheckpointError as err:
        print(f"rllab3.evaluate: error: {err}", file=sys.stderr)
        return 2

    returns, lengths = evaluate_policy(act, run.env, episodes, seed=seed)
    print(
        f"{run.algo.name} {which} model, {episodes} episodes (seed {seed}): "
        f"return {returns.mean():.2f} +- {returns.std():.2f} (min {returns.min():.0f}, "
        f"max {returns.max():.0f})"
    )
    if args.write:
        rundir.write_eval(returns, lengths)
    if args.gif is not None:
        frames, total = rollout_frames(act, run, seed)
        save_gif(frames, args.gif)
        print(f"wrote {args.gif} ({len(frames)} steps rendered, episode return {total:.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
