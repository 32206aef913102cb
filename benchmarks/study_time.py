"""Where the whole study's time goes: per cell, per phase, and on a timeline of the two cores.

    python benchmarks/study_time.py outputs/multirun/study/<date>_<time> [--total-s S]

Reads every run of a finished ``make reproduce`` sweep (meta.json's start, summary.json's finish
and phase timings) and writes the section "Whole study" of benchmarks/results.md
(benchmarks/sections/study_time.md) with a timeline figure (benchmarks/study_time.png/.pdf):

- per cell: runs, training (learning alone), model selection (the periodic evaluations that pick
  best_model; SB3 counts them apart, REINFORCE's are inside training), the 100-episode test,
  the rest of each run (model building, JAX compilation, writing files), and the runs' wall time;
- the sweep: its span (first start to last finish), the run time summed over runs, and how full
  the cores were (summed run time / (span x parallel jobs)).

``--total-s``: the wall time ``make reproduce`` printed (set-up of the venv excluded, report
included), to account for what lies outside the runs (worker start-up, validation, the report).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from datetime import datetime
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rllab3.rundir import find_runs
from sections import HERE, write_section

ORDER = ["SAC (sbx)", "SAC", "PPO"]  # then REINFORCE's cells


def cell_of(config: dict) -> str:
    algo = config["algo"]
    name = algo["name"]
    if name == "reinforce":
        return f"REINFORCE, {config['baseline']['name']}"
    backend = algo.get("backend", "sb3")
    label = name.upper()
    return label if backend in (None, "sb3") else f"{label} ({backend})"


def load(root: Path) -> list[dict]:
    runs = []
    for run in find_runs(root):
        summary = run.read_summary() or {}
        if summary.get("status") != "completed":
            sys.exit(f"study_time: {run.path} is not a completed run ({summary.get('status')})")
        meta = run.read_meta()
        start = datetime.fromisoformat(meta["started_at"]).timestamp()
        finish = datetime.fromisoformat(summary["finished_at"]).timestamp()
        train = float(summary["train_time_s"])
        selection = float(summary.get("selection_time_s", 0.0))
        test = float(summary.get("eval_time_s", 0.0))
        wall = finish - start
        runs.append(
            {
                "cell": cell_of(run.read_config()),
                "name": run.path.name,
                "start": start,
                "finish": finish,
                "wall": wall,
                "train": train,
                "selection": selection,
                "test": test,
                "rest": max(wall - train - selection - test, 0.0),
                "commit": meta.get("git", {}).get("commit", "?")[:7],
            }
        )
    if not runs:
        sys.exit(f"study_time: no runs below {root}")
    return runs


def lanes(runs: list[dict]) -> list[int]:
    """Assign each run to a core lane: the first lane free at its start (greedy, by start)."""
    free_at: list[float] = []
    out = [0] * len(runs)
    for i in sorted(range(len(runs)), key=lambda i: runs[i]["start"]):
        r = runs[i]
        for lane, t in enumerate(free_at):
            if t <= r["start"] + 1.0:  # timestamps have 1 s resolution
                free_at[lane] = r["finish"]
                out[i] = lane
                break
        else:
            free_at.append(r["finish"])
            out[i] = len(free_at) - 1
    return out


def cell_order(cells) -> list[str]:
    known = [c for c in ORDER if c in cells]
    return known + sorted(c for c in cells if c not in ORDER)


def timeline(runs: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = min(r["start"] for r in runs)
    lane = lanes(runs)
    cells = cell_order({r["cell"] for r in runs})
    colours = dict(zip(cells, plt.get_cmap("tab10").colors, strict=False))
    fig, ax = plt.subplots(figsize=(7.0, 1.2 + 0.45 * (max(lane) + 1)), layout="constrained")
    for r, y in zip(runs, lane, strict=True):
        ax.barh(
            y,
            (r["finish"] - r["start"]) / 60,
            left=(r["start"] - t0) / 60,
            height=0.7,
            color=colours[r["cell"]],
            edgecolor="white",
            linewidth=0.6,
        )
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[c]) for c in cells]
    ax.legend(handles, cells, ncols=3, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.35))
    ax.set_yticks(range(max(lane) + 1), [f"job slot {i + 1}" for i in range(max(lane) + 1)])
    ax.invert_yaxis()
    ax.set_xlabel("time since the first run started [min]")
    ax.set_title("Whole study on the joblib launcher: one bar per run", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    for suffix in (".png", ".pdf"):
        fig.savefig(path.with_suffix(suffix), dpi=150)
    plt.close(fig)


def section(root: Path, runs: list[dict], total_s: float | None, figure: Path) -> str:
    by_cell: dict[str, list[dict]] = defaultdict(list)
    for r in runs:
        by_cell[r["cell"]].append(r)
    span = max(r["finish"] for r in runs) - min(r["start"] for r in runs)
    slots = max(lanes(runs)) + 1
    summed = sum(r["wall"] for r in runs)
    commits = sorted({r["commit"] for r in runs})
    lines = [
        "## Whole study: where the time goes",
        "",
        f"`python benchmarks/study_time.py {root}"
        + (f" --total-s {total_s:.0f}" if total_s else "")
        + f"`: {len(runs)} runs of one `make reproduce` (commit {', '.join(commits)}), "
        f"{slots} parallel job slots. Seconds summed over each cell's runs; the share is of the "
        "summed run time.",
        "",
        "| cell | runs | training [s] | model selection [s] | test [s] | rest [s] "
        "| run wall [s] | per run [s] | share |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for cell in cell_order(by_cell):
        rs = by_cell[cell]
        wall = sum(r["wall"] for r in rs)
        lines.append(
            f"| {cell} | {len(rs)} | {sum(r['train'] for r in rs):.0f} "
            f"| {sum(r['selection'] for r in rs):.0f} | {sum(r['test'] for r in rs):.1f} "
            f"| {sum(r['rest'] for r in rs):.0f} | {wall:.0f} | {wall / len(rs):.0f} "
            f"| {wall / summed:.0%} |"
        )
    lines.append(
        f"| **all** | {len(runs)} | {sum(r['train'] for r in runs):.0f} "
        f"| {sum(r['selection'] for r in runs):.0f} | {sum(r['test'] for r in runs):.1f} "
        f"| {sum(r['rest'] for r in runs):.0f} | {summed:.0f} | | 100% |"
    )
    lines += [
        "",
        f"- Sweep span (first run start to last run finish): **{span:.0f} s "
        f"({span / 60:.1f} min)**; summed run time / (span x {slots} slots) = "
        f"{summed / (span * slots):.0%} of the cores busy with runs.",
        f"- Lower bound for {slots} slots: max(longest run {max(r['wall'] for r in runs):.0f} s, "
        f"summed run time / {slots} = {summed / slots:.0f} s).",
    ]
    if total_s:
        lines.append(
            f"- `make reproduce` wall time (set-up excluded): **{total_s:.0f} s "
            f"({total_s / 60:.1f} min)**; outside the runs' span: {total_s - span:.0f} s "
            "(validating the 30 jobs, starting the workers, building the report)."
        )
    lines += ["", f"![timeline]({figure.relative_to(HERE).as_posix()})"]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path, help="the sweep directory of make reproduce")
    parser.add_argument("--total-s", type=float, help="make reproduce's printed wall time")
    parser.add_argument(
        "--print-only", action="store_true", help="print the section; write nothing"
    )
    args = parser.parse_args()
    runs = load(args.sweep)
    figure = HERE / "study_time.png"
    text = section(args.sweep, runs, args.total_s, figure)
    if not args.print_only:
        timeline(runs, figure)
        write_section("study_time", text)
    print(text)


if __name__ == "__main__":
    main()
