"""The lab's CartPole physics compiled with numba, for lockstep training of many seeds.

:func:`step` is :meth:`rllab3.envs.cartpole.ContinuousCartPoleEnv.step`'s arithmetic on
float64 scalars, op for op and in the same order (numba, without ``fastmath``, neither fuses
nor reorders float operations, and its ``cos``/``sin`` are the C library's that python's
``math`` calls), so a transition is the scalar env's bit for bit; tests/test_group.py checks
it seed by seed. Imported only by the grouped trainer (numba compiles on first use and caches
the machine code next to this file).
"""

from __future__ import annotations

import math

import numba

from rllab3.envs.cartpole import (
    GRAVITY,
    HALF_LENGTH,
    MASS_POLE,
    MAX_FORCE,
    POLEMASS_LENGTH,
    TAU,
    THETA_THRESHOLD,
    TOTAL_MASS,
    X_THRESHOLD,
)


@numba.njit(cache=True, inline="always")
def step(
    x: float, x_dot: float, theta: float, theta_dot: float, action: float
) -> tuple[float, float, float, float, bool]:
    """One step from a state and a raw action (clipped to +-1 N): the next state and whether
    it failed (the time limit is the caller's)."""
    force = min(max(action, -MAX_FORCE), MAX_FORCE)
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
