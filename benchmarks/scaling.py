"""How cost grows: training time against budget per algorithm, sweep time against jobs and cores.

    python benchmarks/scaling.py [--study outputs/multirun/study/<date>_<time>] [--quick]

1. Budget: ``python -m rllab3`` once per algorithm and budget (seed 0, one thread, one run at a
   time, 100 test episodes), the smallest budget standing for the fixed cost of a run
   (interpreter, imports, validation, model building, JAX compilation, the test). Each row gives
   the process's wall time, the training time (learning alone, summary.json) and steps/s.
2. Sweeps: the same REINFORCE job (constant baseline, ``--sweep-episodes`` episodes, seeds
   0..J-1) as a J-job sweep for J in 1, 2, 4, 8, with Hydra's basic launcher (one process, one
   job after another) and with the joblib launcher on 1 and on 2 cores (``n_jobs``).
3. ``--study``: the cumulative training time inside the runs of a real ``make reproduce`` (the
   ``wall_time_s`` column of rewards.csv, mean and min-max band over the 5 seeds; two jobs shared
   the cores) is drawn beside the single runs of 1.

Writes the section "How cost grows" of benchmarks/results.md (benchmarks/sections/scaling.md)
and the figure benchmarks/scaling.png/.pdf. Run it on an idle machine: it times everything.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_all import _rllab3_summary
from sections import HERE, write_section
from sweep_speedup import run_sweep


@dataclass(frozen=True)
class Algo:
    label: str
    overrides: tuple[str, ...]
    budget_key: str  # algo.episodes or algo.total_timesteps
    unit: str  # the budget's unit
    budgets: tuple[int, ...]
    quick: tuple[int, ...]


ALGOS = (
    Algo(
        "REINFORCE (constant)",
        ("algo=reinforce", "baseline=constant"),
        "algo.episodes",
        "episodes",
        (1, 1000, 2500, 5000, 10000),
        (1, 50),
    ),
    # PPO collects whole rollouts of n_steps=2048: budgets are multiples of it.
    Algo(
        "PPO",
        ("algo=ppo",),
        "algo.total_timesteps",
        "timesteps",
        (2048, 10240, 25600, 51200, 102400),
        (2048, 4096),
    ),
    Algo(
        "SAC (sb3)",
        ("algo=sac", "algo.backend=sb3"),
        "algo.total_timesteps",
        "timesteps",
        (200, 2000, 5000, 10000),
        (200, 400),
    ),
    Algo(
        "SAC (sbx)",
        ("algo=sac", "algo.backend=sbx"),
        "algo.total_timesteps",
        "timesteps",
        (200, 2000, 5000, 10000, 20000),
        (200, 400),
    ),
)
DATA = HERE / "sections" / "scaling.json"  # both parts' rows, for --only / --replot
PARTS = ("budget", "sweeps")
SWEEP_JOBS = (1, 2, 4, 8)
LAUNCHERS = (
    ("basic (1 core)", []),
    ("joblib, 1 core", ["hydra/launcher=joblib", "hydra.launcher.n_jobs=1"]),
    ("joblib, 2 cores", ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]),
)


def sbx_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("sbx") is not None


def measure_budgets(algos, work: Path, quick: bool) -> list[dict]:
    rows = []
    for algo in algos:
        for budget in algo.quick if quick else algo.budgets:
            run_dir = work / f"{re.sub(r'[^a-z0-9]+', '_', algo.label.lower())}{budget}"
            t = time.perf_counter()
            s = _rllab3_summary(work, run_dir, *algo.overrides, f"{algo.budget_key}={budget}")
            wall = time.perf_counter() - t
            row = {
                "algo": algo.label,
                "unit": algo.unit,
                "budget": budget,
                "wall": wall,
                "train": s["train_time_s"],
                "timesteps": s["train_timesteps"],
                "steps_per_s": s["steps_per_s"],
            }
            rows.append(row)
            print(
                f"  {algo.label:<22} {budget:>7} {algo.unit:<9} wall {wall:7.1f} s, "
                f"train {row['train']:7.1f} s, {row['steps_per_s']:9,.0f} steps/s",
                flush=True,
            )
    return rows


def measure_sweeps(episodes: int, work: Path, jobs_list) -> list[dict]:
    budget = [f"algo.episodes={episodes}", "progress=off", "threads=1", "baseline=constant"]
    rows = []
    for jobs in jobs_list:
        grid = ["seed=" + ",".join(str(s) for s in range(jobs))]
        for label, launcher in LAUNCHERS:
            name = f"{re.sub(r'[^a-z0-9]+', '_', label)}{jobs}"
            wall = run_sweep(work, name, budget, launcher, grid=grid, jobs=jobs)
            rows.append({"jobs": jobs, "launcher": label, "wall": wall})
            print(f"  {jobs} jobs, {label:<16} {wall:7.1f} s", flush=True)
    return rows


def study_curves(root: Path) -> dict[str, tuple]:
    """Per algorithm label: x grid, mean, min, max over seeds of cumulative training time, and
    the number of seeds."""
    from rllab3.rundir import find_runs
    from study_time import cell_of

    wanted = {"REINFORCE, constant": "REINFORCE (constant)", "PPO": "PPO", "SAC": "SAC (sb3)"}
    wanted["SAC (sbx)"] = "SAC (sbx)"
    by_label: dict[str, list] = {}
    for run in find_runs(root):
        label = wanted.get(cell_of(run.read_config()))
        if label is None:
            continue
        df = run.read_frame("rewards.csv")
        x = (df["episode"] + 1) if label.startswith("REINFORCE") else df["timesteps"]
        by_label.setdefault(label, []).append((x.to_numpy(float), df["wall_time_s"].to_numpy()))
    out = {}
    for label, curves in by_label.items():
        top = min(x[-1] for x, _ in curves)
        grid = np.linspace(top / 50, top, 50)
        ys = np.array([np.interp(grid, x, y) for x, y in curves])
        out[label] = (grid, ys.mean(0), ys.min(0), ys.max(0), len(curves))
    return out


def figure(budget_rows, sweep_rows, curves, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained")
    colours = dict(zip([a.label for a in ALGOS], plt.get_cmap("tab10").colors, strict=False))
    for ax, unit in zip(axes[:2], ("episodes", "timesteps"), strict=True):
        for label in [a.label for a in ALGOS if a.unit == unit]:
            rows = [r for r in budget_rows if r["algo"] == label]
            if not rows:
                continue
            b = [r["budget"] for r in rows]
            c = colours[label]
            trained = [r for r in rows if r["train"] > 0]  # a log axis has no 0 (1 episode)
            ax.plot([r["budget"] for r in trained], [r["train"] for r in trained], "o-",
                    color=c, label=f"{label}: training")  # fmt: skip
            ax.plot(b, [r["wall"] for r in rows], "s--", color=c, alpha=0.6, ms=4,
                    label=f"{label}: whole process")  # fmt: skip
            if label in curves:
                grid, mean, lo, hi, n = curves[label]
                ax.plot(grid, mean, ":", color=c, lw=1.2,
                        label=f"{label}: inside study runs (mean, {n} seeds)")  # fmt: skip
                ax.fill_between(grid, lo, hi, color=c, alpha=0.15, lw=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"budget [{unit}]")
        ax.set_ylabel("time [s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6, loc="upper left")
    axes[0].set_title("(a) REINFORCE: time against episodes", fontsize=9)
    axes[1].set_title("(b) SB3 / sbx: time against timesteps", fontsize=9)
    ax = axes[2]
    for label, _ in LAUNCHERS:
        rows = [r for r in sweep_rows if r["launcher"] == label]
        ax.plot([r["jobs"] for r in rows], [r["wall"] for r in rows], "o-", label=label)
    ax.set_xscale("log", base=2)
    ax.set_xticks(SWEEP_JOBS, [str(j) for j in SWEEP_JOBS])
    ax.set_xlabel("jobs in the sweep")
    ax.set_ylabel("sweep wall time [s]")
    ax.set_title("(c) REINFORCE sweep: time against jobs and cores", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for suffix in (".png", ".pdf"):
        fig.savefig(path.with_suffix(suffix), dpi=150)
    plt.close(fig)


def section(parts: dict, args, figure_path: Path) -> str:
    budget_rows, sweep_rows = parts["budget"]["rows"], parts["sweeps"]["rows"]
    cmd = "python benchmarks/scaling.py" + (f" --study {args.study}" if args.study else "")
    lines = [
        "## How cost grows",
        "",
        f"`{cmd}` on {os.cpu_count()} CPUs (`--only budget` / `--only sweeps` re-measure one "
        "part; the numbers of both are in benchmarks/sections/scaling.json).",
        "",
        "### Training time against budget",
        "",
        f"Measured {parts['budget']['at']} in {parts['budget']['seconds']:.0f} s: one run at a "
        "time, one thread, seed 0, 100 test episodes per run.",
        "",
        "| algorithm | budget | process wall [s] | training [s] | steps/s "
        "| rest of the process [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in budget_rows:
        lines.append(
            f"| {r['algo']} | {r['budget']:,} {r['unit']} | {r['wall']:.1f} | {r['train']:.1f} "
            f"| {r['steps_per_s']:,.0f} | {r['wall'] - r['train']:.1f} |"
        )
    lines += [
        "",
        "The smallest budget of each algorithm is its fixed cost (start-up, validation, model "
        "building, JAX compilation for sbx, the 100 test episodes, model selection for SB3).",
        "",
        "### Sweep time against jobs and cores",
        "",
        f"Measured {parts['sweeps']['at']} in {parts['sweeps']['seconds']:.0f} s: a J-job "
        f"REINFORCE sweep (constant baseline, {parts['sweeps']['episodes']} episodes and 100 "
        "test episodes a job, seeds 0..J-1, threads=1), the whole `python -m rllab3 -m` "
        "command timed.",
        "",
        "| jobs | "
        + " | ".join(label for label, _ in LAUNCHERS)
        + " | speed-up 2 cores vs basic |",
        "|---:|" + "---:|" * (len(LAUNCHERS) + 1),
    ]
    for jobs in sorted({r["jobs"] for r in sweep_rows}):
        walls = {r["launcher"]: r["wall"] for r in sweep_rows if r["jobs"] == jobs}
        cells = " | ".join(f"{walls[label]:.1f} s" for label, _ in LAUNCHERS)
        speedup = walls[LAUNCHERS[0][0]] / walls[LAUNCHERS[-1][0]]
        lines.append(f"| {jobs} | {cells} | {speedup:.2f}x |")
    lines += ["", f"![how cost grows]({figure_path.relative_to(HERE).as_posix()})"]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, help="a make reproduce sweep dir to draw beside")
    parser.add_argument("--sweep-episodes", type=int, default=5000)
    parser.add_argument(
        "--only",
        choices=PARTS,
        help="measure one part; the other's last numbers come from benchmarks/sections/"
        "scaling.json",
    )
    parser.add_argument("--quick", action="store_true", help="tiny budgets; writes nothing")
    parser.add_argument(
        "--replot", action="store_true", help="measure nothing: redraw from scaling.json"
    )
    args = parser.parse_args()
    measure = set() if args.replot else {args.only} if args.only else set(PARTS)
    algos = [a for a in ALGOS if "sbx" not in a.label or sbx_installed()]
    reuse = measure != set(PARTS)
    parts = json.loads(DATA.read_text()) if reuse and DATA.is_file() else {}
    if reuse and not args.quick and not parts:
        sys.exit(f"scaling: --only / --replot need {DATA} from an earlier full run")
    with tempfile.TemporaryDirectory(prefix="rllab3-scaling-") as tmp:
        work = Path(tmp)
        if "budget" in measure:
            print("training time against budget:", flush=True)
            t0 = time.perf_counter()
            rows = measure_budgets(algos, work, args.quick)
            parts["budget"] = {"rows": rows, "seconds": time.perf_counter() - t0, "at": now()}
        if "sweeps" in measure:
            print("sweep time against jobs and cores:", flush=True)
            episodes = 20 if args.quick else args.sweep_episodes
            t0 = time.perf_counter()
            rows = measure_sweeps(episodes, work, (1, 2) if args.quick else SWEEP_JOBS)
            parts["sweeps"] = {
                "rows": rows,
                "episodes": episodes,
                "seconds": time.perf_counter() - t0,
                "at": now(),
            }
    curves = study_curves(args.study) if args.study else {}
    path = HERE / "scaling.png"
    if args.quick:
        path = Path(tempfile.gettempdir()) / "rllab3-scaling-quick.png"
    figure(parts["budget"]["rows"], parts["sweeps"]["rows"], curves, path)
    text = section(parts, args, HERE / "scaling.png")
    if not args.quick:
        DATA.write_text(json.dumps(parts, indent=1) + "\n", encoding="utf-8")
        write_section("scaling", text)
    print(text)


def now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")


if __name__ == "__main__":
    main()
