"""The ablations table: each of the lab's choices against its alternative, per method.

An ablation group is a setting of the ablation runs (``experiments/ablation_<factor>.yaml``)
whose config differs from one of the study's settings in exactly one factor's keys; that study
setting is its lab cell, taken on the same seeds as the ablation (the study has more seeds than
an ablation; comparing all of them would mix a difference of seeds into the factor's: a factor
that cannot change training, as the limit's reading for REINFORCE, must show exactly 0). Scores
are the per-seed test returns of the selected model (each run's ``eval.model``): mean with a
95% percentile-bootstrap CI, the difference of means (alternative - lab) with its bootstrap CI,
and the two-sided Mann-Whitney U p-value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rllab3.report import stats
from rllab3.report.format import Table, fmt_ci, fmt_num, fmt_p
from rllab3.report.runs import Group, differing_keys
from rllab3.report.scores import finite, run_scores


@dataclass(frozen=True)
class Factor:
    """One of the lab's choices: the config key(s) it sets, how its two settings read."""

    name: str  # experiments/ablation_<name>.yaml
    title: str
    keys: tuple[str, ...]  # dotted config keys (a prefix covers its subkeys)
    lab: str  # the lab's setting, in words
    alternative: str

    def covers(self, key: str) -> bool:
        return any(key == k or key.startswith(k + ".") for k in self.keys)


FACTORS = (
    Factor(
        "std",
        "Policy std",
        ("algo.policy.std",),
        "std 5 (the lab's code)",
        "std √5 (the text's σ² = 5)",
    ),
    Factor(
        "truncation",
        "500-step limit",
        ("env.time_limit_terminal",),
        "a terminal (gym 0.21, the lab)",
        "truncation (gymnasium)",
    ),
    Factor(
        "model",
        "Tested model",
        ("eval.model",),
        "best training episode (the lab)",
        "final model",
    ),
    Factor(
        "force",
        "Force limit",
        ("env.kwargs",),
        "±1 N (the lab's code)",
        "±10 N (CartPole's own)",
    ),
)


@dataclass
class Cell:
    """One method under one factor: the lab's runs and the alternative's."""

    factor: Factor
    lab: Group
    alternative: Group

    @property
    def method(self) -> str:
        return self.lab.label

    def scores(self) -> tuple[np.ndarray, np.ndarray]:
        return finite(run_scores(self.lab)), finite(run_scores(self.alternative))

    @property
    def paired(self) -> bool:
        """Both settings ran the same seeds (the usual case): compare them seed by seed."""
        lab, alt = self.scores()
        return sorted(self.lab.seeds) == sorted(self.alternative.seeds) and lab.size == alt.size

    def difference(self) -> stats.Difference:
        """alternative - lab: paired over seeds when both ran the same seeds (a seed starts
        from the same weights and env states under both; a factor that cannot change training
        then shows exactly 0), else two independent samples."""
        lab, alt = self.scores()
        if self.paired:
            return stats.paired_difference(alt, lab)
        return stats.difference(alt, lab)


def factor_of(keys: Sequence[str]) -> Factor | None:
    """The factor whose keys are exactly where two settings differ (None: no single one)."""
    if not keys:
        return None
    for factor in FACTORS:
        if all(factor.covers(k) for k in keys):
            return factor
    return None


def match_cells(study: Sequence[Group], ablations: Sequence[Group]) -> tuple[list[Cell], list[str]]:
    """Pair each ablation group with the study group it differs from in one factor; notes for
    the groups that match none (or several)."""
    cells: list[Cell] = []
    notes: list[str] = []
    for alt in ablations:
        found = []
        for lab in study:
            factor = factor_of(differing_keys([lab.setting, alt.setting]))
            if factor is not None:
                found.append((factor, lab))
        if len(found) == 1:
            factor, lab = found[0]
            cells.append(Cell(factor, _on_seeds(lab, set(alt.seeds)), alt))
        else:
            why = "no study setting" if not found else f"{len(found)} study settings"
            notes.append(
                f"ablation runs of seeds {alt.seeds} ({alt.label}) differ from {why} in exactly "
                "one factor; they are not in the ablations table"
            )
    order = {f.name: i for i, f in enumerate(FACTORS)}
    methods = {g.label: i for i, g in enumerate(study)}
    cells.sort(key=lambda c: (order[c.factor.name], methods[c.lab.label]))
    return cells, notes


def _on_seeds(group: Group, seeds: set[int]) -> Group:
    """The group's runs of ``seeds`` (all of them if it has none of those seeds)."""
    runs = [r for r in group.runs if r.seed in seeds] or group.runs
    return Group(group.setting, runs, group.label, group.short_label)


_COLUMNS = [
    "factor",
    "setting",
    "is_lab_setting",
    "method",
    "algo",
    "baseline",
    "seeds",
    "seed_list",
    "mean",
    "ci95_low",
    "ci95_high",
    "diff_vs_lab",
    "diff_ci95_low",
    "diff_ci95_high",
    "p_value",
    "test",
    "p_improvement",
]


def ablation_table(cells: Sequence[Cell]) -> Table:
    """One row per cell and setting: the lab's, then the alternative with its difference."""
    rows, display = [], []
    for cell in cells:
        cell_rows, cell_display = _cell_rows(cell)
        rows += cell_rows
        display += cell_display
    caption = (
        "Ablations: each of the lab's choices against its alternative, per method, on the "
        "continuous CartPole. Score: the test return of each seed's selected model (the mean "
        "over its 100 test episodes); mean over seeds with its 95% percentile-bootstrap CI. "
        "The lab's setting: the study's runs of the same seeds. Δ: the mean over seeds of "
        "(alternative - lab's setting), seed by seed (a seed starts from the same weights and "
        "env states under both), with its 95% percentile-bootstrap CI (seeds resampled); p: "
        "two-sided Wilcoxon signed-rank test of the per-seed differences (1 where every seed "
        "scores the same). Cells whose seeds differ: unpaired, Mann-Whitney U ('p' marked U)."
    )
    header = ["Factor", "Setting", "Method", "Seeds", "Test return", "95% CI", "Δ", "Δ 95% CI", "p"]
    return Table(
        "ablations",
        caption,
        header,
        display,
        pd.DataFrame(rows, columns=_COLUMNS),
        "lllrrcrcr",
        heading="Ablations",
    )


def _cell_rows(cell: Cell) -> tuple[list[dict[str, Any]], list[list[str]]]:
    """A cell's two CSV rows and their cells: the lab's setting, then the alternative's."""
    rows, display = [], []
    lab, alt = cell.scores()
    d = cell.difference()
    poi = stats.probability_of_improvement(alt, lab) if lab.size and alt.size else np.nan
    for is_lab, group, scores in ((True, cell.lab, lab), (False, cell.alternative, alt)):
        s = stats.seed_stats(scores)
        setting = cell.factor.lab if is_lab else cell.factor.alternative
        rows.append(
            {
                "factor": cell.factor.name,
                "setting": setting,
                "is_lab_setting": is_lab,
                "method": cell.method,
                "algo": group.algo,
                "baseline": group.baseline,
                "seeds": s.n,
                "seed_list": " ".join(str(x) for x in sorted(group.seeds)),
                "mean": s.mean,
                "ci95_low": s.ci_low,
                "ci95_high": s.ci_high,
                "diff_vs_lab": np.nan if is_lab else d.diff,
                "diff_ci95_low": np.nan if is_lab else d.ci_low,
                "diff_ci95_high": np.nan if is_lab else d.ci_high,
                "p_value": np.nan if is_lab else d.p_value,
                "test": "" if is_lab else ("wilcoxon" if cell.paired else "mannwhitneyu"),
                "p_improvement": np.nan if is_lab else poi,
            }
        )
        display.append(
            [
                cell.factor.title if is_lab else "",
                setting,
                cell.method,
                str(s.n),
                fmt_num(s.mean),
                fmt_ci(s.ci_low, s.ci_high),
                "(lab)" if is_lab else f"{d.diff:+.2f}",
                "" if is_lab else fmt_ci(d.ci_low, d.ci_high),
                "" if is_lab else fmt_p(d.p_value) + ("" if cell.paired else " (U)"),
            ]
        )
    return rows, display


def summary_of(cells: Sequence[Cell]) -> list[dict[str, Any]]:
    """Per cell: the factor, method, difference and whether its CI excludes 0 (for the text)."""
    out = []
    for cell in cells:
        d = cell.difference()
        lab, alt = cell.scores()
        out.append(
            {
                "factor": cell.factor,
                "method": cell.method,
                "short": cell.lab.short_label or cell.method,
                "algo": cell.lab.algo,
                "lab_mean": float(lab.mean()) if lab.size else np.nan,
                "alt_mean": float(alt.mean()) if alt.size else np.nan,
                "seeds": (int(lab.size), int(alt.size)),
                "difference": d,
                "moves": bool(d.ci_low > 0 or d.ci_high < 0),
            }
        )
    return out
