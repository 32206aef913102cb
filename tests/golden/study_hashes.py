"""The study's CSV hashes on tiny budgets: a regression fixture across refactors (issue #13).

``study_hashes.json`` maps each study cell (``conf/cell/quick/<cell>.yaml``: the study's
configs on smoke-test budgets, seed 0, 5 test episodes) to the SHA-256 of each CSV its run
writes, with the timing column ``wall_time_s`` removed; ``<cell>@vectorized`` the same for
each seed of the REINFORCE cells trained as one group (``hydra/launcher=vectorized``, seeds
0-2: how ``make reproduce`` trains them, so the numbers in ``docs/results/``).
``tests/test_study_hashes.py`` runs every cell through the CLI and compares. Regenerate (only
for an intended change of numbers, said in the commit message) with

    PYTHONPATH=src python tests/golden/study_hashes.py
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIXTURE = HERE / "study_hashes.json"
CELLS = (
    "reinforce_none",
    "reinforce_constant",
    "reinforce_normalized",
    "reinforce_value",
    "ppo",
    "sac",
    "sac_sbx",
)
CSVS = ("rewards.csv", "losses.csv", "eval.csv", "evaluations.csv")
TIMING = ("wall_time_s",)
GROUP_SEEDS = (0, 1, 2)
GROUPED = tuple(f"{cell}@vectorized" for cell in CELLS if cell.startswith("reinforce"))


def overrides(cell: str) -> list[str]:
    return [f"+cell=quick/{cell}", "seed=0", "eval.episodes=5", "progress=off"]


def csv_hash(path: Path) -> str:
    """SHA-256 of the CSV's text without its timing columns (every other cell byte for byte)."""
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    keep = [i for i, name in enumerate(rows[0]) if name not in TIMING]
    text = "".join(",".join(row[i] for i in keep) + "\n" for row in rows)
    return hashlib.sha256(text.encode()).hexdigest()


def run_cell(cell: str, out: Path) -> dict[str, str]:
    """Run the cell through the CLI into ``out``; the hash of each CSV it wrote."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "rllab3", *overrides(cell), f"hydra.run.dir={out}"]
    subprocess.run(cmd, check=True, env=env, capture_output=True, text=True, timeout=600)
    return {name: csv_hash(out / name) for name in CSVS if (out / name).exists()}


def _sweep(cells: list[str], seeds: tuple[int, ...], launcher: str, out: Path) -> None:
    cmd = [
        sys.executable, "-m", "rllab3", "-m", "+cell=" + ",".join(f"quick/{c}" for c in cells),
        f"seed={','.join(map(str, seeds))}", *overrides(cells[0])[2:],
        f"hydra/launcher={launcher}", f"hydra.sweep.dir={out}",
    ]  # fmt: skip
    if launcher == "vectorized":
        cmd.append("hydra.launcher.n_jobs=1")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    subprocess.run(cmd, check=True, env=env, capture_output=True, text=True, timeout=900)


def _job_dir(out: Path, cell: str, seed: int | None = None) -> Path:
    """A job's directory in a sweep of ``_sweep``: named by the swept keys (cell, and seed)."""
    return out / (f"cell=quick_{cell}" + ("" if seed is None else f",seed={seed}"))


def run_cells(cells: list[str], out: Path) -> dict[str, dict[str, str]]:
    """The cells (seed 0) as one sweep through the CLI: Hydra's basic launcher runs them in turn
    in one process (each a single run, as ``run_cell``'s, without an interpreter each)."""
    _sweep(cells, (0,), "basic", out)
    return {c: {n: csv_hash(_job_dir(out, c) / n) for n in CSVS if (_job_dir(out, c) / n).exists()}
            for c in cells}  # fmt: skip


def run_groups(grouped: list[str], out: Path) -> dict[str, dict[str, str]]:
    """The REINFORCE cells' seeds as one vectorized sweep: one group per cell (``run_group``'s
    groups, all in one process); each cell's seeds' hashes."""
    cells = [g.removesuffix("@vectorized") for g in grouped]
    _sweep(cells, GROUP_SEEDS, "vectorized", out)
    return {
        g: {
            f"seed={seed}/{name}": csv_hash(_job_dir(out, c, seed) / name)
            for seed in GROUP_SEEDS
            for name in CSVS
            if (_job_dir(out, c, seed) / name).exists()
        }
        for g, c in zip(grouped, cells, strict=True)
    }


def run_group(grouped: str, out: Path) -> dict[str, str]:
    """Run the cell's seeds as one group (a vectorized sweep into ``out``); each seed's hashes."""
    cell = grouped.removesuffix("@vectorized")
    seeds = ",".join(str(s) for s in GROUP_SEEDS)
    cmd = [
        sys.executable, "-m", "rllab3", "-m", *overrides(cell)[:1], f"seed={seeds}",
        *overrides(cell)[2:], "hydra/launcher=vectorized", "hydra.launcher.n_jobs=1",
        f"hydra.sweep.dir={out}", "hydra.sweep.subdir=seed_${seed}",
    ]  # fmt: skip
    env = {**os.environ, "MPLBACKEND": "Agg"}
    subprocess.run(cmd, check=True, env=env, capture_output=True, text=True, timeout=600)
    return {
        f"seed={seed}/{name}": csv_hash(out / f"seed_{seed}" / name)
        for seed in GROUP_SEEDS
        for name in CSVS
        if (out / f"seed_{seed}" / name).exists()
    }


def main() -> None:
    hashes = {}
    with tempfile.TemporaryDirectory() as tmp:
        for cell in CELLS:
            hashes[cell] = run_cell(cell, Path(tmp) / cell)
            print(cell, hashes[cell], flush=True)
        for grouped in GROUPED:
            hashes[grouped] = run_group(grouped, Path(tmp) / grouped)
            print(grouped, hashes[grouped], flush=True)
    FIXTURE.write_text(json.dumps(hashes, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
