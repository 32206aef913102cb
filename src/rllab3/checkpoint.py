"""Checkpoints, safe loading and numerical guards.

A REINFORCE checkpoint is written at an episode boundary and holds everything the next
episode depends on: policy and critic weights, both optimisers, every RNG (python, numpy's
global and the trainer's Generator, torch, the env's), the best-model state and the counters.
Resuming drops the CSV rows written after it, so the finished files are byte-identical to an
uninterrupted run (timing column aside). The checkpoint before it is kept beside it
(``reinforce.prev.pt``): a group of seeds killed while it wrote its checkpoints, one seed after
another, resumes every seed at the same episode (:func:`align_group_checkpoints`).

torch and numpy are imported where used: the CLI imports this module for its errors.

Files are read with ``torch.load(weights_only=True)``: a checkpoint or model from elsewhere can
hold only tensors and plain data, never code. Anything wrong with a file becomes a
``CheckpointError`` that names it.
"""

from __future__ import annotations

import math
import os
import pickle
import re
import shutil
import zipfile
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rllab3 import rundir as rd

if TYPE_CHECKING:
    import torch

REINFORCE_CHECKPOINT = rd.REINFORCE_CHECKPOINT
CHECKPOINT_FORMAT = "rllab3-reinforce-checkpoint/1"


class NumericalError(RuntimeError):
    """A NaN or inf in a loss or in the parameters."""


class CheckpointError(ValueError):
    """A model or checkpoint file that is missing, truncated, corrupt or does not fit."""


def guard_finite(value: float, what: str, where: str) -> None:
    if not math.isfinite(value):
        raise NumericalError(f"{what} became {value} at {where}; the run was stopped")


def guard_finite_params(module: torch.nn.Module, where: str) -> None:
    import torch

    for name, p in module.named_parameters():
        if not torch.isfinite(p).all():
            raise NumericalError(f"parameter {name} holds NaN/inf at {where}; the run was stopped")


def not_weights_only(err: BaseException) -> str | None:
    """What a refused weights-only ``torch.load`` met (``pathlib.PosixPath``), in our words
    (torch's own message advises ``weights_only=False``, which would run the file's code);
    None if ``err`` is another error."""
    text = str(err)
    if not isinstance(err, pickle.UnpicklingError) or "Weights only load failed" not in text:
        return None
    found = re.search(r"Unsupported global: GLOBAL ([\w.]+)", text)
    what = found.group(1) if found else "one torch does not load weights-only"
    return (
        f"holds a pickled Python object ({what}) besides tensors and plain data; rllab3 reads "
        "tensors weights-only, whatever the trust flag says, so it cannot run the object's code"
    )


def safe_torch_load(path: str | Path, expected_format: str | None = None) -> dict[str, Any]:
    """``torch.load(weights_only=True)`` with one clear error for every way a file can be bad."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (
        RuntimeError,
        EOFError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        OSError,
        ValueError,
        AttributeError,
    ) as err:
        pickled = not_weights_only(err)
        if pickled:
            raise CheckpointError(f"{path}: {pickled}") from None
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(
            f"{path}: not a readable rllab3 file (truncated, corrupt or from "
            f"elsewhere): {first[:200]}"
        ) from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: unexpected content ({type(data).__name__})")
    if expected_format is not None and data.get("format") != expected_format:
        raise CheckpointError(
            f"{path}: format {data.get('format')!r}, expected {expected_format!r}"
        )
    return data


# ----------------------------------------------------------------------------- REINFORCE
def _checkpoint_path(rundir: rd.RunDir) -> Path:
    return rundir.checkpoint_dir / REINFORCE_CHECKPOINT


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


def _plain_rng(states: dict[str, Any]) -> dict[str, Any]:
    """RNG states as tensors and plain data (what ``weights_only`` loading accepts)."""
    import numpy as np
    import torch

    name, key, pos, has_gauss, cached = states["numpy"]
    return {
        **states,
        "numpy": {
            "name": name,
            "key": torch.from_numpy(np.asarray(key).copy()),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached": float(cached),
        },
    }


def _rng_from_plain(states: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    n = states["numpy"]
    legacy = (n["name"], n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"])
    python = states["python"]
    python = (python[0], tuple(python[1]), python[2])
    return {**states, "numpy": legacy, "python": python}


def save_reinforce_checkpoint(
    rundir: rd.RunDir,
    policy: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    critic: Any,
    state: Any,
    rng_states: dict[str, Any],
) -> None:
    import torch

    rundir.checkpoint_dir.mkdir(exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "policy": policy.state_dict(),
        "optimizer": optimizer.state_dict(),
        "critic": critic.state() if critic is not None else None,
        "train_state": {
            "episode": state.episode,
            "timesteps": state.timesteps,
            "wall_time_s": state.wall_time_s,
            "best_return": state.best_return,
            "best_episode": state.best_episode,
            "best_state": state.best_state,
            "recent_returns": list(state.recent_returns),
        },
        "rng": _plain_rng(rng_states),
    }
    path = _checkpoint_path(rundir)
    with rd.atomic_path(path) as tmp:
        torch.save(payload, tmp)
        _keep_previous(path, _previous_path(rundir))  # then the new one replaces it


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


def load_reinforce_checkpoint(rundir: rd.RunDir, state_cls: type) -> dict[str, Any] | None:
    """The last checkpoint of ``rundir`` (None if it has none), ready for the trainer.

    ``state_cls`` is the trainer's ``TrainState`` (passed in: this module sits below the
    algorithms and imports none of them).
    """
    path = _checkpoint_path(rundir)
    if not path.exists():
        return None
    data = safe_torch_load(path, expected_format=CHECKPOINT_FORMAT)
    try:
        ts = data["train_state"]
        state = state_cls(
            episode=int(ts["episode"]),
            timesteps=int(ts["timesteps"]),
            wall_time_s=float(ts["wall_time_s"]),
            best_return=float(ts["best_return"]),
            best_episode=int(ts["best_episode"]),
            best_state=ts["best_state"],
            recent_returns=deque(ts["recent_returns"], maxlen=100),
        )
        return {**data, "train_state": state, "rng": _rng_from_plain(data["rng"])}
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: checkpoint is incomplete ({err})") from None
