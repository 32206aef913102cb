"""The report of any experiment (issue #30's findings, each re-run as written): an ad-hoc sweep,
a TD3/Pendulum run, a PPO run and single seeds get a section per env x algorithm with only the
tables that have data, evaluation curves beside training curves, figures that warn nothing, and
none of the lab's tables or wording; the lab's study keeps its own (tests/test_report.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from rllab3 import rundir as rd
from rllab3.config import to_container
from rllab3.launch.compose import conf_dir
from rllab3.registry import validate
from rllab3.report import build_report
from test_report import TEST_RETURNS, write_run

ADHOC = "experiment_name=null"  # a run outside the lab's study


def config(*overrides: str) -> dict:
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        cfg = to_container(validate(compose("config", overrides=list(overrides))))
    cfg.pop("resume", None)
    return cfg


def with_evaluations(path: Path, returns: list[float], every: int) -> Path:
    """The run's evaluations during training (``evaluations.csv``), every ``every`` steps."""
    with rd.RunDir(path).csv(rd.EVALUATIONS, rd.EVALUATION_FIELDS) as log:
        for i, value in enumerate(returns):
            row = {"evaluation": i, "timesteps": every * (i + 1), "return_mean": value}
            log.write(row | {"return_std": 1.0, "length_mean": 200.0, "best": True})
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Roots of the findings' runs: a 2-baseline REINFORCE sweep on the lab's CartPole outside
    the study, one TD3 seed on Pendulum, two PPO seeds on CartPole-v1 with evaluations."""
    root = tmp_path_factory.mktemp("runs")
    for baseline in ("none", "constant"):
        for seed in (0, 1):
            cfg = config(ADHOC, f"baseline={baseline}", f"seed={seed}", "eval.episodes=5")
            path = root / "sweep" / f"baseline={baseline},seed={seed}"
            write_run(path, cfg, TEST_RETURNS[baseline][seed], rng_seed=seed)
    td3 = config("algo=td3", "env=pendulum", "algo.total_timesteps=600", "eval.episodes=2")
    write_run(root / "td3" / "run", td3, [-1467.79, -1460.0])
    ppo = config("algo=ppo", "env=cartpole", "algo.total_timesteps=2048", "eval.episodes=3")
    for seed in (0, 1):
        path = write_run(root / "ppo" / f"seed={seed}", ppo | {"seed": seed}, [499.0 + seed])
        with_evaluations(path, [77.0 + seed, 104.0, 141.0, 480.0 + seed], every=512)
    return {name: root / name for name in ("sweep", "td3", "ppo")}


def _no_lab(md: str) -> None:
    assert re.search(r"\blab\b", md, re.IGNORECASE) is None, "the lab's wording"
    assert "_No completed runs" not in md and "{'" not in md  # no empty tables, no raw dicts
    assert "What drives" not in md and "Table 1" not in md


def test_an_adhoc_sweep_gets_its_own_tables_and_nothing_of_the_lab(runs, tmp_path):
    out = tmp_path / "report"
    report = build_report([runs["sweep"]], out, progress=False, figures=False)
    assert not report.skipped and not report.sections  # not the lab's study
    md = report.report_md.read_text()
    _no_lab(md)
    assert "### REINFORCE on ContinuousCartPole-v0" in md
    assert not list(out.glob("table*")), "none of the study's tables"
    results = pd.read_csv(out / "results_ContinuousCartPole-v0_reinforce.csv").set_index("baseline")
    for baseline in ("none", "constant"):  # one score per seed, its mean over test episodes
        scores = [np.mean(np.resize(r, 5)) for r in TEST_RETURNS[baseline][:2]]
        assert results.loc[baseline, "return_mean"] == pytest.approx(np.mean(scores))
        assert results.loc[baseline, "seeds"] == 2
        assert results.loc[baseline, "ci95_low"] <= np.mean(scores)
    pair = pd.read_csv(out / "comparisons_ContinuousCartPole-v0.csv").iloc[0]
    assert (pair["seeds_x"], pair["seeds_y"]) == (2, 2)  # seeds and a CI with every comparison
    assert pair["p_improvement_ci95_low"] <= pair["p_improvement"]
    assert "Test return: each seed's score is the mean return of its tested model" in md


@pytest.mark.filterwarnings("error::UserWarning")  # as `python -W error::UserWarning`
def test_one_td3_seed_on_pendulum_draws_cleanly_without_the_labs_captions(runs, tmp_path):
    report = build_report([runs["td3"]], tmp_path / "report", progress=False)
    assert not report.notes  # no figure failed (a warning would be an error here)
    assert set(report.figures) == {"curves_Pendulum-v1_td3", "test_returns_Pendulum-v1"}
    md = report.report_md.read_text()
    _no_lab(md)
    assert "Std (episodes)" not in md and "Std (seeds)" not in md  # one seed: no spread
    assert "_Not drawn: a performance profile needs a method with 2 seeds or more" in md
    assert "No run here evaluated during training" in md  # its eval_freq is above 600 steps
    from rllab3.report import figures

    group = report.experiment[0].groups[0]
    with figures.paper_style():  # one negative score, no known return: a range, no warning
        fig = figures.figure5([group], figures.colors_for([group]))
    low, high = fig.axes[0].get_xlim()
    assert low < -1463.9 < high


def test_ppo_comes_with_its_evaluation_curve_beside_its_training_curve(runs, tmp_path):
    report = build_report([runs["ppo"]], tmp_path / "report", progress=False)
    assert "curves_CartPole-v1_ppo" in report.figures and not report.notes
    from rllab3.report import figures

    group = report.experiment[0].groups[0]
    with figures.paper_style():
        fig = figures.figure3([group], figures.colors_for([group]), evaluations=True)
    dashed = [
        ln for ln in fig.axes[0].lines if ln.get_linestyle() == "--" and ln.get_marker() == "o"
    ]
    assert len(dashed) == 1  # the mean over the two seeds' evaluations
    np.testing.assert_allclose(dashed[0].get_xdata(), [512, 1024, 1536, 2048])
    np.testing.assert_allclose(dashed[0].get_ydata(), [77.5, 104.0, 141.0, 480.5])
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "evaluation during training" in texts and "± 1 std across seeds" in texts
    md = report.report_md.read_text()
    assert "evaluations during training (evaluations.csv" in md


def test_the_labs_study_and_other_runs_share_a_report_apart(runs, tmp_path):
    lab = tmp_path / "lab"
    for seed, returns in enumerate(TEST_RETURNS["none"][:3]):  # experiment table1: REINFORCE
        cfg = config("+experiment=table1", "baseline=none", f"seed={seed}", "eval.episodes=5")
        write_run(lab / f"baseline=none,seed={seed}", cfg, returns, rng_seed=seed)
    out = tmp_path / "report"
    report = build_report([lab, runs["td3"]], out, progress=False, figures=False)
    assert [t.name for t in report.sections[0].tables] == ["table1"]  # no empty Tables 2-4
    md = report.report_md.read_text()
    lab_md, td3_md = md.split("## Pendulum-v1", 1)
    assert "## The lab's study" in lab_md and "192.17" in lab_md  # the lab report's number
    assert "  - not checked here: no runs of PPO and SAC." in lab_md  # names, not dicts
    _no_lab(td3_md.split("## Skipped runs")[0])


def test_the_default_out_is_outputs_report_experiment(runs, tmp_path, monkeypatch):
    from rllab3.report.__main__ import main

    monkeypatch.chdir(tmp_path)
    assert main([str(runs["sweep"]), "--no-figures", "--quiet"]) == 0
    assert (tmp_path / "outputs" / "report" / "adhoc" / "report.md").is_file()
