"""Re-evaluate a saved run and watch it: ``python -m rllab3.evaluate <run dir> [options]``.

    python -m rllab3.evaluate outputs/runs/<run>                 # the run's own test again
    python -m rllab3.evaluate <run> --model final --episodes 20  # another model / budget
    python -m rllab3.evaluate <run> --gif cartpole.gif           # and an animated rollout
    python -m rllab3.evaluate <run> --video cartpole.mp4         # the same as an mp4

With the defaults (the run's selected model, its ``eval.episodes`` and test seed) the returns
are those of the run's ``eval.csv``. The GIF's frames are the env's own ``env.render()``
(rgb_array, no display needed): the lab's CartPole draws itself with PIL, gymnasium's
classic-control envs with pygame (in the core), offscreen through SDL's dummy drivers
(``rllab3.envs.render.headless``); an env that cannot render is refused in one line before the
test runs. The mp4 (``--video``, H.264) is
written by imageio-ffmpeg's bundled ffmpeg (``pip install 'rllab3[tracking]'``), headless too.
"""

from __future__ import annotations

import argparse
import importlib.util
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

import numpy as np

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.config import MAX_TEST_EPISODES, ConfigError, RunConfig
from rllab3.envs.render import check_renders, rollout_frames, save_gif, save_video
from rllab3.evaluation import evaluate_policy, first_observation
from rllab3.extras import needs_extra
from rllab3.messages import shorten_words, shown

Actor = Callable[[np.ndarray], np.ndarray]
PROG = "rllab3.evaluate"


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line (no usage block) like every rllab3 error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message} (see --help)\n")


def _count(text: str, low: int, high: int | None) -> int:
    """An argparse type: an integer in [low, high]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {shown(text)}, expected an integer") from None
    if value < low or (high is not None and value > high):
        allowed = f"from {low} to {high}" if high is not None else f">= {low}"
        raise argparse.ArgumentTypeError(f"got {value}, expected an integer {allowed}")
    return value


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = _Parser(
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
        type=lambda t: _count(t, 1, MAX_TEST_EPISODES),
        default=None,
        help=f"test episodes, at most {MAX_TEST_EPISODES} (default: the run's eval.episodes)",
    )
    parser.add_argument(
        "--seed",
        type=lambda t: _count(t, 0, None),
        default=None,
        help="test seed >= 0 (default: the run's seed + eval.seed, as in training)",
    )
    parser.add_argument("--gif", type=Path, default=None, help="also write a rollout GIF here")
    parser.add_argument(
        "--video", type=Path, default=None, help="also write the rollout as an mp4 here"
    )
    parser.add_argument(
        "--write", action="store_true", help="overwrite the run's eval.csv with this evaluation"
    )
    parser.add_argument(
        "--trust",
        action="store_true",
        help="trust the run directory: load an SB3 zip with SB3's own loader, which runs any "
        "code pickled in it, and import what config.yaml's env.id names (module:EnvId) "
        "(default: rebuild a zip's pickled entries from config.yaml; refuse what cannot be)",
    )
    return parser.parse_args(argv)


class _Refused(Exception):
    """One line for the user; ``main`` prints it and exits with status 2."""


def _load(run_dir: Path, trust: bool) -> RunConfig:
    from rllab3.registry import load_run_config

    try:
        return load_run_config(run_dir, trust=trust)
    except FileNotFoundError:
        raise _Refused(f"{run_dir} is not a run directory (no {rd.CONFIG})") from None
    except (ConfigError, ValueError, OSError) as err:
        raise _Refused(f"{run_dir / rd.CONFIG}: {err}") from None


def _check_fits(act: Actor, run: RunConfig, which: str, run_dir: Path) -> None:
    """The model takes the run's env's observations (a model from another env does not)."""
    obs = first_observation(act, run.env)
    try:
        action = np.asarray(act(obs))
    except (ValueError, RuntimeError) as err:
        detail = " ".join(str(err).split())[:200]
        raise _Refused(
            f"{run_dir}: the {which} model does not take env={run.env.name}'s observations of "
            f"shape {obs.shape[1:]} ({detail})"
        ) from None
    if action.shape[:1] != (1,):
        raise _Refused(f"{run_dir}: the {which} model gives actions of shape {action.shape}")


def _check_renders(run: RunConfig, flag: str) -> None:
    """The env can draw itself (before the test, which may take a while)."""
    try:
        check_renders(run.env)
    except Exception as err:  # e.g. gymnasium's DependencyNotInstalled (no pygame, no mujoco)
        detail = " ".join(str(err).split())[:200]
        raise _Refused(
            f"{flag}: env={run.env.name} ({run.env.id}) cannot render rgb_array frames "
            f"({type(err).__name__}: {detail})"
        ) from None


def _check_output(path: Path, flag: str, run: RunConfig) -> None:
    try:
        rd.probe_writable(path.parent)
    except OSError as err:
        raise _Refused(f"{flag}: cannot write {path}: {err.strerror or err}") from None
    if flag == "--video" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise _Refused(needs_extra("--video (imageio-ffmpeg)", "tracking"))
    _check_renders(run, flag)


def _write_rollout(act: Actor, run: RunConfig, seed: int, path: Path, flag: str) -> None:
    frames, total = rollout_frames(act, run.env, seed)
    try:
        (save_gif if flag == "--gif" else save_video)(frames, path)
    except OSError as err:
        raise _Refused(f"{flag}: cannot write {path}: {err.strerror or err}") from None
    print(f"wrote {path} ({len(frames)} steps rendered, episode return {total:.6g})")


class _Terminated(Exception):
    """SIGTERM, raised in the main thread as Ctrl-C raises KeyboardInterrupt."""


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    before = signal.signal(signal.SIGTERM, _terminate)
    try:
        evaluate(args)
    except _Refused as err:
        print(f"{PROG}: error: {shorten_words(str(err))}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, _Terminated) as err:  # eval.csv is written whole or not at all
        name = "SIGTERM" if isinstance(err, _Terminated) else "SIGINT"
        print(f"{PROG}: error: interrupted by {name}; nothing was written", file=sys.stderr)
        return 128 + (signal.SIGTERM if name == "SIGTERM" else signal.SIGINT)
    finally:
        signal.signal(signal.SIGTERM, before)
    return 0


def evaluate(args: argparse.Namespace) -> None:
    """Re-run the test of ``args.run_dir``'s model; raise ``_Refused`` for a bad input."""
    rundir = rd.RunDir(args.run_dir)
    run = _load(args.run_dir, args.trust)
    outputs = {"--gif": args.gif, "--video": args.video}
    for flag, path in outputs.items():  # before the test, which may take a while
        if path is not None:
            _check_output(path, flag, run)
    which = args.model or run.eval.model.value
    episodes = args.episodes or run.eval.episodes
    seed = run.seed + run.eval.seed if args.seed is None else args.seed
    from rllab3.registry import ALGORITHMS

    try:
        act = ALGORITHMS[run.algo.name].load_actor(run, rundir, which, trust=args.trust)
    except CheckpointError as err:
        raise _Refused(str(err)) from None
    _check_fits(act, run, which, args.run_dir)

    returns, lengths = evaluate_policy(act, run.env, episodes, seed=seed)
    print(
        f"{run.algo.name} {which} model, {episodes} episodes (seed {seed}): "
        f"return {returns.mean():.2f} +- {returns.std():.2f} (min {returns.min():.0f}, "
        f"max {returns.max():.0f})"
    )
    if args.write:
        try:
            with rd.locked(rundir.path):  # one writer: not while a run is writing the directory
                rundir.write_eval(returns, lengths)
        except rd.RunDirError as err:
            raise _Refused(f"--write: {err}") from None
        except OSError as err:
            raise _Refused(
                f"--write: cannot write {rundir.file(rd.EVAL)}: {err.strerror or err}"
            ) from None
    for flag, path in outputs.items():
        if path is not None:
            _write_rollout(act, run, seed, path, flag)


if __name__ == "__main__":
    sys.exit(main())
