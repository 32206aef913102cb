"""Regenerate the golden REINFORCE runs (regression fixture): ``python tests/golden/regenerate.py``.

Each ``reinforce_<baseline>/`` holds ``rewards.csv`` and ``losses.csv`` of 50 episodes of the
default config (seed 0) with that baseline, trained by the current code in-process (one torch
thread, as the CLI's ``threads: 1``), without the ``wall_time_s`` column. See README.md here.
"""

from __future__ import annotations

import csv
import io
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # tests/, for inprocess

BASELINES = ("none", "constant", "normalized", "value")
EPISODES = 50
FILES = ("rewards.csv", "losses.csv")
TIMING = "wall_time_s"


def overrides(baseline: str) -> list[str]:
    return [f"baseline={baseline}", f"algo.episodes={EPISODES}", "eval.episodes=1", "seed=0"]


def without_timing(text: str) -> str:
    """The CSV's text with the timing column removed, every other cell byte for byte."""
    rows = list(csv.reader(io.StringIO(text)))
    keep = [i for i, name in enumerate(rows[0]) if name != TIMING]
    return "".join(",".join(row[i] for i in keep) + "\n" for row in rows)


def golden_files(baseline: str, workdir: Path) -> dict[str, str]:
    """Train the golden run of ``baseline`` in ``workdir``; its files as the fixture keeps them."""
    from inprocess import train_run

    rundir, _ = train_run(overrides(baseline), workdir)
    return {name: without_timing(rundir.file(name).read_text()) for name in FILES}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for baseline in BASELINES:
            out = HERE / f"reinforce_{baseline}"
            out.mkdir(exist_ok=True)
            for name, text in golden_files(baseline, Path(tmp) / baseline).items():
                (out / name).write_text(text, encoding="utf-8", newline="")
            print(f"wrote {out}")


if __name__ == "__main__":
    main()
