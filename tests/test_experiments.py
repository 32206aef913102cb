"""The study's experiment configs: each composes, every job of its sweep validates, and the
grids are the study's (study + study_seeds = table1 + table2 through the `cell` group); each
ablation differs from the study in exactly its factor."""

from __future__ import annotations

import dataclasses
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

from rllab3.config import ConfigError, EnvConfig
from rllab3.launch.compose import SWEPT_KEYS_ENV, conf_dir, job_overrides, run_config
from rllab3.registry import ALGORITHMS
from rllab3.report import build_report
from rllab3.rundir import find_runs

ABLATIONS = ("ablation_std", "ablation_truncation", "ablation_model", "ablation_force")
EXPERIMENTS = ("table1", "table2", "study", "study_sb3", "quick", "envs", *ABLATIONS)
SEEDS = {0, 1, 2, 3, 4}
STUDY_SEEDS = set(range(10))  # every cell; study_seeds adds REINFORCE's 10-19
MORE_SEEDS = set(range(10, 20))
BASELINES = ("none", "constant", "normalized", "value")
# The study runs SAC through sbx (cell sac_sbx); study_sb3 is the same grid with SB3's SAC.
CELLS = [f"reinforce_{b}" for b in BASELINES] + ["ppo", "sac_sbx"]
CELLS_SB3 = [*CELLS[:-1], "sac"]
SB3 = ("ppo", "sac")
# rl-zoo's presets of these envs cells normalise (env.normalize): refused, naming the key, on a
# branch whose env schema does not have it yet (issue #30's wrappers), run where it does.
HAS_NORMALIZE = "normalize" in {f.name for f in dataclasses.fields(EnvConfig)}
NORMALIZED_CELLS = {("ppo", "Acrobot-v1"), ("ppo", "MountainCarContinuous-v0")}
NOT_YET = "refused: env.normalize"
needs_sb3 = pytest.mark.skipif(
    not all(a in ALGORITHMS for a in SB3), reason="PPO/SAC are not registered on this branch yet"
)


def _jobs(name: str, *extra: str) -> list[list[str]]:
    jobs = job_overrides(["-m", f"+experiment={name}", *extra])
    assert jobs is not None
    return jobs


@cache
def _composed(name: str, *extra: str) -> tuple:
    """Every job of experiment ``name`` (with overrides ``extra``), composed and validated (once
    per test session)."""
    return tuple(_compose_all(_jobs(name, *extra)))


def _compose_all(jobs: list[list[str]]) -> list:
    """Compose and validate every job (its hyperparams preset applied, as rllab3 runs it); None
    for a job whose algo config is not on this branch, NOT_YET for one that needs env.normalize
    where the schema lacks it."""
    out = []
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        for overrides in jobs:
            try:
                cfg = compose("config", overrides=overrides, return_hydra_config=True)
            except MissingConfigException as err:
                assert any(a in str(err) for a in SB3 if a not in ALGORITHMS), err
                out.append(None)
                continue
            try:
                run = run_config(cfg)
            except ConfigError as err:
                assert not HAS_NORMALIZE and "sets env.normalize" in str(err), err
                out.append(NOT_YET)
                continue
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


@pytest.mark.parametrize("name", [*EXPERIMENTS, "study_seeds"])
def test_experiment_file_is_global_and_named(name):
    path = conf_dir() / "experiment" / f"{name}.yaml"
    text = path.read_text()
    assert text.startswith("# @package _global_\n")
    # study_seeds adds seeds to the study's sweep: its runs are the study's
    assert f"experiment_name: {'study' if name == 'study_seeds' else name}\n" in text


def test_envs_is_seventeen_cells_times_five_seeds_on_their_envs():
    composed = [c for c in _composed("envs") if c != NOT_YET]
    assert len(composed) == 85 - (0 if HAS_NORMALIZE else 10)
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
    if not HAS_NORMALIZE:
        sb3 = {s for s in sb3 if s[::2] not in NORMALIZED_CELLS}
    assert got == reinforce | sb3
    by_cell = {(r.algo.name, r.env.id): r for _, r in composed}
    sac = by_cell[("sac", "Pendulum-v1")].algo  # rl-zoo's: 20k steps, lr 1e-3, SB3's batch 256
    assert (sac.total_timesteps, sac.learning_rate, sac.batch_size) == (20000, 1e-3, 256)
    assert (sac.gradient_steps, sac.backend.value) == (1, "sbx")  # SB3's; the cell's own
    assert by_cell[("ppo", "Pendulum-v1")].algo.n_envs == 4  # rl-zoo's
    dqn = by_cell[("dqn", "CartPole-v1")]
    assert (dqn.algo.train_freq, dqn.algo.gradient_steps, dqn.algo.policy_kwargs) == (
        256,
        128,
        {"net_arch": [256, 256]},
    )
    sources = [r.hyperparams.source for r in by_cell.values() if r.algo.name != "reinforce"]
    assert all(s.startswith("rl-zoo3 ") for s in sources)  # every SB3 cell is rl-zoo3's preset
    assert {r.seed for _, r in composed} == SEEDS


def test_table1_is_reinforce_baselines_times_twenty_seeds():
    composed = _composed("table1")
    assert len(composed) == 80
    got = {(r.algo.name, r.baseline.name, r.seed) for _, r in composed}
    assert got == {("reinforce", b, s) for b in BASELINES for s in STUDY_SEEDS | MORE_SEEDS}
    for cfg, run in composed:
        assert run.algo.episodes == 10000 and run.eval.episodes == 100
        assert run.experiment_name == "table1"
        assert str(cfg.hydra.sweep.dir).startswith("outputs/multirun/table1/")


def test_study_and_quick_sweep_the_same_cells():
    study, quick = _jobs("study"), _jobs("quick")
    assert sorted(_cells(study)) == sorted((c, s) for c in CELLS for s in STUDY_SEEDS)
    assert sorted(_cells(_jobs("study_sb3"))) == sorted(
        (c, s) for c in CELLS_SB3 for s in STUDY_SEEDS
    )
    assert sorted(_cells(_jobs("study_seeds"))) == sorted(
        (c, s) for c in CELLS[:4] for s in MORE_SEEDS
    )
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


def _plain(run) -> dict:
    """A validated run config as a flat dict, the experiment's name and seed aside."""
    from rllab3.report.runs import flatten

    flat = flatten(OmegaConf.to_container(OmegaConf.structured(run), resolve=True))
    return {k: v for k, v in flat.items() if k not in ("experiment_name", "seed")}


FACTOR_KEYS = {
    "ablation_std": {"algo.policy.std": (5.0, 2.23606797749979)},
    "ablation_truncation": {"env.time_limit_terminal": (True, False)},
    "ablation_model": {"eval.model": ("best", "final")},
    "ablation_force": {"env.kwargs.max_force": (None, 10.0)},
}


@needs_sb3
@pytest.mark.parametrize("name", ABLATIONS)
def test_each_ablation_differs_from_the_study_in_exactly_its_factor(name):
    """Job by job: the ablation's config equals the study's same cell and seed except the
    factor's key (lab value -> alternative), and covers seeds 0-9 of its cells."""
    assert {s for _, s in _cells(_jobs(name))} == STUDY_SEEDS
    # composing is the slow part: seeds 0 and 7 of every cell stand for the ten
    study = {(r.algo.name, r.baseline.name, r.seed): r for _, r in _composed("study", "seed=0,7")}
    composed = _composed(name, "seed=0,7")
    reinforce = {b for _, r in composed if r.algo.name == "reinforce" for b in [r.baseline.name]}
    assert reinforce == set(BASELINES)  # every REINFORCE baseline
    if name == "ablation_truncation":  # and PPO and SAC, where bootstrapping matters
        assert {r.algo.name for _, r in composed} == {"reinforce", "ppo", "sac"}
    for _, run in composed:
        lab = _plain(study[(run.algo.name, run.baseline.name, run.seed)])
        alt = _plain(run)
        (key, (lab_value, alt_value)), *_ = FACTOR_KEYS[name].items()
        assert lab.get(key) == lab_value and alt[key] == alt_value
        differ = {k for k in set(lab) | set(alt) if lab.get(k, "absent") != alt.get(k, "absent")}
        assert differ == {key}, differ
        assert run.experiment_name == name


def test_command_line_seeds_override_the_experiment_seeds():
    jobs = _jobs("study", "seed=7")
    assert {s for _, s in _cells(jobs)} == {7} and len(jobs) == len(CELLS)
    jobs = _jobs("quick", "+cell=quick/reinforce_none", "seed=0,1")
    assert _cells(jobs) == [("quick/reinforce_none", 0), ("quick/reinforce_none", 1)]


@needs_sb3
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_job_of_every_experiment_validates(name):
    # the ablations' jobs differ from the study's in their factor only (tested above): two
    # seeds of each of their cells compose for all ten
    composed = _composed(name, "seed=0,7") if name in ABLATIONS else _composed(name)
    assert all(item is not None for item in composed)
    if name == "envs" and not HAS_NORMALIZE:  # only the two cells whose preset normalises
        assert composed.count(NOT_YET) == 10
    else:
        assert NOT_YET not in composed


@needs_sb3
def test_study_is_the_union_of_table1_and_table2():
    def settings(name):
        return sorted((r.algo.name, r.baseline.name, r.seed) for _, r in _composed(name))

    study = settings("study") + settings("study_seeds")
    assert sorted(study) == sorted(settings("table1") + settings("table2"))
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
    more = f"-m rllab3 -m +experiment=study_seeds experiment_name={experiment} hydra/launcher"
    assert (more in out) == (experiment != "quick")  # REINFORCE's seeds 10-19, the same dir
    if experiment != "quick":
        assert f"hydra.sweep.dir={sweep.group(1)}" in out.split("study_seeds", 1)[1]
    assert f"-m rllab3.report {sweep.group(1)} --out outputs/report/{experiment}" in out


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_ablations_runs_each_factor_then_the_report_against_the_study():
    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run(
        ["make", "-n", "-C", str(repo), "ablations", "STUDY_DIR=outputs/multirun/study/X"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "for factor in std truncation model force" in out
    assert "+experiment=ablation_$factor hydra/launcher=vectorized" in out
    abl = re.search(r"hydra\.sweep\.dir=(outputs/multirun/ablations/[^/\s]+)/\$factor", out)
    assert abl, out
    assert f"-m rllab3.report outputs/multirun/study/X --ablations {abl.group(1)}" in out


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_reproduce_trains_the_reinforce_seeds_with_the_vectorized_launcher():
    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run(
        ["make", "-n", "-C", str(repo), "reproduce"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0, res.stderr
    assert "-m rllab3 -m +experiment=study hydra/launcher=vectorized" in res.stdout
