"""The lab's study's tables of one env: Table 1 (REINFORCE per baseline), Table 2 (the other
algorithms), the probability of improvement of every pair; :func:`build_tables` makes them with
the hyperparameter tables. (Runs outside the study: :mod:`rllab3.report.experiment`.)"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from rllab3.report import stats
from rllab3.report.format import NA, Table, fmt_ci, fmt_count, fmt_num, fmt_p, fmt_pm
from rllab3.report.hyperparameters import hyperparameter_table, other_algorithms
from rllab3.report.runs import Group
from rllab3.report.scores import (
    DAGGER,
    budget_differs,
    budget_note,
    finite,
    in_order,
    last_training_scores,
    reference_for,
    run_scores,
    run_within_std,
    seed_list,
    summary_values,
    timestep_budget,
)

STUDY_ENV = "the continuous CartPole"


# ----------------------------------------------------------------------------- Table 1
def table1(groups: list[Group], reference: Mapping[str, Any], env: str = STUDY_ENV) -> Table:
    """REINFORCE per baseline: test return over seeds, with the report's number beside it."""
    spec = reference["table1"]
    order = list(reference["labels"]["baselines"])
    rows, cells = [], []
    for g in in_order([g for g in groups if g.algo == "reinforce"], "baseline.name", order):
        row, cell = _table1_row(g, spec)
        rows.append(row)
        cells.append(cell)
    differs = any(r["report_budget_differs"] for r in rows)
    frame = pd.DataFrame(rows, columns=_T1)
    table = Table("table1", _table1_caption(env), list(_T1_HEADER), cells, frame, "lrrrrrcrcrr")
    return _with_budget_note(table, differs, spec)


def _table1_caption(env: str) -> str:
    return (
        f"REINFORCE on {env}: test return of the selected model, mean over seeds (one score per "
        f"seed: its mean over the test episodes), sample std across seeds, {_CI}, interquartile "
        f"mean (IQM) over seeds; beside it {_LAST_100} (what rl-zoo and CleanRL report; mean "
        "over seeds [95% CI]), and training time. Report: the lab report's Table 1 (one "
        "unseeded run)."
    )


# Words two captions share.
_CI = "95% percentile-bootstrap CI of the mean over seeds"
_LAST_100 = "the mean return of each seed's last 100 training episodes"


def _with_budget_note(table: Table, differs: bool, spec: dict[str, Any]) -> Table:
    """``table``, noting where the report's budget differs from ours."""
    if differs:
        table.notes.append(budget_note(spec))
    return table


def _table1_row(g: Group, spec: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """One baseline's CSV row and cells."""
    s = stats.seed_stats(run_scores(g))
    last = stats.seed_stats(last_training_scores(g))
    t_mean, t_std = stats.mean_std(summary_values(g, "train_time_s"))
    ref = reference_for(g, spec)
    ref_value = ref.get("return_mean") if ref else None
    dagger = DAGGER if ref_value is not None and budget_differs(g, spec) else ""
    row = {
        "method": g.label,
        "algo": g.algo,
        "baseline": g.baseline,
        "train_episodes": g.get("algo.episodes"),
        "eval_episodes": g.get("eval.episodes"),
        "seeds": s.n,
        "seed_list": seed_list(g),
        **_seed_columns(s, last),
        "train_time_mean_s": t_mean,
        "train_time_std_s": t_std,
        "report_return_mean": ref_value,
        "report_budget_differs": bool(dagger),
    }
    cells = [
        g.label,
        fmt_count(g.get("algo.episodes")),
        fmt_count(g.get("eval.episodes")),
        str(s.n),
        fmt_num(s.mean),
        fmt_num(s.std),
        fmt_ci(s.ci_low, s.ci_high),
        fmt_num(s.iqm),
        f"{fmt_num(last.mean)} {fmt_ci(last.ci_low, last.ci_high)}",
        fmt_pm(t_mean, t_std, 1),
        fmt_num(ref_value) + dagger if ref_value is not None else "",
    ]
    return row, cells


def _seed_columns(s: stats.SeedStats, last: stats.SeedStats) -> dict[str, Any]:
    """The CSV columns Tables 1 and 2 share (their order is the table's ``columns``): the test
    return over seeds, and the last 100 training episodes' mean with its CI."""
    return {
        "return_mean": s.mean,
        "return_std_across_seeds": s.std,
        "ci95_low": s.ci_low,
        "ci95_high": s.ci_high,
        "iqm": s.iqm,
        "last100_train_mean": last.mean,
        "last100_train_ci95_low": last.ci_low,
        "last100_train_ci95_high": last.ci_high,
    }


_T1_HEADER = (
    "Method",
    "Train episodes",
    "Test episodes",
    "Seeds",
    "Test return",
    "Std (seeds)",
    "95% CI",
    "IQM",
    "Last 100 train episodes [95% CI]",
    "Train time [s]",
    "Report",
)
# The columns of the scores over seeds, in Tables 1 and 2 alike.
_SCORE_COLUMNS = [
    "return_std_across_seeds",
    "ci95_low",
    "ci95_high",
    "iqm",
    "last100_train_mean",
    "last100_train_ci95_low",
    "last100_train_ci95_high",
]
_T1 = [
    "method",
    "algo",
    "baseline",
    "train_episodes",
    "eval_episodes",
    "seeds",
    "seed_list",
    "return_mean",
    *_SCORE_COLUMNS,
    "train_time_mean_s",
    "train_time_std_s",
    "report_return_mean",
    "report_budget_differs",
]


# ----------------------------------------------------------------------------- Table 2
def table2(groups: list[Group], reference: Mapping[str, Any], env: str = STUDY_ENV) -> Table:
    """Every algorithm but REINFORCE (the study's PPO and SAC), each followed by the report's
    row where it has one."""
    spec = reference["table2"]
    order = list(reference["labels"]["algos"])
    rows, cells = [], []
    others = in_order([g for g in groups if g.algo != "reinforce"], "algo.name", order)
    daggers = False
    for i, g in enumerate(others):
        row, cell = _table2_row(g)
        rows.append(row)
        cells.append(cell)
        last_of_algo = i + 1 == len(others) or others[i + 1].algo != g.algo
        ref = _reference_row(others, g.algo, spec) if last_of_algo else None
        if ref is not None:
            name = reference["labels"]["algos"].get(g.algo, g.algo)
            same_algo = [o for o in others if o.algo == g.algo]
            dagger = DAGGER if any(budget_differs(o, spec) for o in same_algo) else ""
            daggers = daggers or bool(dagger)
            row, cell = _table2_report_row(g.algo, name, ref, dagger)
            rows.append(row)
            cells.append(cell)
    names = list(dict.fromkeys(g.algo.upper() for g in others)) or ["PPO", "SAC"]
    algos = " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)
    frame = pd.DataFrame(rows, columns=_T2)
    table = Table(
        "table2", _table2_caption(algos, env), list(_T2_HEADER), cells, frame, "lrrrrccrr"
    )
    return _with_budget_note(table, bool(daggers), spec)


def _table2_caption(algos: str, env: str) -> str:
    return (
        f"{algos} on {env}: test return mean over seeds, the lab's std (over one run's test "
        f"episodes, averaged over seeds), the std across seeds, the {_CI}, {_LAST_100} (mean "
        "over seeds [95% CI]), training timesteps and training time (mean ± std over seeds), "
        "each followed by the lab report's Table 2 row (one unseeded run)."
    )


def _table2_row(g: Group) -> tuple[dict[str, Any], list[str]]:
    """One setting's CSV row and cells."""
    s = stats.seed_stats(run_scores(g))
    last = stats.seed_stats(last_training_scores(g))
    within = run_within_std(g)
    t_mean, t_std = stats.mean_std(summary_values(g, "train_time_s"))
    steps = summary_values(g, "train_timesteps")
    row = {
        "method": g.label,
        "source": "rllab3",
        "algo": g.algo,
        "seeds": s.n,
        "seed_list": seed_list(g),
        "eval_episodes": g.get("eval.episodes"),
        "return_std_within_run_mean": float(within.mean()),
        **_seed_columns(s, last),
        "total_timesteps": timestep_budget(g),
        "train_timesteps_mean": float(np.nanmean(steps)) if len(steps) else np.nan,
        "train_time_mean_s": t_mean,
        "train_time_std_s": t_std,
    }
    cells = [
        g.label,
        str(s.n),
        fmt_num(s.mean),
        fmt_num(float(within.mean())),
        fmt_num(s.std),
        fmt_ci(s.ci_low, s.ci_high),
        f"{fmt_num(last.mean)} {fmt_ci(last.ci_low, last.ci_high)}",
        fmt_count(row["train_timesteps_mean"]),
        fmt_pm(t_mean, t_std),
    ]
    return row, cells


def _table2_report_row(
    algo: str, name: str, ref: Mapping[str, Any], dagger: str
) -> tuple[dict[str, Any], list[str]]:
    """The lab report's row of ``algo`` (``name``: its label)."""
    row = {
        "method": f"{name} (lab report)",
        "source": "lab report",
        "algo": algo,
        "seeds": 1,
        "return_mean": ref.get("return_mean"),
        "return_std_within_run_mean": ref.get("return_std"),
        "train_timesteps_mean": ref.get("timesteps"),
        "train_time_mean_s": ref.get("train_time_s"),
    }
    cells = [
        f"{name} (lab report){dagger}",
        "1",
        fmt_num(ref.get("return_mean")),
        fmt_num(ref.get("return_std")),
        NA,
        NA,
        NA,
        fmt_count(ref.get("timesteps")),
        fmt_num(ref.get("train_time_s")),
    ]
    return row, cells


_T2_HEADER = (
    "Method",
    "Seeds",
    "Test return",
    "Std (episodes)",
    "Std (seeds)",
    "95% CI",
    "Last 100 train episodes [95% CI]",
    "Timesteps",
    "Train time [s]",
)
_T2 = [
    "method",
    "source",
    "algo",
    "seeds",
    "seed_list",
    "eval_episodes",
    "return_mean",
    "return_std_within_run_mean",
    *_SCORE_COLUMNS,
    "total_timesteps",
    "train_timesteps_mean",
    "train_time_mean_s",
    "train_time_std_s",
]


def _reference_row(groups: list[Group], algo: str, spec: Mapping[str, Any]) -> Any:
    for g in groups:
        if g.algo == algo:
            ref = reference_for(g, spec)
            if ref is not None:
                return ref
    return None


# ----------------------------------------------------------------------------- comparisons
def comparisons_table(groups: list[Group], env: str) -> Table:
    """Probability of improvement for every pair of methods on one env (rliable's definition:
    the Mann-Whitney U statistic over n x m), with its stratified-bootstrap 95% CI and the
    two-sided Mann-Whitney U p-value; one row per pair, X before Y in the tables' order
    (P(Y > X) = 1 - P(X > Y))."""
    rows, cells = [], []
    scored = [(g, finite(run_scores(g))) for g in groups]
    scored = [(g, x) for g, x in scored if x.size]
    for i, (gx, x) in enumerate(scored):
        for gy, y in scored[i + 1 :]:
            poi, low, high = stats.poi_interval(x, y)
            p = stats.difference(x, y).p_value
            rows.append(
                {
                    "method_x": gx.label,
                    "method_y": gy.label,
                    "seeds_x": int(x.size),
                    "seeds_y": int(y.size),
                    "mean_x": float(x.mean()),
                    "mean_y": float(y.mean()),
                    "p_improvement": poi,
                    "p_improvement_ci95_low": low,
                    "p_improvement_ci95_high": high,
                    "p_value_mannwhitney": p,
                }
            )
            cells.append(
                [
                    gx.label,
                    gy.label,
                    f"{x.size} / {y.size}",
                    fmt_num(poi),
                    fmt_ci(low, high),
                    fmt_p(p),
                ]
            )
    caption = (
        f"Probability of improvement on {env}: P(X > Y), the probability that a seed of X "
        "scores above a seed of Y (the Mann-Whitney U statistic over n x m pairs, ties counting "
        "one half; rliable's definition), on the per-seed test return of the selected model; "
        "95% CI: percentile bootstrap, each method's seeds resampled independently; p: "
        "two-sided Mann-Whitney U test. 0.5 is no difference; P(Y > X) = 1 - P(X > Y)."
    )
    header = ["X", "Y", "Seeds (X / Y)", "P(X > Y)", "95% CI", "p"]
    return Table(
        "comparisons",
        caption,
        header,
        cells,
        pd.DataFrame(rows, columns=_COMPARISONS),
        "llrrcr",
        heading="Probability of improvement",
    )


_COMPARISONS = [
    "method_x",
    "method_y",
    "seeds_x",
    "seeds_y",
    "mean_x",
    "mean_y",
    "p_improvement",
    "p_improvement_ci95_low",
    "p_improvement_ci95_high",
    "p_value_mannwhitney",
]


def build_tables(
    groups: list[Group], reference: Mapping[str, Any], env: str = "", suffix: str = ""
) -> list[Table]:
    """Tables 1-4 of one env's groups, then one hyperparameter table per other algorithm
    present (Table 5 on, as Tables 3 and 4 without a report column). ``env``: the env's label,
    named in the captions and titles when the report has several; ``suffix``: the file names'
    then (``table1_Pendulum-v1``)."""
    from rllab3.envs import LAB_IDS

    in_env = STUDY_ENV if env in ("", *LAB_IDS) else env
    tables = [
        table1(groups, reference, in_env),
        table2(groups, reference, in_env),
        hyperparameter_table("table3", groups, reference, "table3"),
        hyperparameter_table("table4", groups, reference, "table4"),
    ]
    for table in tables:
        table.name += suffix
        table.env = env if suffix else ""
    for number, algo in enumerate(other_algorithms(groups, reference), start=len(tables) + 1):
        name = reference["labels"]["algos"].get(algo, algo.upper())
        spec = {"algo": algo, "title": f"{name} hyperparameters"}
        tables.append(hyperparameter_table(f"table{number}", groups, reference, spec=spec))
    if len(groups) > 1:
        tables.append(comparisons_table(groups, in_env))
    for table in tables[4:]:
        table.name += suffix
        table.env = env if suffix else ""
    return tables
