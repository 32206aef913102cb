"""Per-group numbers the tables share: one score per seed, the summaries' values, the lab
report's row that fits a group, a group's budget and seeds."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rllab3.report.format import fmt_value
from rllab3.report.runs import Group, matches


def run_scores(group: Group) -> np.ndarray:
    """One score per seed: the run's mean test return (over its eval.csv episodes)."""
    return np.array([float(r.test_returns.mean()) for r in group.runs])


def run_within_std(group: Group) -> np.ndarray:
    """Each run's std over its test episodes (population std: the lab's and SB3's np.std)."""
    return np.array([float(np.std(r.test_returns.to_numpy(dtype=float))) for r in group.runs])


def summary_values(group: Group, key: str) -> np.ndarray:
    return np.array(
        [float(r.summary[key]) if is_number(r.summary.get(key)) else np.nan for r in group.runs]
    )


def is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def reference_for(group: Group, spec: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The reference row whose ``match`` (and the table's) fits the group's setting."""
    if not matches(group.setting, spec.get("match", {})):
        return None
    for row in spec.get("rows", []):
        if matches(group.setting, row.get("match", {})):
            return row
    return None


DAGGER = "†"


def budget_differs(group: Group, spec: Mapping[str, Any]) -> bool:
    """True if the group's budget is not the report's (its reference number gets a dagger)."""
    return not matches(group.setting, spec.get("budget", {}))


def budget_note(spec: Mapping[str, Any]) -> str:
    budget = ", ".join(f"{k}={fmt_value(v)}" for k, v in spec.get("budget", {}).items())
    return f"{DAGGER} the report's run had another budget ({budget}) than this row's."


def in_order(groups: list[Group], key: str, order: list[str]) -> list[Group]:
    def rank(g: Group) -> tuple[int, str]:
        value = str(g.get(key))
        return (order.index(value) if value in order else len(order), g.label)

    return sorted(groups, key=rank)


def seed_list(group: Group) -> str:
    return " ".join(str(s) for s in group.seeds)


def timestep_budget(g: Group) -> Any:
    for key, value in g.setting.items():
        if key.startswith("algo.") and key.rsplit(".", 1)[-1] == "total_timesteps":
            return value
    return None


def model_scores(group: Group, which: str) -> np.ndarray:
    """One score per seed: the run's mean test return of its ``which`` model (summary.json's
    ``eval_by_model``; every run tests both)."""
    out = []
    for r in group.runs:
        by_model = r.summary.get("eval_by_model") or {}
        value = (by_model.get(which) or {}).get("return_mean")
        out.append(float(value) if is_number(value) else np.nan)
    return np.array(out)


def last_training_scores(group: Group, window: int = 100) -> np.ndarray:
    """One score per seed: the mean return of its last ``window`` training episodes (what
    rl-zoo and CleanRL report as training performance)."""
    return np.array(
        [float(r.rewards["return"].to_numpy(dtype=float)[-window:].mean()) for r in group.runs]
    )


def finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]
