"""SB3 / sbx model zips and replay buffers, read without unpickling anything.

An SB3 zip stores its tensors as ``*.pth`` files, which SB3 reads with
``torch.load(weights_only=True)``, and its other attributes in the JSON member ``data``: plain
values as JSON, every other object as a base64 cloudpickle (``{":serialized:": ...}``). SB3's
``load`` unpickles those, so a crafted zip runs code. :func:`load_model` reads ``data`` as
JSON first and gives ``load`` a ``custom_objects`` entry for every serialised key, so no pickle
is ever opened:

* what the config determines (spaces, schedules, policy class and kwargs, buffer class,
  ``train_freq``, the action noise of ``algo.action_noise``, sbx's flax modules and target
  entropy) comes from a *reference* model that the caller builds from the run's validated
  config on a fresh env; ARS's ``weights`` (its policy's parameters as one vector) from the
  loaded parameters;
* what training changed lives in rllab3's own members of the zip (:func:`save_model` writes
  them next to SB3's, which ignores them): ``rllab3_state.json`` (episode-info buffers),
  ``rllab3_arrays.npz`` (last observations, ``allow_pickle=False``) and, for sbx, whose
  zip pickles the whole policy, ``rllab3_jax.msgpack`` (flax's msgpack state of every train
  state and PRNG key). A zip without them (plain SB3) still loads: the last observations and
  episode buffers are what SB3 itself drops on a reset; sbx's policy cannot, and is refused.

A serialised key that is in none of these lists is refused with one line naming the file and
the key. ``trust=True`` (``trust_pickles=true``, ``--trust``) prints a warning and uses SB3's
own loading instead, pickles included.

Replay buffers (:func:`save_replay_buffer`): ``replay_buffer.npz`` of the buffer's arrays (the
rows written so far) and ``replay_buffer.json`` (``pos``, ``full``, sizes), restored into the
fresh buffer of the loaded model; SB3's ``replay_buffer.pkl`` only with trust.
"""

from __future__ import annotations

import io
import json
import sys
import zipfile
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError, not_weights_only
from rllab3.config import TRUST_FLAGS
from rllab3.messages import first_line

STATE_MEMBER = "rllab3_state.json"
ARRAYS_MEMBER = "rllab3_arrays.npz"
JAX_MEMBER = "rllab3_jax.msgpack"
STATE_FORMAT = "rllab3-sb3-state/1"
REPLAY_ARRAYS = "replay_buffer.npz"
REPLAY_STATE = "replay_buffer.json"
REPLAY_PICKLE = "replay_buffer.pkl"  # SB3's own format (older rllab3 checkpoints)
REPLAY_FORMAT = "rllab3-replay-buffer/1"

# Serialised ``data`` keys whose value follows from the config (and the env's spaces).
FROM_CONFIG = (
    "policy_class",
    "policy_kwargs",
    "observation_space",
    "action_space",
    "lr_schedule",
    "learning_rate",  # a schedule (algo.learning_rate=lin_<x>); a number is plain JSON
    "clip_range",
    "clip_range_vf",
    "rollout_buffer_class",
    "replay_buffer_class",
    "train_freq",
    "target_entropy",
    "exploration_schedule",  # DQN
    "delta_std_schedule",  # ARS
    "clip_range_schedule",  # sbx's PPO
    "actor",  # sbx: flax modules (structure only; their parameters are in the train states)
    "qf",
    "vf",
    "ent_coef",
)
# Rebuilt from the config only where the config sets one (a fresh noise process: what SB3's
# own loading gives too once ``learn`` resets it); a pickled one with none configured is refused.
FROM_CONFIG_IF_SET = ("action_noise",)
# ARS's ``weights``: its policy's parameters as one vector (``load_from_vector`` keeps the two
# equal), so it is read back from the loaded parameters (:func:`load_model`).
FROM_PARAMETERS = ("weights",)
LAST_OBS = ("_last_obs", "_last_episode_starts", "_last_original_obs")
EPISODE_BUFFERS = ("ep_info_buffer", "ep_success_buffer")
JAX_STATE = ("policy", "ent_coef_state", "key")  # sbx: the trained parameters, PRNG keys
TRUST_HINT = f"load it only if you trust the file: {TRUST_FLAGS}"


def warn_trusted(path: Path) -> None:
    print(
        f"rllab3: warning: trusting {path}: loading it with SB3's own loader, which runs any "
        "code pickled in it",
        file=sys.stderr,
        flush=True,
    )


# ----------------------------------------------------------------------------- model zips
def save_model(model: BaseAlgorithm, path: Path) -> None:
    """``model.save(path)`` (SB3's format), plus rllab3's pickle-free members of the state."""
    model.save(path)
    buffers = {k: list(getattr(model, k)) for k in EPISODE_BUFFERS if getattr(model, k) is not None}
    state = {"format": STATE_FORMAT, "maxlen": model._stats_window_size, **buffers}
    arrays = {k: getattr(model, k) for k in LAST_OBS if isinstance(getattr(model, k), np.ndarray)}
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr(STATE_MEMBER, json.dumps(state, default=float))
        archive.writestr(ARRAYS_MEMBER, _npz_bytes(arrays))
        if _is_sbx(model):
            archive.writestr(JAX_MEMBER, _jax_state_bytes(model))


def load_model(
    cls: type,
    path: Path,
    build_reference: Callable[[], BaseAlgorithm],
    env: Any = None,
    trust: bool = False,
    force_reset: bool = True,
) -> BaseAlgorithm:
    """``cls.load(path)`` with every pickled entry of ``data`` rebuilt (see the module doc).

    ``build_reference()`` builds a fresh model from the run's config (not needed with trust);
    ``force_reset``: SB3's (False keeps the saved ``_last_obs``, for an exact resume).
    """
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file")
    try:
        if trust:
            warn_trusted(path)
            return cls.load(path, env=env, device="cpu", force_reset=force_reset)
        custom = custom_objects(path, build_reference())
        model = cls.load(
            path, env=env, device="cpu", custom_objects=custom, force_reset=force_reset
        )
        if set(custom) & set(FROM_PARAMETERS):
            from torch.nn.utils import parameters_to_vector

            model.weights = parameters_to_vector(model.policy.parameters()).detach()
        return model
    except CheckpointError:
        raise
    except Exception as err:  # SB3 raises many types for a bad zip; name the file
        pickled = not_weights_only(err)
        if pickled:  # a .pth member (SB3 reads them weights-only too)
            raise CheckpointError(f"{path}: a tensor member {pickled}") from None
        raise CheckpointError(
            f"{path}: not a readable SB3 model ({type(err).__name__}: {first_line(str(err))})"
        ) from None


def serialised_keys(path: Path) -> list[str]:
    """The keys of the zip's ``data`` JSON that hold a cloudpickle (read as JSON only)."""
    data = json.loads(_member(path, "data"))
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: its data member is not a JSON object")
    return [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]


def custom_objects(path: Path, reference: BaseAlgorithm) -> dict[str, Any]:
    """A replacement for every serialised key of ``path``; refuses a key rllab3 cannot supply.

    The values are ``reference``'s own objects (sbx: its policy, holding the saved state), so a
    reference serves one load.
    """
    keys = serialised_keys(path)
    state = _saved_state(path)
    arrays = _saved_arrays(path)
    jax_state = _saved_jax_state(path, reference) if set(keys) & set(JAX_STATE) else {}
    custom: dict[str, Any] = {}
    for key in keys:
        if _from_config(key, reference):
            custom[key] = getattr(reference, key)  # FROM_PARAMETERS: replaced after loading
        elif key in LAST_OBS:
            custom[key] = arrays.get(key)
        elif key in EPISODE_BUFFERS:
            saved = state.get(key)
            custom[key] = None if saved is None else deque(saved, maxlen=state.get("maxlen"))
        elif key in jax_state:
            custom[key] = jax_state[key]
        else:
            raise CheckpointError(
                f"{path}: data entry {key!r} is a pickle that rllab3 cannot rebuild "
                f"without running it; {TRUST_HINT}"
            )
    return custom


def _from_config(key: str, reference: BaseAlgorithm) -> bool:
    if key in FROM_CONFIG_IF_SET:
        return getattr(reference, key, None) is not None
    return key in (*FROM_CONFIG, *FROM_PARAMETERS) and hasattr(reference, key)


def _member(path: Path, name: str) -> bytes | None:
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.read(name) if name in archive.namelist() else None
    except (zipfile.BadZipFile, OSError) as err:
        raise CheckpointError(f"{path}: not a readable SB3 model zip ({err})") from None


def _saved_state(path: Path) -> dict[str, Any]:
    raw = _member(path, STATE_MEMBER)
    state = json.loads(raw) if raw is not None else {}
    if raw is not None and (not isinstance(state, dict) or state.get("format") != STATE_FORMAT):
        raise CheckpointError(f"{path}: {STATE_MEMBER} is not in format {STATE_FORMAT!r}")
    return state


def _saved_arrays(path: Path) -> dict[str, np.ndarray]:
    raw = _member(path, ARRAYS_MEMBER)
    if raw is None:
        return {}
    with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


# ----------------------------------------------------------------------------- sbx (JAX)
def _is_sbx(model: Any) -> bool:
    return type(model).__module__.split(".")[0] == "sbx"


def _jax_vars(obj: Any) -> dict[str, Any]:
    """The attributes of ``obj`` that hold JAX state: arrays (PRNG keys) and train states."""
    import jax
    from flax import struct

    return {k: v for k, v in vars(obj).items() if isinstance(v, jax.Array | struct.PyTreeNode)}


def _jax_tree(model: Any) -> dict[str, Any]:
    top = {k: v for k, v in _jax_vars(model).items() if k in JAX_STATE}
    return {"model": top, "policy": _jax_vars(model.policy)}


def _jax_state_bytes(model: Any) -> bytes:
    from flax import serialization

    return serialization.to_bytes(_jax_tree(model))


def _saved_jax_state(path: Path, reference: Any) -> dict[str, Any]:
    """sbx's policy, entropy train state and key: flax's msgpack state put into the reference."""
    raw = _member(path, JAX_MEMBER)
    if raw is None or not _is_sbx(reference):
        return {}
    import jax
    from flax import serialization

    try:
        tree = serialization.from_bytes(_jax_tree(reference), raw)
    except (ValueError, KeyError, TypeError) as err:
        raise CheckpointError(f"{path}: {JAX_MEMBER} does not fit this config ({err})") from None
    tree = jax.tree_util.tree_map(
        lambda v: jax.numpy.asarray(v) if isinstance(v, np.ndarray) else v, tree
    )
    policy = reference.policy
    for name, value in tree["policy"].items():
        setattr(policy, name, value)
    return {"policy": policy, **tree["model"]}


# ----------------------------------------------------------------------------- replay buffers
def save_replay_buffer(buffer: Any, folder: Path) -> None:
    """``replay_buffer.npz`` (the rows written so far of every array) and its JSON state.

    Rows past ``pos`` of a buffer that never wrapped are the zeros a fresh buffer holds; one
    row more is kept for ``optimize_memory_usage``, which stores the next observation there.
    """
    rows = buffer.buffer_size if buffer.full else min(buffer.pos + 1, buffer.buffer_size)
    arrays = {k: v[:rows] for k, v in vars(buffer).items() if isinstance(v, np.ndarray)}
    with rd.atomic_path(folder / REPLAY_ARRAYS) as tmp:
        np.savez(tmp, **arrays)
    state = {
        "format": REPLAY_FORMAT,
        "class": type(buffer).__name__,
        "pos": int(buffer.pos),
        "full": bool(buffer.full),
        "buffer_size": int(buffer.buffer_size),
        "n_envs": int(buffer.n_envs),
        "rows": rows,
    }
    rd.atomic_write_json(folder / REPLAY_STATE, state)


def load_replay_buffer(model: BaseAlgorithm, folder: Path, trust: bool = False) -> None:
    """Restore ``model.replay_buffer`` from a checkpoint folder (npz; SB3's pickle if trusted)."""
    if (folder / REPLAY_STATE).exists():
        _fill_replay_buffer(model.replay_buffer, folder)
    elif (folder / REPLAY_PICKLE).exists():
        if not trust:
            raise CheckpointError(
                f"{folder / REPLAY_PICKLE}: a pickled replay buffer (SB3's format) runs any "
                f"code in it when loaded; {TRUST_HINT}"
            )
        warn_trusted(folder / REPLAY_PICKLE)
        model.load_replay_buffer(folder / REPLAY_PICKLE)


def _fill_replay_buffer(buffer: Any, folder: Path) -> None:
    path = folder / REPLAY_ARRAYS
    try:
        state = rd.read_json(folder / REPLAY_STATE)
        expected = (REPLAY_FORMAT, type(buffer).__name__, buffer.buffer_size, buffer.n_envs)
        found = (state["format"], state["class"], state["buffer_size"], state["n_envs"])
        if found != expected:
            raise ValueError(f"{REPLAY_STATE} says {found}, this config needs {expected}")
        rows = int(state["rows"])
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        fresh = {k: v for k, v in vars(buffer).items() if isinstance(v, np.ndarray)}
        if set(arrays) != set(fresh):
            raise ValueError(f"arrays {sorted(arrays)}, expected {sorted(fresh)}")
        for name, array in arrays.items():
            target = fresh[name]
            if array.dtype != target.dtype or array.shape != (rows, *target.shape[1:]):
                raise ValueError(f"{name} is {array.dtype}{array.shape}, expected {target.dtype}")
            target[:rows] = array
        buffer.pos, buffer.full = int(state["pos"]), bool(state["full"])
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path}: not a replay buffer of this run ({err})") from None
