"""Train a run in the test process: the CLI's steps without its ~3 s interpreter start-up.

``train_run`` composes ``conf/config.yaml`` with Hydra's compose API, validates it, writes the run
directory's start files and runs the registry's learner through the Runner, as
``rllab3.cli.run`` does; torch runs on one thread (the config's ``threads: 1``, which the CLI pins),
so the files are the ones ``python -m rllab3`` writes with the same overrides.
"""

from __future__ import annotations

import contextlib
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import torch
from hydra import compose, initialize_config_dir

from rllab3.config import RunConfig, to_container
from rllab3.launch.compose import conf_dir
from rllab3.registry import ALGORITHMS, validate
from rllab3.rundir import RunDir
from rllab3.runner import Runner


def run_config(overrides: list[str]) -> RunConfig:
    """The validated config ``python -m rllab3 *overrides`` would run."""
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        return validate(compose("config", overrides=["progress=off", *overrides]))


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def train_run(
    overrides: list[str],
    path: Path,
    resume: bool = False,
    stop_requested: Callable[[], bool] | None = None,
) -> tuple[RunDir, dict[str, Any]]:
    """Train ``overrides`` into ``path``; return the run directory and the trainer's summary."""
    run = run_config(overrides)
    rundir = RunDir(Path(path))
    rundir.ensure_writable()
    if not resume:
        rundir.write_start(to_container(run), ["pytest", *overrides])
    learner = ALGORITHMS[run.algo.name].make_learner(run)
    with one_thread():
        summary = Runner(run, rundir, learner, resume=resume, stop_requested=stop_requested).train()
    rundir.write_summary(summary)
    return rundir, summary


def without_wall_time(path: Path) -> str:
    """A CSV's text without its timing column (the only column that differs between runs)."""
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in ("wall_time_s",) if c in df.columns]).to_csv(index=False)


def wait_for(
    condition: Callable[[], bool], proc: subprocess.Popen, what: str, limit: float = 180
) -> None:
    """Poll ``condition`` until it holds, while ``proc`` runs; fail naming ``what`` if it never
    does (the process ended first, or ``limit`` seconds passed)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and proc.poll() is None:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"never happened: {what}")
