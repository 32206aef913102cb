"""How long the report takes to draw Figures 1 and 2 of a full study's curves.

Four REINFORCE settings x 5 seeds x 10,000 episodes of synthetic curves (the study's size),
drawn and saved as the report does (``rllab3.report.figures``). This timing was an assertion in
``tests/test_report.py`` (``< 20 s``); timings live here, the test keeps the behaviour (the
files stay small because long curves are thinned).

    MPLBACKEND=Agg python benchmarks/report_figures.py [--rounds 3]

Prints the wall time of each round and the median.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

os.environ.setdefault("MPLBACKEND", "Agg")

from rllab3 import rundir as rd
from rllab3.report import figures
from rllab3.report.runs import Group, Run

BASELINES = ("none", "constant", "normalized", "value")


def synthetic_group(n_seeds: int, episodes: int, baseline: str, rng) -> Group:
    """Random learning curves of the study's shape for one REINFORCE setting."""
    runs = []
    for seed in range(n_seeds):
        lengths = rng.integers(10, 500, size=episodes)
        rewards = pd.DataFrame(
            {"episode": np.arange(episodes), "timesteps": np.cumsum(lengths), "return": lengths}
        )
        losses = pd.DataFrame({"update": np.arange(episodes), "loss": rng.normal(size=episodes)})
        evals = pd.DataFrame({"return": rng.integers(10, 500, size=100).astype(float)})
        runs.append(Run(rd.RunDir("x"), {"seed": seed}, {}, None, rewards, losses, evals))
    setting = {"algo.name": "reinforce", "baseline.name": baseline, "env.max_episode_steps": 500}
    return Group(setting, runs, label=f"REINFORCE, {baseline}", short_label=baseline)


def draw(groups: list[Group], out: Path) -> float:
    colors = figures.colors_for(groups)
    t0 = time.perf_counter()
    with figures.paper_style():
        figures.save(figures.figure1(groups, colors), out, "f1")
        figures.save(figures.figure2(groups, colors), out, "f2")
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=10_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    groups = [synthetic_group(5, args.episodes, b, rng) for b in BASELINES]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.rounds):
            times.append(draw(groups, Path(tmp)))
            print(f"round {i}: figures 1 and 2 in {times[-1]:.2f} s", flush=True)
    print(f"median {statistics.median(times):.2f} s over {args.rounds} rounds")


if __name__ == "__main__":
    main()
