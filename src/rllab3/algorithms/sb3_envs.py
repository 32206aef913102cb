"""SB3's side of the ``env`` config: the training VecEnv, and ``VecNormalize``'s statistics
saved beside every model without pickles.

The training env is SB3's ``make_vec_env`` as rl-baselines3-zoo builds it: ``algo.n_envs``
envs, each the env of the config with SB3's ``Monitor`` beneath ``env.wrappers`` (so
``rewards.csv`` holds the env's own returns), then ``VecNormalize`` (``env.normalize``, with
the algorithm's ``gamma``) and ``VecFrameStack`` (``env.frame_stack``). Without either, one env
stays a plain ``Monitor``-wrapped env, as the lab trained.

``VecNormalize``'s statistics (observations' and returns' running mean, variance and count,
the clip values, ``gamma``, ``epsilon``) are written as JSON beside each model zip
(``best_model.vecnormalize.json`` beside ``best_model.zip``: the statistics when that model
was saved; the same in each checkpoint), floats written exactly (JSON's shortest round-trip
form of each float64). They are what the test, ``python -m rllab3.evaluate`` and model
selection normalise observations with, frozen (``training=False``) and with rewards left as
the env gives them (``norm_reward=False``), as rl-zoo's ``sync_envs_normalization`` and its
``enjoy.py`` do; resume restores them into the training env.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack, VecNormalize

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.envs import env_spaces, gym_wrappers, make_bare_env, make_env, vec_wrapped
from rllab3.envs.replay import EpisodeReplay
from rllab3.envs.wrappers import apply_wrappers

STATS_FORMAT = "rllab3-vecnormalize/1"
DEFAULT_GAMMA = 0.99  # VecNormalize's own, for an algorithm without a gamma
SETTINGS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")


# ----------------------------------------------------------------------------- the train env
def normalizes(env_cfg: Any) -> bool:
    return bool(env_cfg.normalize.obs or env_cfg.normalize.reward)


def make_train_env(env_cfg: Any, n_envs: int = 1, gamma: float = DEFAULT_GAMMA) -> Any:
    """The training env (the module's docstring): a ``Monitor``-wrapped env, or a VecEnv.
    Each env is an :class:`EpisodeReplay` outside everything (what exact resume replays)."""
    if n_envs == 1 and not vec_wrapped(env_cfg):
        return EpisodeReplay(make_env(env_cfg, beneath=Monitor))
    venv: VecEnv = make_vec_env(
        lambda: make_bare_env(env_cfg),
        n_envs=n_envs,
        vec_env_cls=DummyVecEnv,
        wrapper_class=lambda env: EpisodeReplay(apply_wrappers(env, gym_wrappers(env_cfg))),
    )
    if normalizes(env_cfg):
        n = env_cfg.normalize
        venv = VecNormalize(
            venv,
            norm_obs=n.obs,
            norm_reward=n.reward,
            clip_obs=n.clip_obs,
            clip_reward=n.clip_reward,
            gamma=gamma,
            epsilon=n.epsilon,
        )
    if env_cfg.frame_stack > 1:
        venv = VecFrameStack(venv, env_cfg.frame_stack)
    return venv


# ----------------------------------------------------------------------------- statistics
def stats_path(model_zip: Path) -> Path:
    """``best_model.zip`` -> ``best_model.vecnormalize.json`` (beside it)."""
    return model_zip.with_name(model_zip.stem + rd.NORMALIZATION_SUFFIX)


def _rms(rms: RunningMeanStd) -> dict[str, Any]:
    return {"mean": rms.mean.tolist(), "var": rms.var.tolist(), "count": float(rms.count)}


def normalization_stats(vec_normalize: VecNormalize) -> dict[str, Any]:
    """The statistics and settings of ``vec_normalize``, as plain JSON values (a copy)."""
    return {
        "format": STATS_FORMAT,
        **{name: getattr(vec_normalize, name) for name in SETTINGS},
        "obs_rms": _rms(vec_normalize.obs_rms),
        "ret_rms": _rms(vec_normalize.ret_rms),
    }


def save_normalization(model: Any, model_zip: Path) -> None:
    """The statistics of the model's training env beside ``model_zip`` (if it normalises)."""
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        rd.atomic_write_json(stats_path(model_zip), normalization_stats(vec_normalize))


def copy_model(source: Path, target: Path) -> None:
    """A model zip, and its statistics if it has any (a stale copy's removed)."""
    with rd.atomic_path(target) as tmp:
        shutil.copyfile(source, tmp)
    if stats_path(source).exists():
        with rd.atomic_path(stats_path(target)) as tmp:
            shutil.copyfile(stats_path(source), tmp)
    else:
        stats_path(target).unlink(missing_ok=True)


def load_normalization(model_zip: Path, obs_shape: tuple[int, ...]) -> dict[str, Any]:
    """The statistics saved beside ``model_zip``, checked (``CheckpointError`` naming the file):
    the format, the settings' types, arrays of the env's observation shape, finite floats."""
    path = stats_path(model_zip)
    try:
        stats = rd.read_json(path)
        if not isinstance(stats, dict) or stats.get("format") != STATS_FORMAT:
            raise ValueError(f"not {STATS_FORMAT}")
        for name, shape in (("obs_rms", obs_shape), ("ret_rms", ())):
            for part in ("mean", "var"):
                array = np.asarray(stats[name][part], dtype=np.float64)
                if array.shape != shape or not np.isfinite(array).all():
                    raise ValueError(f"{name}.{part} is not {len(shape)}-d finite of {shape}")
            float(stats[name]["count"])
        for name in SETTINGS:
            if not isinstance(stats[name], bool | float | int):
                raise ValueError(f"{name} is {stats[name]!r}")
    except FileNotFoundError:
        raise CheckpointError(
            f"{path}: missing; the model {model_zip.name} was trained with env.normalize and "
            "is tested with the statistics saved beside it"
        ) from None
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: not VecNormalize statistics of this run ({err})") from None
    return stats


def set_normalization(vec_normalize: VecNormalize, stats: dict[str, Any]) -> None:
    """Put saved statistics (:func:`load_normalization`) into ``vec_normalize``, exactly."""
    for name in ("obs_rms", "ret_rms"):
        rms = getattr(vec_normalize, name)
        rms.mean = np.asarray(stats[name]["mean"], dtype=np.float64)
        rms.var = np.asarray(stats[name]["var"], dtype=np.float64)
        rms.count = float(stats[name]["count"])


def obs_shape(env_cfg: Any) -> tuple[int, ...]:
    """The shape of one env's observations (``env.wrappers`` applied, not stacked yet)."""
    return tuple(env_spaces(env_cfg)[0].shape)


def restore_normalization(model: Any, model_zip: Path, env_cfg: Any) -> None:
    """Resume: the training env's statistics as the checkpoint's model saw them."""
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        set_normalization(vec_normalize, load_normalization(model_zip, obs_shape(env_cfg)))


# ----------------------------------------------------------------------------- the test's side
@dataclass(frozen=True)
class VecObservation:
    """What a model's observations go through besides the env: ``VecNormalize`` with frozen
    statistics (None: no normalisation) and ``VecFrameStack`` (1: none)."""

    stats: dict[str, Any] | None
    frame_stack: int

    def wrap(self, venv: VecEnv) -> VecEnv:
        """``venv`` (the test's vector env of one) inside the training's VecEnv wrappers."""
        if self.stats is not None:
            s = self.stats
            venv = VecNormalize(
                venv,
                training=False,
                norm_obs=s["norm_obs"],
                norm_reward=False,  # the test's return is the env's own reward
                clip_obs=s["clip_obs"],
                clip_reward=s["clip_reward"],
                gamma=s["gamma"],
                epsilon=s["epsilon"],
            )
            set_normalization(venv, s)
        if self.frame_stack > 1:
            venv = VecFrameStack(venv, self.frame_stack)
        return venv


def frozen_observation(model: Any, env_cfg: Any) -> VecObservation | None:
    """The training env's VecEnv wrappers for a test of ``model`` now, its statistics frozen
    at this moment (model selection: rl-zoo's ``sync_envs_normalization``)."""
    if not vec_wrapped(env_cfg):
        return None
    vec_normalize = model.get_vec_normalize_env()
    stats = normalization_stats(vec_normalize) if vec_normalize is not None else None
    return VecObservation(stats, env_cfg.frame_stack)


def saved_observation(env_cfg: Any, model_zip: Path) -> VecObservation | None:
    """The VecEnv wrappers of a saved model's test, with the statistics saved beside it."""
    if not vec_wrapped(env_cfg):
        return None
    stats = load_normalization(model_zip, obs_shape(env_cfg)) if normalizes(env_cfg) else None
    return VecObservation(stats, env_cfg.frame_stack)
