"""What the sweep tests read from a sweep: its job directories, its last line, equal results.

Shared by tests/test_sweeps.py (local launchers) and tests/test_slurm.py (a real SLURM).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pandas as pd

from rllab3.rundir import RunDir


def job_dirs(sweep_dir: Path) -> dict[str, RunDir]:
    """The sweep's run directories by name (not ``.submitit/`` and other dot folders)."""
    dirs = [p for p in sorted(sweep_dir.iterdir()) if p.is_dir() and not p.name.startswith(".")]
    return {p.name: RunDir(p) for p in dirs}


def summary_stamps(sweep_dir: Path) -> dict[str, int]:
    """Each job's summary.json modification time: unchanged if the job did not run again."""
    jobs = job_dirs(sweep_dir)
    return {name: run.file("summary.json").stat().st_mtime_ns for name, run in jobs.items()}


def last_line(res: subprocess.CompletedProcess) -> str:
    """The sweep's final line: the last line of stderr (failures) or of stdout."""
    for stream in (res.stderr, res.stdout):
        lines = stream.strip().splitlines()
        if lines and lines[-1].startswith("rllab3: sweep finished"):
            return lines[-1]
    raise AssertionError(f"no final line:\n{res.stdout}\n{res.stderr}")


def assert_same_results(run: RunDir, ref: Path) -> None:
    """A stopped and continued run ends as the uninterrupted run in ``ref``: the same training
    CSVs (but for their timing column) and a byte-identical test."""
    for name in ("rewards.csv", "losses.csv"):
        got = pd.read_csv(run.file(name)).drop(columns=["wall_time_s"], errors="ignore")
        want = pd.read_csv(ref / name).drop(columns=["wall_time_s"], errors="ignore")
        pd.testing.assert_frame_equal(got, want)
    assert run.file("eval.csv").read_bytes() == (ref / "eval.csv").read_bytes()
