"""What a run ran on: the source commit, the Python environment against the lockfile, the machine.

``meta.json`` of every run records these (:func:`provenance`). The environment part answers the
question a reproduction asks first: were the packages the ones ``uv.lock`` pins? It compares every
installed distribution with the lock (the lock of the checkout rllab3 was imported from, or the
copy a wheel carries) and lists the packages that differ or that the lock does not know.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import re
import socket
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path
from typing import Any

# The packages whose versions meta.json lists by name (the whole environment is in "environment").
TRACKED_PACKAGES = (
    "rllab3",
    "torch",
    "numpy",
    "numba",
    "gymnasium",
    "stable-baselines3",
    "hydra-core",
    "omegaconf",
    "pandas",
    "matplotlib",
    "scipy",
    "sbx-rl",
    "jax",
)
LOCKFILE = "uv.lock"
_HERE = Path(__file__).resolve().parent


def git_commit() -> dict[str, Any]:
    """Commit of the source tree rllab3 was imported from (None when not a git checkout)."""

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=_HERE, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
        return {"commit": commit, "dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


def package_versions() -> dict[str, str]:
    out: dict[str, str] = {}
    for name in TRACKED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def machine_info() -> dict[str, Any]:
    affinity = getattr(os, "sched_getaffinity", None)  # Linux; not macOS
    return {
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "cpu_count": os.cpu_count(),
        # the cores this process may run on: a scheduler's binding (SLURM's --cpus-per-task)
        "cpu_affinity": sorted(affinity(0)) if affinity else None,
        "python": sys.version.split()[0],
    }


# ----------------------------------------------------------------------------- the lockfile
def normalize(name: str) -> str:
    """A distribution's name as PEP 503 compares it (``Hydra_Core`` -> ``hydra-core``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def lockfile_path() -> Path | None:
    """The lock a wheel carries (``rllab3/uv.lock``), else the checkout's, else None."""
    for candidate in (_HERE / LOCKFILE, _HERE.parents[1] / LOCKFILE):
        if candidate.is_file():
            return candidate
    return None


def locked_versions(lock_text: str) -> dict[str, set[str]]:
    """Each package of a uv.lock and the versions it pins (more than one where markers fork)."""
    pins: dict[str, set[str]] = {}
    for package in tomllib.loads(lock_text).get("package", []):
        if "version" in package:
            pins.setdefault(normalize(package["name"]), set()).add(str(package["version"]))
    return pins


def installed_versions() -> dict[str, str]:
    """Every distribution importable in this interpreter, by normalised name."""
    out: dict[str, str] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            out.setdefault(normalize(name), dist.version)
    return out


def compare_with_lock(installed: dict[str, str], pins: dict[str, set[str]]) -> dict[str, Any]:
    """Which installed packages differ from the lock, and which the lock does not name. Packages
    the lock pins but this environment lacks are the extras nobody asked for: not a difference."""
    differs = {
        name: {"installed": version, "locked": sorted(pins[name])}
        for name, version in sorted(installed.items())
        if name in pins and version not in pins[name]
    }
    unlocked = {name: v for name, v in sorted(installed.items()) if name not in pins}
    matches = not differs and not unlocked
    return {"matches_lock": matches, "differs": differs, "not_in_lock": unlocked}


@functools.cache
def environment() -> dict[str, Any]:
    """The interpreter, and how its packages compare with the lockfile (once per process)."""
    out: dict[str, Any] = {"executable": sys.executable, "prefix": sys.prefix}
    if "torch" in sys.modules:  # the kernel set torch runs (rllab3/__init__.py pins it)
        out["torch_cpu_capability"] = sys.modules["torch"].backends.cpu.get_cpu_capability()
    path = lockfile_path()
    if path is None:
        return {**out, "lockfile": None, "matches_lock": None}
    data = path.read_bytes()
    lock = {"path": str(path), "sha256": hashlib.sha256(data).hexdigest()}
    pins = locked_versions(data.decode("utf-8"))
    return {**out, "lockfile": lock, **compare_with_lock(installed_versions(), pins)}


def provenance() -> dict[str, Any]:
    """meta.json's record of the code, the environment and the machine."""
    return {
        "git": git_commit(),
        "packages": package_versions(),
        "environment": environment(),
        "machine": machine_info(),
    }
