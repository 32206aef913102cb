"""REINFORCE's maths against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from rllab3.algorithms.reinforce import (
    Policy,
    reinforce_loss,
    returns_to_go,
)
from rllab3.baselines import (
    ValueBaseline,
    baseline_weights,
    constant_baseline,
    no_baseline,
    normalized_returns,
)
from rllab3.config import ConstantBaselineConfig, NoBaselineConfig, NormalizedBaselineConfig


def test_returns_to_go_by_hand():
    # r = (1, 1, 1), gamma 0.5: G = (1 + .5 + .25, 1 + .5, 1)
    np.testing.assert_allclose(returns_to_go(np.ones(3), 0.5), [1.75, 1.5, 1.0])
    np.testing.assert_allclose(
        returns_to_go(np.array([1.0, 2.0, 3.0]), 0.9), [1 + 0.9 * 2 + 0.81 * 3, 2 + 0.9 * 3, 3]
    )
    assert returns_to_go(np.ones(1), 0.98)[0] == 1.0


def test_returns_to_go_geometric_series():
    g = returns_to_go(np.ones(500), 0.98)
    assert g[0] == pytest.approx((1 - 0.98**500) / (1 - 0.98))
    assert np.all(np.diff(g) < 0)


def test_baselines_by_hand():
    g = np.array([3.0, 2.0, 1.0])
    np.testing.assert_array_equal(no_baseline(g), g)
    np.testing.assert_array_equal(constant_baseline(g, 20.0), [-17.0, -18.0, -19.0])
    # mean 2, unbiased std 1
    np.testing.assert_allclose(normalized_returns(g), [1.0, 0.0, -1.0])
    # torch's unbiased std, as the lab
    t = torch.tensor(g)
    np.testing.assert_allclose(normalized_returns(g), ((t - t.mean()) / t.std()).numpy())


def test_normalized_guards_degenerate_episodes():
    assert normalized_returns(np.array([5.0]))[0] == 0.0
    np.testing.assert_array_equal(normalized_returns(np.array([2.0, 2.0])), [0.0, 0.0])


def test_baseline_dispatch():
    g, s = np.array([3.0, 2.0, 1.0]), torch.zeros(3, 4)
    np.testing.assert_array_equal(baseline_weights(NoBaselineConfig(), g, s, None), g)
    np.testing.assert_array_equal(
        baseline_weights(ConstantBaselineConfig(value=1.0), g, s, None), g - 1
    )
    np.testing.assert_allclose(baseline_weights(NormalizedBaselineConfig(), g, s, None), [1, 0, -1])


def test_value_baseline_advantage_and_learning():
    torch.manual_seed(0)
    critic = ValueBaseline(obs_dim=4, hidden_size=16, lr=0.05, epochs=1)
    states = torch.randn(32, 4)
    g = np.linspace(10, 1, 32)
    with torch.no_grad():
        v = critic(states).double().numpy()
    np.testing.assert_allclose(critic.advantages(g, states), g - v)
    first = critic.update(states, g)
    for _ in range(300):
        last = critic.update(states, g)
    assert last < first / 20  # the critic fits the returns, so advantages shrink


def test_loss_by_hand():
    logp = torch.tensor([-1.0, -2.0])
    w = torch.tensor([3.0, -1.0])
    # -(1/2) * ((-1)(3) + (-2)(-1)) = -(1/2)(-3 + 2) = 0.5
    assert reinforce_loss(logp, w).item() == pytest.approx(0.5)


def test_gaussian_log_prob_and_gradient_direction():
    torch.manual_seed(0)
    policy = Policy(4, None, hidden_size=8, std=5.0)
    s = torch.randn(1, 4)
    mean = policy(s).item()
    a = torch.tensor([mean + 1.0])
    logp = policy.distribution(s).log_prob(a)
    expected = -0.5 * (1.0 / 5.0) ** 2 - math.log(5.0) - 0.5 * math.log(2 * math.pi)
    assert logp.item() == pytest.approx(expected, rel=1e-5)
    # A positive weight on an action above the mean pushes the mean up.
    loss = reinforce_loss(logp, torch.tensor([1.0]))
    loss.backward()
    with torch.no_grad():
        for p in policy.parameters():
            p -= 0.01 * p.grad
    assert policy(s).item() > mean


def test_numpy_forward_matches_torch():
    torch.manual_seed(1)
    for n_actions, squash in ((None, "none"), (None, "tanh"), (2, "none")):
        policy = Policy(4, n_actions, squash=squash)
        x = np.random.default_rng(0).normal(size=(10, 4)).astype(np.float32)
        np.testing.assert_allclose(
            policy.numpy_forward(x),
            policy(torch.as_tensor(x)).detach().numpy(),
            rtol=1e-5,
            atol=1e-4,
        )


def test_lab_init_is_standard_normal_with_zero_bias():
    torch.manual_seed(0)
    p = Policy(4, None, hidden_size=4096, init="normal")
    assert torch.all(p.fc1.bias == 0) and torch.all(p.fc2.bias == 0)
    assert abs(p.fc1.weight.std().item() - 1.0) < 0.03


def test_batched_log_probs_equal_per_step_log_probs():
    """The trainer's one batched forward gives the per-step graph's gradient."""
    torch.manual_seed(0)
    policy = Policy(4, None, hidden_size=16)
    states = torch.randn(20, 4)
    actions = torch.randn(20) * 5
    w = torch.randn(20)
    reinforce_loss(policy.distribution(states).log_prob(actions), w).backward()
    batched = [p.grad.clone() for p in policy.parameters()]
    policy.zero_grad()
    per_step = torch.stack([policy.distribution(states[i]).log_prob(actions[i]) for i in range(20)])
    reinforce_loss(per_step, w).backward()
    for g1, p in zip(batched, policy.parameters(), strict=False):
        torch.testing.assert_close(g1, p.grad)


@pytest.mark.parametrize(
    ("n_actions", "action_shape", "squash", "std"),
    [
        (None, (1,), "none", 5.0),  # the lab's policy
        (None, (1,), "none", math.sqrt(5)),
        (None, (1,), "tanh", 2.0),
        (None, (3,), "none", 0.7),
        (None, (2, 2), "tanh", 5.0),
        (3, (), "none", 5.0),
    ],
)
def test_closed_form_log_prob_is_the_distributions_bit_for_bit(
    n_actions, action_shape, squash, std
):
    """``Policy.log_prob`` (closed form) against torch.distributions, values and autograd's
    gradient: equal bits, for episode lengths on either side of the SIMD widths."""
    gen = torch.Generator().manual_seed(0)
    for length in [*range(1, 20), 31, 32, 33, 64, 129, 500]:
        torch.manual_seed(length)
        policy = Policy(4, n_actions, 16, "normal", std, squash, action_shape)
        states = torch.randn(length, 4, generator=gen) * 2
        if n_actions:
            actions = torch.randint(0, n_actions, (length,), generator=gen)
        else:
            actions = torch.randn(length, policy.action_dim, generator=gen) * 6
        weights = torch.randn(length, generator=gen) * 10
        dist = policy.distribution(states)
        log_probs = dist.log_prob(actions if n_actions else actions.reshape(dist.mean.shape))
        if not (n_actions or policy.scalar):
            log_probs = log_probs.sum(-1)
        want = reinforce_loss(log_probs, weights)
        want.backward()
        want_grads = [p.grad.clone() for p in policy.parameters()]
        policy.zero_grad()
        closed = policy.log_prob(states, actions)
        assert torch.equal(closed, log_probs)
        reinforce_loss(closed, weights).backward()
        for p, want_grad in zip(policy.parameters(), want_grads, strict=True):
            assert torch.equal(p.grad, want_grad)


def test_normalized_returns_divide_by_the_std_not_the_variance():
    # mean 2, unbiased std 2 (variance 4): a variance in the denominator would give +-0.5
    np.testing.assert_allclose(normalized_returns(np.array([4.0, 0.0, 2.0])), [1.0, -1.0, 0.0])
    g = np.array([10.0, 7.0, 1.0, 0.5])
    np.testing.assert_allclose(normalized_returns(g), (g - g.mean()) / g.std(ddof=1))


@pytest.mark.parametrize("shape", [(2,), (3, 2)])
def test_vector_action_sampler_draws_mean_plus_std_times_a_standard_normal(shape):
    """The sampler that trains every Box env but the lab's CartPole: action = mean + std * z, z
    the generator's standard normals in order (a twin generator replays them exactly), so a
    variance in place of the std, or any other scale, fails."""
    torch.manual_seed(0)
    policy = Policy(obs_dim=4, n_actions=None, hidden_size=8, std=3.0, action_shape=shape)
    obs = np.array([0.1, -0.2, 0.3, 0.05], dtype=np.float32)
    act = policy.actor(np.random.default_rng(7), scalar=False)
    twin = np.random.default_rng(7)
    mean = policy.deterministic_action(obs[None])[0]
    for _ in range(3):
        want = (mean.reshape(-1) + 3.0 * twin.standard_normal(int(np.prod(shape)))).reshape(shape)
        np.testing.assert_allclose(act(obs), want.astype(np.float32), rtol=1e-6, atol=1e-6)
    draws = np.stack([act(obs) for _ in range(4000)]) - mean
    assert draws.std() == pytest.approx(3.0, rel=0.05)


def test_value_baseline_learns_the_discounted_returns_to_go(tmp_path, monkeypatch):
    """The reference learner (a softmax env) regresses its critic on G_t = sum_k gamma^k r_t+k,
    not on undiscounted sums: CartPole-v1 pays 1 a step, so each episode's targets are the
    discounted returns-to-go of a vector of ones."""
    from inprocess import train_run

    targets = []
    real = ValueBaseline.update

    def record(self, states, returns):
        targets.append(np.array(returns, copy=True))
        return real(self, states, returns)

    monkeypatch.setattr(ValueBaseline, "update", record)
    rundir, _ = train_run(
        ["env=cartpole", "baseline=value", "algo.gamma=0.9", "algo.episodes=4", "eval.episodes=1"],
        tmp_path / "run",
    )
    lengths = np.loadtxt(rundir.file("rewards.csv"), delimiter=",", skiprows=1, usecols=3)
    assert len(targets) == len(lengths) == 4
    for got, length in zip(targets, lengths, strict=True):
        np.testing.assert_allclose(got, returns_to_go(np.ones(int(length)), 0.9))
        assert got[0] < length - 1  # discounted: below the undiscounted sum


def test_the_compiled_critic_learns_the_discounted_returns_to_go(tmp_path, monkeypatch):
    """The compiled backend (the lab CartPole, what trains by default) regresses its critic on
    the same G_t as the reference: every epoch's targets are the discounted returns-to-go."""
    from inprocess import train_run
    from rllab3.algorithms import reinforce_compiled

    targets = []
    real = reinforce_compiled.mse_critic_grads

    def record(w1t, b1, w2, b2, states, episode_targets, lengths):
        targets.extend(row[:n].copy() for row, n in zip(episode_targets, lengths, strict=True))
        return real(w1t, b1, w2, b2, states, episode_targets, lengths)

    monkeypatch.setattr(reinforce_compiled, "mse_critic_grads", record)
    run = ["baseline=value", "baseline.epochs=2", "algo.gamma=0.9", "algo.episodes=3"]
    rundir, _ = train_run([*run, "eval.episodes=1"], tmp_path / "run")
    lengths = np.loadtxt(rundir.file("rewards.csv"), delimiter=",", skiprows=1, usecols=3)
    assert len(targets) == 2 * len(lengths) == 6  # two epochs per episode
    for got, length in zip(targets, np.repeat(lengths, 2), strict=True):
        np.testing.assert_allclose(got, returns_to_go(np.ones(int(length)), 0.9), rtol=1e-6)
        assert got[0] < length - 1  # discounted: below the undiscounted sum
