"""An SB3 run stopped several times at random moments and resumed each time equals the same
run never stopped: every CSV (timing aside) and every tensor of both model zips (issue #32).

The fast tests stop in process through the Runner's stop flag (what SIGINT, SIGTERM and
SLURM's signal set), at steps drawn at random, three times; a stop takes effect where a
checkpoint is exact (as the next rollout starts), and the periodic checkpoints in between
are the ones a `kill -9` resumes from (the slow test kills the CLI). One algorithm of each
family runs with `make test`, the others with the slow set.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import run_cli
from inprocess import train_run, wait_for, without_wall_time

CSVS = ("rewards.csv", "losses.csv", "evaluations.csv", "eval.csv")
COMMON = ["eval.episodes=3", "progress=off", "seed=5"]
# name -> (overrides, budget in env steps): small rollouts, a checkpoint every few of them
FAST = {
    "ppo": ("algo=ppo algo.n_steps=128 algo.eval_freq=512 checkpoint.every_steps=256", 1536),
    "sac": ("algo=sac algo.learning_starts=100 algo.eval_freq=150 checkpoint.every_steps=40", 300),
    "dqn": (
        "algo=dqn env=cartpole algo.learning_starts=100 algo.eval_freq=400 "
        "checkpoint.every_steps=100",
        1200,
    ),
}
OFF_POLICY = "algo.learning_starts=100 checkpoint.every_steps=50"
SLOW = {
    # A2C dumps SB3's logger every 100 rollouts (losses.csv): counted from the run's start
    "a2c": ("algo=a2c algo.eval_freq=250 checkpoint.every_steps=50", 1000),
    "td3": (f"algo=td3 {OFF_POLICY}", 400),
    "ddpg": (f"algo=ddpg {OFF_POLICY}", 400),
    "tqc": (f"algo=tqc {OFF_POLICY}", 300),
    "crossq": (f"algo=crossq {OFF_POLICY}", 300),
    "qrdqn": ("algo=qrdqn env=cartpole algo.learning_starts=100 checkpoint.every_steps=100", 1200),
    "trpo": ("algo=trpo algo.n_steps=256 checkpoint.every_steps=256", 2048),
    "recurrent_ppo": ("algo=recurrent_ppo algo.n_steps=128 checkpoint.every_steps=128", 1024),
    "maskable_ppo": (
        "algo=maskable_ppo env=masked_choice algo.n_steps=256 checkpoint.every_steps=256",
        2048,
    ),
    # a MuJoCo simulation and a Box2D world, rebuilt by replaying the episode in progress
    "sac_hopper": (f"algo=sac env=gymnasium env.id=Hopper-v5 {OFF_POLICY}", 400),
    "ppo_lunar_lander": (
        "algo=ppo env=gymnasium env.id=LunarLander-v3 algo.n_steps=256 checkpoint.every_steps=256",
        2048,
    ),
    # VecNormalize's running returns and raw observation; Pendulum's episodes replayed
    "ppo_normalize": (
        "algo=ppo env=gymnasium env.id=Pendulum-v1 env.normalize.obs=true "
        "env.normalize.reward=true algo.n_steps=128 checkpoint.every_steps=256",
        1536,
    ),
}


def assert_same_run(a: Path, b: Path) -> None:
    """Every CSV (without its timing column) and every tensor of both model zips."""
    for name in CSVS:
        assert without_wall_time(a / name) == without_wall_time(b / name), name
    for model in ("final_model.zip", "best_model.zip"):
        with zipfile.ZipFile(a / model) as za, zipfile.ZipFile(b / model) as zb:
            tensors = [n for n in za.namelist() if n.endswith(".pth")]
            assert tensors and all(za.read(n) == zb.read(n) for n in tensors), model


def stopped_three_times(overrides: list[str], path: Path, episodes: int, seed: int) -> None:
    """Train ``overrides`` into ``path`` stopped three times, each once ``rewards.csv`` has
    reached a number of episodes drawn at random (of the uninterrupted run's ``episodes``),
    and resumed each time; the stop flag is the Runner's (what SIGINT, SIGTERM and SLURM's
    signal set)."""
    rewards = path / "rewards.csv"
    # in the first 70% of the run: each stop lands before the last rollout starts
    early = np.arange(1, max(int(episodes * 0.7), 4))
    resume = False
    for rows in sorted(np.random.default_rng(seed).choice(early, 3, replace=False)):

        def stop_requested(rows: int = int(rows)) -> bool:
            return rewards.exists() and len(rewards.read_text().splitlines()) > rows

        _, summary = train_run(overrides, path, resume=resume, stop_requested=stop_requested)
        assert summary["status"] == "interrupted", summary
        resume = True
    assert train_run(overrides, path, resume=True)[1]["status"] == "completed"


def _check(name: str, overrides: str, budget: int, tmp_path: Path, capfd) -> None:
    overrides = [*overrides.split(), f"algo.total_timesteps={budget}", *COMMON]
    reference, summary = train_run(overrides, tmp_path / "uninterrupted")
    stopped_three_times(overrides, tmp_path / "run", summary["train_episodes"], seed=len(name))
    assert "not exactly" not in capfd.readouterr().err  # no resume fell back to continuing
    assert_same_run(reference.path, tmp_path / "run")


@pytest.fixture(autouse=True)
def _rows_on_disk_at_once(monkeypatch):
    from rllab3 import rundir as rd

    monkeypatch.setattr(rd.CsvLog, "FLUSH_EVERY_S", 0.0)  # every row on disk: the stop trigger


@pytest.mark.parametrize("name", list(FAST))
def test_stopped_three_times_equals_uninterrupted(name, tmp_path, capfd):
    _check(name, *FAST[name], tmp_path, capfd)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SLOW))
def test_every_algorithm_stopped_three_times_equals_uninterrupted(name, tmp_path, capfd):
    _check(name, *SLOW[name], tmp_path, capfd)


def test_what_does_not_resume_exactly_says_so_in_one_line(tmp_path, capfd):
    overrides = ["algo=ppo", "algo.use_sde=true", "algo.n_steps=128", "checkpoint.every_steps=128"]
    overrides += ["algo.total_timesteps=512", *COMMON]
    rewards = tmp_path / "run" / "rewards.csv"

    def stop_requested() -> bool:
        return rewards.exists() and len(rewards.read_text().splitlines()) > 3

    train_run(overrides, tmp_path / "run", stop_requested=stop_requested)
    capfd.readouterr()
    assert train_run(overrides, tmp_path / "run", resume=True)[1]["status"] == "completed"
    notices = [line for line in capfd.readouterr().err.splitlines() if "not exactly" in line]
    assert notices == [
        "rllab3: notice: resume continues, not exactly: algo.use_sde=true (the exploration "
        "noise drawn as a rollout starts is not saved)"
    ]


# ----------------------------------------------------------------------------- kill -9
def _kill_at_random(args: list[str], cwd: Path, kills: int, seed: int) -> int:
    """The CLI into ``run``, SIGKILLed ``kills`` times at random moments after its first
    checkpoint, re-run with resume=true each time, then to the end; the kills that landed."""
    rng = np.random.default_rng(seed)
    pointer = cwd / "run" / "checkpoints" / "sb3_latest.json"
    landed, resume = 0, []
    for _ in range(kills):
        proc = subprocess.Popen(
            [sys.executable, "-m", "rllab3", *args, *resume],
            cwd=cwd, env={**os.environ, "MPLBACKEND": "Agg"},
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        before = pointer.stat().st_mtime_ns if pointer.exists() else None
        wait_for(
            lambda b=before: pointer.exists() and pointer.stat().st_mtime_ns != b, proc,
            "a new checkpoint",
        )  # fmt: skip
        time.sleep(float(rng.uniform(0, 1.5)))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            landed += 1
        proc.wait()
        resume = ["resume=true"]
    res = run_cli([*args, "resume=true"], cwd)
    assert res.returncode == 0, res.stderr
    assert "not exactly" not in res.stderr
    return landed


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        [*FAST["ppo"][0].split(), "algo.total_timesteps=6144"],
        [*FAST["sac"][0].split(), "algo.total_timesteps=1500"],
    ],
    ids=["ppo", "sac"],
)
def test_kill_9_three_times_then_resume_equals_uninterrupted(args, tmp_path):
    args = [*args, *COMMON, "hydra.run.dir=run"]
    reference = tmp_path / "reference"
    reference.mkdir()
    assert run_cli(args, reference).returncode == 0
    assert _kill_at_random(args, tmp_path, kills=3, seed=len(args)) >= 3
    assert_same_run(reference / "run", tmp_path / "run")
