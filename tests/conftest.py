"""Shared fixtures: compose configs with Hydra's compose API, run the CLI in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from rllab3.cli import conf_dir

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def compose_cfg():
    """``compose_cfg(overrides) -> DictConfig`` of ``conf/config.yaml``."""

    def _compose(overrides: list[str] | None = None, return_hydra_config: bool = False):
        with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
            return compose(
                "config", overrides=overrides or [], return_hydra_config=return_hydra_config
            )

    return _compose


def run_cli(
    args: list[str], cwd: Path, timeout: float = 600, env: dict | None = None
) -> subprocess.CompletedProcess:
    """``python -m rllab3 *args`` in ``cwd`` (progress as lines, so logs stay short)."""
    full_env = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "rllab3", *args],
        cwd=cwd,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def cli(tmp_path):
    """Run the CLI in a temporary working directory; returns (result, tmp_path)."""

    def _run(*args: str, timeout: float = 600, env: dict | None = None):
        return run_cli(list(args), tmp_path, timeout=timeout, env=env)

    return _run
