"""A REINFORCE run stopped at an episode boundary (as SIGINT/SIGTERM and SLURM's time-limit
signal stop it: the CLI's stop flag) and resumed equals the same run never stopped.

In-process and small, so it runs with the fast suite; the signal delivery itself is covered by
tests/test_reliability.py and the slow sweep tests.
"""

from __future__ import annotations

import pytest
import torch

from inprocess import train_run, without_wall_time
from rllab3 import rundir as rd

RUN = ["baseline=value", "seed=7", "algo.episodes=40", "checkpoint.every_episodes=15"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    return train_run([*RUN, "eval.episodes=5"], tmp_path_factory.mktemp("ref") / "run")


@pytest.mark.parametrize("stop_after", [9, 15, 31])  # between checkpoints, at one, after two
def test_stopped_then_resumed_equals_uninterrupted(
    tmp_path, uninterrupted, stop_after, monkeypatch
):
    ref, ref_summary = uninterrupted
    path = tmp_path / "run"
    monkeypatch.setattr(rd.CsvLog, "FLUSH_EVERY_S", 0.0)  # every row on disk: the stop trigger

    def stop_requested() -> bool:  # the CLI's flag, set once `stop_after` rows are written
        rewards = path / "rewards.csv"
        return rewards.exists() and len(rewards.read_text().splitlines()) > stop_after

    rundir, summary = train_run([*RUN, "eval.episodes=5"], path, stop_requested=stop_requested)
    assert summary["status"] == "interrupted" and summary["train_episodes"] == stop_after
    assert not rundir.model_path("final", ".pt").exists()
    rundir, summary = train_run([*RUN, "eval.episodes=5"], path, resume=True)
    assert summary["status"] == "completed"
    for name in ("rewards.csv", "losses.csv"):
        assert without_wall_time(rundir.file(name)) == without_wall_time(ref.file(name)), name
    assert rundir.file("eval.csv").read_bytes() == ref.file("eval.csv").read_bytes()
    for which in ("best", "final"):
        a = torch.load(rundir.model_path(which, ".pt"), weights_only=True)["state_dict"]
        b = torch.load(ref.model_path(which, ".pt"), weights_only=True)["state_dict"]
        assert all(torch.equal(a[k], b[k]) for k in b), which
    keep = ("best_episode", "best_train_return", "train_timesteps", "eval_return_mean")
    assert {k: summary[k] for k in keep} == {k: ref_summary[k] for k in keep}
