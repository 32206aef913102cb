"""rllab3 with ``hyperparams=zoo`` side by side with rl-zoo3 itself (issue #30, item 6).

For each (algo, env id) pair and each seed, the same machine trains twice: rl-zoo3's own
``python -m rl_zoo3.train --algo A --env E --seed S -n BUDGET`` (its tuned hyperparameters, the
``zoo`` extra) and ``python -m rllab3 algo=A env=gymnasium env.id=E hyperparams=zoo seed=S
algo.total_timesteps=BUDGET``, which reads the same rl-zoo3 files. Both evaluate the policy
every ``BUDGET / 4`` steps on ``EVAL_EPISODES`` deterministic episodes (rl-zoo3's EvalCallback;
rllab3's model selection): the metric is each side's last evaluation, at the end of training
(mean return over those episodes, normalisation frozen where the preset normalises). Time is
the whole training process's wall time (start-up included on both sides; rllab3's 100-episode
test phase is set to one episode, since rl-zoo3's train has none).

The two processes of one seed run at the same time, one per core and one thread each, so that
both see the same machine. Per pair: mean and 95% bootstrap CI over seeds of each side, the
two-sided Mann-Whitney U p-value (rllab3 vs rl-zoo3), and the wall-time ratio rllab3 / rl-zoo3
(median over seeds), against the issue's targets: no pair significantly worse (p < 0.05 with
rllab3's mean lower) and ratio <= 1.05. rl-zoo's published ``benchmark.md`` number is quoted
beside ours (one run, its own budget and env version), never instead of ours.

    python benchmarks/zoo.py [--seeds 5] [--pairs ppo:CartPole-v1,dqn:CartPole-v1] [--quick]

``--quick`` (two seeds, 2% budgets) only checks that everything runs; it writes no section.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from scipy import stats

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from rllab3.report.stats import bootstrap_ci  # noqa: E402
from sections import SECTIONS, write_section  # noqa: E402

EVAL_EPISODES = 10
EVALUATIONS = 4  # per run, the last at the end of training
# rl-baselines3-zoo's benchmark.md (DLR-RM/rl-baselines3-zoo at 0088472): one run per pair,
# n_timesteps its own, on the env version it names.
BENCHMARK_MD = "DLR-RM/rl-baselines3-zoo benchmark.md (commit 0088472)"


@dataclass(frozen=True)
class Pair:
    algo: str
    env_id: str
    budget: int  # env steps, the same for both sides
    published: str  # rl-zoo's benchmark.md: mean +- std (its budget, its env version)
    # the rl-zoo3 entry both sides take when its file has none for env_id (rl-zoo3 2.9.2's
    # sac.yml has Hopper-v4 only): rllab3's hyperparams.env_id, rl-zoo3's --conf-file
    entry: str | None = None


PAIRS = (
    Pair("ppo", "CartPole-v1", 100_000, "500.0 +- 0.0 (100k)"),
    Pair("dqn", "CartPole-v1", 50_000, "500.0 +- 0.0 (50k)"),
    Pair("ppo", "MountainCarContinuous-v0", 20_000, "88.3 +- 2.6 (20k)"),
    # the costly pairs at a budget that fits (rl-zoo trains them on 1M steps)
    Pair("ppo", "LunarLander-v3", 100_000, "242.1 +- 31.8 (1M, LunarLander-v2)"),
    # off-policy: one gradient step per env step, 6-15 minutes a run on this machine's core
    Pair("sac", "Pendulum-v1", 20_000, "-157.0 +- 88.7 (20k)"),
    Pair("td3", "Pendulum-v1", 20_000, "-151.9 +- 90.2 (20k)"),
    Pair("sac", "Hopper-v5", 30_000, "2325.5 +- 1129.7 (1M, Hopper-v3)", entry="Hopper-v4"),
    Pair("tqc", "Pendulum-v1", 20_000, "not in benchmark.md"),
)


def _cpus() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return list(range(os.cpu_count() or 1))


def _timed(cmd: list[str], cwd: Path, cpu: int | None) -> tuple[float, float]:
    """Run ``cmd`` (on one CPU where the OS allows it): its wall and CPU (user + sys) seconds.

    CPU time is the load-robust number: on a shared machine wall time grows with the load,
    the CPU a single-threaded process spends does not."""
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    start = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        with contextlib.suppress(OSError):  # a CPU the process may not use: run anywhere
            os.sched_setaffinity(proc.pid, {cpu})
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own rusage
    elapsed = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    proc.stdout.close()
    if proc.returncode != 0:
        tail = "\n".join(out.splitlines()[-15:])
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{tail}")
    return elapsed, usage.ru_utime + usage.ru_stime


def _zoo_conf(pair: Pair, work: Path) -> Path:
    """rl-zoo3's own entry ``pair.entry`` of its file, under ``pair.env_id``: a conf file."""
    import yaml

    from rllab3.hyperparams import zoo_file

    algo_file = "ppo_lstm" if pair.algo == "recurrent_ppo" else pair.algo
    path = work / f"zoo_{pair.algo}_{pair.env_id}.yml"
    path.write_text(yaml.safe_dump({pair.env_id: zoo_file(algo_file)[pair.entry]}))
    return path


def zoo_run(pair: Pair, seed: int, budget: int, work: Path, cpu: int | None) -> dict:
    """rl-zoo3's own training; its last EvalCallback evaluation (evaluations.npz)."""
    logs = work / f"zoo_{pair.algo}_{pair.env_id}_{seed}"
    cmd = [
        sys.executable,
        *("-m", "rl_zoo3.train", "--algo", pair.algo, "--env", pair.env_id),
        *("--seed", str(seed), "-n", str(budget), "-f", str(logs)),
        *("--eval-freq", str(budget // EVALUATIONS), "--eval-episodes", str(EVAL_EPISODES)),
        *("--n-eval-envs", "1", "--num-threads", "1", "--device", "cpu", "--vec-env", "dummy"),
        *("--verbose", "0", "--log-interval", "-1"),
    ]
    if pair.entry is not None:
        cmd += ["--conf-file", str(_zoo_conf(pair, work))]
    wall, cpu_s = _timed(cmd, work, cpu)
    npz = next(logs.glob(f"{pair.algo}/{pair.env_id}_*/evaluations.npz"))
    data = np.load(npz, allow_pickle=False)  # numbers only; rl-zoo writes it with numpy
    return {
        "return": float(np.mean(data["results"][-1])),
        "steps": int(data["timesteps"][-1]),
        "wall_s": wall,
        "cpu_s": cpu_s,
    }


def rllab3_run(pair: Pair, seed: int, budget: int, work: Path, cpu: int | None) -> dict:
    """rllab3 with rl-zoo3's preset; its last model-selection evaluation (evaluations.csv)."""
    run = work / f"rllab3_{pair.algo}_{pair.env_id}_{seed}"
    cmd = [
        sys.executable,
        *("-m", "rllab3", f"algo={pair.algo}", "env=gymnasium", f"env.id={pair.env_id}"),
        *("hyperparams=zoo", f"seed={seed}", f"algo.total_timesteps={budget}"),
        *([f"hyperparams.env_id={pair.entry}"] if pair.entry else []),
        f"algo.eval_freq={budget // EVALUATIONS}",
        f"algo.eval_episodes={EVAL_EPISODES}",
        *("eval.episodes=1", "threads=1", "progress=off", "logger=none"),
        f"hydra.run.dir={run}",
    ]
    wall, cpu_s = _timed(cmd, work, cpu)
    with open(run / "evaluations.csv", newline="") as fh:
        last = list(csv.DictReader(fh))[-1]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed", summary
    steps = int(last["timesteps"])
    return {"return": float(last["return_mean"]), "steps": steps, "wall_s": wall, "cpu_s": cpu_s}


def measure(pair: Pair, seeds: list[int], budget: int, work: Path, done: dict, save) -> dict:
    """Both sides at each seed not in ``done`` (seed -> both runs), side by side (one CPU
    each), ``save()`` after each seed; every seed's runs, in the order of ``seeds``."""
    cpus = _cpus()
    cpu_zoo, cpu_ours = (cpus[0], cpus[1]) if len(cpus) > 1 else (None, None)
    with ThreadPoolExecutor(max_workers=2) as pool:
        for seed in (s for s in seeds if str(s) not in done):
            a = pool.submit(zoo_run, pair, seed, budget, work, cpu_zoo)
            b = pool.submit(rllab3_run, pair, seed, budget, work, cpu_ours)
            zoo, ours = a.result(), b.result()
            done[str(seed)] = {"zoo": zoo, "rllab3": ours}
            save()
            print(
                f"  seed {seed}: rl-zoo3 {zoo['return']:9.2f} ({zoo['wall_s']:6.1f} s)"
                f"  rllab3 {ours['return']:9.2f} ({ours['wall_s']:6.1f} s)",
                flush=True,
            )
    return {side: [done[str(s)][side] for s in seeds] for side in ("zoo", "rllab3")}


def compare(result: dict) -> dict:
    """Means, 95% CIs, Mann-Whitney p, the time ratio, and the two targets."""
    zoo = np.array([r["return"] for r in result["zoo"]])
    ours = np.array([r["return"] for r in result["rllab3"]])
    pairs = list(zip(result["rllab3"], result["zoo"], strict=True))
    ratios = np.array([o["wall_s"] / z["wall_s"] for o, z in pairs])
    cpu_ratios = np.array([o["cpu_s"] / z["cpu_s"] for o, z in pairs])
    if np.all(zoo == zoo[0]) and np.all(ours == zoo[0]):
        p = 1.0  # identical samples: nothing to tell apart (scipy returns nan)
    else:
        p = float(stats.mannwhitneyu(ours, zoo, alternative="two-sided").pvalue)
    worse = p < 0.05 and ours.mean() < zoo.mean()
    return {
        "zoo": (zoo.mean(), *bootstrap_ci(zoo)),
        "rllab3": (ours.mean(), *bootstrap_ci(ours)),
        "p": p,
        "ratio": float(np.median(ratios)),
        "ratio_range": (float(ratios.min()), float(ratios.max())),
        "cpu_ratio": float(np.median(cpu_ratios)),
        "not_worse": not worse,
        "time_ok": float(np.median(ratios)) <= 1.05,
    }


def _ci(point_low_high: tuple[float, float, float]) -> str:
    point, low, high = point_low_high
    return f"{point:.1f} [{low:.1f}, {high:.1f}]"


def section(rows: list[tuple[Pair, int, dict]], seeds: list[int]) -> str:
    day = datetime.now(UTC).strftime("%Y-%m-%d")
    lines = [
        f"## Side by side with rl-zoo3 ({day})",
        "",
        f"`python benchmarks/zoo.py --seeds {len(seeds)}`: rl-zoo3's own `rl_zoo3.train` and",
        "rllab3 with `hyperparams=zoo` (the same rl-zoo3 files), same seeds "
        f"({', '.join(map(str, seeds))}), same budget, same machine, the two processes of a seed",
        "side by side on one core each. Return: each side's last deterministic evaluation at the",
        f"end of training, mean over {EVAL_EPISODES} episodes, then mean and 95% bootstrap CI over "
        "seeds. p: two-sided Mann-Whitney U. Time: whole training process, rllab3 / rl-zoo3, "
        "median over seeds (range); CPU: the same ratio of the processes' user + sys seconds, "
        "which does not grow with the machine's load. Targets: not significantly worse "
        "(p < 0.05 with a lower mean) and time <= 1.05.",
        "",
        "| algo | env | budget | rl-zoo3 return | rllab3 return | p | not worse | time ratio "
        f"| CPU ratio | <= 1.05 | published ({BENCHMARK_MD}) |",
        "|---|---|--:|--:|--:|--:|---|--:|--:|---|---|",
    ]
    for pair, budget, c in rows:
        low, high = c["ratio_range"]
        lines.append(
            f"| {pair.algo} | {pair.env_id} | {budget:,} | {_ci(c['zoo'])} | {_ci(c['rllab3'])} "
            f"| {c['p']:.3f} | {'yes' if c['not_worse'] else 'no'} "
            f"| {c['ratio']:.3f} ({low:.2f}-{high:.2f}) | {c['cpu_ratio']:.3f} "
            f"| {'yes' if c['time_ok'] else 'no'} "
            f"| {pair.published} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--pairs", default="", help="algo:env_id,... (default: all eight)")
    parser.add_argument("--quick", action="store_true", help="2 seeds, 2%% budgets, no section")
    parser.add_argument(
        "--raw",
        type=Path,
        help="JSON of every run, written after each seed; runs in it are kept "
        "(default: benchmarks/sections/zoo.json, none with --quick)",
    )
    parser.add_argument(
        "--report-only", action="store_true", help="train nothing: the section from --raw's runs"
    )
    args = parser.parse_args()
    wanted = {tuple(p.split(":", 1)) for p in args.pairs.split(",") if p}
    pairs = [p for p in PAIRS if not wanted or (p.algo, p.env_id) in wanted]
    seeds = list(range(2 if args.quick else args.seeds))
    if args.raw is None and not args.quick:  # every measured seed, kept with the section
        args.raw = SECTIONS / "zoo.json"
    raw = json.loads(args.raw.read_text()) if args.raw and args.raw.exists() else {}

    def save() -> None:
        if args.raw:
            args.raw.write_text(json.dumps(raw, indent=1))

    rows, missing = [], []
    with tempfile.TemporaryDirectory(prefix="rllab3_zoo_") as tmp:
        for pair in pairs:
            budget = max(pair.budget // 50, 2_000) if args.quick else pair.budget
            done = raw.setdefault(f"{pair.algo}:{pair.env_id}:{budget}", {})
            if args.report_only and not all(str(s) in done for s in seeds):
                missing.append(f"{pair.algo} {pair.env_id} ({len(done)} of {len(seeds)} seeds)")
                continue
            print(f"{pair.algo} {pair.env_id}: {budget:,} steps x {len(seeds)} seeds", flush=True)
            result = measure(pair, seeds, budget, Path(tmp), done, save)
            rows.append((pair, budget, compare(result)))
    text = section(rows, seeds)
    if missing:
        text += (
            "\n\nNot measured yet (`--raw` keeps every finished seed): " + ", ".join(missing) + "."
        )
    print(text)
    if not args.quick and not wanted:
        print(f"wrote {write_section('zoo', text)}")


if __name__ == "__main__":
    main()
