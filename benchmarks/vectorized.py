"""hydra/launcher=vectorized: speed and fidelity of REINFORCE seeds trained in lockstep.

    python benchmarks/vectorized.py throughput [--seeds 20] [--episodes 2000]
    python benchmarks/vectorized.py processes [--seeds 20] [--episodes 2000]
    python benchmarks/vectorized.py table1 [--seeds 20] [--episodes 10000] [--joblib-dir DIR]
    python benchmarks/vectorized.py fidelity SINGLE_SWEEP GROUP_SWEEP

``throughput``: env steps/s on one core (one thread, this process) of a group of ``--seeds``
seeds trained together (``GroupRunner``) against single runs of three of those seeds, one after
the other (the one-seed-per-process path: the registry's learner, the same compiled engine as a
group of one), both from scratch on the lab's CartPole with the constant baseline; training
time only (not the test phase): what the group saves per episode.

``processes``: the same seeds as whole processes, one ``python -m rllab3 seed=k`` each, against
one vectorized process: what a seed costs a sweep on one core (start-up, imports and test
phase included); also checks that both give each seed the same CSV bytes.

``table1``: the study's Table 1 sweep (4 baselines x ``--seeds`` seeds, ``--episodes`` each,
100 test episodes, threads=1) through ``python -m rllab3 -m`` with ``hydra/launcher=vectorized``
and with ``hydra/launcher=joblib`` (both on every core), wall time of the whole command; then
checks that the two sweeps gave every run the same CSV bytes. ``--joblib-dir`` reuses a joblib
sweep already run (its time read from ``--joblib-seconds``).

``fidelity``: per baseline, two sweeps of the same jobs trained two ways (kept: reinforce.py's
torch update against the compiled engine), over seeds: the best and the final model's test
return and the mean of the last 100 training returns, compared with a two-sample
Kolmogorov-Smirnov test and a Mann-Whitney U test (two-sided, scipy).

Each writes its section of benchmarks/results.md (``--no-write``: print only).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from sections import write_section  # noqa: E402

BASELINES = ("none", "constant", "normalized", "value")
METRICS = {
    "best model test return": lambda s, r: s["eval_by_model"]["best"]["return_mean"],
    "final model test return": lambda s, r: s["eval_by_model"]["final"]["return_mean"],
    "mean of last 100 training returns": lambda s, r: float(r["return"].tail(100).mean()),
}


# ----------------------------------------------------------------------------- throughput
def _runners(root: Path, seeds: list[int], episodes: int, *overrides: str):
    from hydra import compose, initialize_config_dir

    from rllab3.launch.compose import conf_dir
    from rllab3.registry import ALGORITHMS, validate
    from rllab3.rundir import RunDir
    from rllab3.runner import Runner

    runners = []
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="bench"):
        for seed in seeds:
            cfg = compose(
                "config",
                overrides=[f"algo.episodes={episodes}", f"seed={seed}", "eval.episodes=1",
                           "progress=off", f"checkpoint.every_episodes={episodes}", *overrides],
            )  # fmt: skip
            run = validate(cfg)
            rundir = RunDir(root / f"seed={seed}")
            rundir.ensure_writable()
            rundir.write_start({}, [])
            runners.append(Runner(run, rundir, ALGORITHMS["reinforce"].make_learner(run)))
    return runners


def throughput(seeds: int, episodes: int, write: bool) -> dict:
    import torch

    from rllab3.registry import ALGORITHMS
    from rllab3.runner import GroupRunner

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        # warm-up: numba's compile (cached on disk after the first run) and torch's first ops
        warm = _runners(Path(tmp) / "warm", [0, 1], 5)
        GroupRunner(
            warm, ALGORITHMS["reinforce"].make_group([r.learner for r in warm]).learn
        ).execute()
        group = _runners(Path(tmp) / "group", list(range(seeds)), episodes)
        learn = ALGORITHMS["reinforce"].make_group([r.learner for r in group]).learn
        outcomes = GroupRunner(group, learn).execute()
        g_steps = sum(o["train_timesteps"] for o in outcomes)
        g_time = max(o["train_time_s"] for o in outcomes)  # the seeds share one clock
        s_steps = s_time = 0.0
        for seed in (0, 1, 2):
            (runner,) = _runners(Path(tmp) / "single", [seed], episodes)
            summary = runner.execute()
            s_steps += summary["train_timesteps"]
            s_time += summary["train_time_s"]
    group_sps, single_sps = g_steps / g_time, s_steps / s_time
    ratio = group_sps / single_sps
    text = (
        f"| a {seeds}-seed group vs one seed per process, {episodes} episodes from scratch "
        f"(lab CartPole, b = 20, one thread) | {group_sps:,.0f} steps/s | {single_sps:,.0f} "
        f"steps/s (seeds 0-2, one after the other) | {ratio:.1f}x | >= 10x (goal 30x) |"
    )
    print(text)
    if write:
        _write("throughput", text)
    return {"group_steps_per_s": group_sps, "single_steps_per_s": single_sps, "ratio": ratio}


def processes(seeds: int, episodes: int, write: bool) -> dict:
    """One seed per process as a sweep runs it: ``seeds`` ``python -m rllab3 seed=k`` commands
    one after another on one core, against one ``python -m rllab3 -m`` process training the
    same seeds as one vectorized group; env steps per second of wall time (per core: each side
    uses one core, one thread), each process's start-up, imports and test phase included."""
    common = [f"algo.episodes={episodes}", "threads=1", "progress=off", "eval.episodes=10"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        for seed in range(seeds):
            cmd = [sys.executable, "-m", "rllab3", f"seed={seed}", *common,
                   f"hydra.run.dir={tmp}/single/seed_{seed}"]  # fmt: skip
            subprocess.run(cmd, check=True, capture_output=True, env=env)
        single_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "rllab3", "-m", f"seed=range(0,{seeds})", *common,
               "hydra/launcher=vectorized", "hydra.launcher.n_jobs=1",
               f"hydra.launcher.max_group={seeds}", f"hydra.sweep.dir={tmp}/group",
               "hydra.sweep.subdir=seed_${seed}"]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        group_wall = time.perf_counter() - t0
        steps = [
            json.loads((Path(tmp) / side / f"seed_{seed}" / "summary.json").read_text())[
                "train_timesteps"
            ]
            for side in ("single", "group")
            for seed in range(seeds)
        ]
        same, _ = identical(Path(tmp) / "single", Path(tmp) / "group")
    single_sps, group_sps = sum(steps[:seeds]) / single_wall, sum(steps[seeds:]) / group_wall
    ratio = group_sps / single_sps
    text = (
        f"| whole processes: {seeds} seeds x {episodes} episodes + 10 test episodes, one "
        f"`python -m rllab3 seed=k` each vs one vectorized process, one core, wall time "
        f"(start-up and test included) | {group_sps:,.0f} steps/s ({group_wall:.0f} s) | "
        f"{single_sps:,.0f} steps/s ({single_wall:.0f} s) | {ratio:.1f}x | >= 10x (goal 30x) |"
    )
    print(text)
    print(f"the same CSV bytes (but timing) single and grouped: {same} of {seeds} seeds")
    if write:
        _write("processes", text)
    return {"group_steps_per_s": group_sps, "single_steps_per_s": single_sps, "ratio": ratio}


# ----------------------------------------------------------------------------- table 1
def _sweep(workdir: Path, name: str, seeds: int, episodes: int, launcher: list[str]) -> float:
    cmd = [sys.executable, "-m", "rllab3", "-m", "+experiment=table1", f"seed=range(0,{seeds})",
           f"algo.episodes={episodes}", "threads=1", "progress=off", *launcher,
           f"hydra.sweep.dir={name}"]  # fmt: skip
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=os.environ)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"vectorized: the {name} sweep failed:\n{res.stderr[-2000:]}")
    return wall


def table1(args: argparse.Namespace) -> None:
    work = Path(args.workdir or tempfile.mkdtemp(prefix="rllab3-vectorized-"))
    work.mkdir(parents=True, exist_ok=True)
    group_wall = _sweep(
        work, "vectorized", args.seeds, args.episodes, ["hydra/launcher=vectorized"]
    )
    if args.joblib_dir:
        joblib_dir, joblib_wall = Path(args.joblib_dir), args.joblib_seconds
    else:
        joblib_wall = _sweep(work, "joblib", args.seeds, args.episodes, ["hydra/launcher=joblib"])
        joblib_dir = work / "joblib"
    jobs = 4 * args.seeds
    same, total = identical(joblib_dir, work / "vectorized")
    text = (
        f"| Table 1 sweep: 4 baselines x {args.seeds} seeds x {args.episodes} episodes + 100 "
        f"test episodes ({jobs} runs, 2 cores, the whole `python -m rllab3 -m` command; the "
        f"same CSV bytes from both for {same} of {total} runs) | {group_wall:.0f} s "
        f"(vectorized) | {joblib_wall:.0f} s (joblib, n_jobs=-1) | "
        f"{joblib_wall / group_wall:.1f}x | <= 180 s (goal 120 s) |"
    )
    print(text)
    if args.write:
        _write("table1", text)


def identical(single: Path, group: Path) -> tuple[int, int]:
    """How many of ``single``'s runs have the same CSV bytes (timing columns aside) as the
    same job in ``group``: a single run is a group of one, so all of them."""
    sys.path.insert(0, str(HERE.parent / "tests" / "golden"))
    from study_hashes import CSVS, csv_hash

    runs = sorted(p.parent for p in single.glob("*/summary.json"))
    same = sum(
        all(
            csv_hash(run / name) == csv_hash(group / run.name / name)
            for name in CSVS
            if (run / name).exists()
        )
        for run in runs
    )
    return same, len(runs)


# ----------------------------------------------------------------------------- fidelity
def _collect(sweep: Path) -> dict[str, dict[str, list[float]]]:
    from rllab3.rundir import RunDir, find_runs

    out: dict[str, dict[str, list[float]]] = {b: {m: [] for m in METRICS} for b in BASELINES}
    for run in find_runs(sweep):
        run = RunDir(run.path) if not isinstance(run, RunDir) else run
        summary = run.read_summary() or {}
        if summary.get("status") != "completed":
            continue
        rewards = pd.read_csv(run.file("rewards.csv"))
        for metric, get in METRICS.items():
            out[summary["baseline"]][metric].append(get(summary, rewards))
    return out


def fidelity(single: Path, group: Path, write: bool) -> str:
    from scipy import stats

    a, b = _collect(single), _collect(group)
    rows = [
        "| baseline | metric | single: seeds, mean | grouped: seeds, mean | KS D (p) | "
        "Mann-Whitney U (p) |",
        "|---|---|---|---|---|---|",
    ]
    for base in BASELINES:
        for metric in METRICS:
            x, y = np.array(a[base][metric]), np.array(b[base][metric])
            if len(x) < 2 or len(y) < 2:
                continue
            ks = stats.ks_2samp(x, y)
            mw = stats.mannwhitneyu(x, y, alternative="two-sided")
            rows.append(
                f"| {base} | {metric} | {len(x)}, {x.mean():.1f} | {len(y)}, {y.mean():.1f} | "
                f"{ks.statistic:.2f} ({ks.pvalue:.2f}) | {mw.statistic:.0f} ({mw.pvalue:.2f}) |"
            )
    text = "\n".join(rows)
    print(text)
    if write:
        _write(
            "fidelity",
            text + f"\n\nSingle: the runs in `{single}`; grouped: the runs in `{group}`.",
        )
    return text


# ----------------------------------------------------------------------------- results.md
def _write(part: str, text: str) -> None:
    """Keep the parts (throughput, processes, table1, fidelity) in one section, each
    replaceable."""
    store = HERE / "sections" / "vectorized.json"
    parts = json.loads(store.read_text()) if store.exists() else {}
    parts[part] = {"text": text, "measured": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    store.write_text(json.dumps(parts, indent=1) + "\n")
    lines = ["## Many seeds in one process (`hydra/launcher=vectorized`)", ""]
    rows = [p for p in ("throughput", "processes", "table1") if p in parts]
    if rows:
        lines += ["| what | vectorized | reference | ratio | target |", "|---|---:|---:|---:|---|"]
        lines += [parts[p]["text"] for p in rows]
        lines += [""]
        lines += [
            f"- {p}: `python benchmarks/vectorized.py {p}`, measured {parts[p]['measured']}"
            for p in rows
        ]
        lines += [""]
    if "fidelity" in parts:
        lines += [
            "Grouped vs single training, per baseline over seeds (two-sided tests; a small "
            f"p would say the two differ). `python benchmarks/vectorized.py fidelity`, measured "
            f"{parts['fidelity']['measured']}:",
            "",
            parts["fidelity"]["text"],
        ]
    write_section("vectorized", "\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("throughput")
    t.add_argument("--seeds", type=int, default=20)
    t.add_argument("--episodes", type=int, default=2000)
    pr = sub.add_parser("processes")
    pr.add_argument("--seeds", type=int, default=20)
    pr.add_argument("--episodes", type=int, default=2000)
    t1 = sub.add_parser("table1")
    t1.add_argument("--seeds", type=int, default=20)
    t1.add_argument("--episodes", type=int, default=10000)
    t1.add_argument("--workdir")
    t1.add_argument("--joblib-dir")
    t1.add_argument("--joblib-seconds", type=float)
    f = sub.add_parser("fidelity")
    f.add_argument("single")
    f.add_argument("group")
    for p in (t, pr, t1, f):
        p.add_argument("--no-write", dest="write", action="store_false")
    args = parser.parse_args()
    if args.what == "throughput":
        throughput(args.seeds, args.episodes, args.write)
    elif args.what == "processes":
        processes(args.seeds, args.episodes, args.write)
    elif args.what == "table1":
        table1(args)
    else:
        fidelity(Path(args.single), Path(args.group), args.write)


if __name__ == "__main__":
    main()
