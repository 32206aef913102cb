"""Exact resume for SB3: what a checkpoint holds beside the model zip and the replay buffer.

SB3's zip holds the weights, the optimisers, ``_last_obs``, the episode-start flags, the
episode-info buffer and the step/update counters. A run continues exactly as the uninterrupted
one only if everything else the next step reads is the same as well (issue #32):

- the global RNGs SB3 samples from: Python's ``random``, numpy's legacy global state (action
  noise, ``sample()`` of spaces seeded by it) and torch's CPU generator (the policy's actions,
  the minibatch order, the replay buffer's samples);
- the model's ``action_space`` RNG (the random actions before ``learning_starts``);
- each training env's state, rebuilt by replaying the episode in progress
  (:class:`rllab3.envs.replay.EpisodeReplay`), checked against the saved observation;
- ``VecNormalize``'s running discounted returns and last raw observation (its statistics are
  saved beside the model zip), the state of Ornstein-Uhlenbeck action noise, and
  RecurrentPPO's LSTM states (which SB3's zip leaves out).

A checkpoint is taken where SB3's loop has nothing in flight: as a rollout starts
(:class:`rllab3.algorithms.sb3_callbacks.Checkpointer`); a stop request ends ``learn`` there too.
Everything is numbers: ``run_state.json`` and ``run_state.npz`` (read with
``allow_pickle=False``). :func:`not_exact` names what still only continues.
"""

from __future__ import annotations

import io
import random
from pathlib import Path
from typing import Any

import numpy as np

from rllab3 import rundir as rd
from rllab3.envs.replay import EpisodeReplay, generator, rng_state

RUN_STATE = "run_state.json"
RUN_ARRAYS = "run_state.npz"
FORMAT = "rllab3-sb3-run-state/1"


def not_exact(run: Any, model: Any) -> str | None:
    """Why resuming this run continues without being exact (None: it is exact)."""
    from rllab3.algorithms.sb3_callbacks import collects_rollouts
    from rllab3.algorithms.sb3_config import Backend, backend_of

    if backend_of(run.algo) is Backend.sbx:
        return "algo.backend=sbx (its JAX random keys are not restored yet)"
    if not collects_rollouts(model):
        return f"{type(model).__name__} trains outside SB3's rollout loop"
    if getattr(model, "use_sde", False):
        return "algo.use_sde=true (the exploration noise drawn as a rollout starts is not saved)"
    if run.env.frame_stack > 1:
        return "env.frame_stack (the stacked frames, and ALE's own RNG, are not saved)"
    return None


def _noises(model: Any) -> list[Any]:
    noise = getattr(model, "action_noise", None)
    return list(getattr(noise, "noises", [noise])) if noise is not None else []


def capture(model: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Everything of :mod:`this module's <rllab3.algorithms.sb3_resume>` list, as JSON values
    and arrays."""
    import torch

    version, keys, gauss = random.getstate()
    name, mt, pos, has_gauss, cached = np.random.get_state()
    state: dict[str, Any] = {
        "format": FORMAT,
        "python_random": [version, list(keys), gauss],
        "numpy_random": [name, int(pos), int(has_gauss), float(cached)],
        "action_space_rng": rng_state(model.action_space.np_random),
        "envs": [],
    }
    arrays = {"numpy_random_keys": mt, "torch_random": torch.get_rng_state().numpy()}
    for i, env in enumerate(model.get_env().unwrapped.envs):
        begun, arrays[f"env{i}_actions"] = env.snapshot()
        state["envs"].append(begun)
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        arrays["vecnormalize_returns"] = vec_normalize.returns
        arrays["vecnormalize_old_obs"] = vec_normalize.old_obs
    for i, noise in enumerate(_noises(model)):
        if hasattr(noise, "noise_prev"):
            arrays[f"action_noise{i}"] = noise.noise_prev
    lstm = getattr(model, "_last_lstm_states", None)  # RecurrentPPO (not in SB3's zip)
    if lstm is not None:
        for part in ("pi", "vf"):
            for j, tensor in enumerate(getattr(lstm, part)):
                arrays[f"lstm_{part}{j}"] = tensor.detach().cpu().numpy()
    return state, arrays


def save(model: Any, folder: Path) -> None:
    state, arrays = capture(model)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    rd.atomic_write_bytes(folder / RUN_ARRAYS, buffer.getvalue())
    rd.atomic_write_json(folder / RUN_STATE, state)


def load(folder: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
    """The run state saved in ``folder`` (None: a checkpoint of an rllab3 before it)."""
    if not (folder / RUN_STATE).exists():
        return None
    state = rd.read_json(folder / RUN_STATE)
    if state.get("format") != FORMAT:
        raise ValueError(f"{RUN_STATE}: format {state.get('format')!r}, expected {FORMAT!r}")
    with np.load(folder / RUN_ARRAYS, allow_pickle=False) as data:
        return state, {name: data[name] for name in data.files}


def resume(run: Any, model: Any, saved: tuple[dict[str, Any], dict] | None) -> str | None:
    """Put ``saved`` (of :func:`load`) into ``model``; None, or why this resume is not exact."""
    why = not_exact(run, model)
    if why is None and saved is None:
        why = "the checkpoint was written by an rllab3 without exact resume"
    return why if why is not None else restore(model, *saved)


def restore(model: Any, state: dict[str, Any], arrays: dict[str, np.ndarray]) -> str | None:
    """Put the run state into a model loaded from the same checkpoint (its env fresh); None,
    or why an env's replayed state differs from the checkpoint's (the RNGs are set anyway)."""
    import torch

    version, keys, gauss = state["python_random"]
    random.setstate((version, tuple(keys), gauss))
    name, pos, has_gauss, cached = state["numpy_random"]
    np.random.set_state((name, arrays["numpy_random_keys"], pos, has_gauss, cached))
    torch.set_rng_state(torch.from_numpy(arrays["torch_random"].copy()))
    model.action_space._np_random = generator(state["action_space_rng"])
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        vec_normalize.returns = arrays["vecnormalize_returns"].copy()
        vec_normalize.old_obs = arrays["vecnormalize_old_obs"].copy()
    for i, noise in enumerate(_noises(model)):
        if f"action_noise{i}" in arrays:
            noise.noise_prev = arrays[f"action_noise{i}"].copy()
    lstm = getattr(model, "_last_lstm_states", None)
    if lstm is not None:
        model._last_lstm_states = type(lstm)(
            *(
                tuple(
                    torch.from_numpy(arrays[f"lstm_{part}{j}"].copy())
                    for j in range(len(getattr(lstm, part)))
                )
                for part in ("pi", "vf")
            )
        )
    for i, env in enumerate(model.get_env().unwrapped.envs):
        if not isinstance(env, EpisodeReplay):
            return f"env {i} is not replayable (a run directory of an older rllab3)"
        obs = env.restore(state["envs"][i], arrays[f"env{i}_actions"])
        if not _same_obs(model, vec_normalize, i, obs):
            return (
                f"env {i}'s state, replayed from its episode's start, is not the checkpoint's "
                "(the env draws on an RNG of its own)"
            )
    return None


def _same_obs(model: Any, vec_normalize: Any, i: int, obs: Any) -> bool:
    """Is the replayed raw observation env ``i``'s saved one (``VecNormalize``'s raw
    observation where the run normalises, else the model's ``_last_obs``)?"""
    saved = vec_normalize.old_obs if vec_normalize is not None else model._last_obs
    if isinstance(saved, dict):
        return all(_equal(obs[key], saved[key][i]) for key in saved)
    return _equal(obs, saved[i])


def _equal(obs: Any, saved: np.ndarray) -> bool:
    return np.array_equal(np.asarray(obs, dtype=saved.dtype).reshape(saved.shape), saved)
