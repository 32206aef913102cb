"""REINFORCE's trainer wired together: its logged losses recomputed by hand from a replay, and a
golden record of 50 episodes per baseline (a regression fixture, ``tests/golden/README.md``).

The unit tests check each function (returns-to-go, baselines, the loss) alone; these check that
the trainer feeds them the config's gamma, baseline and learning rate and logs what it minimised.
"""

from __future__ import annotations

import importlib.util
import math
import random
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from inprocess import one_thread, run_config, train_run
from rllab3.algorithms.reinforce import Policy
from rllab3.baselines import ValueBaseline
from rllab3.envs import make_env

GOLDEN = Path(__file__).resolve().parent / "golden"
# Every wired number away from its default, so a trainer that ignores one of them shows.
SETTINGS = [
    "algo.gamma=0.9",
    "algo.lr=0.02",
    "algo.policy.std=2.0",
    "algo.policy.hidden_size=16",
    "seed=5",
]
BASELINES = {
    "none": ["baseline=none"],
    "constant": ["baseline=constant", "baseline.value=7.5"],
    "normalized": ["baseline=normalized"],
    "value": ["baseline=value", "baseline.lr=0.05", "baseline.hidden_size=8", "baseline.epochs=2"],
}
EPISODES = 3


def _discounted(length: int, gamma: float) -> list[float]:
    """G_t = sum_{k >= t} gamma^(k - t) * 1, term by term (every reward is +1)."""
    return [sum(gamma ** (k - t) for k in range(t, length)) for t in range(length)]


def _advantages(base, g: list[float], states: torch.Tensor, critic) -> list[float]:
    if base.name == "none":
        return g
    if base.name == "constant":
        return [x - base.value for x in g]
    if base.name == "normalized":
        mean = sum(g) / len(g)
        std = math.sqrt(sum((x - mean) ** 2 for x in g) / (len(g) - 1)) if len(g) > 1 else 0.0
        return [(x - mean) / max(std, base.eps) for x in g]
    with torch.no_grad():  # V(s_t) from before the critic's update of this episode
        values = critic(states).tolist()
    return [x - v for x, v in zip(g, values, strict=True)]


def _replay(overrides: list[str]) -> tuple[list[int], list[float], list[float]]:
    """The run re-acted from its seed; each episode's loss -(1/T) sum log pi(a|s) G' by hand."""
    run = run_config(overrides)
    algo, base = run.algo, run.baseline
    random.seed(run.seed)
    np.random.seed(run.seed)
    torch.manual_seed(run.seed)
    rng = np.random.default_rng(run.seed)
    env = make_env(run.env)
    env.reset(seed=run.seed)
    env.action_space.seed(run.seed)
    p = algo.policy
    policy = Policy(4, None, p.hidden_size, p.init.value, p.std, p.squash.value)
    optimizer = torch.optim.Adam(policy.parameters(), lr=algo.lr)
    critic = (
        ValueBaseline(4, base.hidden_size, base.lr, base.epochs) if base.name == "value" else None
    )
    lengths, losses, value_losses = [], [], []
    for _ in range(algo.episodes):
        obs, _ = env.reset()
        act, states, actions, done = policy.actor(rng), [], [], False
        while not done:
            action = act(obs)
            states.append(obs)
            actions.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        s = torch.as_tensor(np.stack(states))
        weights = _advantages(base, _discounted(len(actions), algo.gamma), s, critic)
        mean = policy(s)
        a = torch.tensor(actions, dtype=torch.float32)
        log_pi = -0.5 * ((a - mean) / p.std) ** 2 - math.log(p.std) - 0.5 * math.log(2 * math.pi)
        loss = -(log_pi * torch.tensor(weights, dtype=torch.float32)).sum() / len(actions)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if critic is not None:
            value_losses.append(critic.update(s, np.array(_discounted(len(actions), algo.gamma))))
        lengths.append(len(actions))
        losses.append(loss.item())
    return lengths, losses, value_losses


@pytest.mark.parametrize("update", ["compiled", "autograd"])
@pytest.mark.parametrize("baseline", list(BASELINES))
def test_logged_losses_are_the_replayed_episodes_losses(tmp_path, baseline, update):
    """Both update engines (``algo.update``) train what the replay computes by hand."""
    overrides = [
        *SETTINGS,
        *BASELINES[baseline],
        f"algo.update={update}",
        f"algo.episodes={EPISODES}",
        "eval.episodes=1",
    ]
    rundir, _ = train_run(overrides, tmp_path / "run")
    rewards = pd.read_csv(rundir.file("rewards.csv"))
    logged = pd.read_csv(rundir.file("losses.csv"))
    with one_thread():
        lengths, losses, value_losses = _replay(overrides)
    assert rewards["length"].tolist() == lengths and len(set(lengths)) > 1
    assert logged["update"].tolist() == list(range(EPISODES))
    assert logged["timesteps"].tolist() == np.cumsum(lengths).tolist()
    np.testing.assert_allclose(logged["loss"], losses, rtol=1e-5, atol=1e-6)
    if baseline == "value":
        np.testing.assert_allclose(logged["value_loss"], value_losses, rtol=1e-5, atol=1e-6)
    else:
        assert "value_loss" not in logged.columns


def _golden_module():
    spec = importlib.util.spec_from_file_location("regenerate", GOLDEN / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("baseline", ["none", "constant", "normalized", "value"])
def test_fifty_episodes_equal_the_golden_files(tmp_path, baseline):
    """Regression fixture: the bytes the code wrote when the fixture was made (timing dropped)."""
    golden = _golden_module()
    files = golden.golden_files(baseline, tmp_path / "run")
    for name, text in files.items():
        want = (GOLDEN / f"reinforce_{baseline}" / name).read_text(encoding="utf-8")
        assert len(text.splitlines()) == golden.EPISODES + 1
        assert text == want, f"{name} of baseline={baseline} differs from tests/golden"


def test_the_autograd_update_trains_through_reinforce_py_and_alone(monkeypatch, tmp_path):
    """``algo.update=autograd`` runs reinforce.py's update (the reference), not the compiled
    backend, and the vectorized launcher never groups it."""
    from rllab3.algorithms import reinforce_compiled
    from rllab3.launch.groups import group_key

    def no_group(*args, **kwargs):
        raise AssertionError("the compiled group engine ran")

    monkeypatch.setattr(reinforce_compiled.Lockstep, "train_round", no_group)
    train_run(["algo.update=autograd", "algo.episodes=2", "eval.episodes=1"], tmp_path / "a")
    with pytest.raises(AssertionError, match="group engine"):
        train_run(["algo.episodes=2", "eval.episodes=1"], tmp_path / "c")
    assert group_key(run_config(["algo.update=autograd"])) is None
    assert group_key(run_config(["algo.update=compiled"])) is not None
