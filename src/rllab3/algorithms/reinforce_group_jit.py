"""The grouped REINFORCE's compiled loops (numba): the lab CartPole's episodes, and returns.

Imported only by :mod:`rllab3.algorithms.reinforce_group`; numba compiles each function on its
first call and caches the machine code beside this file (``__pycache__``), so later processes
load it in a fraction of a second.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from rllab3.envs import cartpole_jit


@numba.njit(cache=True)
def lab_rollout(
    start, w1t, b1, w2, b2, std, squash, noise, limit, max_force, states, actions, lengths
):
    """One episode per seed on the lab CartPole, each with its own policy and noise.

    Seed ``s`` starts from ``start[s]`` (the float64 state its env's reset drew) and acts
    ``mean + std * noise[s, t]`` (the raw Normal sample, as the single run's sampler), the mean
    from its MLP ``w1t[s]`` (in, hidden), ``b1[s]``, ``w2[s]`` (hidden,), ``b2[s]`` in float32
    (``tanh``-squashed if ``squash``). Writes each step's float32 observation into
    ``states[s, t]``, the action into ``actions[s, t]`` and the episode's length into
    ``lengths[s]``; the episode ends when the pole falls or the cart leaves the track, or at
    ``limit`` steps (the env's time limit). Transitions are the env's (``cartpole_jit.step``,
    the force clipped to +-``max_force`` N).
    """
    n_seeds, hidden = b1.shape
    h = np.empty(hidden, np.float32)
    for s in range(n_seeds):
        x, x_dot, theta, theta_dot = start[s, 0], start[s, 1], start[s, 2], start[s, 3]
        for t in range(limit):
            obs = states[s, t]
            obs[0], obs[1], obs[2], obs[3] = x, x_dot, theta, theta_dot  # float32, as the env
            # h = relu(b1 + sum_i obs_i w1t_i): inputs outer, units inner (independent lanes,
            # so the compiler vectorises it without reordering any sum)
            h[:] = b1[s]
            for i in range(4):
                o = obs[i]
                for j in range(hidden):
                    h[j] += o * w1t[s, i, j]
            acc = np.float32(0.0)
            for j in range(hidden):
                acc += max(h[j], np.float32(0.0)) * w2[s, j]
            mean = float(acc) + float(b2[s])
            if squash:
                mean = math.tanh(mean)
            action = mean + std * noise[s, t]
            actions[s, t] = action
            x, x_dot, theta, theta_dot, failed = cartpole_jit.step(
                x, x_dot, theta, theta_dot, action, max_force
            )
            if failed or t + 1 == limit:
                lengths[s] = t + 1
                break


@numba.njit(cache=True)
def discounted_returns(rewards, gamma):
    """``G[s, t] = r[s, t] + gamma G[s, t + 1]`` for each row of a padded ``(S, T)`` batch (zero
    rewards after an episode's end keep its returns), in float64 as ``returns_to_go``."""
    n, t_max = rewards.shape
    out = np.empty((n, t_max), np.float64)
    for s in range(n):
        running = 0.0
        for t in range(t_max - 1, -1, -1):
            running = rewards[s, t] + gamma * running
            out[s, t] = running
    return out
