"""The parameter NaN/inf guard: its message names the parameter and the episode, and a run whose
update leaves a non-finite weight stops before writing a checkpoint or a model from it."""

from __future__ import annotations

import pytest
import torch

from inprocess import train_run
from rllab3.algorithms.reinforce import Policy
from rllab3.numerics import NumericalError, guard_finite_params


def test_guard_names_the_parameter_and_where():
    policy = Policy(4, None, hidden_size=8)
    guard_finite_params(policy, "episode 7")  # finite: nothing happens
    with torch.no_grad():
        policy.fc2.bias[0] = float("inf")
    with pytest.raises(NumericalError) as err:
        guard_finite_params(policy, "episode 7")
    assert str(err.value) == "parameter fc2.bias holds NaN/inf at episode 7; the run was stopped"
    with torch.no_grad():
        policy.fc2.bias[0] = 0.0
        policy.fc1.weight[3, 1] = float("nan")
    with pytest.raises(NumericalError, match=r"^parameter fc1\.weight holds NaN/inf at episode 0;"):
        guard_finite_params(policy, "episode 0")


@pytest.fixture
def update_leaves_nan(monkeypatch):
    """Adam's real step, then fc1.weight[0, 0] = NaN: an update that broke the weights while the
    episode's loss was finite (the loss guard cannot see it)."""
    step = torch.optim.Adam.step

    def broken_step(self, *args, **kwargs):
        out = step(self, *args, **kwargs)
        with torch.no_grad():
            self.param_groups[0]["params"][0][0, 0] = float("nan")
        return out

    monkeypatch.setattr(torch.optim.Adam, "step", broken_step)


@pytest.mark.parametrize(
    ("overrides", "where"),
    [
        (["algo.episodes=1"], "episode 0"),  # the guard before the models are saved
        (["algo.episodes=5", "checkpoint.every_episodes=1"], "episode 0"),  # before a checkpoint
    ],
)
def test_run_stops_with_the_parameter_and_episode(tmp_path, update_leaves_nan, overrides, where):
    with pytest.raises(NumericalError) as err:
        train_run([*overrides, "eval.episodes=1"], tmp_path / "run")
    assert str(err.value) == f"parameter fc1.weight holds NaN/inf at {where}; the run was stopped"
    run = tmp_path / "run"
    assert not (run / "final_model.pt").exists() and not (run / "best_model.pt").exists()
    assert not (run / "checkpoints" / "reinforce.pt").exists()
