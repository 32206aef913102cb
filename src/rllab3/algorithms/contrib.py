"""What two sb3-contrib algorithms need at test time beyond :mod:`.sb3`'s plain ``predict``.

Every sb3-contrib algorithm is built, trained, checkpointed and loaded as the SB3 ones are
(:mod:`.sb3`); two act on more than the observation:

* ``MaskablePPO`` chooses only among the actions the env's ``action_masks()`` allows. The env
  must have the method (:func:`check_env`, before anything is written), and every test and
  selection episode passes the masks, as sb3-contrib's own ``evaluate_policy`` does
  (:class:`MaskedActor`, ``get_action_masks``).
* ``RecurrentPPO``'s LSTM carries a state through an episode: :class:`RecurrentActor` keeps it
  and marks each episode's first step, as SB3's ``evaluate_policy`` does for it.

Both are actors with ``begin_episode(env)`` (:mod:`rllab3.evaluation`), so they are stepped one
episode after another on the env that gives them their masks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sb3_contrib import MaskablePPO, RecurrentPPO
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from stable_baselines3.common.base_class import BaseAlgorithm

from rllab3.config import ConfigError
from rllab3.envs import is_wrapped, make_env


class RecurrentActor:
    """RecurrentPPO's deterministic policy over an episode: its LSTM state, reset at each
    episode's first step (``episode_start``)."""

    def __init__(self, model: BaseAlgorithm) -> None:
        self.model = model
        self.begin_episode(None)

    def begin_episode(self, env: Any) -> None:
        self.state: Any = None
        self.episode_start = np.ones(1, dtype=bool)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        actions, self.state = self.model.predict(
            obs, state=self.state, episode_start=self.episode_start, deterministic=True
        )
        self.episode_start = np.zeros(len(obs), dtype=bool)
        return actions


class MaskedActor:
    """MaskablePPO's deterministic policy among the actions the episode's env allows now (no
    env yet, e.g. a shape check: unmasked)."""

    def __init__(self, model: BaseAlgorithm) -> None:
        self.model = model
        self.env: Any = None

    def begin_episode(self, env: Any) -> None:
        self.env = env

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        masks = None if self.env is None else get_action_masks(self.env)
        return self.model.predict(obs, deterministic=True, action_masks=masks)[0]


def contrib_actor(model: BaseAlgorithm) -> RecurrentActor | MaskedActor | None:
    """The actor of an sb3-contrib model that needs more than ``predict(obs)`` (None: plain)."""
    if isinstance(model, RecurrentPPO):
        return RecurrentActor(model)
    if isinstance(model, MaskablePPO):
        return MaskedActor(model)
    return None


def check_env(cls: type, env_cfg: Any) -> None:
    """What the class needs of the env beyond its action space (``ConfigError``, one line):
    MaskablePPO, an ``action_masks()`` method; MaskablePPO and RecurrentPPO, no wrappers (their
    actors are stepped episode by episode on the bare env, not on SB3's wrapped VecEnv)."""
    if issubclass(cls, (MaskablePPO, RecurrentPPO)) and is_wrapped(env_cfg):
        name = "maskable_ppo" if issubclass(cls, MaskablePPO) else "recurrent_ppo"
        raise ConfigError(
            "env",
            f"algo={name} runs on the env without wrappers: set env.wrappers=[], "
            "env.normalize.obs=false, env.normalize.reward=false, env.frame_stack=1",
        )
    if not issubclass(cls, MaskablePPO):
        return
    env = make_env(env_cfg)
    try:
        masked = is_masking_supported(env)
    finally:
        env.close()
    if not masked:
        raise ConfigError(
            "env",
            f"algo=maskable_ppo needs an env with action_masks() (sb3-contrib's "
            f"get_action_masks); env={env_cfg.name} ({env_cfg.id}) has none (use "
            "env=masked_choice, or an env that defines it)",
        )
