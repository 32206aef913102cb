"""Resuming a run: its CSVs must hold the rows its checkpoint counts (a gap is refused, not
completed), and its config's budget must not be below the checkpoint's progress."""

from __future__ import annotations

import csv
from pathlib import Path

from rllab3.rundir.csvlog import read_csv_rows, truncate_csv
from rllab3.rundir.layout import CONFIG, RunDir


class ResumeError(ValueError):
    """The run directory does not hold what its checkpoint says was written: resuming it
    would leave a gap, so the run is refused (one line) rather than completed."""


def check_budget(key: str, budget: int, reached: int, unit: str, slack: int = 0) -> None:
    """The run's budget (``config.yaml``'s ``key``) is not below the checkpoint's progress."""
    if reached > budget + slack:
        raise ResumeError(
            f"resume=true: {CONFIG} says {key}={budget}, but the checkpoint is at {reached} "
            f"{unit}; a config.yaml that contradicts its checkpoint cannot be resumed"
        )


def resume_logs(run: RunDir, logs: dict[str, tuple[str, int]]) -> None:
    """Check that each CSV ``name`` holds the checkpoint's ``rows`` rows numbered 0..rows-1 in
    ``column``, then drop the rows written after the checkpoint."""
    for name, (column, rows) in logs.items():
        _check_rows(run.file(name), column, rows)
    for name, (_, rows) in logs.items():
        truncate_csv(run.file(name), rows)


def _check_rows(path: Path, column: str, rows: int) -> None:
    if rows == 0:
        return
    fix = "it cannot be resumed without a gap (overwrite=true starts it afresh)"
    if not path.is_file():
        raise ResumeError(
            f"resume=true: {path} is missing, the checkpoint holds {rows} rows; {fix}"
        )
    try:
        values = [row.get(column) for row in read_csv_rows(path)[:rows]]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ResumeError(f"resume=true: {path} is unreadable ({err}); {fix}") from None
    if len(values) < rows:
        raise ResumeError(
            f"resume=true: {path} holds {len(values)} rows, the checkpoint {rows}; {fix}"
        )
    for i, value in enumerate(values):
        if value != str(i):
            raise ResumeError(
                f"resume=true: {path}: line {i + 2}: {column} {value!r}, expected {i}; {fix}"
            )
