"""Environments: the lab's continuous CartPole and the `env` config group's factory.

An ``env`` config (``conf/env/*.yaml``) names a gymnasium id, its constructor's ``kwargs``, the
time limit (``max_episode_steps``; null: the id's registered limit) and how the limit ends an
episode (``time_limit_terminal``), the gymnasium wrappers around it (``wrappers``:
:mod:`rllab3.envs.wrappers`) and SB3's VecEnv wrappers (``normalize``, ``frame_stack``: built by
:mod:`rllab3.algorithms.sb3`). Everything else (discrete or continuous, the shapes, the return
threshold) is read from the env's own spaces and spec, never from its preset name.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym

from rllab3.envs import masked
from rllab3.envs.cartpole import ContinuousCartPoleEnv
from rllab3.envs.wrappers import apply_wrappers
from rllab3.extras import needs_extra

ENV_ID = "ContinuousCartPole-v0"
LAB_IDS = (ENV_ID, f"rllab3:{ENV_ID}")
# CartPoles: +1 per step, so the time limit is the best possible return (not the spec's
# reward_threshold, which is CartPole-v1's 475 "solved" mark).
CARTPOLE_IDS = (*LAB_IDS, "CartPole-v1", "CartPole-v0")
# gymnasium's compatibility envs (shimmy): they make another library's env by its name,
# ``env.kwargs.env_id``, which may be ``module:EnvId`` too.
MAKES_BY_NAME = ("GymV21Environment-v0", "GymV26Environment-v0")
ALE_PREFIX = "ALE/"  # ale-py's Atari games (the atari extra), registered when one is used


def register_envs() -> None:
    """Register ``ContinuousCartPole-v0`` (lab semantics: the 500-step limit is terminal) and
    ``MaskedChoice-v0`` (an env with action masks, for ``algo=maskable_ppo``)."""
    masked.register()
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="rllab3.envs.cartpole:ContinuousCartPoleEnv",
            kwargs={"max_episode_steps": 500, "time_limit_terminal": True},
            reward_threshold=500.0,
        )


class TimeLimitTerminal(gym.Wrapper):
    """At the time limit, ``terminated=True, truncated=False``: the lab's reading of a limit
    (no bootstrapping past it), for any gymnasium env (``env.time_limit_terminal=true``)."""

    def __init__(self, env: gym.Env, max_episode_steps: int) -> None:
        super().__init__(env)
        self.max_episode_steps = max_episode_steps
        self.elapsed_steps = 0

    def reset(self, **kwargs: Any) -> Any:
        self.elapsed_steps = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.elapsed_steps += 1
        if truncated and not terminated and self.elapsed_steps >= self.max_episode_steps:
            terminated, truncated = True, False
        return obs, reward, terminated, truncated, info


def is_lab_cartpole(env_cfg: Any) -> bool:
    """The lab's ContinuousCartPole-v0 (built directly; without wrappers, tested batched)."""
    return str(env_cfg.id) in LAB_IDS


def code_names(env_cfg: Any) -> list[tuple[str, str]]:
    """``(key, name)`` for each name in an ``env`` config (a plain mapping, e.g. a run
    directory's, not yet validated) that making the env would import as Python code: the
    ``module`` of ``env.id: module:EnvId`` (rllab3's own aside), and the env a compatibility
    env makes by name. A registered id without a module names code already installed."""
    if not isinstance(env_cfg, Mapping) or not isinstance(env_cfg.get("id"), str):
        return []
    env_id, found = env_cfg["id"], []
    module, _, name = env_id.rpartition(":")
    if module and env_id not in LAB_IDS:
        found.append(("env.id", env_id))
    kwargs = env_cfg.get("kwargs")
    if name in MAKES_BY_NAME and isinstance(kwargs, Mapping) and "env_id" in kwargs:
        found.append(("env.kwargs.env_id", str(kwargs["env_id"])))
    return found


def registered_spec(env_id: str) -> gym.envs.registration.EnvSpec | None:
    """The spec of ``env_id`` if it is registered in this process, importing nothing (for
    readers of run directories: a ``module:`` is never imported to find it)."""
    return gym.registry.get(str(env_id).rpartition(":")[2])


def register_family(env_id: str) -> None:
    """An ``ALE/<Game>-v5`` id: ale-py's envs registered with gymnasium, only when one is used
    (``DependencyNotInstalled`` naming the atari extra if ale-py is not installed)."""
    if not str(env_id).startswith(ALE_PREFIX) or env_id in gym.registry:
        return
    try:
        import ale_py
    except ImportError:
        raise gym.error.DependencyNotInstalled(
            needs_extra(f"{env_id} (ale-py, the Atari games)", "atari")
        ) from None
    gym.register_envs(ale_py)
    ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)  # no banner on every start


def find_spec(env_id: str) -> gym.envs.registration.EnvSpec:
    """The registered spec of ``env_id``, importing ``module`` first for ``"module:EnvId"``
    (as ``gymnasium.make`` does). Raises gymnasium's errors or ModuleNotFoundError."""
    module, _, name = env_id.rpartition(":")
    if module:
        importlib.import_module(module)
    register_family(name)
    return gym.spec(name)


def gym_wrappers(env_cfg: Any) -> list[Any]:
    """The config's ``env.wrappers`` (gymnasium wrappers around every env it makes)."""
    return list(getattr(env_cfg, "wrappers", None) or [])


def vec_wrapped(env_cfg: Any) -> bool:
    """Whether the config asks for SB3's VecEnv wrappers: ``env.normalize`` (observations or
    rewards) or ``env.frame_stack`` > 1."""
    normalize = getattr(env_cfg, "normalize", None)
    on = normalize is not None and (normalize.obs or normalize.reward)
    return bool(on) or getattr(env_cfg, "frame_stack", 1) > 1


def is_wrapped(env_cfg: Any) -> bool:
    """Any wrapper of the config's: the env is not the bare one its id makes."""
    return bool(gym_wrappers(env_cfg)) or vec_wrapped(env_cfg)


def is_bare_lab_cartpole(env_cfg: Any) -> bool:
    """The lab's CartPole without wrappers: its fast paths (float actions, the batched test,
    the compiled backend's batched episodes) step its dynamics directly."""
    return is_lab_cartpole(env_cfg) and not is_wrapped(env_cfg)


def make_env(
    env_cfg: Any,
    render_mode: str | None = None,
    beneath: Callable[[gym.Env], gym.Env] | None = None,
) -> gym.Env:
    """Build the env an ``env`` config describes (``conf/env/*.yaml``).

    ``ContinuousCartPole-v0`` is constructed directly (no gymnasium wrappers, so the trainer's
    hot loop pays for nothing it does not use); any other id is ``gymnasium.make(id, **kwargs)``
    with the config's limit, and :class:`TimeLimitTerminal` if the limit is terminal. Then
    ``beneath`` (SB3's ``Monitor``, the test's episode recorder: they see the env's own rewards
    and episodes) and ``env.wrappers`` around it, in order (:mod:`rllab3.envs.wrappers`).
    """
    env = make_bare_env(env_cfg, render_mode)
    if beneath is not None:
        env = beneath(env)
    wrappers = gym_wrappers(env_cfg)
    return apply_wrappers(env, wrappers) if wrappers else env


def make_bare_env(env_cfg: Any, render_mode: str | None = None) -> gym.Env:
    """The env of the id, its kwargs and its time limit, without ``env.wrappers``."""
    kwargs = dict(env_cfg.kwargs or {})
    steps = env_cfg.max_episode_steps
    if is_lab_cartpole(env_cfg):
        return ContinuousCartPoleEnv(
            max_episode_steps=int(steps) if steps is not None else 500,
            time_limit_terminal=bool(env_cfg.time_limit_terminal),
            render_mode=render_mode,
            **kwargs,
        )
    register_family(str(env_cfg.id))
    env = gym.make(
        str(env_cfg.id),
        max_episode_steps=int(steps) if steps is not None else None,
        render_mode=render_mode,
        **kwargs,
    )
    if env_cfg.time_limit_terminal:
        limit = env.spec.max_episode_steps if env.spec is not None else None
        if limit is None:
            env.close()
            raise ValueError(f"{env_cfg.id} has no time limit; set env.max_episode_steps")
        env = TimeLimitTerminal(env, int(limit))
    return env


def env_spaces(env_cfg: Any) -> tuple[gym.Space, gym.Space]:
    """The observation and action spaces of the env ``env_cfg`` describes (made once, closed)."""
    env = make_env(env_cfg)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def return_reference(env_id: str, max_episode_steps: Any) -> tuple[float, str] | None:
    """A known return to draw as a line: a CartPole's optimum (its time limit, +1 per step),
    else the spec's ``reward_threshold``; None if neither is known (or the id is not
    registered). Reads the registry only: the report never imports a run's ``module:``."""
    spec = registered_spec(env_id)
    if str(env_id) in CARTPOLE_IDS:
        steps = max_episode_steps or (spec.max_episode_steps if spec else None) or 500
        return float(steps), f"optimum ({int(steps)} steps)"
    threshold = spec.reward_threshold if spec is not None else None
    if threshold is None or not math.isfinite(float(threshold)):
        return None
    return float(threshold), f"reward threshold ({float(threshold):g})"


def is_discrete(env: gym.Env) -> bool:
    return isinstance(env.action_space, gym.spaces.Discrete)


__all__ = [
    "CARTPOLE_IDS",
    "ENV_ID",
    "ContinuousCartPoleEnv",
    "TimeLimitTerminal",
    "code_names",
    "env_spaces",
    "find_spec",
    "gym_wrappers",
    "is_bare_lab_cartpole",
    "is_discrete",
    "is_lab_cartpole",
    "is_wrapped",
    "make_bare_env",
    "make_env",
    "register_envs",
    "register_family",
    "registered_spec",
    "return_reference",
    "vec_wrapped",
]
