"""``MaskedChoice-v0``: a small env with action masks, for sb3-contrib's MaskablePPO.

sb3-contrib's own test env (``sb3_contrib.common.envs.InvalidActionEnvDiscrete``) observes a
``Discrete`` state and is registered nowhere; this is the same task with a ``Box``
observation, which rllab3 trains on: each step shows one of ``n`` choices (one-hot), choosing
it earns 1. ``action_masks()`` allows ``n - n_invalid`` of the ``n`` actions, the shown one
always among them; a masked action earns -1 (an agent that respects the masks never loses a
point). Registered with a 20-step limit (truncation), so a return is at most 20.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

ENV_ID = "MaskedChoice-v0"
MAX_EPISODE_STEPS = 20


class MaskedChoiceEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, n: int = 5, n_invalid: int = 2, render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"MaskedChoice-v0 does not render (render_mode={render_mode!r})")
        if not 0 <= n_invalid < n:
            raise ValueError(f"n_invalid must be in [0, n), got n={n}, n_invalid={n_invalid}")
        self.n, self.n_invalid = n, n_invalid
        self.observation_space = spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float32)
        self.action_space = spaces.Discrete(n)
        self._choice = 0
        self._mask = np.ones(n, dtype=bool)

    def _draw(self) -> np.ndarray:
        self._choice = int(self.np_random.integers(self.n))
        others = [a for a in range(self.n) if a != self._choice]
        self._mask = np.ones(self.n, dtype=bool)
        self._mask[self.np_random.choice(others, size=self.n_invalid, replace=False)] = False
        obs = np.zeros(self.n, dtype=np.float32)
        obs[self._choice] = 1.0
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._draw(), {}

    def step(self, action: Any):
        action = int(action)
        reward = 1.0 if action == self._choice else (0.0 if self._mask[action] else -1.0)
        return self._draw(), reward, False, False, {}

    def action_masks(self) -> np.ndarray:
        """The actions allowed now (True: allowed), as sb3-contrib's ``get_action_masks`` asks."""
        return self._mask.copy()


def register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="rllab3.envs.masked:MaskedChoiceEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            reward_threshold=float(MAX_EPISODE_STEPS),
        )
