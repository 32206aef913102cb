"""report.md's "What drives the lab's numbers": each of the lab report's claims against seeds.

Three kinds of evidence, all computed from the runs here:
- the ranking: for each pair of methods a claim ranks (``reference.yaml``'s ``claims``), the
  probability of improvement P(X > Y) with its 95% bootstrap CI. A claim "X ahead of Y" holds
  when the CI lies above 0.5, is reversed when it lies below, and is undecided otherwise;
- the ablations (``rllab3.report.ablations``): which of the lab's choices moves each method's
  score (the difference's 95% CI excludes 0) and by how much;
- the report's single numbers: each one's percentile among our seeds of the same setting (a
  number below the 10th or above the 90th percentile is not what a typical seed gives).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rllab3.report import stats
from rllab3.report.ablations import FACTORS, Cell
from rllab3.report.format import fmt_ci, fmt_num, p_text
from rllab3.report.runs import Group, matches, method_label
from rllab3.report.scores import reference_for, run_scores

TYPICAL = (10.0, 90.0)  # percentiles between which a single run's number counts as typical


def _scores(group: Group) -> np.ndarray:
    x = run_scores(group)
    return x[np.isfinite(x)]


def find(groups: Sequence[Group], wanted: Mapping[str, Any], reference: Mapping) -> Group | None:
    """The one study group matching ``wanted``; several: the one the lab's tables match."""
    found = [g for g in groups if matches(g.setting, wanted)]
    if len(found) > 1:
        for table in ("table1", "table2"):
            lab = [g for g in found if matches(g.setting, reference[table]["match"])]
            if len(lab) == 1:
                return lab[0]
        return None
    return found[0] if found else None


def verdict_ahead(low: float, high: float) -> str:
    if np.isnan(low):
        return "undecided (too few seeds for an interval)"
    if low > 0.5:
        return "holds"
    if high < 0.5:
        return "reversed"
    return "undecided"


def _pair_line(x: Group, y: Group, kind: str) -> str:
    sx, sy = _scores(x), _scores(y)
    poi, low, high = stats.poi_interval(sx, sy)
    p = stats.difference(sx, sy).p_value
    if kind == "ahead":
        verdict = verdict_ahead(low, high)
    elif np.isnan(low) or low <= 0.5 <= high:
        verdict = "consistent with no difference (which does not prove equality)"
    else:
        verdict = f"{x.label if low > 0.5 else y.label} is ahead"
    return (
        f"  - {x.label} ({fmt_num(float(sx.mean()))}, {sx.size} seeds) vs {y.label} "
        f"({fmt_num(float(sy.mean()))}, {sy.size} seeds): P(X > Y) = {fmt_num(poi)} "
        f"{fmt_ci(low, high)}, Mann-Whitney {p_text(p)}: **{verdict}**."
    )


def claims_lines(groups: Sequence[Group], reference: Mapping[str, Any]) -> list[str]:
    lines = ["### The report's claims over seeds", ""]
    for claim in reference.get("claims", []):
        lines.append(f'- *"{claim["text"]}"* ({claim["where"]}).')
        for kind in ("ahead", "similar"):
            for wanted_x, wanted_y in claim.get(kind, []):
                x, y = find(groups, wanted_x, reference), find(groups, wanted_y, reference)
                if x is None or y is None:
                    missing = [w for w, g in ((wanted_x, x), (wanted_y, y)) if g is None]
                    names = " and ".join(method_label(w, reference["labels"]) for w in missing)
                    lines.append(f"  - not checked here: no runs of {names}.")
                    continue
                lines.append(_pair_line(x, y, kind))
    lines += [
        "",
        "P(X > Y): the probability that a seed of X scores above a seed of Y (test return of "
        "the selected model); [95% bootstrap CI]. A ranking holds when the CI lies above 0.5, "
        "is reversed below it, and is undecided by these seeds otherwise.",
        "",
    ]
    return lines


def ablation_lines(cells: Sequence[Cell]) -> list[str]:
    lines = ["### Which of the lab's choices move the scores", ""]
    if not cells:
        return [*lines, "_No ablation runs (`make ablations`)._", ""]
    for factor in FACTORS:
        mine = [c for c in cells if c.factor is factor]
        if not mine:
            continue
        parts = []
        for cell in mine:
            lab, alt = cell.scores()
            d = cell.difference()
            moves = d.ci_low > 0 or d.ci_high < 0
            parts.append(
                f"{cell.lab.short_label or cell.method} {fmt_num(float(lab.mean()))} → "
                f"{fmt_num(float(alt.mean()))} (Δ {d.diff:+.1f} {fmt_ci(d.ci_low, d.ci_high, 1)}, "
                f"{p_text(d.p_value)}; {lab.size}/{alt.size} seeds)"
                + (" **moves**" if moves else "")
                + (" (the same score on every seed)" if np.array_equal(lab, alt) else "")
            )
        lines.append(
            f"- **{factor.title}**: {factor.lab} → {factor.alternative}: " + "; ".join(parts) + "."
        )
    lines += [
        "",
        "Δ: mean test return (alternative - the lab's setting), seed by seed on the same "
        "seeds, with its 95% bootstrap CI; **moves**: the CI excludes 0. p: two-sided "
        "Wilcoxon signed-rank. Every row is in [ablations.md](ablations.md).",
        "",
    ]
    return lines


def typical_lines(groups: Sequence[Group], reference: Mapping[str, Any]) -> list[str]:
    lines = ["### Are the report's single numbers typical?", ""]
    for table in ("table1", "table2"):
        spec = reference[table]
        for g in groups:
            ref = reference_for(g, spec)
            value = (ref or {}).get("return_mean")
            if value is None:
                continue
            scores = _scores(g)
            pct = stats.percentile_of(float(value), scores)
            if scores.size < 5:
                verdict = "too few seeds to tell"
            elif pct < TYPICAL[0]:
                verdict = "below what a typical seed gives (unlucky)"
            elif pct > TYPICAL[1]:
                verdict = "above what a typical seed gives (lucky)"
            else:
                verdict = "typical"
            lines.append(
                f"- {g.label}: the report's {fmt_num(float(value))} is at the "
                f"{pct:.0f}th percentile of our {scores.size} seeds (median "
                f"{fmt_num(float(np.median(scores)))}, range {fmt_num(float(scores.min()))}-"
                f"{fmt_num(float(scores.max()))}): **{verdict}**."
            )
    lines += [
        "",
        f"Percentile: the share of our seeds scoring below the report's number (ties count one "
        f"half); typical: between the {TYPICAL[0]:.0f}th and {TYPICAL[1]:.0f}th.",
        "",
    ]
    return lines


def findings_section(
    groups: Sequence[Group], cells: Sequence[Cell], reference: Mapping[str, Any]
) -> list[str]:
    """The section's Markdown lines (``groups``: the study's settings on the lab's env)."""
    return [
        "## What drives the lab's numbers",
        "",
        "Each claim of the lab report (one unseeded run per method) checked against the seeds "
        "here, which of the lab's choices move each method's score (the ablations), and where "
        "the report's single numbers fall among our seeds.",
        "",
        *claims_lines(groups, reference),
        *ablation_lines(cells),
        *typical_lines(groups, reference),
    ]
