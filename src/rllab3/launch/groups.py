"""A sweep's seeds of one setting trained together in one process (``hydra/launcher=vectorized``).

Jobs whose validated configs differ only in ``seed``, of an algorithm with a group learner in the
registry, share a group key (:func:`group_key`). The launcher groups a sweep's jobs by it
(:func:`group_keys`: one validation per setting, as pre-flight) and runs each group with
:func:`run_group`; every seed still writes its own complete run directory, with the bytes it
would have alone.
"""

from __future__ import annotations

import contextlib
import json
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3.config import ConfigError, RunConfig, to_container
from rllab3.launch import job
from rllab3.launch.compose import run_config
from rllab3.launch.plan import comparable
from rllab3.registry import ALGORITHMS

SEED_KEY = "seed"  # what the jobs of a group differ in
# Hydra's parser reads these as the int itself; longer ones go through the full validation,
# whose error names them (Python converts at most 4300 digits)
_PLAIN_INT = re.compile(r"0|[1-9][0-9]{0,99}")
_SEED_INTERPOLATION = re.compile(r"\$\{[^}]*\bseed\b")  # (eval.seed too: erring on the safe side)
_DEFAULT_SUBDIR = "${rllab3_job_dirname:${hydra.overrides.task}}"  # conf/config.yaml


def group_key(run_cfg: RunConfig) -> str | None:
    """What jobs must share to train as one group (None: this job runs alone)."""
    if ALGORITHMS[run_cfg.algo.name].group_learner is None:
        return None
    if getattr(run_cfg.algo, "update", None) == "autograd":  # the reference runs alone
        return None
    config = comparable(to_container(run_cfg))
    config.pop(SEED_KEY, None)
    return json.dumps(config, sort_keys=True, default=str)


def seed_apart(overrides: list[str]) -> tuple[tuple[Any, ...], int | None]:
    """A job's overrides without its plain ``seed=<int>`` (the setting's key), and that seed."""
    found = [i for i, o in enumerate(overrides) if o.partition("=")[0] == SEED_KEY]
    if len(found) != 1 or not _PLAIN_INT.fullmatch(overrides[found[0]].partition("=")[2]):
        return tuple(overrides), None
    i = found[0]
    return (*overrides[:i], i, *overrides[i + 1 :]), int(overrides[i].partition("=")[2])


def task_overrides(overrides: list[str]) -> tuple[str, ...]:
    """A job's overrides without Hydra's own (``hydra.overrides.task``: what the launcher gets;
    Hydra's ``Override.is_hydra_override`` on the key)."""

    def hydras(override: str) -> bool:
        return override.split("=", 1)[0].lstrip("+~").split("@")[0].startswith(("hydra.", "hydra/"))

    return tuple(o for o in overrides if not hydras(o))


def seed_only(cfg: DictConfig, out_key: str | None) -> bool:
    """Nothing but the seed key itself can differ between ``cfg``'s jobs of other seeds: no
    value interpolates the seed and a sweep job's directory is the default name."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        plain = OmegaConf.to_container(cfg, resolve=False)
    except OmegaConfBaseException:
        return False
    hydra_node = plain.pop("hydra", {})
    if any(_SEED_INTERPOLATION.search(str(v)) for v in _leaves(plain)):
        return False
    if out_key is None:
        return True
    sweep_node = hydra_node.get("sweep", {})
    named_by_default = sweep_node.get("subdir") == _DEFAULT_SUBDIR
    return named_by_default and not _SEED_INTERPOLATION.search(str(sweep_node.get("dir")))


def _leaves(node: Any) -> Iterator[Any]:
    if isinstance(node, dict):
        for value in node.values():
            yield from _leaves(value)
    elif isinstance(node, list):
        for value in node:
            yield from _leaves(value)
    else:
        yield node


def group_keys(
    job_overrides: list[list[str]], compose: Callable[[int], DictConfig]
) -> list[str | None]:
    """:func:`group_key` of every job of a sweep (``compose(i)``: job i's config): the first
    job of each setting is composed and validated; a seed-only sibling shares its key."""
    known: dict[tuple[Any, ...], str | None] = {}
    keys: list[str | None] = []
    for i, overrides in enumerate(job_overrides):
        setting, seed = seed_apart(list(overrides))
        if seed is not None and setting in known:
            keys.append(known[setting])
            continue
        try:
            cfg = compose(i)
            key = group_key(run_config(cfg))
        except ConfigError:
            key = None  # its own job says what is wrong
        else:
            if seed is not None and seed_only(cfg, "hydra.sweep.dir"):
                known[setting] = key
        keys.append(key)
    return keys


@dataclass
class _Member:
    """A group's job that trains: its config, directory, sweep directory, trial reporter."""

    run_cfg: RunConfig
    rundir: rd.RunDir
    sweep_dir: str
    reporter: Any


def run_group(hydra_context: Any, configs: list[DictConfig]) -> list[Any]:
    """Run sweep jobs that differ only in their seed as one group in this process; a Hydra
    ``JobReturn`` per job, in order. Each job's directory is set up by Hydra's ``run_job``
    (its ``.hydra/`` files, callbacks) and locked for the whole group."""
    from hydra.core.utils import JobStatus, run_job

    meta = {
        "group": {
            "launcher": "vectorized",
            "size": len(configs),
            "seeds": [int(c.seed) for c in configs],
            "jobs": [str(c.hydra.sweep.subdir) for c in configs],
        }
    }
    returns, members = [], []
    with contextlib.ExitStack() as locks:
        for cfg in configs:
            found: list[_Member] = []

            def enter(task_cfg: DictConfig, found: list[_Member] = found) -> dict[str, Any]:
                return _enter(task_cfg, locks, meta, found)

            returns.append(
                run_job(
                    hydra_context=hydra_context,
                    config=cfg,
                    task_function=enter,
                    job_dir_key="hydra.sweep.dir",
                    job_subdir_key="hydra.sweep.subdir",
                )
            )
            members.append(found[0] if found else None)
        training = [(i, m) for i, m in enumerate(members) if m is not None]
        if training:
            results, status = _train([m for _, m in training])
            for (i, _), summary in zip(training, results, strict=True):
                returns[i].return_value, returns[i].status = summary, JobStatus.COMPLETED
                # an interrupted group: the launching process exits with 128 + the signal
                returns[i].rllab3_exit_status = status  # (a worker must not exit itself)
    return returns


def _enter(
    cfg: DictConfig, locks: contextlib.ExitStack, meta: dict[str, Any], found: list[_Member]
) -> dict[str, Any]:
    """A single job's start for one job of a group: validate, lock, prepare; a job to train goes
    into ``found`` (its summary comes later), one with nothing to do returns its summary."""
    out = Path(HydraConfig.get().runtime.output_dir)
    try:
        run_cfg = run_config(cfg)
        locks.enter_context(rd.locked(out))
    except (ConfigError, rd.RunDirError) as err:
        job.refused(err)
        return {}
    started = job.start_job(run_cfg, rd.RunDir(out), True, meta)
    if not isinstance(started, RunConfig):
        return started
    sweep_dir = str(HydraConfig.get().sweep.dir)
    found.append(_Member(started, rd.RunDir(out), sweep_dir, job.trial_reporter()))
    return {}


def _train(members: list[_Member]) -> tuple[list[dict[str, Any]], int | None]:
    """Train a group's members in lockstep; each one's summary, and the exit status of an
    interrupted group (None when it completed, or the scheduler stopped it)."""
    from rllab3.runner import GroupRunner

    runners = [job.make_runner(m.run_cfg, m.rundir, m.sweep_dir, m.reporter) for m in members]
    group = ALGORITHMS[members[0].run_cfg.algo.name].make_group([r.learner for r in runners])
    resumes = [m.run_cfg.resume for m in members]
    for line in group.align_checkpoints([m.rundir for m in members], resumes):
        print(f"rllab3: {line}", flush=True)
    extra = job.scheduler_signals()
    group_runner = GroupRunner(runners, group.learn)
    outcomes = group_runner.execute(extra)
    results, exit_status = [], None
    for member, outcome in zip(members, outcomes, strict=True):
        summary, status = job.job_result(
            outcome, group_runner.stop.signum, member.rundir.path, True, member.sweep_dir
        )
        results.append(summary)
        if status is not None and not extra:
            exit_status = status
    return results, exit_status
