"""A tiny env for tests, registered on import: ``env.id=rllab3_test_envs:PlaneReach-v0``.

A point in the plane pushed by a 2-dim Box action towards the origin; the observation is a
(2, 2) array (position and velocity), so REINFORCE's flattening and vector actions both show.
Rewards are the negative distance to the origin (returns < 0).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

ENV_ID = "PlaneReach-v0"


class PlaneReachEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, friction: float = 0.5, render_mode: str | None = None) -> None:
        self.friction = friction
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(2, 2), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._state = np.zeros((2, 2))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._state = np.stack([self.np_random.uniform(-1, 1, size=2), np.zeros(2)])
        return self._state.astype(np.float32), {}

    def step(self, action):
        force = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        pos, vel = self._state
        vel = (1 - self.friction) * vel + 0.1 * force
        pos = np.clip(pos + vel, -10.0, 10.0)
        self._state = np.stack([pos, vel])
        reward = -float(np.linalg.norm(pos))
        return self._state.astype(np.float32), reward, False, False, {}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        frame = np.full((32, 32, 3), 255, dtype=np.uint8)
        x, y = np.clip(((self._state[0] + 2) * 8).astype(int), 0, 31)
        frame[y, x] = 0
        return frame


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=PlaneReachEnv, max_episode_steps=20)
