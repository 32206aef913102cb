"""End-to-end runs of ``python -m rllab3`` on tiny budgets."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import torch

from conftest import run_cli
from rllab3.algorithms.reinforce import load_policy
from rllab3.rundir import RunDir

RUN_FILES = (
    "config.yaml",
    "command.txt",
    "meta.json",
    "rewards.csv",
    "losses.csv",
    "eval.csv",
    "summary.json",
    "best_model.pt",
    "final_model.pt",
)
TINY = ["algo.episodes=50", "eval.episodes=5", "progress=off"]
BASELINES = ("none", "constant", "normalized", "value")


@pytest.fixture(scope="module")
def baseline_runs(tmp_path_factory):
    """The four baselines as one sweep: Hydra's basic launcher runs them in turn in one process
    (one interpreter start-up, not four)."""
    root = tmp_path_factory.mktemp("cli")
    args = ["-m", "algo=reinforce", f"baseline={','.join(BASELINES)}", *TINY]
    res = run_cli([*args, "hydra.sweep.dir=sweep", "hydra.sweep.subdir=${baseline.name}"], root)
    assert res.returncode == 0, res.stderr
    return {baseline: root / "sweep" / baseline for baseline in BASELINES}


@pytest.mark.parametrize("baseline", BASELINES)
def test_each_baseline_writes_the_full_run_directory(baseline_runs, baseline):
    run = baseline_runs[baseline]
    for name in RUN_FILES:
        assert (run / name).is_file(), name
    summary = json.loads((run / "summary.json").read_text())
    for key in (
        "status",
        "algo",
        "baseline",
        "env",
        "seed",
        "train_episodes",
        "train_timesteps",
        "train_time_s",
        "eval_episodes",
        "eval_return_mean",
        "eval_return_std",
        "selected_model",
    ):
        assert key in summary, key
    assert summary["status"] == "completed" and summary["baseline"] == baseline
    rewards = pd.read_csv(run / "rewards.csv")
    assert list(rewards.columns[:5]) == ["episode", "timesteps", "return", "length", "wall_time_s"]
    assert len(rewards) == 50 and rewards["timesteps"].iloc[-1] == summary["train_timesteps"]
    assert (rewards["return"] == rewards["length"]).all()
    losses = pd.read_csv(run / "losses.csv")
    assert len(losses) == 50 and {"update", "timesteps", "loss"} <= set(losses.columns)
    ev = pd.read_csv(run / "eval.csv")
    assert len(ev) == 5 and ev["return"].mean() == pytest.approx(summary["eval_return_mean"])
    meta = json.loads((run / "meta.json").read_text())
    assert {"git", "packages", "environment", "machine", "started_at"} <= set(meta)
    assert "torch" in meta["packages"]
    # the run's interpreter is the venv make test synced from uv.lock, and nothing differs from it
    assert meta["environment"]["matches_lock"] is True, meta["environment"]
    assert meta["environment"]["lockfile"]["path"].endswith("uv.lock")
    policy = load_policy(run / "best_model.pt")
    assert policy(torch.zeros(1, 4)).shape == (1,)
    assert f"baseline={baseline}" in (run / "command.txt").read_text()
    assert RunDir(run).read_config()["baseline"]["name"] == baseline


def test_discrete_cartpole_uses_a_softmax_policy(cli, tmp_path):
    res = cli("env=cartpole", *TINY, "hydra.run.dir=run")
    assert res.returncode == 0, res.stderr
    policy = load_policy(tmp_path / "run" / "best_model.pt")
    assert policy.discrete and policy(torch.zeros(1, 4)).shape == (1, 2)


def _csv_bytes(path, drop=("wall_time_s",)):
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in drop if c in df.columns]).to_csv(index=False)


def test_same_seed_same_csvs_other_seed_differs(cli, tmp_path):
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        res = cli("baseline=value", *TINY, f"seed={seed}", f"hydra.run.dir={name}")
        assert res.returncode == 0, res.stderr
    for csv in ("rewards.csv", "losses.csv", "eval.csv"):
        assert _csv_bytes(tmp_path / "a" / csv) == _csv_bytes(tmp_path / "b" / csv), csv
    assert _csv_bytes(tmp_path / "a" / "rewards.csv") != _csv_bytes(tmp_path / "c" / "rewards.csv")
    assert (tmp_path / "a" / "eval.csv").read_bytes() == (tmp_path / "b" / "eval.csv").read_bytes()


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("algo.episodes=-3", "algo.episodes"),
        ("algo.policy.std=0", "algo.policy.std"),
        ("seed=abc", "seed"),
        ("baseline.value=foo", "baseline.value"),
    ],
)
def test_bad_value_one_line_exit_2_no_files(cli, tmp_path, override, key):
    res = cli(override, "hydra.run.dir=run")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"rllab3: error: {key}"), res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    assert not (tmp_path / "run").exists()
    assert not (tmp_path / "outputs").exists()


def test_bad_value_in_a_sweep_is_refused_before_any_job(cli, tmp_path):
    res = cli("-m", "seed=0,1", "algo.episodes=0")
    assert res.returncode == 2 and "algo.episodes" in res.stderr
    assert not (tmp_path / "outputs").exists() and not (tmp_path / "multirun").exists()


def test_unknown_option_is_one_line_with_hydras_choices(cli, tmp_path):
    res = cli("baseline=median", "hydra.run.dir=run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [
        "rllab3: error: baseline: no option 'median'; choose one of: constant, none, normalized,"
        " value"
    ]
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_sweep_names_job_dirs_from_config(cli, tmp_path):
    res = cli(
        "-m",
        "baseline=none,constant,normalized,value",
        "seed=0,1",
        *TINY,
        "hydra.sweep.dir=sweep",
        timeout=900,
    )
    assert res.returncode == 0, res.stderr
    jobs = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    expected = sorted(
        f"baseline={b},seed={s}"
        for b in ("none", "constant", "normalized", "value")
        for s in (0, 1)
    )
    assert jobs == expected
    for job in jobs:
        assert RunDir(tmp_path / "sweep" / job).is_completed()


def test_runs_from_any_working_directory(cli, tmp_path):
    sub = tmp_path / "deep" / "er"
    sub.mkdir(parents=True)
    res = cli(*TINY, f"hydra.run.dir={sub}/run")
    assert res.returncode == 0, res.stderr
    assert "test return" in res.stdout


def test_help_lists_the_groups(cli):
    res = cli("--help")
    assert res.returncode == 0
    assert "baseline: constant, none, normalized, value" in res.stdout
    envs = (
        "acrobot, atari, cartpole, continuous_cartpole, gymnasium, masked_choice, "
        "mountain_car_continuous, pendulum"
    )
    assert f"env: {envs}" in res.stdout
    assert "sb3_defaults" not in res.stdout  # a source the algo YAMLs compose, not a choice
    assert "resume=true" in res.stdout


def _scalar_tags(logdir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(logdir))
    acc.Reload()
    return set(acc.Tags()["scalars"])


def test_tensorboard_uses_the_same_tags_for_reinforce_and_ppo(cli, tmp_path):
    res = cli("baseline=value", *TINY, "logger.tensorboard=true", "hydra.run.dir=rf")
    assert res.returncode == 0, res.stderr
    res = cli(
        "algo=ppo",
        "algo.total_timesteps=1024",
        "algo.n_steps=512",
        "eval.episodes=2",
        "progress=off",
        "logger.tensorboard=true",
        "hydra.run.dir=ppo",
    )
    assert res.returncode == 0, res.stderr
    reinforce, ppo = (
        _scalar_tags(tmp_path / "rf" / "tensorboard"),
        _scalar_tags(tmp_path / "ppo" / "tensorboard"),
    )
    shared = {"rollout/ep_rew_mean", "train/loss", "time/fps"}
    assert shared <= reinforce and shared <= ppo
    assert "train/value_loss" in reinforce and "train/value_loss" in ppo
