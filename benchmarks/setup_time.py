"""Set-up from nothing: a fresh clone, empty caches, then ``make run`` and ``make test``'s set-up.

    python benchmarks/setup_time.py      # measures, prints, writes benchmarks/sections/setup.md

Each measurement clones the committed HEAD into a temporary directory and gives uv and pip an
empty cache of their own, so every package is downloaded (or, for torch, copied from the
machine's wheel) as on a new machine. Three figures, as benchmarks/results.md gives them:

- ``make run``: seconds from the command to its first result line (set-up, the compile of the
  REINFORCE kernels, 10000 training episodes and the test), and to the end of its set-up;
- ``.venv`` size of the core (``du``: on disk, and apparent);
- ``make setup-test`` from nothing (every extra and the test tools): seconds and size.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from sections import write_section  # noqa: E402

RESULT_LINE = "rllab3: reinforce"  # the default run's one result line
SYNC_LINE = "uv sync"  # make echoes the sync command; the next line is the training's


def fresh_clone(where: Path) -> Path:
    clone = where / "clone"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    return clone


def clean_env(where: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("UV_", "VIRTUAL_ENV"))}
    env.update(UV_CACHE_DIR=str(where / "uv-cache"), PIP_NO_CACHE_DIR="1", MPLBACKEND="Agg")
    return env


def du_mib(path: Path, apparent: bool = False) -> int:
    args = ["du", "-sm", *(["--apparent-size"] if apparent else []), str(path)]
    return int(subprocess.run(args, capture_output=True, text=True, check=True).stdout.split()[0])


def time_make_run(clone: Path, env: dict[str, str]) -> tuple[float, float]:
    """(seconds to the end of set-up, seconds to the first result line) of ``make run``."""
    start = time.perf_counter()
    setup_done = None
    proc = subprocess.Popen(
        ["make", "run"],
        cwd=clone,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if setup_done is None and line.startswith(".venv/bin/python -m rllab3"):
            setup_done = time.perf_counter() - start
        if line.startswith(RESULT_LINE):
            first_result = time.perf_counter() - start
            break
    else:
        raise SystemExit(f"make run printed no result line (exit {proc.wait()})")
    proc.wait()
    if setup_done is None:
        raise SystemExit("make run: could not tell where its set-up ended")
    return setup_done, first_result


def time_make(clone: Path, env: dict[str, str], target: str) -> float:
    start = time.perf_counter()
    subprocess.run(["make", target], cwd=clone, env=env, check=True, capture_output=True)
    return time.perf_counter() - start


def measure() -> dict[str, float]:
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="rllab3-setup-") as tmp:
        where = Path(tmp)
        clone, env = fresh_clone(where), clean_env(where)
        out["core_setup_s"], out["run_first_result_s"] = time_make_run(clone, env)
        out["core_mib"] = du_mib(clone / ".venv")
        out["core_apparent_mib"] = du_mib(clone / ".venv", apparent=True)
    with tempfile.TemporaryDirectory(prefix="rllab3-setup-") as tmp:
        where = Path(tmp)
        clone, env = fresh_clone(where), clean_env(where)
        out["full_setup_s"] = time_make(clone, env, "setup-test")
        out["full_mib"] = du_mib(clone / ".venv")
    return out


def section(m: dict[str, float], commit: str) -> str:
    size = f"{m['core_mib']:,.0f} MiB on disk ({m['core_apparent_mib']:,.0f} MiB apparent)"
    rows = "\n".join(
        [
            "| `make run`: set-up of the core (uv itself, then `uv sync --locked`) | "
            f"{m['core_setup_s']:.1f} s | {size} | <= 60 s, <= 1.2 GB |",
            "| `make run`: to its first result line (set-up, kernel compile, 10000 episodes, "
            f"the test) | {m['run_first_result_s']:.1f} s | | |",
            "| `make test`'s set-up from nothing (every extra and the test tools) | "
            f"{m['full_setup_s']:.1f} s | {m['full_mib']:,.0f} MiB | <= 120 s |",
        ]
    )
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    return f"""## Set-up

`python benchmarks/setup_time.py` on {when} at `{commit}`: a fresh clone of HEAD, empty uv and
pip caches of its own, on this machine kind (2 cores, Python {sys.version.split()[0]}).

| what | time | `.venv` size | target |
|---|---:|---:|---|
{rows}

Of the core, torch's CPU wheel is about 700 MiB and numba's llvmlite about 170 MiB; the rest is
numpy, scipy, pandas, matplotlib and SB3."""


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    m = measure()
    for key, value in m.items():
        print(f"{key}: {value:.1f}")
    print(f"wrote {write_section('setup', section(m, commit))}")


if __name__ == "__main__":
    main()
