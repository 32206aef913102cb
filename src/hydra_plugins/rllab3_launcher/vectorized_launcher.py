"""``hydra/launcher=vectorized``: a sweep's seeds of one config train together in one process.

The launcher groups a sweep's jobs whose validated configs differ only in ``seed`` (for an
algorithm with a group learner in rllab3's registry: REINFORCE) and trains each group in one
process (:func:`rllab3.launch.groups.run_group`: every seed still writes its own complete run
directory). Other jobs run one per process, as with the joblib launcher. ``n_jobs`` processes
run at a time (joblib's loky workers; -1: every core, as joblib counts them); ``max_group``
bounds a group's size (null: the grouped jobs spread evenly over the processes).

    python -m rllab3 -m baseline=none,constant,normalized,value 'seed=range(0,20)' \\
        hydra/launcher=vectorized
"""

# No ``from __future__ import annotations``: Hydra executes plugin modules before they are in
# sys.modules, where dataclasses look string annotations up.
import contextlib
import logging
import math
import os
import signal
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import (
    JobReturn,
    JobStatus,
    configure_log,
    filter_overrides,
    run_job,
    setup_globals,
)
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, open_dict

log = logging.getLogger(__name__)


MIN_PART = 8  # null max_group: seeds in a group part at least (a group's per-round cost is shared)
# null max_group: seeds in a group part at most. A group sets up each seed's run before its
# first round (about 0.2 s a seed), so a part of 50000 seeds would train its first episode
# hours after the sweep started; the per-round savings of a group level off well below 64.
MAX_PART = 64


@dataclass
class VectorizedLauncherConf:
    _target_: str = "hydra_plugins.rllab3_launcher.vectorized_launcher.VectorizedLauncher"
    n_jobs: int = -1  # processes at a time; -1: every core (joblib's count)
    max_group: Optional[int] = None  # noqa: UP045 (see the import note)


ConfigStore.instance().store(
    group="hydra/launcher", name="vectorized", node=VectorizedLauncherConf, provider="rllab3"
)


def check_keys(launcher: DictConfig, jobs: Sequence[Any]) -> None:
    """This launcher's keys, checked by rllab3's pre-flight before its processes start."""
    from rllab3.config import ConfigError

    max_group, n_jobs = launcher.get("max_group"), launcher.get("n_jobs")
    if max_group is not None and (not isinstance(max_group, int) or max_group < 1):
        raise ConfigError(
            "hydra.launcher.max_group", f"got {max_group!r}; expected an integer >= 1 or null"
        )
    if not isinstance(n_jobs, int) or n_jobs == 0:
        raise ConfigError(
            "hydra.launcher.n_jobs",
            f"got {n_jobs!r}; expected processes at a time (>= 1, or -1 for every core)",
        )


def _job_config(
    hydra_context: HydraContext, config: DictConfig, idx: int, overrides: Sequence[str]
) -> DictConfig:
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    return sweep_config


def _execute(
    unit: list[tuple[int, Sequence[str]]],
    grouped: bool,
    hydra_context: HydraContext,
    config: DictConfig,
    task_function: TaskFunction,
    singleton_state: dict[Any, Any],
) -> list[JobReturn]:
    """In a worker: one job as Hydra's joblib launcher runs it, or a group of seeds."""
    setup_globals()
    Singleton.set_state(singleton_state)
    configs = [_job_config(hydra_context, config, idx, overrides) for idx, overrides in unit]
    if not grouped:
        HydraConfig.instance().set_config(configs[0])
        try:
            ret = run_job(
                hydra_context=hydra_context,
                config=configs[0],
                task_function=task_function,
                job_dir_key="hydra.sweep.dir",
                job_subdir_key="hydra.sweep.subdir",
            )
        except SystemExit as stop:  # an interrupted job (128 + signal): the launcher exits so,
            ret = JobReturn(status=JobStatus.COMPLETED)  # once the other jobs have returned
            ret.rllab3_exit_status = stop.code
        return [ret]
    from rllab3.launch.groups import run_group

    return run_group(hydra_context, configs)


def plan_units(
    keys: list[str | None], n_workers: int, max_group: int | None
) -> list[tuple[list[int], bool]]:
    """Job indices per unit of work, and whether the unit is a group: jobs with the same key
    form a group, split into even parts of at most ``max_group`` seeds (None: each group in
    ``n_workers`` parts, but none smaller than ``MIN_PART`` seeds nor larger than
    ``MAX_PART``, so a sweep of groups that
    cost differently, e.g. the value baseline's, still keeps every process busy until the end);
    a None key runs alone. Units start in the sweep's order (of
    their first job), so an experiment that lists its longest jobs first keeps them first."""
    groups: dict[str, list[int]] = {}
    alone: list[int] = []
    for i, key in enumerate(keys):
        (alone if key is None else groups.setdefault(key, [])).append(i)
    units: list[tuple[list[int], bool]] = []
    for members in groups.values():
        bound = max_group
        if bound is None:  # every group spread over the processes, parts of >= MIN_PART seeds
            bound = min(MAX_PART, max(MIN_PART, math.ceil(len(members) / max(1, n_workers))))
        n_parts = math.ceil(len(members) / bound)
        size = math.ceil(len(members) / n_parts)  # even parts: 20 seeds, at most 8 -> 7, 7, 6
        units += [(members[i : i + size], True) for i in range(0, len(members), size)]
    units += [([i], False) for i in alone]
    return sorted(units, key=lambda unit: unit[0][0])


def _workers() -> list[int]:
    """This process's loky workers (Linux: /proc), not joblib's resource tracker."""
    pids = []
    for children in Path("/proc/self/task").glob("*/children"):
        for pid in children.read_text().split():
            try:
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"popen_loky" in cmdline:
                pids.append(int(pid))
    return pids


class _StopRelay:
    """While the workers run: SIGTERM is passed on to them, SIGINT (a terminal sends it to
    every worker already) is not; either way this process waits for the workers, which
    checkpoint and return. A second signal stops this process at once."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def handler(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        if signum == signal.SIGTERM:
            for pid in _workers():
                with contextlib.suppress(ProcessLookupError):  # it has just ended
                    os.kill(pid, signal.SIGTERM)
        print(
            f"rllab3: {signal.Signals(signum).name} received: every job checkpoints and "
            "stops; waiting for them...",
            file=sys.stderr,
            flush=True,
        )


class VectorizedLauncher(Launcher):
    def __init__(self, n_jobs: int = -1, max_group: int | None = None) -> None:
        if max_group is not None and max_group < 1:
            raise ValueError(f"hydra.launcher.max_group must be >= 1 or null, got {max_group}")
        self.n_jobs, self.max_group = n_jobs, max_group
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config, self.task_function, self.hydra_context = config, task_function, hydra_context

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        from joblib import Parallel, delayed, effective_n_jobs

        from rllab3.launch.groups import group_keys

        assert self.config is not None and self.hydra_context is not None
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        hydra_context, config = self.hydra_context, self.config
        keys = group_keys(
            [list(o) for o in job_overrides],
            lambda i: _job_config(hydra_context, config, initial_job_idx + i, job_overrides[i]),
        )
        n_workers = effective_n_jobs(self.n_jobs)
        units = plan_units(keys, n_workers, self.max_group)
        log.info(
            f"Vectorized launcher: {len(job_overrides)} jobs in {len(units)} processes "
            f"({sum(g for _, g in units)} groups), {n_workers} at a time"
        )
        for members, grouped in units:
            shown = [" ".join(filter_overrides(job_overrides[i])) for i in members]
            log.info(f"\t{'group' if grouped else 'job'} of {len(members)}: {shown[0]}, ...")
        state = Singleton.get_state()
        relay = _StopRelay()
        previous = {s: signal.signal(s, relay.handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            results = Parallel(n_jobs=self.n_jobs, backend="loky")(
                delayed(_execute)(
                    [(initial_job_idx + i, job_overrides[i]) for i in members],
                    grouped,
                    self.hydra_context,
                    self.config,
                    self.task_function,
                    state,
                )
                for members, grouped in units
            )
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
        returns: list[JobReturn | None] = [None] * len(job_overrides)
        for (members, _), rets in zip(units, results, strict=True):
            for i, ret in zip(members, rets, strict=True):
                returns[i] = ret
        statuses = [getattr(r, "rllab3_exit_status", None) for r in returns]
        status = next((s for s in statuses if s is not None), None)
        if status is None and relay.signum is not None:
            status = 128 + relay.signum
        if status is not None:  # interrupted jobs: as a single run, exit 128 + the signal
            sys.exit(status)
        return returns
