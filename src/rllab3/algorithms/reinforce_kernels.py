"""REINFORCE's numba kernels: the lab CartPole's episodes, returns, the policy's and the critic's
losses and gradients, for S seeds at once (each seed's numbers from its own episode alone).

Called by the compiled backend, :mod:`rllab3.algorithms.reinforce_compiled`; numba compiles
each function on its first call and caches the machine code beside this file (``__pycache__``),
so later processes load it in a fraction of a second.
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


# ----------------------------------------------------------------------------- the update
# Each seed's loss and gradient from its own episode alone, step by step in float32: no
# padding and no batch-wide sums, so a seed's numbers do not depend on the other seeds of its
# group (nor on how many there are). Weights as the rollout takes them: ``w1t`` (S, in, hidden),
# ``b1`` (S, hidden), ``w2`` (S, out, hidden), ``b2`` (S, out); the gradients in the same shapes.
@numba.njit(cache=True, inline="always")
def _hidden(x, w1t, b1, h):
    """``h = relu(b1 + x @ w1t)`` for one state (inputs outer, units inner: vectorisable)."""
    h[:] = b1
    for i in range(x.shape[0]):
        xi = x[i]
        for j in range(h.shape[0]):
            h[j] += xi * w1t[i, j]
    for j in range(h.shape[0]):
        if h[j] < np.float32(0.0):
            h[j] = np.float32(0.0)


@numba.njit(cache=True, inline="always")
def _output(h, w2, b2, a):
    acc = np.float32(0.0)
    for j in range(h.shape[0]):
        acc += h[j] * w2[a, j]
    return acc + b2[a]


@numba.njit(cache=True, inline="always")
def _backward(x, h, dout, w2, gw1t, gb1, gw2, gb2, gh):
    """Accumulate one state's gradient from ``dout`` = d loss / d output."""
    gh[:] = np.float32(0.0)
    for a in range(dout.shape[0]):
        d = dout[a]
        gb2[a] += d
        for j in range(h.shape[0]):
            gw2[a, j] += d * h[j]
            gh[j] += d * w2[a, j]
    for j in range(h.shape[0]):
        if h[j] <= np.float32(0.0):  # the ReLU's gradient (zero where it was cut)
            gh[j] = np.float32(0.0)
        gb1[j] += gh[j]
    for i in range(x.shape[0]):
        xi = x[i]
        for j in range(h.shape[0]):
            gw1t[i, j] += xi * gh[j]


@numba.njit(cache=True, inline="always")
def _buffers(w1t, b1, w2, b2, n_out):
    """A kernel's zeroed losses (S,) and gradients (the weights' shapes), and its per-step
    scratch: the hidden layer, its gradient and d loss / d output."""
    hidden = w1t.shape[2]
    grads = (np.zeros_like(w1t), np.zeros_like(b1), np.zeros_like(w2), np.zeros_like(b2))
    scratch = (np.empty(hidden, np.float32), np.empty(hidden, np.float32))
    return np.zeros(w1t.shape[0]), grads, scratch, np.empty(n_out, np.float32)


@numba.njit(cache=True)
def normal_policy_grads(w1t, b1, w2, b2, states, actions, weights, lengths, std, tanh):
    """Each seed's REINFORCE loss ``-(1/T) sum_t w_t log N(a_t; mu(s_t), std)`` over its episode
    of ``lengths[s]`` steps (``states`` (S, T, in), ``actions`` (S, T, out), ``weights`` (S, T),
    all float32) and its gradient: (losses (S,) float64, gw1t, gb1, gw2, gb2)."""
    n_seeds, n_out = w1t.shape[0], w2.shape[1]
    var = np.float32(std * std)
    log_norm = math.log(std) + 0.5 * math.log(2.0 * math.pi)
    losses, (gw1t, gb1, gw2, gb2), (h, gh), dout = _buffers(w1t, b1, w2, b2, n_out)
    for s in range(n_seeds):
        length = lengths[s]
        scale = np.float32(1.0) / np.float32(length)
        total = 0.0
        for t in range(length):
            x = states[s, t]
            _hidden(x, w1t[s], b1[s], h)
            log_prob = 0.0
            coeff = -weights[s, t] * scale / var  # d loss / d mean = coeff * (a - mean)
            for a in range(n_out):
                mean = _output(h, w2[s], b2[s], a)
                if tanh:
                    mean = np.float32(math.tanh(mean))
                diff = actions[s, t, a] - mean
                log_prob += -0.5 * float(diff) * float(diff) / float(var) - log_norm
                d = coeff * diff
                dout[a] = d * (np.float32(1.0) - mean * mean) if tanh else d
            total += log_prob * float(weights[s, t])
            _backward(x, h, dout, w2[s], gw1t[s], gb1[s], gw2[s], gb2[s], gh)
        losses[s] = -total / length
    return losses, gw1t, gb1, gw2, gb2


@numba.njit(cache=True)
def mse_critic_grads(w1t, b1, w2, b2, states, targets, lengths):
    """Each seed's critic loss ``(1/T) sum_t (V(s_t) - G_t)^2`` over its episode and its
    gradient, and ``V(s_t)`` before the step: (losses (S,) float64, values (S, T) float32
    zero-padded, gw1t, gb1, gw2, gb2)."""
    n_seeds = w1t.shape[0]
    values = np.zeros(targets.shape, np.float32)
    losses, (gw1t, gb1, gw2, gb2), (h, gh), dout = _buffers(w1t, b1, w2, b2, 1)
    for s in range(n_seeds):
        total, scale = 0.0, np.float32(2.0) / np.float32(lengths[s])
        for t in range(lengths[s]):
            _hidden(states[s, t], w1t[s], b1[s], h)
            values[s, t] = value = _output(h, w2[s], b2[s], 0)
            diff = value - targets[s, t]
            total += float(diff) * float(diff)
            dout[0] = scale * diff
            _backward(states[s, t], h, dout, w2[s], gw1t[s], gb1[s], gw2[s], gb2[s], gh)
        losses[s] = total / lengths[s]
    return losses, values, gw1t, gb1, gw2, gb2


def load_kernels() -> None:
    """Start numba's runtime and load the cached machine code (about 0.4 s once per process,
    measured), before a run's clock starts: its training time counts training alone."""
    discounted_returns(np.zeros((1, 1)), 0.0)
