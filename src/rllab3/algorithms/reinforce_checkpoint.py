"""REINFORCE's checkpoint: everything the next episode depends on, in one weights-only file.

Written at an episode boundary: the policy and critic weights, their optimisers' state (the
learner's own Adam, read and written directly), every RNG (python, numpy's global and the
learner's Generator, torch, the env's), the best model so far and the Runner's counters.
Resuming drops the CSV rows written after it, so the finished files are byte-identical to an
uninterrupted run (timing column aside). The checkpoint before it is kept beside it
(``reinforce.prev.pt``): a group of seeds killed while it wrote its checkpoints, one seed after
another, resumes every seed at the same episode (:func:`align_group_checkpoints`).
"""

from __future__ import annotations

import os
import random
import shutil
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError, safe_torch_load
from rllab3.run_context import RECENT_EPISODES, Counters

CHECKPOINT_FORMAT = "rllab3-reinforce-checkpoint/1"


# ----------------------------------------------------------------------------- the RNGs
def rng_states(rng: np.random.Generator, env: Any) -> dict[str, Any]:
    """Every RNG a REINFORCE episode draws from, as tensors and plain data (weights-only)."""
    name, key, pos, has_gauss, cached = np.random.get_state()
    return {
        "python": random.getstate(),
        "numpy": {
            "name": name,
            "key": torch.from_numpy(np.asarray(key).copy()),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached": float(cached),
        },
        "generator": rng.bit_generator.state,
        "torch": torch.get_rng_state(),
        "env": env.unwrapped.np_random.bit_generator.state,
    }


def set_rng_states(states: dict[str, Any], rng: np.random.Generator, env: Any) -> None:
    """Put back what :func:`rng_states` saved (as a checkpoint file gives it back)."""
    n, python = states["numpy"], states["python"]
    random.setstate((python[0], tuple(python[1]), python[2]))
    np.random.set_state(
        (n["name"], n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"])
    )
    rng.bit_generator.state = states["generator"]
    torch.set_rng_state(states["torch"])
    env.unwrapped.np_random.bit_generator.state = states["env"]


# ----------------------------------------------------------------------------- the file
def _checkpoint_path(rundir: rd.RunDir) -> Path:
    return rundir.checkpoint_dir / rd.REINFORCE_CHECKPOINT


def _previous_path(rundir: rd.RunDir) -> Path:
    return rundir.checkpoint_dir / rd.REINFORCE_PREVIOUS


def _keep_previous(path: Path, previous: Path) -> None:
    """The checkpoint in force (if any) becomes ``previous``: a hard link (no copy), replacing
    the older one atomically; a copy where the filesystem has no hard links."""
    if not path.exists():
        return
    with rd.atomic_path(previous) as tmp:
        tmp.unlink()
        try:
            os.link(path, tmp)
        except OSError:
            shutil.copyfile(path, tmp)


def _own(state: Any) -> Any:
    """``state`` with each tensor copied: the compiled backend's are views of a group's stacked
    tensors, which ``torch.save`` would write whole."""
    if isinstance(state, torch.Tensor):
        return state.clone()
    if isinstance(state, dict):
        return {k: _own(v) for k, v in state.items()}
    if isinstance(state, list):
        return [_own(v) for v in state]
    return state


def save_reinforce_checkpoint(rundir: rd.RunDir, learner: Any, counters: Counters) -> None:
    """``learner``'s (a :class:`~rllab3.algorithms.reinforce.Reinforce`) state and ``counters``
    into the run's checkpoint, the one before it kept beside it."""
    rundir.checkpoint_dir.mkdir(exist_ok=True)
    critic = learner.critic
    payload = {
        "format": CHECKPOINT_FORMAT,
        "policy": _own(learner.policy.state_dict()),
        "optimizer": _own(learner.optimizer.state_dict()),
        "critic": _own(critic.state()) if critic is not None else None,
        "train_state": {
            "episode": counters.episodes,
            "timesteps": counters.timesteps,
            "wall_time_s": counters.train_time_s,
            "best_return": learner.best_return,
            "best_episode": learner.best_episode,
            "best_state": learner.best_state,
            "recent_returns": list(counters.recent_returns),
        },
        "rng": rng_states(learner.rng, learner.env),
    }
    path = _checkpoint_path(rundir)
    with rd.atomic_path(path) as tmp:
        torch.save(payload, tmp)
        _keep_previous(path, _previous_path(rundir))  # then the new one replaces it


def load_reinforce_checkpoint(rundir: rd.RunDir) -> dict[str, Any] | None:
    """The last checkpoint of ``rundir`` (None if it has none): its ``policy``, ``optimizer``,
    ``critic``, ``rng`` and ``best`` (return, episode, state) entries and the Runner's
    ``counters`` (:class:`~rllab3.run_context.Counters`, one loss row per episode)."""
    path = _checkpoint_path(rundir)
    if not path.exists():
        return None
    data = safe_torch_load(path, expected_format=CHECKPOINT_FORMAT)
    try:
        ts = data["train_state"]
        episodes = int(ts["episode"])
        counters = Counters(
            episodes=episodes,
            timesteps=int(ts["timesteps"]),
            loss_rows=episodes,
            train_time_s=float(ts["wall_time_s"]),
            recent_returns=deque(ts["recent_returns"], maxlen=RECENT_EPISODES),
        )
        best = (float(ts["best_return"]), int(ts["best_episode"]), ts["best_state"])
        return {**data, "counters": counters, "best": best}
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: checkpoint is incomplete ({err})") from None


def _checkpoint_episode(path: Path) -> int | None:
    """The episode a checkpoint file was written at (None: no file, or an unreadable one)."""
    try:
        return int(
            safe_torch_load(path, expected_format=CHECKPOINT_FORMAT)["train_state"]["episode"]
        )
    except (CheckpointError, KeyError, TypeError, ValueError):
        return None


def align_group_checkpoints(rundirs: Sequence[rd.RunDir], resumed: Sequence[bool]) -> list[str]:
    """Put a group's seeds back at one episode before they resume; returns a line per move.

    A group checkpoints its seeds one after another at the same episode; killed in between,
    some seeds hold the new checkpoint and the rest the one before (or none yet). Trained on
    from there, the two sets would train apart, each in a smaller batch, which rounds
    differently from the whole group: the results would not be the uninterrupted group's.
    So each seed ahead goes back to its previous checkpoint when that is where the others are,
    or, when the others start afresh and it holds only its first checkpoint, starts afresh too
    (its checkpoint kept as the previous one). A seed further ahead than one checkpoint is left
    where it is (it trains on in a set of its own). ``resumed[i]``: seed ``i`` resumes (else it
    starts afresh, at episode 0).
    """
    paths = [_checkpoint_path(r) for r in rundirs]
    episodes = [
        (_checkpoint_episode(p) or 0) if resume else 0
        for p, resume in zip(paths, resumed, strict=True)
    ]
    target = min(episodes, default=0)
    lines = []
    for rundir, path, episode in zip(rundirs, paths, episodes, strict=True):
        if episode == target:
            continue
        previous = _previous_path(rundir)
        before = _checkpoint_episode(previous)
        if before == target:
            os.replace(previous, path)
            where = f"its checkpoint at episode {target}"
        elif target == 0 and before is None:
            os.replace(path, previous)
            where = "a fresh start"
        else:
            continue
        lines.append(
            f"{rundir.path}: back from episode {episode} to {where}, where the rest of its "
            "group is (the group was stopped while it wrote its checkpoints)"
        )
    return lines
