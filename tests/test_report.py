"""The report from run directories written through rllab3.rundir, with numbers known in advance."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from rllab3 import rundir as rd
from rllab3.config import to_container
from rllab3.registry import validate
from rllab3.report import build_report
from rllab3.report import stats as rstats
from rllab3.report.reference import load_reference
from rllab3.report.runs import Group, Run, flatten, group_runs, load_run

# ----------------------------------------------------------------------------- fabrication
# Per-seed test returns of each fabricated cell (5 test episodes per run): the numbers the
# tables must reproduce.
TEST_RETURNS = {
    "none": [[100, 120, 140, 160, 180], [200] * 5, [90, 110, 100, 100, 100], [300] * 5, [50] * 5],
    "constant": [[500] * 5, [480, 490, 500, 500, 500], [450] * 5],
    "normalized": [[275.0, 275.0, 275.0, 275.0, 275.0]],
}
TRAIN_TIME = {"none": [10.0, 12.0, 14.0, 16.0, 18.0], "constant": [20.0, 22.0, 30.0]}


# The lab's study (rllab3.report.scope): runs of its experiments get its tables and wording.
STUDY = "experiment_name=study"


def reinforce_config(compose_cfg, baseline: str, seed: int, *overrides: str) -> dict:
    """A REINFORCE config.yaml of the lab's study (``experiment_name=null`` among the
    ``overrides``: a run outside it)."""
    overrides = (STUDY, f"baseline={baseline}", f"seed={seed}", *overrides)
    cfg = to_container(validate(compose_cfg(list(overrides))))
    cfg.pop("resume", None)
    return cfg


def sb3_config(algo: str, seed: int, nested: bool, **hyper) -> dict:
    """A PPO/SAC config.yaml, with the hyperparameters flat in algo or under algo.hyperparams."""
    defaults = {
        "ppo": {
            "learning_rate": 0.0003,
            "n_steps": 2048,
            "batch_size": 64,
            "n_epochs": 10,
            "gae_lambda": 0.95,
            "clip_range": 0.2,
        },
        "sac": {
            "learning_rate": 0.0003,
            "batch_size": 64,
            "buffer_size": 1000000,
            "learning_starts": 100,
            "tau": 0.005,
            "gamma": 0.99,
            "target_update_interval": 1,
            "train_freq": 1,
            "gradient_steps": -1,
            "ent_coef": "auto",
        },
    }[algo] | hyper
    node = {"name": algo, "total_timesteps": 100000}
    node |= {"hyperparams": defaults} if nested else defaults
    return {
        "algo": node,
        "baseline": {"name": "none"},
        "env": {
            "name": "continuous_cartpole",
            "max_episode_steps": 500,
            "time_limit_terminal": True,
        },
        "seed": seed,
        "threads": 1,
        "eval": {"episodes": 5, "model": "best", "seed": 1000000},
        "progress": "off",
        "experiment_name": "study",
    }


def _episode_lengths(algo: dict, rng: np.random.Generator) -> np.ndarray:
    if "episodes" in algo:
        return rng.integers(10, 500, size=algo["episodes"])
    lengths = rng.integers(10, 500, size=2 * algo["total_timesteps"] // 10)
    return lengths[: int(np.searchsorted(np.cumsum(lengths), algo["total_timesteps"])) + 1]


def write_run(
    path: Path,
    config: dict,
    test_returns: list[float],
    train_time: float = 1.0,
    status: str = "completed",
    rng_seed: int = 0,
    finished_at: str | None = None,
) -> Path:
    """A run directory through RunDir's writers, as a trainer and the CLI would leave it.

    The files hold what the config asks (the report checks it): REINFORCE's ``algo.episodes``
    episodes, SB3's episodes up to ``algo.total_timesteps`` steps, and ``eval.episodes`` test
    episodes, the ``test_returns`` repeated (same mean and std).
    """
    run = rd.RunDir(path)
    run.ensure_writable()
    run.write_start(config, ["python", "-m", "rllab3", f"seed={config['seed']}"])
    rng = np.random.default_rng(rng_seed)
    lengths = _episode_lengths(config["algo"], rng)
    episodes = len(lengths)
    test_returns = np.resize(np.asarray(test_returns, dtype=float), config["eval"]["episodes"])
    with run.csv(rd.REWARDS, rd.REWARD_FIELDS) as log:
        steps = 0
        for i, n in enumerate(lengths):
            steps += int(n)
            log.write(
                {
                    "episode": i,
                    "timesteps": steps,
                    "return": float(n),
                    "length": int(n),
                    "wall_time_s": 0.01 * i,
                }
            )
    with run.csv(rd.LOSSES, ["update", "timesteps", "loss"]) as log:
        for i in range(episodes):
            log.write({"update": i, "timesteps": i, "loss": float(rng.normal())})
    run.write_eval([float(r) for r in test_returns], [int(r) for r in test_returns])
    summary = {
        "status": status,
        "algo": config["algo"]["name"],
        "baseline": config["baseline"]["name"],
        "env": config["env"]["name"],
        "seed": config["seed"],
        "train_episodes": episodes,
        "train_timesteps": int(lengths.sum()),
        "train_time_s": train_time,
        "eval_episodes": len(test_returns),
        "eval_return_mean": float(np.mean(test_returns)),
        "eval_return_std": float(np.std(test_returns)),
        "selected_model": "best",
    }
    if status == "failed":
        summary = {"status": "failed", "error": "RuntimeError: loss is NaN at episode 7"}
    run.write_summary(summary)
    if finished_at is not None:
        data = json.loads(run.file(rd.SUMMARY).read_text())
        data["finished_at"] = finished_at
        rd.atomic_write_json(run.file(rd.SUMMARY), data)
    return path


@pytest.fixture
def study(study_runs, tmp_path):
    """A sweep directory with Table 1's REINFORCE cells and Table 2's PPO/SAC cells: each test
    its own copy (some add runs to it), of runs written once per module (~6 s of writing)."""
    shutil.copytree(study_runs, tmp_path / "runs")
    return tmp_path / "runs"


@pytest.fixture(scope="module")
def study_runs(tmp_path_factory, compose_cfg):
    root = tmp_path_factory.mktemp("study") / "runs"
    for baseline, per_seed in TEST_RETURNS.items():
        for seed, returns in enumerate(per_seed):
            write_run(
                root / f"baseline={baseline},seed={seed}",
                reinforce_config(compose_cfg, baseline, seed),
                returns,
                train_time=TRAIN_TIME.get(baseline, [5.0] * 5)[seed],
                rng_seed=seed,
            )
    for seed in range(3):
        write_run(
            root / f"algo=ppo,seed={seed}",
            sb3_config("ppo", seed, nested=False),
            [500.0] * 5,
            train_time=50.0 + seed,
            rng_seed=10 + seed,
        )
        write_run(
            root / f"algo=sac,seed={seed}",
            sb3_config("sac", seed, nested=True),
            [500.0, 500.0, 490.0, 500.0, 480.0 + seed],
            train_time=2000.0 + 10 * seed,
            rng_seed=20 + seed,
        )
    return root


def csv_table(out: Path, name: str) -> pd.DataFrame:
    if name in ("table3", "table4"):  # values as written, "differs" as a bool
        return pd.read_csv(out / f"{name}.csv", dtype=str, keep_default_na=False).assign(
            differs=lambda t: t["differs"] == "True"
        )
    return pd.read_csv(out / f"{name}.csv")


# ----------------------------------------------------------------------------- Table 1
def test_table1_numbers_match_hand_computation(study, tmp_path):
    out = tmp_path / "report"
    report = build_report([study], out, progress=False, figures=False)
    assert not report.skipped
    t1 = csv_table(out, "table1").set_index("baseline")
    assert list(t1.index) == ["none", "constant", "normalized"]  # the study's order

    scores = np.array([np.mean(r) for r in TEST_RETURNS["none"]])  # 140, 200, 100, 300, 50
    row = t1.loc["none"]
    assert row["seeds"] == 5 and row["seed_list"] == "0 1 2 3 4"
    assert row["return_mean"] == pytest.approx(158.0)
    assert row["return_std_across_seeds"] == pytest.approx(np.sqrt(np.sum((scores - 158) ** 2) / 4))
    assert row["iqm"] == pytest.approx(np.mean([100, 140, 200]))  # middle three of five
    assert row["iqm"] == pytest.approx(sps.trim_mean(scores, 0.25))
    ci = sps.bootstrap(
        (scores,),
        np.mean,
        n_resamples=10_000,
        confidence_level=0.95,
        method="percentile",
        rng=np.random.default_rng(0),
    ).confidence_interval
    assert (row["ci95_low"], row["ci95_high"]) == pytest.approx((ci.low, ci.high))
    assert scores.min() <= row["ci95_low"] < 158.0 < row["ci95_high"] <= scores.max()
    assert row["train_time_mean_s"] == pytest.approx(14.0)
    assert row["train_time_std_s"] == pytest.approx(np.std(TRAIN_TIME["none"], ddof=1))
    assert row["report_return_mean"] == pytest.approx(192.17)
    assert row["train_episodes"] == 10000 and row["eval_episodes"] == 100

    row = t1.loc["constant"]
    scores = np.array([500.0, 494.0, 450.0])
    assert row["return_mean"] == pytest.approx(scores.mean())
    assert row["return_std_across_seeds"] == pytest.approx(scores.std(ddof=1))
    assert row["iqm"] == pytest.approx(sps.trim_mean(scores, 0.25))  # 3 seeds: nothing cut
    assert row["report_return_mean"] == pytest.approx(499.81)

    row = t1.loc["normalized"]  # one seed: no spread, no interval
    assert row["seeds"] == 1 and row["return_mean"] == pytest.approx(275.0)
    assert np.isnan(row["return_std_across_seeds"]) and np.isnan(row["ci95_low"])
    assert row["report_return_mean"] == pytest.approx(275.15)

    md = (out / "table1.md").read_text()
    assert "| REINFORCE, no baseline | 10000 | 100 | 5 | 158.00 |" in md
    assert "192.17" in md and "499.81" in md and "n/a" in md
    tex = (out / "table1.tex").read_text()
    for token in ("\\toprule", "\\midrule", "\\bottomrule", "\\begin{tabular}", "95\\% CI"):
        assert token in tex
    assert "$\\pm$" in tex and "±" not in tex


def test_constant_baseline_with_another_value_gets_no_report_number(tmp_path, compose_cfg):
    root = tmp_path / "runs"
    cfg = reinforce_config(compose_cfg, "constant", 0, "baseline.value=50")
    write_run(root / "b50", cfg, [100.0] * 5)
    out = tmp_path / "report"
    build_report([root], out, progress=False, figures=False)
    t1 = csv_table(out, "table1")
    assert t1["method"].tolist() == ["REINFORCE, baseline b = 50"]
    assert t1["report_return_mean"].isna().all()


def test_different_settings_are_never_averaged(tmp_path, compose_cfg):
    root = tmp_path / "runs"
    for seed in range(2):
        write_run(root / f"a{seed}", reinforce_config(compose_cfg, "none", seed), [100.0] * 5)
        cfg = reinforce_config(compose_cfg, "none", seed, "algo.episodes=500")
        write_run(root / f"b{seed}", cfg, [300.0] * 5)
        cfg = reinforce_config(compose_cfg, "none", seed, "algo.policy.std=2.23606797749979")
        write_run(root / f"c{seed}", cfg, [200.0] * 5)
    out = tmp_path / "report"
    report = build_report([root], out, progress=False, figures=False)
    t1 = csv_table(out, "table1").set_index("method")
    assert len(t1) == 3 and (t1["seeds"] == 2).all()
    labels = {m: t1.loc[m, "return_mean"] for m in t1.index}
    by_value = {v: m for m, v in labels.items()}
    assert "algo.episodes=500" in by_value[300.0] and "algo.policy.std=5" in by_value[300.0]
    assert "algo.policy.std=2.23607" in by_value[200.0]
    assert "algo.episodes=10000" in by_value[100.0]
    # only the lab's setting (std 5) gets the report's number
    assert np.isnan(t1.loc[by_value[200.0], "report_return_mean"])
    assert t1.loc[by_value[100.0], "report_return_mean"] == pytest.approx(192.17)
    # another budget still gets the number, marked
    assert t1.loc[by_value[300.0], "report_return_mean"] == pytest.approx(192.17)
    assert t1.loc[by_value[300.0], "report_budget_differs"]
    assert not t1.loc[by_value[100.0], "report_budget_differs"]
    md = (out / "table1.md").read_text()
    assert "192.17† |" in md and "another budget (algo.episodes=10000, eval.episodes=100)" in md
    assert len(report.groups) == 3


def test_a_seed_run_twice_counts_once_and_the_older_run_is_listed(tmp_path, compose_cfg):
    root = tmp_path / "runs"
    cfg = reinforce_config(compose_cfg, "none", 0)
    write_run(root / "old", cfg, [100.0] * 5, finished_at="2025-01-01T00:00:00+00:00")
    write_run(root / "new", cfg, [300.0] * 5, finished_at="2025-06-01T00:00:00+00:00")
    out = tmp_path / "report"
    report = build_report([root], out, progress=False, figures=False)
    assert csv_table(out, "table1")["return_mean"].tolist() == [300.0]
    assert [s.path.name for s in report.skipped] == ["old"]
    assert "duplicate" in report.skipped[0].reason


# ----------------------------------------------------------------------------- Table 2, 3, 4
def test_table2_ppo_sac_with_report_rows(study, tmp_path):
    out = tmp_path / "report"
    build_report([study], out, progress=False, figures=False)
    t2 = csv_table(out, "table2")
    assert t2["method"].tolist() == ["PPO", "PPO (lab report)", "SAC", "SAC (lab report)"]
    ppo, ppo_ref, sac, sac_ref = (t2.iloc[i] for i in range(4))
    assert ppo["return_mean"] == 500.0 and ppo["return_std_within_run_mean"] == 0.0
    assert ppo["return_std_across_seeds"] == 0.0 and ppo["ci95_low"] == ppo["ci95_high"] == 500.0
    assert ppo["train_time_mean_s"] == pytest.approx(51.0)
    assert ppo["train_time_std_s"] == pytest.approx(1.0)
    assert ppo["total_timesteps"] == 100000
    sac_runs = [[500.0, 500.0, 490.0, 500.0, 480.0 + s] for s in range(3)]
    assert sac["return_mean"] == pytest.approx(np.mean([np.mean(r) for r in sac_runs]))
    assert sac["return_std_within_run_mean"] == pytest.approx(
        np.mean([np.std(r) for r in sac_runs])
    )
    assert sac["return_std_across_seeds"] == pytest.approx(
        np.std([np.mean(r) for r in sac_runs], ddof=1)
    )
    assert sac["train_time_mean_s"] == pytest.approx(2010.0)
    assert (ppo_ref["return_mean"], ppo_ref["return_std_within_run_mean"]) == (500.0, 0.0)
    assert ppo_ref["train_time_mean_s"] == pytest.approx(50.98)
    assert (sac_ref["return_mean"], sac_ref["return_std_within_run_mean"]) == (499.24, 5.34)
    assert sac_ref["train_time_mean_s"] == pytest.approx(1958.86)
    md = (out / "table2.md").read_text()
    # the fabricated runs test on 5 episodes, the report on 100: its rows are marked
    assert "| PPO (lab report)† | 1 | 500.00 | 0.00 | n/a | n/a | n/a | 100000 | 50.98 |" in md
    assert "51.00 ± 1.00" in md


def test_hyperparameter_tables_read_configs_flat_or_nested(study, tmp_path):
    out = tmp_path / "report"
    build_report([study], out, progress=False, figures=False)
    t3 = csv_table(out, "table3").set_index("key")  # PPO: flat algo.learning_rate
    assert t3.loc["learning_rate", "hyperparameter"] == "Learning rate"
    assert t3.loc["gae_lambda", "hyperparameter"] == "GAE λ"
    assert t3.loc["n_steps", "PPO"] == "2048" and t3.loc["n_steps", "report"] == "2048"
    assert t3.loc["total_timesteps", "PPO"] == "100000"
    assert list(t3.index[:7]) == [
        "learning_rate",
        "n_steps",
        "batch_size",
        "n_epochs",
        "gae_lambda",
        "clip_range",
        "total_timesteps",
    ]
    t4 = csv_table(out, "table4").set_index("key")  # SAC: nested algo.hyperparams.*
    assert t4.loc["hyperparams.tau", "hyperparameter"] == "τ"
    assert (
        t4.loc["hyperparams.tau", "SAC"] == "0.005"
        and t4.loc["hyperparams.tau", "report"] == "0.005"
    )
    assert t4.loc["hyperparams.ent_coef", "SAC"] == "auto"
    assert t4.loc["hyperparams.buffer_size", "report"] == "1000000"
    assert not t4["differs"].any()
    tex = (out / "table4.tex").read_text()
    assert "$\\tau$" in tex and "$\\gamma$" in tex


def test_differing_hyperparameters_become_columns(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "a", sb3_config("ppo", 0, nested=True), [500.0] * 5)
    write_run(root / "b", sb3_config("ppo", 0, nested=True, learning_rate=0.001), [400.0] * 5)
    out = tmp_path / "report"
    build_report([root], out, progress=False, figures=False)
    t3 = csv_table(out, "table3").set_index("key")
    columns = [c for c in t3.columns if c.startswith("PPO")]
    assert len(columns) == 2 and all("learning_rate" in c for c in columns)
    assert sorted(t3.loc["hyperparams.learning_rate", columns]) == ["0.0003", "0.001"]
    assert t3.loc["hyperparams.learning_rate", "differs"]
    assert not t3.loc["hyperparams.n_steps", "differs"]
    assert "Learning rate *" in (out / "table3.md").read_text()
    assert len(csv_table(out, "table2")) == 3  # two PPO settings, one report row


def test_flatten_keeps_full_keys_and_makes_values_hashable():
    flat = flatten({"a": {"b": {"c": 1}, "d": [1, [2, 3]], "f": [{"x": 1}]}, "e": None})
    assert flat == {"a.b.c": 1, "a.d": (1, (2, 3)), "a.f": ('{"x": 1}',), "e": None}
    assert hash(tuple(flat.items()))


# ----------------------------------------------------------------------------- skipped runs
def test_corrupt_failed_and_incomplete_runs_are_skipped_with_reasons(study, tmp_path, compose_cfg):
    cfg = reinforce_config(compose_cfg, "value", 0)
    # truncated CSV: a torn last line and rows missing
    torn = write_run(study / "torn", cfg, [100.0] * 5)
    text = (torn / rd.REWARDS).read_text().splitlines(keepends=True)
    (torn / rd.REWARDS).write_text("".join(text[:-10]) + text[-10][:5])
    # unreadable config
    bad_cfg = write_run(study / "badcfg", cfg, [100.0] * 5)
    (bad_cfg / rd.CONFIG).write_text("algo: [unclosed\n  name: : :\n")
    # a failed run
    write_run(study / "failed", cfg, [100.0] * 5, status="failed")
    # ragged eval.csv (a row with too many fields)
    ragged = write_run(study / "ragged", cfg, [100.0] * 5)
    with open(ragged / rd.EVAL, "a") as fh:
        fh.write("5,100.0,100,extra\n")
    # text where a number belongs
    texty = write_run(study / "texty", cfg, [100.0] * 5)
    (texty / rd.EVAL).write_text((texty / rd.EVAL).read_text().replace("100.0", "oops", 1))
    # still running: no summary yet
    running = write_run(study / "running", cfg, [100.0] * 5)
    (running / rd.SUMMARY).unlink()

    out = tmp_path / "report"
    report = build_report([study], out, progress=False, figures=False)
    reasons = {s.path.name: s.reason for s in report.skipped}
    assert set(reasons) == {"torn", "badcfg", "failed", "ragged", "texty", "running"}
    truncated = reasons["torn"]
    assert "rewards.csv truncated" in truncated and "the summary says 10000" in truncated
    assert "config.yaml unreadable" in reasons["badcfg"]
    assert reasons["failed"] == "failed: RuntimeError: loss is NaN at episode 7"
    assert "eval.csv unreadable" in reasons["ragged"]
    assert "line 2" in reasons["texty"] and "'return'" in reasons["texty"]
    assert "no summary.json" in reasons["running"]
    # the report still builds, with every good run in it and every bad one named
    assert csv_table(out, "table1")["seeds"].tolist() == [5, 3, 1]
    md = report.report_md.read_text()
    assert "## Skipped runs" in md
    for name, reason in reasons.items():
        assert f"`{study / name}`" in md and reason.split(" (")[0] in md
    # reading never modifies a run
    assert not (torn / rd.REWARDS).read_text().endswith("\n")


def test_load_run_reports_a_corrupt_summary(tmp_path, compose_cfg):
    path = write_run(tmp_path / "r", reinforce_config(compose_cfg, "none", 0), [1.0])
    (path / rd.SUMMARY).write_text('{"status": "compl')
    result = load_run(rd.RunDir(path))
    assert not isinstance(result, Run) and "summary.json unreadable" in result.reason


def test_read_frame_drops_a_torn_line_and_checks_the_layout(tmp_path):
    path = tmp_path / rd.EVAL
    path.write_text("episode,return,length\n0,1.0,1\n1,2.0,2\n2,3.")
    frame = rd.RunDir(tmp_path).read_frame(rd.EVAL)
    assert frame["return"].tolist() == [1.0, 2.0]
    path.write_text("episode,length\n0,1\n")
    with pytest.raises(ValueError, match="missing column"):
        rd.RunDir(tmp_path).read_frame(rd.EVAL)
    path.write_text("")
    with pytest.raises(ValueError, match="empty file"):
        rd.RunDir(tmp_path).read_frame(rd.EVAL)


# ----------------------------------------------------------------------------- figures, report
def test_figures_are_written_as_png_and_pdf(study, tmp_path):
    out = tmp_path / "report"
    report = build_report([study], out, progress=False)
    assert set(report.figures) == {"figure1", "figure2", "figure3", "figure4", "figure5"}
    for png, pdf in report.figures.values():
        assert png.stat().st_size > 20_000 and pdf.stat().st_size > 5_000
        assert pdf.read_bytes().startswith(b"%PDF")
        height, width = mpimg.imread(png).shape[:2]
        assert 900 <= width <= 1300, "drawn for a 3.5 in column at 300 dpi"
        assert height > 300
    md = report.report_md.read_text()
    for name in (
        "fig1_reward_history.png",
        "fig3_learning_curves.png",
        "fig5_performance_profiles.png",
        "table1.tex",
    ):
        assert name in md
    assert "Machine (" in md and "torch" in md and "Seeds" in md


def test_the_same_runs_give_the_same_report(study, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    build_report([study], a, progress=False)
    build_report([study], b, progress=False)
    for name in ("table1.csv", "table2.md", "table3.tex", "fig1_reward_history.pdf"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_empty_root_still_builds(tmp_path):
    (tmp_path / "runs").mkdir()
    report = build_report([tmp_path / "runs"], tmp_path / "out", progress=False)
    assert not report.runs and not report.figures
    assert "_No completed runs: no tables or figures._" in report.report_md.read_text()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.md"]  # no empty tables


def _fake_group(n_seeds: int, episodes: int, baseline: str, rng) -> Group:
    runs = []
    for seed in range(n_seeds):
        lengths = rng.integers(10, 500, size=episodes)
        rewards = pd.DataFrame(
            {"episode": np.arange(episodes), "timesteps": np.cumsum(lengths), "return": lengths}
        )
        losses = pd.DataFrame({"update": np.arange(episodes), "loss": rng.normal(size=episodes)})
        evals = pd.DataFrame({"return": rng.integers(10, 500, size=100).astype(float)})
        runs.append(Run(rd.RunDir("x"), {"seed": seed}, {}, None, rewards, losses, evals))
    setting = {"algo.name": "reinforce", "baseline.name": baseline, "env.max_episode_steps": 500}
    return Group(setting, runs, label=f"REINFORCE, {baseline}", short_label=baseline)


def test_ten_thousand_episodes_times_seeds_plot_small_files(tmp_path):
    # The time this takes is measured by benchmarks/report_figures.py (no test asserts a time).
    from rllab3.report import figures

    rng = np.random.default_rng(0)
    groups = [_fake_group(5, 10_000, b, rng) for b in ("none", "constant", "normalized", "value")]
    colors = figures.colors_for(groups)
    with figures.paper_style():
        figures.save(figures.figure1(groups, colors), tmp_path, "f1")
        figures.save(figures.figure2(groups, colors), tmp_path, "f2")
    assert (tmp_path / "f1.pdf").stat().st_size < 2_000_000


def test_reference_file_ships_inside_the_package():
    ref = load_reference()
    assert [r["return_mean"] for r in ref["table1"]["rows"]] == [192.17, 499.81, 275.15]
    assert ref["table3"]["algo"] == "ppo" and ref["table4"]["algo"] == "sac"
    from importlib import resources

    assert resources.files("rllab3.report").joinpath("reference.yaml").is_file()
    ref["table1"]["rows"].clear()
    assert load_reference()["table1"]["rows"], "callers get a copy"


# ----------------------------------------------------------------------------- stats
def test_bootstrap_ci_edge_cases():
    assert all(np.isnan(rstats.bootstrap_ci(np.array([3.0]))))
    assert rstats.bootstrap_ci(np.array([2.0, 2.0, 2.0])) == (2.0, 2.0)
    x = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    assert rstats.bootstrap_ci(x) == rstats.bootstrap_ci(x.copy())  # fixed seed


def test_moving_average_by_hand():
    # Trailing window of 3; the first points average what exists so far.
    x = np.array([[1.0, 2.0, 3.0, 4.0, 5.0], [0.0, 0.0, 3.0, 3.0, 3.0]])
    want = [[1.0, 1.5, 2.0, 3.0, 4.0], [0.0, 0.0, 1.0, 2.0, 3.0]]
    np.testing.assert_allclose(rstats.moving_average(x, 3), want)
    np.testing.assert_allclose(rstats.moving_average(x[0], 3), want[0])  # one curve
    x = np.random.default_rng(1).normal(size=250)
    np.testing.assert_allclose(rstats.moving_average(x, 100)[150], x[51:151].mean())


def test_common_grid_and_thinning():
    xs = [np.array([0.0, 10.0, 20.0]), np.array([5.0, 15.0, 30.0])]
    ys = [np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 1.0])]
    grid, curves = rstats.on_common_grid(xs, ys, points=3)
    np.testing.assert_allclose(grid, [5.0, 12.5, 20.0])
    np.testing.assert_allclose(curves[0], [0.5, 1.25, 2.0])
    x = np.arange(10_001, dtype=float)
    tx, ty = rstats.thin(x, x * 2, max_points=1000)
    assert len(tx) <= 1001 and tx[0] == 0 and tx[-1] == 10_000 and np.all(ty == 2 * tx)


# ----------------------------------------------------------------------------- the CLI
def test_cli_builds_a_report_and_refuses_a_missing_directory(study, tmp_path):
    env = {"PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src"), "MPLBACKEND": "Agg"}

    env = {**os.environ, **env}
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "rllab3.report",
            str(study),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "runs in 5 settings, 0 skipped" in res.stdout
    assert (tmp_path / "o" / "report.md").is_file()
    res = subprocess.run(
        [sys.executable, "-m", "rllab3.report", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=tmp_path,
    )
    assert res.returncode == 2 and "no such directory" in res.stderr
    assert "Traceback" not in res.stderr


def test_group_runs_orders_seeds(study):
    runs = [r for r in (load_run(p) for p in rd.find_runs(study)) if isinstance(r, Run)]
    groups, dups = group_runs(runs)
    assert not dups
    for g in groups:
        assert g.seeds == sorted(g.seeds)
    none = next(g for g in groups if g.baseline == "none" and g.algo == "reinforce")
    assert none.label == "REINFORCE, no baseline" and none.short_label == "no baseline"


def test_a_figure_that_cannot_be_drawn_is_a_note_not_a_crash(tmp_path, compose_cfg):
    root = tmp_path / "runs"
    path = write_run(root / "r", reinforce_config(compose_cfg, "none", 0), [100.0] * 5)
    lines = (path / rd.LOSSES).read_text().splitlines()
    bad = [lines[0]] + [",".join([*line.split(",")[:2], "not-a-number"]) for line in lines[1:]]
    (path / rd.LOSSES).write_text("\n".join(bad) + "\n")
    report = build_report([root], tmp_path / "out", progress=False)
    assert "figure1" in report.figures and "figure2" not in report.figures
    assert any(n.startswith("figure2 could not be drawn") for n in report.notes)
    assert "figure2 could not be drawn" in report.report_md.read_text()


# ----------------------------------------------------------------------------- comparisons
def _seed_means(baseline: str) -> np.ndarray:
    return np.array([np.mean(r) for r in TEST_RETURNS[baseline]])


def test_comparisons_table_is_the_probability_of_improvement_of_each_pair(study, tmp_path):
    out = tmp_path / "report"
    build_report([study], out, progress=False, figures=False)
    table = csv_table(out, "comparisons")
    assert len(table) == 5 * 4 // 2  # every pair of the 5 methods once
    row = table.set_index(["method_x", "method_y"]).loc
    none, constant = _seed_means("none"), _seed_means("constant")  # 140 200 100 300 50; 500 ...
    got = row[("REINFORCE, no baseline", "REINFORCE, baseline b = 20")]
    assert got["p_improvement"] == 0.0  # every b = 20 seed beats every seed without
    assert (got["seeds_x"], got["seeds_y"]) == (5, 3)
    assert got["p_value_mannwhitney"] == pytest.approx(
        sps.mannwhitneyu(none, constant, alternative="two-sided").pvalue
    )
    # the one normalised seed (275) beats 4 of the 5 seeds without a baseline (not 300)
    got = row[("REINFORCE, no baseline", "REINFORCE, normalized returns")]
    assert got["p_improvement"] == pytest.approx(1 / 5)
    assert np.isnan(got["p_improvement_ci95_low"])  # one seed: no interval
    got = row[("PPO", "SAC")]  # PPO 500 on all 3 seeds, SAC 494-494.4
    assert got["p_improvement"] == 1.0
    assert got["p_improvement_ci95_low"] == got["p_improvement_ci95_high"] == 1.0
    md = (out / "report.md").read_text()
    assert "## Probability of improvement" in md and "P(X > Y)" in md


def _ablation_runs(root: Path, compose_cfg) -> None:
    """Ablation settings over the study fixture's cells, returns known in advance."""
    std = "algo.policy.std=2.23606797749979"
    for seed, returns in enumerate([[300.0] * 5, [320.0] * 5, [340.0] * 5, [360.0] * 5]):
        config = reinforce_config(compose_cfg, "none", seed, std) | {
            "experiment_name": "ablation_std"
        }
        write_run(root / "std" / f"cell=reinforce_none,seed={seed}", config, returns, rng_seed=seed)
    for seed, returns in enumerate([[400.0] * 5, [420.0] * 5, [440.0] * 5]):
        config = reinforce_config(compose_cfg, "constant", seed, "eval.model=final")
        write_run(root / "model" / f"cell=reinforce_constant,seed={seed}", config, returns)
    config = reinforce_config(compose_cfg, "none", 0, "+env.kwargs.max_force=10.0")
    write_run(root / "force" / "cell=reinforce_none,seed=0", config, [480.0] * 5)
    config = reinforce_config(compose_cfg, "none", 0, std, "algo.lr=0.5")  # two factors at once
    write_run(root / "odd" / "seed=0", config, [1.0] * 5)


def test_ablations_pair_each_setting_with_its_study_cell(study, tmp_path, compose_cfg):
    abl = tmp_path / "ablations"
    _ablation_runs(abl, compose_cfg)
    out = tmp_path / "report"
    report = build_report([study], out, progress=False, figures=False, ablations=[abl])
    table = csv_table(out, "ablations")
    assert table["factor"].tolist() == ["std", "std", "model", "model", "force", "force"]
    assert table["is_lab_setting"].tolist() == [True, False] * 3
    alt = table[~table["is_lab_setting"]].set_index("factor")
    lab = table[table["is_lab_setting"]].set_index("factor")
    none = _seed_means("none")[:4]  # the lab's runs of the ablation's seeds 0-3
    assert lab.loc["std", "seeds"] == 4 and lab.loc["std", "mean"] == pytest.approx(none.mean())
    assert lab.loc["std", "seed_list"] == "0 1 2 3"
    assert alt.loc["std", "seeds"] == 4 and alt.loc["std", "mean"] == 330.0
    assert alt.loc["std", "diff_vs_lab"] == pytest.approx(330.0 - none.mean())
    assert alt.loc["std", "diff_ci95_low"] < alt.loc["std", "diff_vs_lab"]
    assert alt.loc["std", "diff_vs_lab"] < alt.loc["std", "diff_ci95_high"]
    # paired seed by seed (seeds 0-3 under both): Wilcoxon on 300-140, 320-200, 340-100, 360-300
    expected_p = sps.wilcoxon(np.array([300, 320, 340, 360]) - none).pvalue
    assert alt.loc["std", "p_value"] == pytest.approx(expected_p)
    assert alt.loc["std", "test"] == "wilcoxon"
    assert alt.loc["model", "method"] == "REINFORCE, baseline b = 20"
    assert alt.loc["model", "diff_vs_lab"] == pytest.approx(420.0 - _seed_means("constant").mean())
    assert alt.loc["force", "seeds"] == 1 and np.isnan(alt.loc["force", "p_value"])
    assert lab.loc["force", "seeds"] == 1  # seed 0 only, as the ablation
    # the run that changed two keys is not an ablation of one factor: a note, not a row
    assert any("not in the ablations table" in n for n in report.notes)
    md = (out / "report.md").read_text()
    assert "## Ablations" in md and "ablations.csv" in md
    assert f"python -m rllab3.report {study} --ablations {abl} --out {out}" in md  # re-runnable
    assert "**Policy std**: std 5 (the lab's code) → std √5" in md
    assert (out / "ablations.tex").read_text().count("\\midrule") == 1


def test_what_drives_the_lab_numbers_answers_each_claim(study, tmp_path):
    out = tmp_path / "report"
    build_report([study], out, progress=False, figures=False)
    md = (out / "report.md").read_text()
    section = md.split("## What drives the lab's numbers", 1)[1].split("\n## ", 1)[0]
    for claim in load_reference()["claims"]:
        assert claim["text"] in section
    # b = 20 (500, 494, 450) against no baseline: P = 1, its bootstrap CI [1, 1]: holds
    assert (
        "REINFORCE, baseline b = 20 (481.33, 3 seeds) vs REINFORCE, no baseline (158.00, 5 seeds)"
        ": P(X > Y) = 1.00 [1.00, 1.00]"
    ) in section
    assert "**holds**" in section
    assert "_No ablation runs (`make ablations`)._" in section
    # the report's 192.17 without a baseline: above 140, 100 and 50 of our 5 seeds -> 60th
    assert "the report's 192.17 is at the 60th percentile of our 5 seeds" in section
    assert "typical" in section
    assert "too few seeds to tell" in section  # b = 20 has 3 seeds here


def test_the_claims_verdicts_by_hand():
    from rllab3.report.findings import verdict_ahead

    assert verdict_ahead(0.6, 0.9) == "holds"
    assert verdict_ahead(0.1, 0.45) == "reversed"
    assert verdict_ahead(0.3, 0.8) == "undecided"
    assert verdict_ahead(float("nan"), float("nan")).startswith("undecided")


def test_an_oversize_csv_skips_its_run_unread_and_the_good_runs_are_reported(tmp_path, compose_cfg):
    from rllab3.report.runs import MAX_ROW_BYTES, load_runs

    overrides = ("algo.episodes=20", "eval.episodes=5")
    write_run(tmp_path / "good", reinforce_config(compose_cfg, "none", 0, *overrides), [1.0])
    bad = write_run(tmp_path / "bad", reinforce_config(compose_cfg, "none", 1, *overrides), [1.0])
    with open(bad / rd.REWARDS, "a") as fh:  # blank lines: pandas skips them, so they parse
        fh.write("\n" * (22 * MAX_ROW_BYTES))  # more than 20 rows and a header can take
    runs, skipped = load_runs([tmp_path], progress=False)
    assert [r.path.name for r in runs] == ["good"]
    assert [s.path.name for s in skipped] == ["bad"]
    assert skipped[0].reason.startswith("rewards.csv unreadable (")
    assert "bytes, more than its rows can hold" in skipped[0].reason


def test_sigterm_while_reading_runs_is_one_line_and_writes_no_report(tmp_path, compose_cfg):
    import signal

    config = reinforce_config(compose_cfg, "none", 0, "algo.episodes=20", "eval.episodes=5")
    first = write_run(tmp_path / "runs" / "r0", config, [1.0])
    for i in range(1, 400):  # enough runs that reading them takes a while
        shutil.copytree(first, tmp_path / "runs" / f"r{i}")
    command = ["runs", "--out", "out", "--no-figures", "--progress"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rllab3.report", *command],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    seen = ""
    while "reading runs" not in seen:  # the phase has begun
        char = proc.stderr.read(1)
        assert char, f"the report ended first: {seen}"
        seen += char
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 143
    err = seen + proc.stderr.read()
    assert "Traceback" not in err
    errors = [line for line in err.replace("\r", "\n").splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith("rllab3.report: error: interrupted by SIGTERM")
    assert not (tmp_path / "out" / "report.md").exists()
