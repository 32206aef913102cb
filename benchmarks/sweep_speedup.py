"""Wall time of one 8-job REINFORCE sweep, run one job after another and with joblib.

    python benchmarks/sweep_speedup.py --episodes 2000          # the numbers for the issue
    python benchmarks/sweep_speedup.py --episodes 20 --eval-episodes 3   # a smoke run

The sweep is the study's grid, ``baseline=none,constant,normalized,value seed=0,1``, every job
pinned to ``threads=1``. It runs twice through ``python -m rllab3 -m`` (the same code path as a
user's sweep, process start-up included): with Hydra's basic launcher, then with
``hydra/launcher=joblib hydra.launcher.n_jobs=N``. Both sweeps must complete all 8 jobs with the
same CSVs (a launcher must not change results); the script prints both wall times and the
speed-up. Machines shared with other work give noisy numbers: run it on an idle one.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rllab3.rundir import RunDir, find_runs

GRID = ["baseline=none,constant,normalized,value", "seed=0,1"]
JOBS = 8


def run_sweep(
    workdir: Path,
    name: str,
    budget: list[str],
    launcher: list[str],
    grid: list[str] = GRID,
    jobs: int = JOBS,
) -> float:
    """Run the sweep ``grid`` (``jobs`` jobs) into ``workdir/name``; return its wall time [s]."""
    cmd = [sys.executable, "-m", "rllab3", "-m", *grid, *budget, *launcher]
    cmd.append(f"hydra.sweep.dir={name}")
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    runs = find_runs(workdir / name)
    done = sum(r.is_completed() for r in runs)
    if res.returncode != 0 or done != jobs:
        sys.exit(
            f"sweep_speedup: the {name} sweep failed (exit {res.returncode}, {done}/{jobs} "
            f"completed):\n{res.stderr[-2000:]}"
        )
    return wall


def _rows(run: RunDir, name: str) -> list[dict[str, str]]:
    return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in run.read_csv(name)]


def same_results(a: Path, b: Path) -> bool:
    for run in find_runs(a):
        other = RunDir(b / run.path.name)
        for name in ("rewards.csv", "losses.csv", "eval.csv"):
            if _rows(run, name) != _rows(other, name):
                return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, required=True, help="algo.episodes of each job")
    parser.add_argument("--eval-episodes", type=int, default=20, help="eval.episodes of each job")
    parser.add_argument("--n-jobs", type=int, default=2, help="joblib's parallel jobs")
    parser.add_argument("--keep", type=Path, help="keep both sweep directories here")
    args = parser.parse_args()

    budget = [
        f"algo.episodes={args.episodes}",
        f"eval.episodes={args.eval_episodes}",
        "progress=off",
        "threads=1",
    ]
    joblib = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={args.n_jobs}"]
    with tempfile.TemporaryDirectory(prefix="rllab3-sweep-speedup-") as tmp:
        workdir = args.keep or Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)
        basic = run_sweep(workdir, "basic", budget, [])
        parallel = run_sweep(workdir, "joblib", budget, joblib)
        identical = same_results(workdir / "basic", workdir / "joblib")

    print(
        f"{JOBS}-job REINFORCE sweep ({' '.join(GRID)}), {args.episodes} episodes + "
        f"{args.eval_episodes} test episodes per job, threads=1, {os.cpu_count()} CPUs:"
    )
    for label, wall in (
        ("basic launcher (one job after another)", basic),
        (f"joblib launcher, n_jobs={args.n_jobs}", parallel),
    ):
        print(f"  {label + ':':<42}{wall:8.1f} s")
    print(f"  speed-up: {basic / parallel:.2f}x (ideal {min(args.n_jobs, JOBS):.2f}x)")
    print(f"  same CSVs from both launchers: {'yes' if identical else 'NO'}")
    if not identical:
        sys.exit(1)


if __name__ == "__main__":
    main()
