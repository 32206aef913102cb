"""Tables 3 and 4 (PPO's and SAC's hyperparameters beside the lab report's), and one such table
per other algorithm: read from the runs' resolved config.yaml, so every key of the algo node
shows, flat or nested."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from rllab3.report.format import Table, fmt_value
from rllab3.report.runs import Group, flatten, same_value


def hyperparameters(group: Group) -> dict[str, list[Any]]:
    """Every key of the runs' algo node (flattened, ``name`` aside) -> its distinct values.

    Read from each run's config.yaml, so ``algo.learning_rate`` and
    ``algo.hyperparams.learning_rate`` both show up (as ``learning_rate`` /
    ``hyperparams.learning_rate``) whatever the algorithm's config nests.
    """
    out: dict[str, list[Any]] = {}
    for run in group.runs:
        for key, value in flatten(run.config.get("algo", {})).items():
            if key == "name":
                continue
            values = out.setdefault(key, [])
            if not any(same_value(value, v) and type(value) is type(v) for v in values):
                values.append(value)
    return out


def hyperparameter_table(
    name: str,
    groups: list[Group],
    reference: Mapping[str, Any],
    spec_key: str | None = None,
    spec: Mapping[str, Any] | None = None,
) -> Table:
    """One row per hyperparameter, one column per group of ``spec.algo``, then the report's.

    ``spec``: ``reference[spec_key]`` (Tables 3 and 4), or for an algorithm the report did not
    run ``{"algo": name, "title": ...}`` (no report column).
    """
    spec = reference[spec_key] if spec is None else spec
    has_report = "hyperparameters" in spec
    labels = reference["labels"]["hyperparameters"]
    ref_values: Mapping[str, Any] = spec.get("hyperparameters", {})
    algo_groups = sorted([g for g in groups if g.algo == spec["algo"]], key=lambda g: g.label)
    per_group = [hyperparameters(g) for g in algo_groups]
    keys = _ordered_keys(per_group, list(ref_values))

    multi = len(algo_groups) > 1
    header = ["Hyperparameter"] + [
        (g.label if multi else "rllab3") + f" ({len(g.runs)} run{'s' * (len(g.runs) != 1)})"
        for g in algo_groups
    ]
    if has_report:
        header.append("Report")
    rows, cells = [], []
    for key in keys:
        row, cell = _row(key, labels, algo_groups, per_group, ref_values if has_report else None)
        rows.append(row)
        cells.append(cell)
    title = spec.get("title", f"{spec['algo']} hyperparameters")
    caption = (
        f"{title}, read from the runs' resolved config.yaml (every key of the algo node); "
        "one column per setting."
    )
    if has_report:
        caption += " Report: the lab report's value where it lists one."
    table = Table(
        name,
        caption,
        header,
        cells if algo_groups else [],
        pd.DataFrame(rows),
        "l" + "r" * (len(header) - 1),
    )
    if any(r["differs"] for r in rows):
        table.notes.append("\\* the value differs between the columns (or between runs: a | b).")
    return table


def _ordered_keys(per_group: list[dict[str, list[Any]]], study_order: list[str]) -> list[str]:
    """Every group's keys: the study's rows first, in its order; then the config's other keys
    in config order."""
    keys: list[str] = []
    for hp in per_group:
        keys += [k for k in hp if k not in keys]

    def rank(key: str) -> tuple[int, int]:
        leaf = key.rsplit(".", 1)[-1]
        return (study_order.index(leaf) if leaf in study_order else len(study_order), 0)

    return sorted(keys, key=rank)  # stable: config order within the rest


def _row(
    key: str,
    labels: Mapping[str, str],
    algo_groups: list[Group],
    per_group: list[dict[str, list[Any]]],
    ref_values: Mapping[str, Any] | None,
) -> tuple[dict[str, Any], list[str]]:
    """One hyperparameter's CSV row and cells (``ref_values``: the report's, None: no column)."""
    leaf = key.rsplit(".", 1)[-1]
    label = labels.get(leaf, key)
    shown = [" | ".join(fmt_value(v) for v in hp.get(key, [])) or "—" for hp in per_group]
    row: dict[str, Any] = {"key": key, "hyperparameter": label}
    for g, value in zip(algo_groups, shown, strict=True):
        row[g.label] = value
    if ref_values is not None:
        ref = ref_values.get(leaf)
        row["report"] = fmt_value(ref) if ref is not None else ""
    differs = len({v for v in shown}) > 1 or any(" | " in v for v in shown)
    row["differs"] = differs
    report_cell = [row["report"]] if ref_values is not None else []
    return row, [label + (" *" if differs else ""), *shown, *report_cell]


def other_algorithms(groups: list[Group], reference: Mapping[str, Any]) -> list[str]:
    """The algorithms among the runs without a table of the study's (Tables 3 and 4: PPO,
    SAC), in the labels' order, then by name."""
    own = {"reinforce"} | {
        spec["algo"] for spec in reference.values() if isinstance(spec, Mapping) and "algo" in spec
    }
    order = list(reference["labels"]["algos"])
    present = {g.algo for g in groups} - own
    return sorted(present, key=lambda a: (order.index(a) if a in order else len(order), a))
