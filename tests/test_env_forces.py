"""ContinuousCartPole-v0 against gymnasium's CartPole-v1 at every force in (-1, 1), to step 500.

``tests/test_env.py`` compares the two at forces of exactly +-1 N with random actions (episodes of
a few dozen steps). Here each step's force is a noisy balancing controller's, strictly inside
(-1, 1), and the reference is gymnasium's own env with ``force_mag`` set to that step's |force|,
so the whole continuous range and long episodes (some reaching the 500-step limit) are compared,
transition by transition (bit for bit: an expected failure, see its reason).
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.classic_control.cartpole import CartPoleEnv

from rllab3.envs.cartpole import ContinuousCartPoleEnv

GAINS = np.array([1.0, 2.0, 20.0, 3.0])  # x, x_dot, theta, theta_dot


def _compare(seeds: range, exact: bool) -> tuple[list[int], np.ndarray]:
    lengths, forces = [], []
    for seed in seeds:
        ours, ref = ContinuousCartPoleEnv(), CartPoleEnv()
        obs, _ = ours.reset(seed=seed)
        obs_ref, _ = ref.reset(seed=seed)
        np.testing.assert_array_equal(obs, obs_ref)
        rng = np.random.default_rng(seed)
        for t in range(1, 501):
            force = np.float32(np.clip(GAINS @ obs + rng.normal(0.0, 0.3), -0.999, 0.999))
            forces.append(force)
            ref.force_mag = abs(float(force))
            obs, reward, term, trunc, _ = ours.step(np.array([force]))
            obs_ref, reward_ref, term_ref, _, _ = ref.step(int(force > 0))
            if exact:
                np.testing.assert_array_equal(ours.state, ref.state)
            else:  # each transition from the same state; then both go on from gymnasium's
                np.testing.assert_allclose(ours.state, ref.state, rtol=1e-14, atol=1e-16)
                np.testing.assert_allclose(obs, obs_ref, rtol=1e-6, atol=1e-9)
                ours.state, obs = ref.state, obs_ref
            assert reward == reward_ref == 1.0 and not trunc
            if term_ref:
                assert term, f"seed {seed}: gymnasium terminated at step {t}, ours did not"
                break
            assert term == (t == 500)  # the lab's true terminal at the limit
        lengths.append(t)
    return lengths, np.abs(forces)


def test_every_force_and_long_episodes_follow_gymnasium_cartpole():
    lengths, forces = _compare(range(20), exact=False)
    assert forces.max() < 1.0 and np.mean(forces < 0.5) > 0.2  # the inside of the range is used
    assert lengths.count(500) >= 2 and len(set(lengths)) >= 10, lengths


@pytest.mark.xfail(
    strict=True,
    reason="ContinuousCartPoleEnv.step computes POLEMASS_LENGTH * theta_dot * theta_dot and "
    "MASS_POLE * costheta * costheta left to right, gymnasium (and cartpole_dynamics) "
    "np.square first: the states differ in the last bit at some forces, so the docstrings' "
    "bit-for-bit claim does not hold (issue 19)",
)
def test_every_force_equals_gymnasium_cartpole_bit_for_bit():
    _compare(range(20), exact=True)
