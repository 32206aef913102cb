"""REINFORCE's training sampler (``Policy.actor``) against the distribution the loss uses.

The trainer acts with ``actor`` (numpy, no autograd) and scores the actions with
``distribution`` (torch). Both must be the same distribution: continuous, the raw sample
``mean + std * z`` with ``z`` the generator's next standard normal (``mean = tanh(output)`` with
``squash=tanh``); discrete, a draw from the softmax of the logits.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import stats

from rllab3.algorithms.reinforce import Policy


def _twin(rng: np.random.Generator) -> np.random.Generator:
    """A generator in the same state: it draws the numbers the sampler is about to draw."""
    copy = np.random.default_rng()
    copy.bit_generator.state = rng.bit_generator.state
    return copy


def _states(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.5, 0.5, size=(n, 4)).astype(np.float32)


@pytest.mark.parametrize("squash", ["none", "tanh"])
@pytest.mark.parametrize("std", [5.0, 2.23606797749979, 0.5])
def test_continuous_sample_is_mean_plus_std_times_the_generators_normal(squash, std):
    torch.manual_seed(0)
    policy = Policy(4, None, hidden_size=16, std=std, squash=squash)
    rng = np.random.default_rng(1)
    twin = _twin(rng)
    act = policy.actor(rng)
    obs = _states(200)
    with torch.no_grad():
        raw = policy.fc2(torch.relu(policy.fc1(torch.as_tensor(obs)))).squeeze(-1).double()
        dist = policy.distribution(torch.as_tensor(obs))
    mean = torch.tanh(raw) if squash == "tanh" else raw
    assert raw.abs().max() > 2.0  # tanh changes these means: a dropped tanh shows
    torch.testing.assert_close(dist.mean.double(), mean, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(dist.stddev, torch.full_like(dist.stddev, std))
    for i, state in enumerate(obs):
        z = twin.standard_normal()
        assert act(state) == pytest.approx(mean[i].item() + std * z, rel=1e-6, abs=1e-5)


def test_continuous_samples_are_the_policys_normal():
    # Independent of the generator's call order: 20000 draws at one state are N(mean, std^2).
    torch.manual_seed(2)
    policy = Policy(4, None, hidden_size=16, std=5.0)
    act = policy.actor(np.random.default_rng(3))
    state = _states(1)[0]
    mean = policy(torch.as_tensor(state)).item()
    draws = np.array([act(state) for _ in range(20_000)])
    assert stats.kstest(draws, stats.norm(mean, 5.0).cdf).pvalue > 1e-3
    assert stats.kstest(draws, stats.norm(mean, 25.0).cdf).pvalue < 1e-6  # std^2 would fail


def _softmax(policy: Policy, state: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return torch.softmax(policy(torch.as_tensor(state)).double(), -1).numpy()


@pytest.mark.parametrize("n_actions", [2, 3])
def test_discrete_frequencies_follow_the_softmax(n_actions):
    torch.manual_seed(4)
    policy = Policy(4, n_actions, hidden_size=8)
    act = policy.actor(np.random.default_rng(5))
    draws = 10_000
    for state in _states(3, seed=6):
        p = _softmax(policy, state)
        assert p.min() > 0.01 and p.max() - p.min() > 0.2, p  # every action drawn, unevenly
        counts = np.bincount([act(state) for _ in range(draws)], minlength=n_actions)
        assert stats.chisquare(counts, draws * p).pvalue > 1e-3, (counts, p)
        # The bound has the power to refuse a wrong distribution: uniform, or softmax(2 logits).
        wrong = p**2 / (p**2).sum()
        for q in (np.full(n_actions, 1 / n_actions), wrong):
            assert stats.chisquare(counts, draws * q).pvalue < 1e-6, (counts, q)


def test_discrete_draw_is_the_inverse_cdf_of_the_generators_uniform():
    torch.manual_seed(7)
    policy = Policy(4, 3, hidden_size=8)
    rng = np.random.default_rng(8)
    twin = _twin(rng)
    act = policy.actor(rng)
    for state in _states(300, seed=9):
        cdf = np.cumsum(_softmax(policy, state))
        u = twin.random()
        if np.min(np.abs(cdf - u)) < 1e-6:  # float rounding could decide this draw
            act(state)
            continue
        assert act(state) == int(np.sum(cdf <= u))
