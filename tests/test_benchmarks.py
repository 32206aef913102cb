"""The benchmark scripts' bookkeeping (no timing is asserted anywhere): results.md assembly,
the study-time breakdown on a real tiny sweep, and the SAC-backend verdict's statistics."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import run_cli

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))

import sac_backends  # noqa: E402
import sections  # noqa: E402
import study_time  # noqa: E402


@pytest.fixture
def bench_dir(tmp_path, monkeypatch):
    """Point the section files and results.md into tmp_path."""
    monkeypatch.setattr(sections, "SECTIONS", tmp_path / "sections")
    monkeypatch.setattr(sections, "RESULTS", tmp_path / "results.md")
    return tmp_path


def test_results_md_joins_sections_in_order_and_keeps_the_others(bench_dir):
    sections.write_section("scaling", "## How cost grows\nB")
    sections.write_section("ratios", "## Speed ratios\nA")
    text = (bench_dir / "results.md").read_text()
    assert text.startswith("# rllab3 benchmarks")
    assert text.index("## Speed ratios") < text.index("## How cost grows")
    sections.write_section("ratios", "## Speed ratios\nA2")  # re-measured: replaced, B kept
    text = (bench_dir / "results.md").read_text()
    assert "A2" in text and "\nA\n" not in text and "## How cost grows\nB" in text
    with pytest.raises(ValueError, match="unknown section"):
        sections.write_section("nope", "x")


def _run(start: float, finish: float) -> dict:
    return {"start": start, "finish": finish}


def test_lanes_put_overlapping_runs_on_different_slots():
    runs = [_run(0, 10), _run(0, 4), _run(4, 8), _run(8, 12), _run(10, 11)]
    assert study_time.lanes(runs) == [0, 1, 1, 1, 0]
    assert study_time.lanes([_run(0, 5), _run(5, 6)]) == [0, 0]  # one after another: one slot


def test_study_time_breaks_a_real_sweep_down_per_cell(tmp_path):
    res = run_cli(
        [
            "-m",
            "baseline=none,constant",
            "seed=0,1",
            "algo.episodes=30",
            "eval.episodes=5",
            "progress=off",
            "hydra.sweep.dir=sweep",
        ],
        tmp_path,
    )
    assert res.returncode == 0, res.stderr
    runs = study_time.load(tmp_path / "sweep")
    assert sorted(r["cell"] for r in runs) == ["REINFORCE, constant"] * 2 + ["REINFORCE, none"] * 2
    for r in runs:
        assert r["wall"] >= 0 and r["train"] > 0 and r["test"] > 0
        assert r["rest"] >= 0 and r["selection"] == 0
    text = study_time.section(tmp_path / "sweep", runs, 99.0, BENCH / "study_time.png")
    assert "| REINFORCE, none | 2 |" in text and "| **all** | 4 |" in text
    assert "1 parallel job slots" in text  # the basic launcher: one job after another
    assert "wall time (set-up excluded): **99 s" in text


def _side(returns, steps_per_s):
    df = pd.DataFrame(
        {
            "seed": range(len(returns)),
            "return": returns,
            "steps_per_s": steps_per_s,
            "train_time_s": [100.0] * len(returns),
            "final_return": returns,
            "commit": ["abc1234"] * len(returns),
        }
    )
    return sac_backends.side(df), df


SB3_SIDE = ([480, 490, 470, 500, 485], [100] * 5)


@pytest.mark.parametrize(
    ("fast", "slow", "verdict"),
    [
        (([470, 480, 490, 460, 500], [300] * 5), SB3_SIDE, "offered"),
        (([470, 480, 490, 460, 500], [150] * 5), SB3_SIDE, "under 2x"),
        (([200, 210, 190, 220, 205], [300] * 5), SB3_SIDE, "differ"),
    ],
)
def test_sac_backend_verdict_needs_2x_and_equal_returns(fast, slow, verdict):
    sbx, df = _side(*fast)
    sb3, _ = _side(*slow)
    args = type("Args", (), {"sbx": "a", "sb3": "b", "sb3_table": None})()
    text = sac_backends.section(sbx, sb3, df, args)
    assert verdict in text
    assert ("**offered**" in text) == (verdict == "offered")


def test_sb3_side_reads_a_report_table(tmp_path):
    table = tmp_path / "table2.csv"
    table.write_text(
        "method,source,algo,seeds,return_mean,return_std_across_seeds,ci95_low,ci95_high,"
        "train_timesteps_mean,train_time_mean_s\n"
        "SAC,rllab3,sac,5,486.4,16.7,471.5,496.2,100000,1000\n"
        "SAC (lab report),lab report,sac,1,499.24,,,,100000,1958.86\n"
    )
    side = sac_backends.side_from_table(table)
    assert side["n"] == 5 and side["mean"] == 486.4 and side["steps_per_s"] == 100.0
