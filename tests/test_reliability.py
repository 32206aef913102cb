"""Crash safety: SIGKILL/SIGTERM and exact resume, guards, refusals, bad files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import torch

from rllab3 import rundir as rd
from rllab3.rundir import drop_torn_last_line, read_csv_rows

EPISODES = 1500
BASE = [
    f"algo.episodes={EPISODES}",
    "eval.episodes=20",
    "checkpoint.every_episodes=100",
    "baseline=value",
    "seed=7",
    "progress=off",
]


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rllab3", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


def _rows(path: Path) -> int:
    try:
        with open(path, "rb") as fh:
            return max(fh.read().count(b"\n") - 1, 0)
    except FileNotFoundError:
        return 0


def _wait_rows(proc: subprocess.Popen, csv: Path, rows: int, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while _rows(csv) < rows:
        if proc.poll() is not None:
            pytest.fail(f"run ended before {rows} rows: {proc.stderr.read()}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"no {rows} rows after {timeout} s")
        time.sleep(0.005)


def _without_timing(path: Path) -> str:
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in ("wall_time_s",) if c in df.columns]).to_csv(index=False)


def _same_run(a: Path, b: Path) -> None:
    for name in ("rewards.csv", "losses.csv"):
        assert _without_timing(a / name) == _without_timing(b / name), name
    assert (a / "eval.csv").read_bytes() == (b / "eval.csv").read_bytes()
    for model in ("best_model.pt", "final_model.pt"):
        sa = torch.load(a / model, weights_only=True)["state_dict"]
        sb = torch.load(b / model, weights_only=True)["state_dict"]
        assert sa.keys() == sb.keys()
        for k in sa:
            assert torch.equal(sa[k], sb[k]), (model, k)
    keep = ("eval_return_mean", "eval_return_std", "train_timesteps", "best_episode", "status")
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert {k: sa[k] for k in keep} == {k: sb[k] for k in keep}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    """The run of BASE without interruption: what every interrupted and resumed run must equal."""
    root = tmp_path_factory.mktemp("reference")
    ref = _start([*BASE, "hydra.run.dir=ref"], root)
    assert ref.wait(timeout=300) == 0, ref.stderr.read()
    return root / "ref"


def test_sigkill_three_times_then_resume_is_identical_to_uninterrupted(tmp_path, uninterrupted):
    run = tmp_path / "run"
    args = [*BASE, f"hydra.run.dir={run}"]
    for moment in (250, 700, 1200):  # rows of rewards.csv at which the run is killed
        proc = _start(args if moment == 250 else ["resume=true", f"hydra.run.dir={run}"], tmp_path)
        _wait_rows(proc, run / "rewards.csv", moment)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert not (run / "summary.json").exists()
    proc = _start(["resume=true", f"hydra.run.dir={run}"], tmp_path)
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    _same_run(uninterrupted, run)
    assert len(pd.read_csv(run / "rewards.csv")) == EPISODES


def test_sigterm_stops_cleanly_and_resumes(tmp_path, uninterrupted):
    run = tmp_path / "run"
    proc = _start([*BASE, f"hydra.run.dir={run}"], tmp_path)
    _wait_rows(proc, run / "rewards.csv", 300)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    err = proc.stderr.read()
    assert "resume=true" in err and str(run) in err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    rows = len(pd.read_csv(run / "rewards.csv"))
    assert summary["train_episodes"] == rows  # the checkpoint holds every written row
    proc = _start(["resume=true", f"hydra.run.dir={run}"], tmp_path)
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    assert json.loads((run / "summary.json").read_text())["status"] == "completed"
    df = pd.read_csv(run / "rewards.csv")
    assert list(df["episode"]) == list(range(EPISODES))
    assert 0 < rows < EPISODES
    _same_run(uninterrupted, run)


def test_nan_guard_stops_with_failed_status_and_keeps_csvs(cli, tmp_path):
    res = cli("baseline.value=1e39", "algo.episodes=20", "progress=off", "hydra.run.dir=run")
    assert res.returncode == 1
    assert "loss became" in res.stderr and "episode 0" in res.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "failed" and "episode 0" in summary["error"]
    assert (tmp_path / "run" / "rewards.csv").exists()
    assert "Traceback" in (tmp_path / "run" / "error.log").read_text()


def test_completed_run_is_not_overwritten_unless_asked(cli, tmp_path):
    args = ("algo.episodes=10", "eval.episodes=2", "progress=off", "hydra.run.dir=run")
    assert cli(*args).returncode == 0
    before = (tmp_path / "run" / "rewards.csv").read_bytes()
    res = cli(*args, "seed=1")
    assert res.returncode == 2 and "overwrite=true" in res.stderr
    assert (tmp_path / "run" / "rewards.csv").read_bytes() == before
    res = cli(*args, "seed=1", "overwrite=true")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "run" / "rewards.csv").read_bytes() != before


def test_unwritable_output_directory_is_refused_before_training(cli, tmp_path):
    (tmp_path / "a_file").write_text("x")
    res = cli("hydra.run.dir=a_file/run")
    assert res.returncode == 2
    assert (
        res.stderr.strip().startswith("rllab3: error: hydra.run.dir")
        and "not a directory" in res.stderr
    )
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_corrupt_checkpoint_is_a_clear_error(cli, tmp_path, damage):
    run = tmp_path / "run"
    assert (
        cli(
            "algo.episodes=20", "checkpoint.every_episodes=10", "progress=off", "hydra.run.dir=run"
        ).returncode
        == 0
    )
    (run / "summary.json").unlink()  # pretend it was interrupted
    ckpt = run / "checkpoints" / "reinforce.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2] if damage == "truncate" else b"not a checkpoint")
    res = cli("resume=true", "hydra.run.dir=run")
    assert res.returncode == 2
    assert str(ckpt) in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_torn_last_line_is_dropped(tmp_path):
    p = tmp_path / "rewards.csv"
    p.write_text("episode,return\n0,1.0\n1,2")
    assert [r["episode"] for r in read_csv_rows(p)] == ["0"]
    assert drop_torn_last_line(p) and p.read_text() == "episode,return\n0,1.0\n"
    assert not drop_torn_last_line(p)


def test_csv_rows_reach_the_file_every_half_second_and_at_flush(tmp_path, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(rd.time, "monotonic", lambda: clock[0])
    log = rd.CsvLog(tmp_path / "rewards.csv", ["episode", "return"])
    path = log.path
    assert path.read_text() == "episode,return\n"  # the header at once
    log.write({"episode": 0, "return": 1.5})
    log.write({"episode": 1, "return": 2.0})
    assert path.read_text() == "episode,return\n"  # buffered
    clock[0] += rd.CsvLog.FLUSH_EVERY_S
    log.write({"episode": 2, "return": 3.0})  # half a second on: all three, whole lines
    assert path.read_text() == "episode,return\n0,1.5\n1,2.0\n2,3.0\n"
    log.write({"episode": 3, "return": 4.0})
    log.flush()  # what the Runner does before a checkpoint
    assert path.read_text().endswith("3,4.0\n")
    log.write({"episode": 4, "return": 5.0})
    log.close()
    assert [r["episode"] for r in read_csv_rows(path)] == ["0", "1", "2", "3", "4"]


# ----------------------------------------------------------------------------- other phases
def test_sigterm_in_the_test_phase_stops_and_resume_tests_again(tmp_path):
    run = tmp_path / "run"
    args = ["env=cartpole", "algo.episodes=20", "eval.episodes=1000", "progress=lines"]
    proc = _start([*args, f"hydra.run.dir={run}"], tmp_path)
    for line in proc.stderr:  # the run says when its test starts (a long one: episode by episode)
        if line.startswith("rllab3: testing"):
            proc.send_signal(signal.SIGTERM)
            break
    else:
        pytest.fail(f"the run never reached its test: {proc.wait(timeout=60)}")
    assert proc.wait(timeout=60) == 143
    err = proc.stderr.read()
    assert "stopping at the next safe point" in err and "resume with" in err, err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["train_episodes"] == 20
    assert not (run / "eval.csv").exists()
    proc = _start(["resume=true", f"hydra.run.dir={run}"], tmp_path)
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["eval_episodes"] == 1000
    assert len(pd.read_csv(run / "eval.csv")) == 1000
    assert len(pd.read_csv(run / "rewards.csv")) == 20


def test_a_stop_while_the_models_are_saved_finishes_them_then_stops(tmp_path):
    from inprocess import run_config
    from rllab3.config import to_container
    from rllab3.registry import ALGORITHMS
    from rllab3.runner import Runner

    run = run_config(["algo.episodes=5", "eval.episodes=3"])
    rundir = rd.RunDir(tmp_path / "run")
    rundir.ensure_writable()
    rundir.write_start(to_container(run), ["pytest"])
    learner = ALGORITHMS["reinforce"].make_learner(run)
    save_models = learner.save_models

    def saving(ctx):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while the models are being written
        save_models(ctx)

    learner.save_models = saving
    assert Runner(run, rundir, learner).execute()["status"] == "interrupted"
    for model in ("best_model.pt", "final_model.pt"):  # whole files
        assert torch.load(rundir.path / model, weights_only=True)["state_dict"]
    assert not (rundir.path / "eval.csv").exists()
    resumed = Runner(run, rundir, ALGORITHMS["reinforce"].make_learner(run), resume=True)
    summary = resumed.execute()
    assert summary["status"] == "completed" and summary["train_episodes"] == 5


def test_a_stop_request_ends_the_batched_test_within_a_step():
    import numpy as np

    from rllab3.evaluation import TestStopped, evaluate_batched_cartpole

    asked = []

    def stopping():
        asked.append(1)
        return len(asked) > 3

    with pytest.raises(TestStopped):
        evaluate_batched_cartpole(lambda s: np.zeros((len(s), 1)), 500, 1000, 0, stopping)
    assert len(asked) == 4
