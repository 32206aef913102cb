"""``make bench``: every speed ratio side by side, printed and written to benchmarks/results.md.

Each ratio compares rllab3 against a plain reference measured in the same run of this script,
one after the other on the same machine (nothing here asserts a time):

1. REINFORCE trainer vs a naive per-step-autograd REINFORCE (``reinforce_throughput.py``), from
   scratch (short early episodes: the first 300, where the per-episode update dominates, and
   the first 2000) and after a warm-up (the long episodes of later training).
2. ``python -m rllab3 algo=ppo`` / ``algo=sac`` vs ``plain_sb3.py`` with identical
   hyperparameters, seed and threads: wall time of ``learn`` (lab's EvalCallback included on
   both sides). Target <= 1.05x.
3. The test phase (100 deterministic episodes of a trained PPO policy): rllab3's batched
   evaluation vs SB3's ``evaluate_policy``. Target >= 10x; the returns must be equal.
4. SAC backends: SB3 and, if the optional ``sbx-rl`` package is installed, sbx (steps/s).
5. ``hydra/launcher=vectorized``: env steps/s on one core of a 20-seed REINFORCE group against
   single runs, in training time (``vectorized.py throughput``) and as whole processes
   (``vectorized.py processes``: start-up and test included); its Table 1 timing is
   ``vectorized.py table1``, a longer run of its own.
6. Tracking (``tracking_overhead.py``): REINFORCE's trainer CPU time with ``logger=many``
   (TensorBoard, MLflow's SQLite store, W&B offline: every row sent) against ``logger=none``,
   runs alternating, the median of each; steps/s and the sender's CPU beside it. Target
   <= 1.05x time.
7. Side by side with rl-zoo3 itself (``zoo.py``): rl-zoo3's ``train`` and rllab3 with
   ``hyperparams=zoo`` on eight (algo, env) pairs, same seeds and budget: returns with CIs, a
   Mann-Whitney p and the wall-time ratio per pair. Its own section; hours at full budget.

    python benchmarks/run_all.py [--ppo-steps 100000] [--sac-steps 10000] [--backend-steps 20000]
        [--quick]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from sections import write_section  # noqa: E402


def _run(cmd: list[str], cwd: Path) -> str:
    out = subprocess.run(
        cmd,
        cwd=cwd,
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    return out.stdout + out.stderr


def _rllab3_summary(work: Path, run_dir: Path, *overrides: str) -> dict:
    """``python -m rllab3 <overrides>`` at seed 0 on one thread; its summary.json."""
    _run(
        [
            sys.executable,
            "-m",
            "rllab3",
            *overrides,
            "seed=0",
            "threads=1",
            "progress=off",
            f"hydra.run.dir={run_dir}",
        ],
        work,
    )
    return json.loads((run_dir / "summary.json").read_text())


def reinforce_ratio(episodes: int, rounds: int, warmup: int = 0, regime: str = "") -> dict:
    import reinforce_throughput

    r = reinforce_throughput.main(
        ["--episodes", str(episodes), "--rounds", str(rounds), "--warmup", str(warmup)]
    )
    if not regime:
        regime = f"{episodes} episodes after {warmup} warm-up" if warmup else f"first {episodes}"
        regime += " episodes"
    return {
        "name": f"REINFORCE trainer vs naive per-step autograd ({regime})",
        "ours": f"{r['rllab3_steps_per_s']:,.0f} steps/s",
        "reference": f"{r['naive_steps_per_s']:,.0f} steps/s",
        "ratio": r["ratio"],
        "target": ">= 20x faster",
    }


def group_ratio(seeds: int, episodes: int) -> dict:
    """hydra/launcher=vectorized: a group of seeds in one process vs one seed per process."""
    import vectorized

    r = vectorized.throughput(seeds, episodes, write=False)
    return {
        "name": f"a {seeds}-seed REINFORCE group (`hydra/launcher=vectorized`) vs one seed per "
        f"process, {episodes} episodes from scratch, env steps/s per core",
        "ours": f"{r['group_steps_per_s']:,.0f} steps/s",
        "reference": f"{r['single_steps_per_s']:,.0f} steps/s",
        "ratio": r["ratio"],
        "target": ">= 10x (goal 30x)",
    }


def group_processes(seeds: int, episodes: int) -> dict:
    """The same seeds as whole processes: one ``python -m rllab3`` per seed vs one group."""
    import vectorized

    r = vectorized.processes(seeds, episodes, write=False)
    return {
        "name": f"the same as whole processes: {seeds} x `python -m rllab3 seed=k` vs one "
        f"vectorized process, {episodes} episodes + 10 test episodes each, one core, wall time "
        "(start-up and test included)",
        "ours": f"{r['group_steps_per_s']:,.0f} steps/s",
        "reference": f"{r['single_steps_per_s']:,.0f} steps/s",
        "ratio": r["ratio"],
        "target": ">= 10x (goal 30x)",
    }


def sb3_overhead(algo: str, steps: int, work: Path) -> dict:
    """rllab3's ``learn_time_s`` vs plain SB3's ``learn`` (both with the lab's EvalCallback)."""
    run_dir = work / f"{algo}_rllab3"
    ours = _rllab3_summary(work, run_dir, f"algo={algo}", f"algo.total_timesteps={steps}")[
        "learn_time_s"
    ]
    text = _run(
        [
            sys.executable,
            str(HERE / "plain_sb3.py"),
            "--algo",
            algo,
            "--timesteps",
            str(steps),
            "--seed",
            "0",
            "--threads",
            "1",
            "--eval-freq",
            "10000",
        ],
        work,
    )
    plain = float(re.search(r"learn ([0-9.]+) s", text).group(1))
    return {
        "name": f"`python -m rllab3 algo={algo}` vs plain SB3 ({steps} steps, wall time)",
        "ours": f"{ours:.2f} s",
        "reference": f"{plain:.2f} s",
        "ratio": ours / plain,
        "target": "<= 1.05x (time ratio)",
        "steps_per_s": steps / plain,
    }


def test_phase(train_steps: int) -> dict:
    """100 test episodes of one trained PPO policy: batched vs SB3's evaluate_policy."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    import rllab3  # noqa: F401  (registers the env)
    from rllab3.config import EnvConfig
    from rllab3.evaluation import evaluate_policy

    torch.set_num_threads(1)
    model = PPO(
        "MlpPolicy",
        gym.make("rllab3:ContinuousCartPole-v0"),
        seed=0,
        device="cpu",
        n_steps=2048,
        batch_size=64,
    )
    model.learn(train_steps)
    env_cfg = EnvConfig(max_episode_steps=500, time_limit_terminal=True)
    t = time.perf_counter()
    ours, _ = evaluate_policy(
        lambda o: model.predict(o, deterministic=True)[0], env_cfg, 100, seed=123
    )
    t_ours = time.perf_counter() - t
    # SB3's way: one seeded reset, then the auto-resetting env continues the same stream.
    env = DummyVecEnv([lambda: Monitor(gym.make("rllab3:ContinuousCartPole-v0"))])
    env.seed(123)
    t = time.perf_counter()
    theirs, _ = sb3_evaluate(
        model, env, n_eval_episodes=100, deterministic=True, return_episode_rewards=True
    )
    t_sb3 = time.perf_counter() - t
    equal = bool(np.array_equal(np.asarray(ours), np.asarray(theirs, dtype=float)))
    return {
        "name": f"test phase, 100 episodes (PPO after {train_steps} steps, mean return "
        f"{np.mean(ours):.1f}); returns equal: {equal}",
        "ours": f"{t_ours:.2f} s",
        "reference": f"{t_sb3:.2f} s",
        "ratio": t_sb3 / t_ours,
        "target": ">= 10x faster",
    }


def sac_backends(steps: int, work: Path) -> dict:
    """``algo=sac`` with ``algo.backend=sb3`` vs ``sbx``: steps/s of learning (summary.json's
    ``steps_per_s``, JAX's compile time included), same seed, one thread each, back to back."""

    def steps_per_s(backend: str) -> float:
        run_dir = work / f"sac_{backend}"
        return _rllab3_summary(
            work, run_dir, "algo=sac", f"algo.backend={backend}", f"algo.total_timesteps={steps}"
        )["steps_per_s"]

    sb3 = steps_per_s("sb3")
    if importlib.util.find_spec("sbx") is None:
        return {
            "name": f"SAC backends: SB3 vs sbx (JAX), {steps} steps",
            "ours": "sbx not installed (optional: pip install -e '.[jax]'); not measured",
            "reference": f"SB3 {sb3:.0f} steps/s",
            "ratio": float("nan"),
            "target": ">= 2x at equal returns to offer it",
        }
    sbx = steps_per_s("sbx")
    return {
        "name": f"SAC backends: `algo.backend=sbx` vs `sb3` ({steps} steps, steps/s)",
        "ours": f"sbx {sbx:.0f} steps/s",
        "reference": f"SB3 {sb3:.0f} steps/s",
        "ratio": sbx / sb3,
        "target": ">= 2x at equal returns to offer it",
    }


def tracking_overhead(episodes: int, rounds: int) -> dict:
    """REINFORCE with every tracker on vs none (``tracking_overhead.py``): the trainer's CPU
    time as the ratio, steps/s and the sender's CPU time beside it."""
    if importlib.util.find_spec("mlflow") is None or importlib.util.find_spec("wandb") is None:
        return {
            "name": f"REINFORCE `logger=many` vs `logger=none` ({episodes} episodes)",
            "ours": "mlflow/wandb not installed (pip install -e '.[tracking]'); not measured",
            "reference": "",
            "ratio": float("nan"),
            "target": "<= 1.05x (time ratio)",
        }
    import tracking_overhead

    r = tracking_overhead.main(["--episodes", str(episodes), "--rounds", str(rounds)])
    cpu, speed = r["trainer_cpu_s"], r["steps_per_s"]
    low, high = r["cpu_ratio_ci"]
    s_low, s_high = r["speed_ratio_ci"]
    return {
        "name": "REINFORCE with `logger=many` (TensorBoard + MLflow SQLite + W&B offline, every "
        f"row) vs `logger=none`, {episodes} episodes from scratch, trainer CPU time: the median "
        f"of {rounds} paired runs' ratios [95% bootstrap CI {low:.2f}, {high:.2f}]; training "
        f"steps/s {speed['many']:,.0f} vs {speed['none']:,.0f}, {r['speed_ratio']:.2f}x "
        f"[{s_low:.2f}, {s_high:.2f}]; the sender process {r['sender_cpu_s']:.2f} s CPU per run "
        "on the other core",
        "ours": f"{cpu['many']:.2f} s",
        "reference": f"{cpu['none']:.2f} s",
        "ratio": r["cpu_ratio"],
        "target": "<= 1.05x (time ratio)",
    }


def results_markdown(rows: list[dict], seconds: float) -> str:
    from rllab3.provenance import machine_info, package_versions

    m = machine_info()
    lines = [
        "## Speed ratios (`make bench`)",
        "",
        "Written by `python benchmarks/run_all.py` (`make bench`) on "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC in {seconds:.0f} s; machine: {m['machine']}, "
        f"{m['cpu_count']} logical CPUs, "
        f"{m['platform']}, Python {m['python']}; packages: "
        + ", ".join(f"{k} {v}" for k, v in package_versions().items())
        + ".",
        "",
        "Every ratio compares rllab3 with a plain reference measured in the same run, one after "
        "the other, one torch thread each. Ratios > 1 mean rllab3 is faster, except the SB3 "
        "overhead rows, which are time ratios (rllab3 / plain; <= 1.05 means the framework "
        "costs at most 5%), and the tracking row, a time ratio too (logger=many / none).",
        "",
        "| measurement | rllab3 | reference | ratio | target |",
        "|---|---:|---:|---:|---|",
    ]
    for r in rows:
        ratio = "n/a" if r["ratio"] != r["ratio"] else f"{r['ratio']:.2f}x"
        lines.append(f"| {r['name']} | {r['ours']} | {r['reference']} | {ratio} | {r['target']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ppo-steps", type=int, default=100_000)
    parser.add_argument("--sac-steps", type=int, default=10_000)
    parser.add_argument(
        "--backend-steps",
        type=int,
        default=20_000,
        help="SAC backends row: steps per run (sbx's steps/s still grows at 10k: JAX compiles)",
    )
    parser.add_argument("--reinforce-episodes", type=int, default=2000)
    parser.add_argument(
        "--scratch-episodes",
        type=int,
        default=300,
        help="REINFORCE from scratch, short episodes: the per-episode update's cost (3 rounds)",
    )
    parser.add_argument(
        "--group-episodes",
        type=int,
        default=2000,
        help="the vectorized-launcher row: episodes per seed of a 20-seed group",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="tiny budgets, a smoke test (prints; results.md keeps the measured numbers)",
    )
    args = parser.parse_args()
    if args.quick:
        args.ppo_steps, args.sac_steps, args.reinforce_episodes = 4096, 500, 100
        args.scratch_episodes, args.group_episodes = 30, 30
        args.backend_steps = 500
    t0 = time.perf_counter()
    rows = [
        reinforce_ratio(
            args.scratch_episodes,
            rounds=3,
            regime=f"{args.scratch_episodes} episodes from scratch",
        ),
        reinforce_ratio(args.reinforce_episodes, rounds=2),
        reinforce_ratio(
            max(args.reinforce_episodes // 10, 10),
            rounds=2,
            warmup=3 * args.reinforce_episodes // 2,
        ),
        group_ratio(20, args.group_episodes),
        group_processes(20, args.group_episodes),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        rows.append(sb3_overhead("ppo", args.ppo_steps, work))
        rows.append(sb3_overhead("sac", args.sac_steps, work))
        backends = sac_backends(args.backend_steps, work)
    rows.append(test_phase(min(args.ppo_steps, 30_720)))
    rows.append(backends)
    rows.append(tracking_overhead(args.reinforce_episodes, 7 if not args.quick else 2))
    text = results_markdown(rows, time.perf_counter() - t0)
    if not args.quick:  # a smoke run's numbers mean nothing; keep the real ones
        write_section("ratios", text)
    print(text)
    zoo = [sys.executable, str(HERE / "zoo.py"), *(["--quick"] if args.quick else [])]
    subprocess.run(zoo, check=True)


if __name__ == "__main__":
    main()
