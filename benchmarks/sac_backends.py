"""SAC through sbx (JAX) against SAC through SB3 (torch): steps/s and test return over seeds.

    python benchmarks/sac_backends.py --sbx outputs/multirun/study/<date>_<time> \\
        [--sb3 outputs/multirun/study_sb3/<date>_<time>
         | --sb3-table docs/results/study_sb3/table2.csv]

Both sides are the study's SAC cell at 100k steps with Table 4's hyperparameters, 5 seeds, 100
test episodes per seed, run inside ``make reproduce`` (two jobs sharing the two cores, one
thread each): ``--sbx`` the sweep of ``make reproduce`` (``experiments/study.yaml``), ``--sb3``
the sweep of ``make reproduce SAC_BACKEND=sb3``, or that sweep's report table (``table2.csv``)
when its runs are gone. The two libraries draw different random numbers, so "equal returns"
is a statistical statement: the means over seeds, their 95% bootstrap CIs, and Welch's t-test.

Writes the section "SAC backends" of benchmarks/results.md (benchmarks/sections/sac_backends.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats as sps

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rllab3.report.stats import seed_stats
from rllab3.rundir import find_runs
from sections import write_section

OFFER = "offer sbx when it is >= 2x SB3's steps/s at equal returns (issue #8)"


def sac_runs(root: Path, backend: str) -> pd.DataFrame:
    rows = []
    for run in find_runs(root):
        algo = run.read_config()["algo"]
        summary = run.read_summary() or {}
        if algo["name"] != "sac" or algo.get("backend", "sb3") != backend:
            continue
        if summary.get("status") != "completed":
            sys.exit(f"sac_backends: {run.path} is not completed ({summary.get('status')})")
        rows.append(
            {
                "seed": summary["seed"],
                "return": summary["eval_return_mean"],
                "return_std": summary["eval_return_std"],
                "final_return": summary["eval_by_model"]["final"]["return_mean"],
                "timesteps": summary["train_timesteps"],
                "train_time_s": summary["train_time_s"],
                "steps_per_s": summary["steps_per_s"],
                "commit": run.read_meta().get("git", {}).get("commit", "?")[:7],
            }
        )
    if not rows:
        sys.exit(f"sac_backends: no completed SAC runs with backend {backend} below {root}")
    return pd.DataFrame(rows).sort_values("seed").reset_index(drop=True)


def side(df: pd.DataFrame) -> dict:
    s = seed_stats(df["return"].to_numpy())
    return {
        "n": s.n,
        "mean": s.mean,
        "std": s.std,
        "ci": (s.ci_low, s.ci_high),
        "steps_per_s": float(df["steps_per_s"].mean()),
        "steps_per_s_std": float(df["steps_per_s"].std(ddof=1)) if len(df) > 1 else 0.0,
        "train_time_s": float(df["train_time_s"].mean()),
        "per_seed": ", ".join(f"{r:.2f}" for r in df["return"]),
    }


def side_from_table(path: Path) -> dict:
    t = pd.read_csv(path)
    row = t[(t["algo"] == "sac") & (t["source"] == "rllab3")].iloc[0]
    return {
        "n": int(row["seeds"]),
        "mean": float(row["return_mean"]),
        "std": float(row["return_std_across_seeds"]),
        "ci": (float(row["ci95_low"]), float(row["ci95_high"])),
        "steps_per_s": float(row["train_timesteps_mean"]) / float(row["train_time_mean_s"]),
        "steps_per_s_std": float("nan"),
        "train_time_s": float(row["train_time_mean_s"]),
        "per_seed": f"(per-seed values in the runs of {path.parent})",
    }


def section(sbx: dict, sb3: dict, df_sbx: pd.DataFrame, args) -> str:
    t = sps.ttest_ind_from_stats(
        sbx["mean"], sbx["std"], sbx["n"], sb3["mean"], sb3["std"], sb3["n"], equal_var=False
    )
    speed = sbx["steps_per_s"] / sb3["steps_per_s"]
    overlap = sbx["ci"][0] <= sb3["ci"][1] and sb3["ci"][0] <= sbx["ci"][1]
    equal = overlap and t.pvalue > 0.05
    source = f"--sb3 {args.sb3}" if args.sb3 else f"--sb3-table {args.sb3_table}"
    lines = [
        "## SAC backends: sbx (JAX) against SB3 (torch)",
        "",
        f"`python benchmarks/sac_backends.py --sbx {args.sbx} {source}`: the study's SAC cell, "
        "Table 4's hyperparameters, 100k steps, one thread, two jobs sharing the two cores "
        "(inside `make reproduce`), 100 deterministic test episodes per seed (best model).",
        "",
        "| backend | seeds | test return (mean over seeds) | std across seeds | 95% CI "
        "| steps/s (training) | training time per run [s] |",
        "|---|---:|---:|---:|:---:|---:|---:|",
    ]
    for name, s in (("sbx (`algo.backend=sbx`)", sbx), ("SB3 (`algo.backend=sb3`)", sb3)):
        sps_std = "" if np.isnan(s["steps_per_s_std"]) else f" ± {s['steps_per_s_std']:.0f}"
        lines.append(
            f"| {name} | {s['n']} | {s['mean']:.2f} | {s['std']:.2f} "
            f"| [{s['ci'][0]:.2f}, {s['ci'][1]:.2f}] | {s['steps_per_s']:.0f}{sps_std} "
            f"| {s['train_time_s']:.0f} |"
        )
    lines += [
        "",
        f"- sbx per seed ({', '.join(str(s) for s in df_sbx['seed'])}): {sbx['per_seed']}; "
        f"final models: {', '.join(f'{r:.2f}' for r in df_sbx['final_return'])} "
        f"(commit {', '.join(sorted(set(df_sbx['commit'])))}).",
        f"- Speed: sbx {speed:.2f}x SB3's steps/s. Returns: CIs "
        f"{'overlap' if overlap else 'do not overlap'}; Welch's t-test t = {t.statistic:.2f}, "
        f"p = {t.pvalue:.2f} ({'no' if t.pvalue > 0.05 else 'a'} significant difference at 5%).",
        f"- Verdict ({OFFER}): "
        + (
            "**offered** — `algo=sac algo.backend=sbx`, and `make reproduce` uses it for the "
            "SAC cell (`make reproduce SAC_BACKEND=sb3` for SB3's)."
            if speed >= 2 and equal
            else "**not offered as the default** — "
            + ("under 2x" if speed < 2 else "returns differ")
            + "; SB3 stays the study's SAC."
        ),
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sbx", type=Path, required=True, help="sweep dir with sbx SAC runs")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--sb3", type=Path, help="sweep dir with SB3 SAC runs")
    group.add_argument("--sb3-table", type=Path, help="table2.csv of the SB3 study's report")
    parser.add_argument("--print-only", action="store_true", help="print; write nothing")
    args = parser.parse_args()
    df_sbx = sac_runs(args.sbx, "sbx")
    sbx = side(df_sbx)
    sb3 = side(sac_runs(args.sb3, "sb3")) if args.sb3 else side_from_table(args.sb3_table)
    text = section(sbx, sb3, df_sbx, args)
    if not args.print_only:
        write_section("sac_backends", text)
    print(text)


if __name__ == "__main__":
    main()
