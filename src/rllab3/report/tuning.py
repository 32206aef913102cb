"""The trials table of each tuning study under the report's roots (``hydra/sweeper=optuna``
writes ``optimization_results.yaml`` into its sweep directory; :mod:`rllab3.tuning.results`)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from rllab3.report.format import Table, fmt_value
from rllab3.tuning.results import RESULTS, read_results


def find_studies(roots: Iterable[Path]) -> list[Path]:
    """Sweep directories of tuning studies below ``roots``, sorted."""
    found = {p.parent for root in roots for p in Path(root).rglob(RESULTS)}
    return sorted(found)


def trials_table(sweep_dir: Path, index: int) -> Table | None:
    """One row per trial: its number, state, value and parameters (None: unreadable)."""
    study = read_results(sweep_dir)
    if study is None or not isinstance(study.get("trials"), list):
        return None
    keys = sorted({k for t in study["trials"] for k in (t.get("params") or {})})
    rows = [
        {
            "trial": t.get("number"),
            "state": t.get("state"),
            "value": t.get("value"),
            **{k: (t.get("params") or {}).get(k) for k in keys},
            "run_dirs": len(t.get("run_dirs") or []),
        }
        for t in study["trials"]
    ]
    data = pd.DataFrame(rows, columns=["trial", "state", "value", *keys, "run_dirs"])
    cells = [
        [str(r["trial"]), str(r["state"]), "—" if r["value"] is None else fmt_value(r["value"])]
        + [fmt_value(r[k]) for k in keys]
        + [str(r["run_dirs"])]
        for r in rows
    ]
    best = study.get("best_trial")
    caption = (
        f"Tuning study {study.get('study_name')!r} in {sweep_dir}: each trial's value is the "
        f"{study.get('objective')} of its seeds' test returns (seeds {study.get('seeds')}; "
        f"{study.get('direction')}); best trial: {'none yet' if best is None else best}. "
        "Pruned and failed trials have no value; their runs are never averaged."
    )
    return Table(
        name=f"tuning{index}" if index else "tuning",
        caption=caption,
        header=["Trial", "State", "Value", *keys, "Runs"],
        cells=cells,
        data=data,
        align="ll" + "r" * (len(keys) + 2),
        heading=f"Tuning trials ({sweep_dir.name})",
    )


def tuning_tables(roots: Iterable[Path]) -> list[Table]:
    tables = (trials_table(d, i) for i, d in enumerate(find_studies(roots)))
    return [t for t in tables if t is not None]
