"""The test phase: deterministic episodes of a trained policy.

``evaluate_policy`` runs ``n`` test episodes of ``act(obs_batch) -> actions`` on the env that
an ``env`` config describes. For the continuous CartPole all episodes are stepped together as
one batch: one policy forward per time step for every live episode, and the dynamics
vectorised in numpy (``envs.cartpole.cartpole_dynamics``). Initial states are drawn exactly as
``n`` sequential ``reset()`` calls of an env seeded with ``seed`` would draw them, so the batched
returns equal the sequential ones (``evaluate_sequential``, kept as the reference and for every
other env; a test checks the two agree). Actions go to an env as its action space takes them:
an int for ``Discrete``, a float32 array of the space's shape for ``Box``. ``stopping`` (the
Runner's stop flag) is asked before every episode (and every batched step): a stop request
ends the test with :class:`TestStopped`. An actor with a ``begin_episode(env)`` method (an LSTM
state to reset, action masks to read from the env: ``rllab3.algorithms.contrib``) is told each
episode's start and env, and always runs sequentially.

A config with wrappers (``env.wrappers``, and SB3's ``env.normalize``, ``env.frame_stack``,
which a :class:`VecObserved` policy brings) is tested on SB3's vector env of one
(:func:`evaluate_vec`): its returns are the env's own rewards over whole episodes, recorded
beneath the wrappers, as SB3's ``Monitor`` records training's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from rllab3.envs import is_bare_lab_cartpole, is_wrapped, make_env
from rllab3.envs.cartpole import MAX_FORCE, RESET_BOUND, cartpole_dynamics, is_failure

Actor = Callable[[np.ndarray], np.ndarray]
EPISODE_KEY = "rllab3_episode"  # the info key of EpisodeRecorder's (return, length)


@dataclass(frozen=True)
class VecObserved:
    """A policy whose observations come through SB3's VecEnv wrappers (``env.normalize``,
    ``env.frame_stack``): ``wrap(venv)`` puts them around the test's vector env of one."""

    act: Actor
    wrap: Callable[[Any], Any]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)


class EpisodeRecorder(gym.Wrapper):
    """Beneath ``env.wrappers`` in the test: the env's own return and length of each whole
    episode, in ``info[EPISODE_KEY]`` at its end, whatever the wrappers above make of rewards
    and episode ends (Atari's clipped rewards, its life lost as a training episode's end)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.total, self.steps = 0.0, 0

    def reset(self, **kwargs: Any) -> Any:
        self.total, self.steps = 0.0, 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.total += float(reward)
        self.steps += 1
        if terminated or truncated:
            info = {**info, EPISODE_KEY: (self.total, self.steps)}
        return obs, reward, terminated, truncated, info


class TestStopped(Exception):
    """A stop was requested during the test: its episodes are not all run."""

    __test__ = False  # not a pytest class


def _never() -> bool:
    return False


def action_converter(space: spaces.Space) -> Callable[[Any], Any]:
    """``policy action -> env action``: an int for ``Discrete``, a float32 array of the space's
    shape (and dtype) for ``Box``."""
    if isinstance(space, spaces.Discrete):
        return lambda action: int(np.asarray(action).reshape(-1)[0])
    if isinstance(space, spaces.Box):
        shape, dtype = space.shape, space.dtype
        return lambda action: np.asarray(action, dtype=dtype).reshape(shape)
    raise ValueError(f"rllab3 acts in Discrete and Box action spaces only, not {space}")


def begin_episode(act: Actor, env: Any) -> None:
    """Tell an actor that keeps state across an episode (``begin_episode``) that one starts."""
    begin = getattr(act, "begin_episode", None)
    if begin is not None:
        begin(env)


def evaluate_sequential(
    act: Actor, env_cfg: Any, episodes: int, seed: int, stopping: Callable[[], bool] = _never
) -> tuple[np.ndarray, np.ndarray]:
    """One env, one episode after another (the reference implementation)."""
    env = make_env(env_cfg)
    to_env = action_converter(env.action_space)
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    obs, _ = env.reset(seed=seed)
    for i in range(episodes):
        if stopping():
            env.close()
            raise TestStopped
        if i:
            obs, _ = env.reset()
        begin_episode(act, env)
        done, total, n = False, 0.0, 0
        while not done:
            action = np.asarray(act(obs[None]))[0]
            obs, reward, terminated, truncated, _ = env.step(to_env(action))
            total += float(reward)
            n += 1
            done = terminated or truncated
        returns[i], lengths[i] = total, n
    env.close()
    return returns, lengths


def evaluate_batched_cartpole(
    act: Actor, max_steps: int, episodes: int, seed: int, stopping: Callable[[], bool] = _never
) -> tuple[np.ndarray, np.ndarray]:
    """All test episodes of the continuous CartPole stepped together."""
    # gymnasium seeds an env's np_random exactly like this, and each reset() draws 4 uniforms.
    rng, _ = seeding.np_random(seed)
    state = np.stack([rng.uniform(-RESET_BOUND, RESET_BOUND, size=(4,)) for _ in range(episodes)])
    lengths = np.zeros(episodes, dtype=np.int64)
    alive = np.arange(episodes)
    for _ in range(max_steps):
        if alive.size == 0:
            break
        if stopping():
            raise TestStopped
        s = state[alive]
        action = np.asarray(act(s.astype(np.float32)), dtype=np.float64).reshape(len(alive), -1)
        force = np.clip(action[:, 0], -MAX_FORCE, MAX_FORCE)
        s = cartpole_dynamics(s, force)
        state[alive] = s
        lengths[alive] += 1
        alive = alive[~is_failure(s)]
    return lengths.astype(np.float64), lengths  # +1 per step: return = length


def make_test_vec_env(act: Actor, env_cfg: Any, render_mode: str | None = None) -> Any:
    """The env a wrapped config's test runs on: SB3's ``DummyVecEnv`` of one env, with
    :class:`EpisodeRecorder` beneath ``env.wrappers``, inside a :class:`VecObserved` policy's
    VecEnv wrappers."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: make_env(env_cfg, render_mode, beneath=EpisodeRecorder)])
    return act.wrap(venv) if isinstance(act, VecObserved) else venv


def first_observation(act: Actor, env_cfg: Any) -> np.ndarray:
    """A batch of one first observation, as the test gives it to ``act``."""
    if not (is_wrapped(env_cfg) or isinstance(act, VecObserved)):
        env = make_env(env_cfg)
        obs, _ = env.reset(seed=0)
        env.close()
        return obs[None]
    venv = make_test_vec_env(act, env_cfg)
    venv.seed(0)
    obs = venv.reset()
    venv.close()
    return obs


def evaluate_vec(
    act: Actor, env_cfg: Any, episodes: int, seed: int, stopping: Callable[[], bool] = _never
) -> tuple[np.ndarray, np.ndarray]:
    """A wrapped config's test: :func:`make_test_vec_env`, seeded with ``seed`` at its first reset
    (as :func:`evaluate_sequential`), episodes and returns as :class:`EpisodeRecorder` counts
    them (the env's own)."""
    venv = make_test_vec_env(act, env_cfg)
    to_env = action_converter(venv.action_space)
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    venv.seed(seed)
    obs, done = venv.reset(), 0
    try:
        while done < episodes:
            if stopping():
                raise TestStopped
            action = np.asarray(act(obs))[0]
            obs, _, _, infos = venv.step([to_env(action)])
            if EPISODE_KEY in infos[0]:
                returns[done], lengths[done] = infos[0][EPISODE_KEY]
                done += 1
    finally:
        venv.close()
    return returns, lengths


def evaluate_policy(
    act: Actor, env_cfg: Any, episodes: int, seed: int, stopping: Callable[[], bool] = _never
) -> tuple[np.ndarray, np.ndarray]:
    """Returns and lengths of ``episodes`` deterministic test episodes (raises
    :class:`TestStopped` if ``stopping()`` says so first)."""
    if is_wrapped(env_cfg) or isinstance(act, VecObserved):
        return evaluate_vec(act, env_cfg, episodes, seed, stopping)
    if is_bare_lab_cartpole(env_cfg) and not env_cfg.kwargs and not hasattr(act, "begin_episode"):
        steps = env_cfg.max_episode_steps
        return evaluate_batched_cartpole(act, int(steps or 500), episodes, seed, stopping)
    return evaluate_sequential(act, env_cfg, episodes, seed, stopping)


def test_summary(
    results: dict[str, tuple[np.ndarray, np.ndarray]], selected: str
) -> dict[str, Any]:
    """The summary.json fields of a run's test: the selected model's, and every model's."""
    returns = results[selected][0]
    return {
        "selected_model": selected,
        "eval_episodes": len(returns),
        "eval_return_mean": float(np.mean(returns)),
        "eval_return_std": float(np.std(returns)),
        "eval_by_model": {
            k: {"return_mean": float(np.mean(r)), "return_std": float(np.std(r))}
            for k, (r, _) in results.items()
        },
    }
