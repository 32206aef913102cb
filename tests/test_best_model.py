"""REINFORCE's best-model rule and ``eval.model``, on real runs (the README's best-vs-final rests on
them).

The lab's rule: the best model is the policy right after the update of the episode with the
strictly highest training return so far, i.e. of the *first* episode that reaches the maximum.
The runs cap episodes at 50 steps, so several episodes tie at the maximum (a ``>=`` would pick
the last of them), and seed 3 makes the best model and the final one test differently.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from inprocess import run_config, train_run, without_wall_time
from rllab3.algorithms.reinforce import load_policy
from rllab3.evaluation import evaluate_sequential

EPISODES = 25
RUN = ["seed=3", "env.max_episode_steps=50", "eval.episodes=5"]


@pytest.fixture(scope="module")
def best_run(tmp_path_factory):
    """The run, its twin tested with ``eval.model=final``, and the same run stopped early."""
    root = tmp_path_factory.mktemp("best_model")
    runs = {
        "best": train_run([*RUN, f"algo.episodes={EPISODES}"], root / "best"),
        "final": train_run([*RUN, f"algo.episodes={EPISODES}", "eval.model=final"], root / "final"),
    }
    best_episode = runs["best"][1]["best_episode"]
    for n in (best_episode, best_episode + 1):  # stopped before / after the best episode's update
        runs[n] = train_run([*RUN, f"algo.episodes={n}"], root / f"stop{n}")
    return runs


def _weights(path):
    return torch.load(path, weights_only=True)["state_dict"]


def _same_weights(a, b) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_best_episode_is_the_first_strict_maximum_of_the_training_returns(best_run):
    rundir, summary = best_run["best"]
    returns = pd.read_csv(rundir.file("rewards.csv"))["return"].to_numpy()
    at_max = np.flatnonzero(returns == returns.max())
    assert len(at_max) >= 2, "the fixture needs a tie at the maximum"
    assert 0 < at_max[0] < EPISODES - 1
    assert summary["best_episode"] == at_max[0]
    assert summary["best_train_return"] == returns.max()
    info = torch.load(rundir.model_path("best", ".pt"), weights_only=True)["info"]
    assert info == {"episode": at_max[0], "train_return": returns.max()}


def test_best_model_is_the_final_model_of_the_run_stopped_after_the_best_episode(best_run):
    rundir, summary = best_run["best"]
    best = _weights(rundir.model_path("best", ".pt"))
    n = summary["best_episode"]
    after, before = (best_run[k][0].model_path("final", ".pt") for k in (n + 1, n))
    assert _same_weights(best, _weights(after))
    assert not _same_weights(best, _weights(before))  # the weights before its update
    assert not _same_weights(best, _weights(rundir.model_path("final", ".pt")))
    # Stopping early does not change the episodes before the stop.
    full = pd.read_csv(rundir.file("rewards.csv")).drop(columns="wall_time_s")
    short = pd.read_csv(best_run[n + 1][0].file("rewards.csv")).drop(columns="wall_time_s")
    pd.testing.assert_frame_equal(full.iloc[: n + 1], short)


@pytest.mark.parametrize("selected", ["best", "final"])
def test_eval_model_tests_the_weights_it_names(best_run, selected):
    rundir, summary = best_run[selected]
    run = run_config(RUN)
    tested = {}
    for which in ("best", "final"):
        act = load_policy(rundir.model_path(which, ".pt")).deterministic_action
        returns, lengths = evaluate_sequential(act, run.env, 5, seed=run.seed + run.eval.seed)
        tested[which] = (returns, lengths)
    assert not np.array_equal(tested["best"][0], tested["final"][0]), "fixture: models must differ"
    ev = pd.read_csv(rundir.file("eval.csv"))
    np.testing.assert_array_equal(ev["return"].to_numpy(), tested[selected][0])
    np.testing.assert_array_equal(ev["length"].to_numpy(), tested[selected][1])
    assert summary["selected_model"] == selected
    assert summary["eval_return_mean"] == pytest.approx(tested[selected][0].mean())
    for which in ("best", "final"):
        assert summary["eval_by_model"][which]["return_mean"] == pytest.approx(
            tested[which][0].mean()
        )
    # eval.model changes only the test: the same training, the same models.
    other = best_run["final" if selected == "best" else "best"][0]
    for name in ("rewards.csv", "losses.csv"):
        assert without_wall_time(rundir.file(name)) == without_wall_time(other.file(name))
    for which in ("best", "final"):
        assert _same_weights(
            _weights(rundir.model_path(which, ".pt")), _weights(other.model_path(which, ".pt"))
        )


def test_the_reference_learner_keeps_the_first_of_tied_best_episodes(tmp_path):
    """The softmax learner (env=cartpole trains through ``Reinforce.autograd_update``, not the
    compiled backend) applies the same strict rule: with episodes capped at 12 steps most of
    them tie at the cap, and the best model is the first to reach it."""
    rundir, summary = train_run(
        ["env=cartpole", "env.max_episode_steps=12", "algo.episodes=20", "eval.episodes=2"],
        tmp_path / "softmax",
    )
    returns = pd.read_csv(rundir.file("rewards.csv"))["return"].to_numpy()
    at_max = np.flatnonzero(returns == returns.max())
    assert len(at_max) >= 2, "the fixture needs a tie at the maximum"
    assert summary["best_episode"] == at_max[0]
    info = torch.load(rundir.model_path("best", ".pt"), weights_only=True)["info"]
    assert info["episode"] == at_max[0]
