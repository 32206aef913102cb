"""The report of any experiment (every run outside the lab's study, :mod:`rllab3.report.scope`):
per env, a part per algorithm (its settings' test returns, its hyperparameters, its learning
curves) and a part comparing every method on that env. A table or figure is made only when it
has runs to show, and nothing of the lab's (its numbers, its wording) is in it.

File names carry the env and the algorithm: ``results_Pendulum-v1_td3.{md,csv,tex}``,
``hyperparameters_Pendulum-v1_td3.*``, ``comparisons_Pendulum-v1.*`` and the figures of
:mod:`rllab3.report.experiment_figures`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rllab3.report import stats
from rllab3.report.format import NA, Table, fmt_ci, fmt_count, fmt_num, fmt_pm, table_section
from rllab3.report.hyperparameters import hyperparameter_table
from rllab3.report.runs import Group, matches, split_by_env
from rllab3.report.scores import (
    finite,
    last_training_scores,
    model_scores,
    run_scores,
    seed_list,
    summary_values,
    timestep_budget,
)
from rllab3.report.tables import comparisons_table


@dataclass
class AlgoPart:
    """One algorithm's settings on one env: its tables and figures (name -> [png, pdf])."""

    algo: str
    title: str  # "TD3 on Pendulum-v1"
    groups: list[Group]
    tables: list[tuple[str, Table]] = field(default_factory=list)  # (heading, table)
    figures: dict[str, list[Path]] = field(default_factory=dict)


@dataclass
class EnvPart:
    """Every method on one env: a part per algorithm, then the comparison of all of them."""

    env: str
    slug: str
    groups: list[Group]
    algos: list[AlgoPart] = field(default_factory=list)
    tables: list[tuple[str, Table]] = field(default_factory=list)
    figures: dict[str, list[Path]] = field(default_factory=dict)
    not_drawn: dict[str, str] = field(default_factory=dict)  # figure name -> why not

    @property
    def all_tables(self) -> list[Table]:
        return [t for part in self.algos for _, t in part.tables] + [t for _, t in self.tables]


def slug(text: str) -> str:
    """``text`` as a file-name part: ``Pendulum-v1 (g=9.81)`` -> ``Pendulum-v1_g_9.81``."""
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")


def algo_name(algo: str, reference: Mapping[str, Any]) -> str:
    return str(reference["labels"]["algos"].get(algo, algo.upper()))


def env_parts(groups: list[Group], reference: Mapping[str, Any]) -> list[EnvPart]:
    """One part per env (every ``env.*`` key equal), each with its tables; no figures yet."""
    parts = []
    for env, members in split_by_env(groups):
        part = EnvPart(env, slug(env), members)
        for algo in dict.fromkeys(g.algo for g in members):
            title = f"{algo_name(algo, reference)} on {env}"
            mine = [g for g in members if g.algo == algo]
            algo_part = AlgoPart(algo, title, mine)
            stem = f"{part.slug}_{slug(algo)}"
            algo_part.tables = [
                ("Test returns", results_table(mine, reference, title, f"results_{stem}")),
                ("Hyperparameters", _hyperparameters(mine, reference, title, stem)),
            ]
            part.algos.append(algo_part)
        if len(members) > 1:
            table = comparisons_table(members, env)
            table.name, table.env = f"comparisons_{part.slug}", env
            part.tables.append(("Probability of improvement", table))
        parts.append(part)
    return parts


def _hyperparameters(
    groups: list[Group], reference: Mapping[str, Any], title: str, stem: str
) -> Table:
    name = algo_name(groups[0].algo, reference)
    spec = {"algo": groups[0].algo, "title": f"{name} hyperparameters"}
    table = hyperparameter_table(f"hyperparameters_{stem}", groups, reference, spec=spec)
    table.heading = f"{title}: hyperparameters"
    return table


# ----------------------------------------------------------------------------- test returns
def _budget(g: Group) -> str:
    episodes = g.get("algo.episodes")
    if episodes is not None:
        return f"{fmt_count(episodes)} episodes"
    return f"{fmt_count(timestep_budget(g))} steps"


def _with_ci(s: stats.SeedStats) -> str:
    """``mean [low, high]``; a single seed's score alone (it has no CI)."""
    if s.n == 0:
        return NA
    return fmt_num(s.mean) if s.n == 1 else f"{fmt_num(s.mean)} {fmt_ci(s.ci_low, s.ci_high)}"


def _published(g: Group, reference: Mapping[str, Any]) -> Mapping[str, Any] | None:
    rows = (reference.get("published") or {}).get("rows", [])
    return next((r for r in rows if matches(g.setting, r["match"])), None)


def _result_row(g: Group, reference: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """One setting's CSV row, and its cells by column heading."""
    s = stats.seed_stats(finite(run_scores(g)))
    best = stats.seed_stats(finite(model_scores(g, "best")))
    final = stats.seed_stats(finite(model_scores(g, "final")))
    last = stats.seed_stats(finite(last_training_scores(g)))
    t_mean, t_std = stats.mean_std(finite(summary_values(g, "train_time_s")))
    ref = _published(g, reference)
    row = {
        "method": g.label,
        "algo": g.algo,
        "baseline": g.baseline if g.algo == "reinforce" else "",
        "seeds": s.n,
        "seed_list": seed_list(g),
        "budget": _budget(g),
        "eval_episodes": g.get("eval.episodes"),
        "tested_model": g.get("eval.model"),
        "return_mean": s.mean,
        "return_std_across_seeds": s.std,
        "ci95_low": s.ci_low,
        "ci95_high": s.ci_high,
        "iqm": s.iqm,
        **{f"{k}_{part}": v for k, x in (("best", best), ("final", final)) for part, v in _ci(x)},
        **{f"last100_train_{part}": v for part, v in _ci(last)},
        "published_mean": ref["return_mean"] if ref else np.nan,
        "published_std_episodes": ref["return_std"] if ref else np.nan,
        "published_timesteps": ref["timesteps"] if ref else np.nan,
        "train_time_mean_s": t_mean,
        "train_time_std_s": t_std,
    }
    published = (
        f"{fmt_pm(ref['return_mean'], ref['return_std'])} ({fmt_count(ref['timesteps'])})"
        if ref
        else NA
    )
    cells = {
        "Method": g.label,
        "Seeds": str(s.n),
        "Budget": _budget(g),
        "Test return": fmt_num(s.mean),
        "Std (seeds)": fmt_num(s.std),
        "95% CI": fmt_ci(s.ci_low, s.ci_high),
        "IQM": fmt_num(s.iqm),
        "Best model [95% CI]": _with_ci(best),
        "Final model [95% CI]": _with_ci(final),
        "Last 100 training episodes [95% CI]": _with_ci(last),
        "Published (rl-zoo)": published,
        "Train time [s]": fmt_pm(t_mean, t_std, 1),
    }
    return row, cells


def _ci(s: stats.SeedStats) -> list[tuple[str, float]]:
    return [("mean", s.mean), ("ci95_low", s.ci_low), ("ci95_high", s.ci_high)]


ALWAYS = ("Method", "Seeds", "Budget", "Test return", "95% CI")  # shown even when n/a
ALIGN = {"Method": "l", "Budget": "r", "Seeds": "r"}


def results_table(
    groups: list[Group], reference: Mapping[str, Any], title: str, name: str
) -> Table:
    """One row per setting of one algorithm on one env: the test return over seeds and what
    puts it in context; a column no row has a value for is left out."""
    rows, by_column = [], []
    for g in groups:
        row, cells = _result_row(g, reference)
        rows.append(row)
        by_column.append(cells)
    header = [
        h for h in by_column[0] if h in ALWAYS or any(c[h] not in (NA, "") for c in by_column)
    ]
    cells = [[c[h] for h in header] for c in by_column]
    align = "".join(
        ALIGN.get(h, "c" if h.endswith("CI]") or h == "95% CI" else "r") for h in header
    )
    table = Table(name, _results_caption(groups, header), header, cells, pd.DataFrame(rows), align)
    table.heading = f"{title}: test returns"
    if any(len(g.runs) == 1 for g in groups):
        table.notes.append("n/a, or a score without [CI]: one seed has no std or CI across seeds.")
    return table


def _results_caption(groups: list[Group], header: list[str]) -> str:
    models = sorted({str(g.get("eval.model")) for g in groups})
    episodes = sorted({fmt_count(g.get("eval.episodes")) for g in groups})
    text = (
        "Test return: each seed's score is the mean return of its tested model "
        f"(`eval.model`: {', '.join(models)}) over its {' / '.join(episodes)} test episodes "
        "(deterministic actions, an env seeded apart from training); the table gives the mean "
        "over seeds, the sample std across seeds, the 95% percentile-bootstrap CI of that mean "
        "and the IQM over seeds. One row per setting: runs whose configs differ in anything but "
        "the seed are never averaged together."
    )
    if "Best model [95% CI]" in header:
        text += (
            " Best / final model: the same score for each of the two models every run tests "
            "(best: its model selection's pick; final: the last weights), mean over seeds [95% CI]."
        )
    if "Last 100 training episodes [95% CI]" in header:
        text += (
            " Last 100 training episodes: the mean return of each seed's last 100 training "
            "episodes (exploring actions; what rl-zoo and CleanRL log), mean over seeds [95% CI]."
        )
    if "Published (rl-zoo)" in header:
        text += (
            " Published: rl-baselines3-zoo's benchmark.md, ONE agent's mean ± std over its own "
            "evaluation episodes (its training timesteps), of its final model: compare it with "
            "the final model's column, not as a CI."
        )
    return text


# ----------------------------------------------------------------------------- report.md
_SMOOTHING = (
    "the 100-episode moving average (mean over seeds; band: ± 1 std across seeds, with 2 "
    "seeds or more)"
)
FIGURES = {  # by the file stem's first part: (heading, caption)
    "rewards": (
        "Training returns",
        "Training return per episode: each seed's (faint dots, an even subsample) and "
        f"{_SMOOTHING}; dashed: the env's known return (a time limit, a reward threshold), "
        "where it has one.",
    ),
    "losses": (
        "Losses",
        f"Loss of each update (one per episode) per setting: each seed's and {_SMOOTHING}.",
    ),
    "curves": (
        "Learning curves",
        "Learning curves against environment timesteps: the training episode return (exploring "
        f"actions), {_SMOOTHING}, solid; and the evaluations during training (evaluations.csv: "
        "the current model's mean return over `algo.eval_episodes` deterministic episodes "
        "every `algo.eval_freq` steps, what model selection uses), each seed's points and "
        "their mean, dashed. The test of the selected model is deterministic too: compare it "
        "with the evaluations, not with the training return.",
    ),
    "test_returns": (
        "Test returns",
        "Test returns per setting: box over every test episode of every seed (whiskers 1.5 "
        "IQR), diamonds: each seed's score (its mean test return).",
    ),
    "profiles": (
        "Performance profiles",
        "Performance profiles: the fraction of seeds whose score (the mean test return of the "
        "tested model) exceeds τ, per setting; band: 95% percentile-bootstrap CI over seeds. A "
        "curve above another over every τ dominates it.",
    ),
}


def part_markdown(part: EnvPart, no_figures: bool) -> list[str]:
    """report.md's lines of one env: a section per algorithm, then every method compared."""
    lines = [f"## {part.env}", ""]
    if no_figures:
        lines += ["_Figures not drawn (--no-figures)._", ""]
    for algo in part.algos:
        lines += [f"### {algo.title}", ""]
        for heading, table in algo.tables:
            lines += table_section(table, "####", heading)
        lines += _figure_lines(algo.figures, algo.title, algo.groups)
    if part.tables or part.figures or part.not_drawn:
        lines += [f"### Every method on {part.env}", ""]
        for heading, table in part.tables:
            lines += table_section(table, "####", heading)
        lines += _figure_lines(part.figures, part.env, part.groups)
        for stem, why in part.not_drawn.items():
            lines += [f"#### {FIGURES[_kind(stem)][0]}", "", f"_Not drawn: {why}._", ""]
    return lines


def _kind(stem: str) -> str:
    return next(kind for kind in FIGURES if stem.startswith(kind + "_"))


NO_EVALUATIONS = (
    " No run here evaluated during training (`algo.eval_freq` above its budget), so only the "
    "training return is drawn; it understates what the deterministic test measures."
)


def _figure_lines(figures: Mapping[str, list[Path]], title: str, groups: list[Group]) -> list[str]:
    lines = []
    evaluated = any(r.evaluations is not None for g in groups for r in g.runs)
    for stem, (png, pdf) in figures.items():
        heading, caption = FIGURES[_kind(stem)]
        if _kind(stem) == "curves" and not evaluated:
            caption = caption.split("; and the evaluations")[0] + "." + NO_EVALUATIONS
        lines += [
            f"#### {heading}",
            "",
            f"![{title}: {heading.lower()}]({png.name})",
            "",
            f"**{title}: {heading.lower()}.** {caption} ([PDF]({pdf.name}))",
            "",
        ]
    return lines
