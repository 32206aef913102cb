"""The lab's continuous CartPole, ported to gymnasium.

Physics, thresholds, reset and reward are those of gymnasium's ``CartPole-v1`` (explicit Euler,
same formulas in the same order). Two things differ, as in the lab's code:

* the action is a float in [-1, 1], clipped, and used directly as the force in newtons
  (``force_mag = 10`` existed in the lab's file but was never used), so ``a = +1 / -1`` is
  CartPole-v1 with ``force_mag = 1.0`` and discrete action ``1 / 0``;
* the 500-step limit ends the episode as a true terminal (``terminated=True``), because the
  lab's gym 0.21 env reported ``done=True`` there. ``time_limit_terminal=False`` gives the
  gymnasium-correct reading (``truncated=True`` at the limit, so PPO/SAC bootstrap).

The env keeps its own step counter instead of relying on a ``TimeLimit`` wrapper so that the
terminal/truncated choice lives in one place.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

GRAVITY = 9.8
MASS_CART = 1.0
MASS_POLE = 0.1
TOTAL_MASS = MASS_CART + MASS_POLE
HALF_LENGTH = 0.5
POLEMASS_LENGTH = MASS_POLE * HALF_LENGTH
TAU = 0.02
THETA_THRESHOLD = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
MAX_FORCE = 1.0
RESET_BOUND = 0.05


def cartpole_dynamics(state: np.ndarray, force: np.ndarray | float) -> np.ndarray:
    """One explicit-Euler step of the cart-pole, for one state ``(4,)`` or a batch ``(n, 4)``.

    The same arithmetic as gymnasium's CartPole-v1 in the same order, so results agree bit for
    bit. Used by the batched evaluator; :class:`ContinuousCartPoleEnv` uses the scalar copy in
    ``step`` because per-call numpy overhead dominates for a single state.
    """
    x, x_dot, theta, theta_dot = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    costheta = np.cos(theta)
    sintheta = np.sin(theta)
    temp = (force + POLEMASS_LENGTH * np.square(theta_dot) * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * np.square(costheta) / TOTAL_MASS)
    )
    xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    return np.stack(
        (x + TAU * x_dot, x_dot + TAU * xacc, theta + TAU * theta_dot, theta_dot + TAU * thetaacc),
        axis=-1,
    )


def is_failure(state: np.ndarray) -> np.ndarray | bool:
    """Cart off the track or pole past 12 degrees (works on ``(4,)`` and ``(n, 4)``)."""
    x, theta = state[..., 0], state[..., 2]
    return (
        (x < -X_THRESHOLD)
        | (x > X_THRESHOLD)
        | (theta < -THETA_THRESHOLD)
        | (theta > THETA_THRESHOLD)
    )


def euler_step(
    x: float,
    x_dot: float,
    theta: float,
    theta_dot: float,
    action: float,
    max_force: float = MAX_FORCE,
) -> tuple[float, float, float, float, bool]:
    """One step of the lab env on python floats: the force is the action clipped to
    +-``max_force`` N (the lab's env clipped the raw policy sample to +-1 N); the next state and
    whether it failed.

    The scalar copy of :func:`cartpole_dynamics` that ``ContinuousCartPoleEnv.step`` runs:
    math's libm functions give the same values as numpy's scalar ufuncs at a fraction of the
    call cost. ``rllab3.envs.cartpole_jit`` compiles this very function (numba) for the grouped
    trainer. Known deviation (tests/test_env_forces.py, xfail strict): theta_dot * theta_dot *
    sintheta and costheta * costheta associate left to right here, where gymnasium squares
    first, so at forces inside (-1, 1) N a state can differ from CartPole-v1's in the last bit
    (at +-1 N, all the tests see, they agree bit for bit). Kept as is: the study's numbers were
    produced by this arithmetic; changing it is a regression-fixture change.
    """
    force = min(max(action, -max_force), max_force)
    costheta = math.cos(theta)
    sintheta = math.sin(theta)
    temp = (force + POLEMASS_LENGTH * theta_dot * theta_dot * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * costheta * costheta / TOTAL_MASS)
    )
    xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    x = x + TAU * x_dot
    x_dot = x_dot + TAU * xacc
    theta = theta + TAU * theta_dot
    theta_dot = theta_dot + TAU * thetaacc
    failed = (
        x < -X_THRESHOLD or x > X_THRESHOLD or theta < -THETA_THRESHOLD or theta > THETA_THRESHOLD
    )
    return x, x_dot, theta, theta_dot, failed


class ContinuousCartPoleEnv(gym.Env[np.ndarray, np.ndarray]):
    """CartPole with a continuous force in [-1, 1] N (see the module docstring).

    ``max_force`` (``env.kwargs.max_force``) widens the clip: 10 N is CartPole-v1's own force
    (``+experiment=ablation_force``); the action space is [-max_force, max_force].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        max_episode_steps: int = 500,
        time_limit_terminal: bool = True,
        render_mode: str | None = None,
        max_force: float = MAX_FORCE,
    ) -> None:
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not (isinstance(max_force, int | float) and math.isfinite(max_force) and max_force > 0):
            raise ValueError(f"max_force must be a finite number > 0, got {max_force!r}")
        self.max_episode_steps = max_episode_steps
        self.max_force = float(max_force)
        self.time_limit_terminal = time_limit_terminal
        self.render_mode = render_mode

        high = np.array(
            [
                X_THRESHOLD * 2,
                np.finfo(np.float32).max,
                THETA_THRESHOLD * 2,
                np.finfo(np.float32).max,
            ],
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        limit = self.max_force
        self.action_space = spaces.Box(-limit, limit, shape=(1,), dtype=np.float32)
        self._state: tuple[float, float, float, float] | None = None
        self.elapsed_steps = 0

    @property
    def state(self) -> np.ndarray | None:
        """(x, x_dot, theta, theta_dot) in float64, as CartPole-v1's ``state``."""
        return None if self._state is None else np.array(self._state, dtype=np.float64)

    @state.setter
    def state(self, value: np.ndarray | None) -> None:
        self._state = None if value is None else tuple(float(v) for v in value)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.state = self.np_random.uniform(low=-RESET_BOUND, high=RESET_BOUND, size=(4,))
        self.elapsed_steps = 0
        return np.array(self._state, dtype=np.float32), {}

    def step(self, action: np.ndarray | float) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        # Lab behaviour: the raw policy sample goes in, the env clips it to +-1 N (max_force).
        force = action if isinstance(action, float) else float(np.asarray(action).reshape(-1)[0])
        x, x_dot, theta, theta_dot, terminated = euler_step(*self._state, force, self.max_force)
        self._state = (x, x_dot, theta, theta_dot)
        self.elapsed_steps += 1
        truncated = False
        if self.elapsed_steps >= self.max_episode_steps and not terminated:
            if self.time_limit_terminal:
                terminated = True
            else:
                truncated = True
        # +1 on every step, the failing one included (as CartPole-v1 and the lab).
        return np.array(self._state, dtype=np.float32), 1.0, terminated, truncated, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render_cartpole(self.state, step=self.elapsed_steps)


# ----------------------------------------------------------------------------- rendering
# Headless (PIL; no display, no pygame): the env's own picture, drawn by ``render()``.
WIDTH, HEIGHT = 600, 400


def render_cartpole(
    state: np.ndarray | None, step: int = 0, width: int = WIDTH, height: int = HEIGHT
) -> np.ndarray:
    """Draw track, cart, pole and a step counter; return an ``(height, width, 3)`` uint8 array."""
    from PIL import Image, ImageDraw

    x, _, theta, _ = (0.0, 0.0, 0.0, 0.0) if state is None else (float(v) for v in state)
    img = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    scale = width / (2 * X_THRESHOLD * 1.25)  # pixels per metre, track edges inside the frame
    track_y = int(height * 0.7)
    left, right = width / 2 - X_THRESHOLD * scale, width / 2 + X_THRESHOLD * scale
    draw.line([(0, track_y), (width, track_y)], fill=(0, 0, 0), width=1)
    for edge in (left, right):  # the +-2.4 m failure limits
        draw.line([(edge, track_y - 15), (edge, track_y + 15)], fill=(200, 0, 0), width=3)

    cart_x = width / 2 + x * scale
    cart_w, cart_h = 50, 30
    draw.rectangle(
        [cart_x - cart_w / 2, track_y - cart_h / 2, cart_x + cart_w / 2, track_y + cart_h / 2],
        fill=(40, 40, 40),
    )
    pole_len = 2 * HALF_LENGTH * scale
    # The pole as a rotated rectangle (PIL's thick lines get jagged at small angles).
    half_w = 5.0
    ux, uy = math.sin(theta), -math.cos(theta)  # along the pole, screen coordinates
    nx, ny = -uy, ux  # across it
    corners = [
        (
            cart_x + sx * half_w * nx + t * pole_len * ux,
            track_y + sx * half_w * ny + t * pole_len * uy,
        )
        for sx, t in ((-1, 0), (1, 0), (1, 1), (-1, 1))
    ]
    draw.polygon(corners, fill=(202, 152, 101))
    draw.ellipse([cart_x - 5, track_y - 5, cart_x + 5, track_y + 5], fill=(129, 132, 203))
    draw.text((10, 10), f"step {step}", fill=(0, 0, 0))
    draw.text((10, 25), f"x = {x:+.2f} m   theta = {math.degrees(theta):+.1f} deg", fill=(0, 0, 0))
    return np.asarray(img, dtype=np.uint8)
