"""An env whose exact state can be saved without pickling it: :class:`EpisodeReplay`.

A gymnasium env's state (a MuJoCo simulation, a Box2D world, a wrapper's counters) has no
general pickle-free form, but a gymnasium env is deterministic given its RNG: the state after
``reset`` and ``k`` actions is a function of the RNG's state at that ``reset``, its seed and
the ``k`` actions. So the wrapper keeps exactly that for the current episode (a numbers-only
snapshot: the RNG's state as JSON, the actions as an array), and rebuilds the state in a fresh
env by resetting it the same way and stepping it through the same actions (at most one
episode's steps). :func:`restore` returns the observation the replay ends on, so the caller
can check it against the one it saved; an env that is not deterministic in this sense (one
with an RNG of its own beside gymnasium's ``np_random``, e.g. ALE's) fails that check.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A numpy Generator's state: plain JSON values (its bit generator's state dict)."""
    return rng.bit_generator.state


def generator(state: dict[str, Any]) -> np.random.Generator:
    """A numpy Generator in ``state`` (of :func:`rng_state`)."""
    bit_generator = getattr(np.random, state["bit_generator"])()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


class EpisodeReplay(gym.Wrapper):
    """Passes everything through; keeps how the current episode began and its actions."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._seed: int | None = None
        self._rng: dict[str, Any] | None = None
        self._actions: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._seed = seed
        self._rng = None if seed is not None else rng_state(self.env.unwrapped.np_random)
        self._actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any):
        self._actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def snapshot(self) -> tuple[dict[str, Any], np.ndarray]:
        """How the current episode began (JSON values) and its actions (one array)."""
        space = self.env.action_space
        actions = (
            np.stack(self._actions)
            if self._actions
            else np.empty((0, *space.shape), dtype=space.dtype)
        )
        return {"seed": self._seed, "rng": self._rng, "steps": len(self._actions)}, actions

    def restore(self, begun: dict[str, Any], actions: np.ndarray) -> Any:
        """This (fresh) env in the snapshot's state; the observation it ends on."""
        if begun["rng"] is not None:
            self.env.unwrapped.np_random = generator(begun["rng"])
        obs, _ = self.reset(seed=begun["seed"])
        for action in actions:
            obs, *_ = self.step(action)
        return obs
