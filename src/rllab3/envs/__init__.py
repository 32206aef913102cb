"""Environments: the lab's continuous CartPole and the `env` config group's factory."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from rllab3.envs.cartpole import ContinuousCartPoleEnv

ENV_ID = "ContinuousCartPole-v0"


def register_envs() -> None:
    """Register ``ContinuousCartPole-v0`` (lab semantics: the 500-step limit is terminal)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="rllab3.envs.cartpole:ContinuousCartPoleEnv",
            kwargs={"max_episode_steps": 500, "time_limit_terminal": True},
            reward_threshold=500.0,
        )


def make_env(env_cfg: Any, render_mode: str | None = None) -> gym.Env:
    """Build the env an ``env`` config describes (``conf/env/*.yaml``).

    ``continuous_cartpole`` is constructed directly (no gymnasium wrappers, so the trainer's hot
    loop pays for nothing it does not use); ``cartpole`` is gymnasium's discrete CartPole-v1.
    """
    name = env_cfg.name
    if name == "continuous_cartpole":
        return ContinuousCartPoleEnv(
            max_episode_steps=int(env_cfg.max_episode_steps),
            time_limit_terminal=bool(env_cfg.time_limit_terminal),
            render_mode=render_mode,
        )
    if name == "cartpole":
        return gym.make(
            "CartPole-v1", max_episode_steps=int(env_cfg.max_episode_steps), render_mode=render_mode
        )
    raise ValueError(f"unknown env {name!r}")


def is_discrete(env: gym.Env) -> bool:
    return isinstance(env.action_space, gym.spaces.Discrete)


__all__ = ["ENV_ID", "ContinuousCartPoleEnv", "is_discrete", "make_env", "register_envs"]
