"""The lockfile: current with pyproject.toml, and what meta.json says of the environment.

``make lock-check`` (``uv lock --check``, in CI) is the full check; the first test is the same
question asked offline, so that ``make test`` alone fails when pyproject.toml changed and
uv.lock did not follow.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet

from rllab3 import provenance
from rllab3.provenance import compare_with_lock, locked_versions, normalize

ROOT = Path(__file__).resolve().parents[1]


def _pyproject_requirements() -> tuple[set, set]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    deps = set()
    optional = project["project"]["optional-dependencies"]
    for extra, reqs in [(None, project["project"]["dependencies"]), *optional.items()]:
        for line in reqs:
            req = Requirement(line)
            deps.add((normalize(req.name), str(req.specifier), extra, tuple(sorted(req.extras))))
    groups = {
        (group, normalize(Requirement(line).name), str(Requirement(line).specifier))
        for group, reqs in project.get("dependency-groups", {}).items()
        for line in reqs
    }
    return deps, groups


def _lock_requirements() -> tuple[set, set]:
    lock = tomllib.loads((ROOT / "uv.lock").read_text())
    (me,) = [p for p in lock["package"] if p["name"] == "rllab3"]
    deps = set()
    for entry in me["metadata"]["requires-dist"]:
        marker = entry.get("marker", "")
        extra = marker.split("'")[1] if marker.startswith("extra ==") else None
        spec = str(SpecifierSet(entry.get("specifier", "")))
        deps.add((normalize(entry["name"]), spec, extra, tuple(sorted(entry.get("extras", [])))))
    groups = {
        (group, normalize(entry["name"]), str(SpecifierSet(entry.get("specifier", ""))))
        for group, entries in me["metadata"].get("requires-dev", {}).items()
        for entry in entries
    }
    return deps, groups


def test_lock_is_current_with_pyproject():
    want_deps, want_groups = _pyproject_requirements()
    have_deps, have_groups = _lock_requirements()
    assert want_deps == have_deps, (
        "pyproject.toml's dependencies differ from uv.lock's: run `make lock` "
        f"(only in pyproject: {sorted(want_deps - have_deps)}, "
        f"only in the lock: {sorted(have_deps - want_deps)})"
    )
    assert want_groups == have_groups, "pyproject.toml's dependency groups changed: `make lock`"


def test_torch_is_locked_to_the_cpu_build():
    pins = locked_versions((ROOT / "uv.lock").read_text())
    assert pins["torch"] == {"2.13.0+cpu"}
    assert not any(name.startswith("nvidia-") for name in pins)


def test_compare_with_lock_names_what_differs():
    pins = {"numpy": {"2.4.6"}, "torch": {"2.13.0+cpu"}, "wandb": {"0.29.0"}}
    same = compare_with_lock({"numpy": "2.4.6", "torch": "2.13.0+cpu"}, pins)
    assert same == {"matches_lock": True, "differs": {}, "not_in_lock": {}}  # wandb: not asked
    other = compare_with_lock({"numpy": "2.5.0", "torch": "2.13.0+cpu", "rich": "14.0"}, pins)
    assert other["matches_lock"] is False
    assert other["differs"] == {"numpy": {"installed": "2.5.0", "locked": ["2.4.6"]}}
    assert other["not_in_lock"] == {"rich": "14.0"}


def test_the_test_environment_is_the_locked_one():
    """make test runs in the venv uv synced from the lock: nothing differs from it."""
    env = provenance.environment()
    assert env["lockfile"]["path"] == str(ROOT / "uv.lock")
    assert env["matches_lock"], json.dumps({k: env[k] for k in ("differs", "not_in_lock")})
