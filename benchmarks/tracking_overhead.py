"""What tracking costs REINFORCE: ``logger=many`` (TensorBoard + MLflow SQLite + W&B offline,
every row sent) against ``logger=none``, in one process, runs alternating, one torch thread.

The trainer's CPU time of ``learn`` + test is the cost to training itself (the hot path appends
rows; a sender process does the sending); the sender's CPU time (its children, wandb-core,
included) is what it takes from the other cores; training steps/s (the Runner's clock) is what
a busy machine shows, both together. A warm-up run starts the sender first (as the second and
later runs of a sweep find it).

The runs come in pairs (one of each, the order alternating from pair to pair) and the ratio is
the median of the pairs' ratios, with a 95% bootstrap CI over the pairs: on a shared virtual
machine the same run's CPU time varies by +-20% from minute to minute (measured: 2.2-3.4 s for
one 2000-episode run), more than the effect measured, and a pair's two runs share their minute.

    python benchmarks/tracking_overhead.py [--episodes 2000] [--rounds 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path


def _cpu_of(pid: int) -> float:
    try:
        import psutil
    except ImportError:
        return float("nan")
    proc = psutil.Process(pid)
    total = sum(proc.cpu_times()[:2])
    for child in proc.children(recursive=True):
        total += sum(child.cpu_times()[:2])
    return total


def _train(overrides: list[str], path: Path) -> dict:
    import torch
    from hydra import compose, initialize_config_dir

    from rllab3.config import to_container
    from rllab3.launch.compose import conf_dir
    from rllab3.registry import ALGORITHMS, validate
    from rllab3.rundir import RunDir
    from rllab3.runner import Runner

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="bench"):
        run = validate(compose("config", overrides=["progress=off", "threads=1", *overrides]))
    torch.set_num_threads(1)
    rundir = RunDir(path)
    rundir.ensure_writable()
    rundir.write_start(to_container(run), ["bench", *overrides])
    runner = Runner(run, rundir, ALGORITHMS[run.algo.name].make_learner(run))
    return runner.completed(runner.train())


def measure(episodes: int, rounds: int, work: Path) -> dict:
    from rllab3 import tracking

    os.chdir(work)  # outputs/mlflow.db and outputs/wandb/ in the scratch directory
    for name in ("DATA", "CACHE", "CONFIG"):
        os.environ[f"WANDB_{name}_DIR"] = str(work / f"wandb-{name.lower()}")
    _train(["logger=many", "algo.episodes=50", "eval.episodes=5"], work / "warm-up")
    cpu: dict[str, list[float]] = {"none": [], "many": []}
    speed: dict[str, list[float]] = {"none": [], "many": []}
    sender_cpu: list[float] = []
    for i in range(rounds):
        for logger in ("none", "many") if i % 2 == 0 else ("many", "none"):
            pid = tracking._sender().process.pid
            before, sender_before = time.process_time(), _cpu_of(pid)
            summary = _train(
                [f"logger={logger}", f"algo.episodes={episodes}", "eval.episodes=10"],
                work / f"{logger}_{i}",
            )
            cpu[logger].append(time.process_time() - before)
            speed[logger].append(summary["steps_per_s"])
            if logger == "many":  # finish() waited for the sender: its work for this run
                sender_cpu.append(_cpu_of(pid) - sender_before)
    med = {k: statistics.median(v) for k, v in cpu.items()}
    fast = {k: statistics.median(v) for k, v in speed.items()}
    cpu_pairs = [m / n for m, n in zip(cpu["many"], cpu["none"], strict=True)]
    speed_pairs = [n / m for m, n in zip(speed["many"], speed["none"], strict=True)]
    return {
        "rounds": rounds,
        "trainer_cpu_s": med,
        "sender_cpu_s": statistics.median(sender_cpu),
        "steps_per_s": fast,
        "cpu_ratio": statistics.median(cpu_pairs),
        "cpu_ratio_ci": median_ci(cpu_pairs),
        "cpu_ratios": cpu_pairs,
        "speed_ratio": statistics.median(speed_pairs),
        "speed_ratio_ci": median_ci(speed_pairs),
    }


def median_ci(values: list[float]) -> tuple[float, float]:
    """The report's 95% percentile-bootstrap CI (fixed seed), of the median."""
    import numpy as np

    from rllab3.report.stats import bootstrap_ci

    return bootstrap_ci(np.asarray(values, float), statistic=np.median)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=7, help="pairs of runs")
    args = parser.parse_args(argv)
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        try:
            result = measure(args.episodes, args.rounds, Path(tmp))
        finally:
            os.chdir(here)
    print(result)
    return result


if __name__ == "__main__":
    main()
