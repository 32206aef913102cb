"""ContinuousCartPole-v0 against gymnasium's own CartPole-v1 (force_mag = 1 N)."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.utils.env_checker import check_env

import rllab3  # noqa: F401  (registers the env)
from rllab3.envs.cartpole import ContinuousCartPoleEnv, cartpole_dynamics


def _reference(seed: int) -> CartPoleEnv:
    env = CartPoleEnv()
    env.force_mag = 1.0
    env.reset(seed=seed)
    return env


@pytest.mark.parametrize("seed", range(40))
def test_transitions_equal_gymnasium_cartpole_with_one_newton(seed):
    ours = ContinuousCartPoleEnv()
    ref = _reference(seed)
    obs_ref, _ = ref.reset(seed=seed)
    obs, _ = ours.reset(seed=seed)
    np.testing.assert_array_equal(obs, obs_ref)
    rng = np.random.default_rng(seed)
    for t in range(1, 501):
        discrete = int(rng.integers(2))
        obs, r, term, trunc, _ = ours.step(np.array([1.0 if discrete else -1.0], np.float32))
        obs_ref, r_ref, term_ref, _, _ = ref.step(discrete)
        np.testing.assert_array_equal(obs, obs_ref)
        assert r == r_ref == 1.0
        assert not trunc
        if term_ref:
            assert term, f"gymnasium terminated at step {t}, ours did not"
            break
        # ours ends at 500 as a true terminal (the lab); gymnasium's TimeLimit would truncate.
        assert term == (t == 500)
    else:  # pragma: no cover - random actions never balance 500 steps
        pytest.fail("episode did not end")


def test_random_episodes_terminate_like_gymnasium_including_failure_step():
    lengths = []
    for seed in range(200):
        ours, ref = ContinuousCartPoleEnv(), _reference(seed)
        ours.reset(seed=seed)
        ref.reset(seed=seed)
        rng = np.random.default_rng(1000 + seed)
        for t in range(1, 501):
            a = int(rng.integers(2))
            _, _, term, _, _ = ours.step(2.0 * a - 1.0)
            _, _, term_ref, _, _ = ref.step(a)
            assert term == term_ref or t == 500
            if term:
                lengths.append(t)
                break
    assert len(lengths) == 200 and min(lengths) >= 8


def test_actions_outside_bounds_are_clipped():
    for big, clipped in ((7.5, 1.0), (-300.0, -1.0), (0.25, 0.25)):
        a, b = ContinuousCartPoleEnv(), ContinuousCartPoleEnv()
        a.reset(seed=3)
        b.reset(seed=3)
        np.testing.assert_array_equal(a.step(np.array([big]))[0], b.step(np.array([clipped]))[0])


def test_max_force_widens_the_clip_to_cartpoles_own_ten_newtons():
    """env.kwargs.max_force=10 (the force ablation): 7.5 N acts as 7.5 N, 300 N as 10 N, and
    10 N is CartPole-v1's push; the action space follows the clip."""
    wide = ContinuousCartPoleEnv(max_force=10.0)
    assert (wide.action_space.low[0], wide.action_space.high[0]) == (-10.0, 10.0)
    for big, clipped in ((7.5, 7.5), (-300.0, -10.0), (0.25, 0.25)):
        a, b = ContinuousCartPoleEnv(max_force=10.0), ContinuousCartPoleEnv(max_force=10.0)
        a.reset(seed=3)
        b.reset(seed=3)
        np.testing.assert_array_equal(a.step(np.array([big]))[0], b.step(np.array([clipped]))[0])
    ours, ref = ContinuousCartPoleEnv(max_force=10.0), gym.make("CartPole-v1").unwrapped
    obs, _ = ours.reset(seed=5)
    ref.reset(seed=5)
    for a in (1, 0, 0, 1, 1):
        obs, *_ = ours.step(10.0 if a else -10.0)
        obs_ref, *_ = ref.step(a)
        np.testing.assert_allclose(obs, obs_ref, rtol=0, atol=1e-6)
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="max_force"):
            ContinuousCartPoleEnv(max_force=bad)


def test_time_limit_variants():
    lab = ContinuousCartPoleEnv(max_episode_steps=5, time_limit_terminal=True)
    gymnasium_style = ContinuousCartPoleEnv(max_episode_steps=5, time_limit_terminal=False)
    for env in (lab, gymnasium_style):
        env.reset(seed=0)
        for _ in range(4):
            assert env.step(0.0)[2:4] == (False, False)
    assert lab.step(0.0)[2:4] == (True, False)
    assert gymnasium_style.step(0.0)[2:4] == (False, True)


def test_passes_gymnasium_env_checker():
    check_env(ContinuousCartPoleEnv(), skip_render_check=True)
    check_env(gym.make("rllab3:ContinuousCartPole-v0").unwrapped, skip_render_check=True)


def test_registered_in_a_fresh_interpreter():
    code = (
        "import gymnasium as g; e = g.make('rllab3:ContinuousCartPole-v0'); "
        "o, _ = e.reset(seed=0); print(e.action_space, o.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "Box(-1.0, 1.0, (1,), float32) (4,)" in out.stdout


def test_batched_dynamics_equal_scalar_step():
    env = ContinuousCartPoleEnv()
    rng = np.random.default_rng(0)
    states = rng.uniform(-0.2, 0.2, size=(64, 4))
    forces = rng.uniform(-1, 1, size=64)
    batched = cartpole_dynamics(states, forces)
    for i in range(64):
        env.state = states[i].copy()
        env.elapsed_steps = 0
        env.step(np.array([forces[i]]))
        np.testing.assert_array_equal(env.state, batched[i])


def test_render_rgb_array():
    env = ContinuousCartPoleEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert frame.min() < 100  # something was drawn
