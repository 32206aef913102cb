"""The study's experiment configs: each composes, every job of its sweep validates, and the
grids are the study's (study = table1 + table2 through the `cell` group)."""

from __future__ import annotations

import re
import shutil
import subprocess
from functools import cache
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import MissingConfigException
from omegaconf import OmegaConf

from rllab3.cli import SWEPT_KEYS_ENV, conf_dir, job_overrides
from rllab3.registry import ALGORITHMS, validate
from rllab3.report import build_report
from rllab3.rundir import find_runs

EXPERIMENTS = ("table1", "table2", "study", "study_sb3", "quick", "envs")
SEEDS = {0, 1, 2, 3, 4}
BASELINES = ("none", "constant", "normalized", "value")
# The study runs SAC through sbx (cell sac_sbx); study_sb3 is the same grid with SB3's SAC.
CELLS = [f"reinforce_{b}" for b in BASELINES] + ["ppo", "sac_sbx"]
CELLS_SB3 = [*CELLS[:-1], "sac"]
SB3 = ("ppo", "sac")
needs_sb3 = pytest.mark.skipif(
    not all(a in ALGORITHMS for a in SB3), reason="PPO/SAC are not registered on this branch yet"
)


def _jobs(name: str, *extra: str) -> list[list[str]]:
    jobs = job_overrides(["-m", f"+experiment={name}", *extra])
    assert jobs is not None
    return jobs


@cache
def _composed(name: str) -> tuple:
    """Every job of experiment ``name``, composed and validated (once per test session)."""
    return tuple(_compose_all(_jobs(name)))


def _compose_all(jobs: list[list[str]]) -> list:
    """Compose and validate every job; None for a job whose algo config is not on this branch."""
    out = []
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        for overrides in jobs:
            try:
                cfg = compose("config", overrides=overrides, return_hydra_config=True)
            except MissingConfigException as err:
                assert any(a in str(err) for a in SB3 if a not in ALGORITHMS), err
                out.append(None)
                continue
            run = validate(_without_hydra(cfg))
            out.append((cfg, run))
    return out


def _without_hydra(cfg):
    return OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])


@pytest.fixture(autouse=True)
def _restore_swept_keys(monkeypatch):
    """job_overrides() records the swept keys in the environment; undo it after each test."""
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")


def _cells(jobs: list[list[str]]) -> list[tuple[str, int]]:
    cells = []
    for job in jobs:
        d = dict(o.lstrip("+").split("=", 1) for o in job)
        cells.append((d.get("cell"), int(d["seed"])))
    return cells


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_file_is_global_and_named(name):
    path = conf_dir() / "experiment" / f"{name}.yaml"
    text = path.read_text()
    assert text.startswith("# @package _global_\n")
    assert f"experiment_name: {name}\n" in text


def test_envs_is_seventeen_cells_times_five_seeds_on_their_envs():
    composed = _composed("envs")
    assert len(composed) == 85
    got = {(r.algo.name, r.baseline.name, r.env.id) for _, r in composed}
    reinforce = {
        ("reinforce", b, e) for b in BASELINES for e in ("Pendulum-v1", "CartPole-v1", "Acrobot-v1")
    }
    sb3 = {
        ("ppo", "none", "Pendulum-v1"),
        ("sac", "none", "Pendulum-v1"),
        ("ppo", "none", "MountainCarContinuous-v0"),
        ("ppo", "none", "Acrobot-v1"),
        ("dqn", "none", "CartPole-v1"),
    }
    assert got == reinforce | sb3
    by_cell = {(r.algo.name, r.env.id): r.algo for _, r in composed}
    sac = by_cell[("sac", "Pendulum-v1")]  # rl-zoo's: 20k steps, lr 1e-3, SB3's batch 256
    assert (sac.total_timesteps, sac.learning_rate, sac.batch_size) == (20000, 1e-3, 256)
    assert by_cell[("ppo", "Pendulum-v1")].n_envs == 4  # rl-zoo's
    assert {r.seed for _, r in composed} == SEEDS


def test_table1_is_reinforce_baselines_times_five_seeds():
    composed = _composed("table1")
    assert len(composed) == 20
    got = {(r.algo.name, r.baseline.name, r.seed) for _, r in composed}
    assert got == {("reinforce", b, s) for b in BASELINES for s in SEEDS}
    for cfg, run in composed:
        assert run.algo.episodes == 10000 and run.eval.episodes == 100
        assert run.experiment_name == "table1"
        assert str(cfg.hydra.sweep.dir).startswith("outputs/multirun/table1/")


def test_study_and_quick_sweep_the_same_cells_times_five_seeds():
    study, quick = _jobs("study"), _jobs("quick")
    assert sorted(_cells(study)) == sorted((c, s) for c in CELLS for s in SEEDS)
    assert sorted(_cells(_jobs("study_sb3"))) == sorted((c, s) for c in CELLS_SB3 for s in SEEDS)
    assert sorted(_cells(quick)) == sorted((f"quick/{c}", s) for c in CELLS for s in SEEDS)


def test_reinforce_cells_of_study_and_quick_compose_with_their_budgets():
    for name, episodes, eval_episodes in (("study", 10000, 100), ("quick", 30, 5)):
        for item in _composed(name):
            if item is None:
                continue
            _, run = item
            if run.algo.name == "reinforce":
                assert (run.algo.episodes, run.eval.episodes) == (episodes, eval_episodes)
                assert run.experiment_name == name


def test_command_line_seeds_override_the_experiment_seeds():
    jobs = _jobs("study", "seed=7")
    assert {s for _, s in _cells(jobs)} == {7} and len(jobs) == len(CELLS)
    jobs = _jobs("quick", "+cell=quick/reinforce_none", "seed=0,1")
    assert _cells(jobs) == [("quick/reinforce_none", 0), ("quick/reinforce_none", 1)]


@needs_sb3
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_job_of_every_experiment_validates(name):
    composed = _composed(name)
    assert all(item is not None for item in composed)


@needs_sb3
def test_study_is_the_union_of_table1_and_table2():
    def settings(name):
        return sorted((r.algo.name, r.baseline.name, r.seed) for _, r in _composed(name))

    assert settings("study") == sorted(settings("table1") + settings("table2"))
    assert settings("study_sb3") == settings("study")
    backends = {
        name: {r.algo.backend.value for _, r in _composed(name) if r.algo.name == "sac"}
        for name in ("table2", "study", "study_sb3")
    }
    assert backends == {"table2": {"sb3"}, "study": {"sbx"}, "study_sb3": {"sb3"}}
    assert {(a, b) for a, b, _ in settings("table2")} == {("ppo", "none"), ("sac", "none")}


# ----------------------------------------------------------------------------- end to end
def _quick_cells_here() -> list[str]:
    return [f"quick/{c}" for c in CELLS if c.split("_")[0] in ALGORITHMS]


@pytest.mark.slow
def test_quick_runs_end_to_end_and_reports(cli, tmp_path):
    """`make reproduce QUICK=1` in small: the quick sweep, then the report on its runs."""
    cells = _quick_cells_here()
    res = cli(
        "-m",
        "+experiment=quick",
        f"+cell={','.join(cells)}",
        "progress=off",
        "hydra.sweep.dir=sweep",
        timeout=1800,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert len(find_runs(tmp_path / "sweep")) == 5 * len(cells)
    report = build_report([tmp_path / "sweep"], tmp_path / "report", progress=False)
    assert not report.skipped, report.skipped
    t1 = pd.read_csv(tmp_path / "report" / "table1.csv")
    assert t1["baseline"].tolist() == list(BASELINES)
    assert (t1["seeds"] == 5).all() and (t1["train_episodes"] == 30).all()
    assert {"figure1", "figure2", "figure4"} <= set(report.figures)
    if all(a in ALGORITHMS for a in SB3):
        t2 = pd.read_csv(tmp_path / "report" / "table2.csv")
        assert t2["method"].tolist() == [
            "PPO",
            "PPO (lab report)",
            "SAC (sbx)",
            "SAC (lab report)",
        ]
        assert "figure3" in report.figures


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.parametrize(
    ("quick", "backend", "experiment"),
    [("1", "sbx", "quick"), ("", "sbx", "study"), ("", "sb3", "study_sb3")],
)
def test_make_reproduce_runs_the_experiment_then_its_report(quick, backend, experiment):
    """`make -n` prints the commands without running anything (no venv, no training)."""
    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run(
        [
            "make",
            "-n",
            "-C",
            str(repo),
            "reproduce",
            f"QUICK={quick}",
            "LAUNCHER=joblib",
            f"SAC_BACKEND={backend}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    out = res.stdout
    sweep = re.search(rf"hydra\.sweep\.dir=(outputs/multirun/{experiment}/\S+)", out)
    assert sweep, out
    assert f"-m rllab3 -m +experiment={experiment} hydra/launcher=joblib" in out
    assert f"-m rllab3.report {sweep.group(1)} --out outputs/report/{experiment}" in out


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_reproduce_trains_the_reinforce_seeds_with_the_vectorized_launcher():
    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run(
        ["make", "-n", "-C", str(repo), "reproduce"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0, res.stderr
    assert "-m rllab3 -m +experiment=study hydra/launcher=vectorized" in res.stdout
