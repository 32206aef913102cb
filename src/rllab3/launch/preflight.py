"""Pre-flight: every job of a command composed and validated before Hydra starts (Hydra writes
``.hydra/`` and ``multirun.yaml`` before a job runs), and what each would do with its directory
decided, so a bad value or a refused directory is one line, exit status 2, nothing written.

A sweep's jobs that differ only in their seed share one setting: its first job is composed and
validated, the others get the seed's own check (its schema field) and their directory's, so a
sweep over many seeds costs one validation per setting.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3.config import ConfigError, RunConfig, to_container
from rllab3.launch import compose, plan, presets
from rllab3.launch.groups import SEED_KEY, seed_apart, seed_only, task_overrides
from rllab3.registry import ALGORITHMS, validate
from rllab3.threads import export_for_workers, pin_threads

PROGRESS_AFTER_S = 3.0  # pre-flight that takes longer says what it is doing
# hydra/launcher option -> the plugin's check of its keys (before anything is launched)
LAUNCHER_CHECKS = {
    "vectorized": "hydra_plugins.rllab3_launcher.vectorized_launcher.check_keys",
    "slurm": "hydra_plugins.rllab3_launcher.slurm_launcher.check_keys",
    "submitit_slurm": "hydra_plugins.rllab3_launcher.slurm_launcher.check_keys",
}


@dataclass
class Checked:
    """A validated job: its composed config and validated setting (a seed-only sibling shares
    its setting's first job's), the seed that replaces the setting's, its directory's name."""

    cfg: DictConfig
    setting: RunConfig
    task: tuple[str, ...]  # its overrides as Hydra hands them to the launcher
    seed: int | None = None
    sweep_dir: str | None = None  # a seed-only sibling's directory, sweep_dir/dirname
    dirname: str = ""

    @property
    def run_cfg(self) -> RunConfig:
        if self.seed is None:
            return self.setting
        return dataclasses.replace(self.setting, seed=self.seed)


@dataclass
class Preflight:
    """What pre-flight found: a single run's directory plan (None in a sweep), the jobs, and a
    fresh single run's learner with its model built (the one that trains)."""

    plan: plan.JobPlan | None
    jobs: list[Checked]
    learner: Any = None

    def validated(self, cfg: DictConfig) -> tuple[RunConfig | None, Any]:
        """The validated config of the job Hydra composed as ``cfg`` (with the learner of a
        single run), if pre-flight validated the same values; else (None, None)."""
        from hydra.core.hydra_config import HydraConfig
        from omegaconf.errors import OmegaConfBaseException

        task = tuple(str(o) for o in HydraConfig.get().overrides.task)
        job = next((j for j in self.jobs if j.task == task), None)
        if job is None:
            return None, None
        try:
            composed = OmegaConf.to_container(_without_hydra(cfg), resolve=True)
            checked = OmegaConf.to_container(_without_hydra(job.cfg), resolve=True)
        except OmegaConfBaseException:
            return None, None
        if job.seed is not None:
            checked[SEED_KEY] = job.seed
        if composed != checked:
            return None, None
        learner, self.learner = self.learner, None  # used once
        return job.run_cfg, learner  # the learner holds this same config


def _without_hydra(cfg: DictConfig) -> DictConfig:
    return OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])


def prevalidate(argv: list[str]) -> Preflight | None:
    """Compose and validate every job, and check what each would do with its directory; raise
    ConfigError on the first bad one. None: ``argv`` asks Hydra for something else (help)."""
    from hydra import initialize_config_dir
    from hydra.core.utils import setup_globals
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if compose.passes_through(argv):
        return None
    setup_globals()  # the ${now:...} resolver of the output directories
    multirun = compose.is_multirun(argv)
    out_key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    try:
        with initialize_config_dir(str(compose.conf_dir()), version_base="1.3", job_name="rllab3"):
            jobs, controller = compose.plan_jobs(argv)
            checked = _validate_jobs(jobs, out_key if multirun else None)
            single = None if multirun else _check_single(checked[0], jobs[0], out_key)
            if single is None or single.action is not plan.Action.skip:
                _check_tracker_dirs(checked)
    except (HydraException, OmegaConfBaseException) as err:  # e.g. a sweep override's syntax
        raise ConfigError("", compose.one_line(err)) from None
    if controller is not None:
        _check_sweep(controller, checked)
    fresh = single is not None and single.action is plan.Action.run
    return Preflight(single, checked, _constructed(checked[0].run_cfg) if fresh else None)


def _constructed(run_cfg: RunConfig) -> Any:
    """A fresh single run's learner with its model built, where building is the last check
    (SB3's constructor); None for a learner that has nothing to build ahead."""
    entry = ALGORITHMS[run_cfg.algo.name]
    if entry.build_check is None:
        return None
    pin_threads(run_cfg.threads)  # the model is built as the job would build it
    learner = entry.make_learner(run_cfg)
    learner.construct()
    return learner


def _check_single(job: Checked, overrides: list[str], out_key: str) -> plan.JobPlan | None:
    """A single run's directory: its own checks first (a refused run must not touch it)."""
    out = OmegaConf.select(job.cfg, out_key, throw_on_resolution_failure=False)
    if out is None:
        return None
    single = plan.check_run_dir(Path(str(out)), job.run_cfg, overrides)
    if single.action is not plan.Action.skip:
        check_writable(Path(str(out)), out_key)
    return single


def _check_tracker_dirs(checked: list[Checked]) -> None:
    """Trackers never write elsewhere than where they can: every setting's local stores."""
    from rllab3.tracking import local_dirs

    dirs: set[tuple[str, Path]] = set()
    for job in {id(c.setting): c for c in checked}.values():  # once per setting
        dirs.update(local_dirs(job.setting.logger))
    for key, path in sorted(dirs):
        check_writable(path, key)


class _Progress:
    """Pre-flight's line when it takes a while: the first after a few seconds, then one every
    ten times as long."""

    def __init__(self, n_jobs: int, n_settings: int) -> None:
        self.n_jobs, self.n_settings = n_jobs, n_settings
        self.next_line, self.shown = time.monotonic() + PROGRESS_AFTER_S, False

    def tick(self, n: int) -> None:
        if time.monotonic() <= self.next_line:
            return
        line = (
            f"checked {n} of {self.n_jobs} jobs"
            if self.shown
            else f"checking {self.n_jobs} jobs ({self.n_settings} distinct settings)"
        )
        print(f"rllab3: {line} ...", file=sys.stderr, flush=True)
        self.next_line, self.shown = time.monotonic() + 10 * PROGRESS_AFTER_S, True


def _validate_jobs(jobs: list[list[str]], out_key: str | None) -> list[Checked]:
    """Every job validated: one full validation per setting."""
    seed_field = next(f for f in dataclasses.fields(RunConfig) if f.name == SEED_KEY)
    seed_ok, _ = seed_field.metadata["check"]
    settings: dict[tuple[Any, ...], tuple[Checked, str | None] | None] = {}
    apart = [seed_apart(overrides) for overrides in jobs]
    progress = _Progress(len(jobs), len({key for key, _ in apart}))
    checked: list[Checked] = []
    writable: set[str] = set()
    noticed: set[str] = set()
    for n, (overrides, (key, seed)) in enumerate(zip(jobs, apart, strict=True)):
        progress.tick(n)
        first = settings.get(key)
        if first is not None and seed is not None and seed_ok(seed):
            job, out = first
            task = task_overrides(overrides)
            named = "" if out is None else compose.job_dirname(task)
            checked.append(Checked(job.cfg, job.setting, task, seed, out, named))
            continue
        cfg = compose.compose_job(overrides)
        compose.check_env_choice(cfg, overrides)
        job = Checked(cfg, validate(cfg), tuple(str(o) for o in cfg.hydra.overrides.task))
        checked.append(job)
        for line in presets.lab_notices(cfg, job.setting, compose.conf_dir()):
            if line not in noticed:  # once per command
                noticed.add(line)
                print(f"rllab3: {line}", file=sys.stderr, flush=True)
        out = None
        if out_key is not None:  # a sweep's setting: what its jobs' constructors will say
            ALGORITHMS[job.setting.algo.name].check_build(job.setting)
            out = OmegaConf.select(cfg, out_key, throw_on_resolution_failure=False)
            out = None if out is None else str(out)
            if out is not None and out not in writable:
                check_writable(Path(out), out_key)
                writable.add(out)
        if key not in settings:  # seed-only siblings may follow this job's validation
            alike = seed is not None and job.task == task_overrides(overrides)
            settings[key] = (job, out) if alike and seed_only(cfg, out_key) else None
    return checked


def check_writable(path: Path, key: str) -> None:
    """The output directory can be created and written (checked on its nearest ancestor)."""
    problem = rd.path_problem(path)
    if problem:
        raise ConfigError(key, f"cannot create {problem}")
    probe = path.absolute()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(key, f"cannot create {path}: {probe} is not a directory")
    try:
        rd.probe_writable(probe)
    except OSError as err:
        raise ConfigError(
            key, f"cannot create {path}: {probe} is not writable ({err.strerror})"
        ) from None


def _check_sweep(controller: DictConfig, jobs: list[Checked]) -> None:
    """Before a sweep starts: its launcher's keys, and no job over another config's results."""
    from hydra.utils import get_method

    threads = {job.setting.threads for job in jobs}
    if len(threads) == 1:
        export_for_workers(threads.pop())
    choices = OmegaConf.select(controller, "hydra.runtime.choices", default={})
    launcher = choices.get("hydra/launcher")
    if launcher in LAUNCHER_CHECKS:
        get_method(LAUNCHER_CHECKS[launcher])(controller.hydra.launcher, [j.setting for j in jobs])
    composed = {id(job.cfg): job.cfg for job in jobs}.values()  # seed-only siblings share one
    late = {cfg.hydra.runtime.choices.get("hydra/launcher") for cfg in composed} - {launcher}
    if late:
        print(
            f"rllab3: warning: a swept config selects hydra/launcher={sorted(map(str, late))[0]}, "
            f"but the sweep is launched by hydra/launcher={launcher} (Hydra picks the launcher "
            "before composing the jobs); put hydra/launcher=... on the command line",
            file=sys.stderr,
            flush=True,
        )
    if not compose.is_tuning(controller):  # a study's trial directories are its own
        _check_job_dirs(jobs)


def _check_job_dirs(jobs: list[Checked]) -> None:
    """Refuse a sweep into job directories that are locked or hold another config's run."""
    from omegaconf.errors import OmegaConfBaseException

    refused: list[tuple[Path, plan.JobPlan]] = []
    listed: dict[str, set[str]] = {}  # a sweep directory's entries, listed once
    for job in jobs:
        if job.sweep_dir is not None:  # a seed-only sibling: only an existing directory counts
            if job.sweep_dir not in listed:
                listed[job.sweep_dir] = _entries(job.sweep_dir)
            if job.dirname not in listed[job.sweep_dir]:
                continue
            path = Path(job.sweep_dir) / job.dirname
        else:
            try:
                path = Path(str(job.cfg.hydra.sweep.dir)) / str(job.cfg.hydra.sweep.subdir)
            except OmegaConfBaseException:
                return  # a job dir only the job can name (${hydra.job.num}): it checks itself
        holder = rd.lock_holder(path)
        if holder is not None:
            raise ConfigError("hydra.sweep.dir", rd.busy_message(path, holder))
        run = rd.RunDir(path)
        if not run.holds_data():  # (as plan_job's first answer, without building the config)
            continue
        job_plan = plan.plan_job(run, to_container(job.run_cfg), job.run_cfg.overwrite)
        if job_plan.action is plan.Action.refuse:
            refused.append((path, job_plan))
    if refused:
        raise ConfigError("", plan.refusal([p for p, _ in refused], refused[0][1]))


def _entries(folder: str) -> set[str]:
    try:
        return set(os.listdir(folder))
    except OSError:  # none yet (a new sweep), or unreadable: each job's own check decides
        return set()


def skip_second_composition(validated: set[tuple[str, ...]]) -> None:
    """Hydra's sweepers compose every job of a batch again before launching it
    (``Sweeper.validate_batch_is_legal``, "can be a bit slow for large jobs"): 0.1 s a job, hours
    for 10^5 seeds. A batch whose every job pre-flight ``validated`` is not composed again; any
    other batch is, as Hydra does."""
    from hydra.plugins.sweeper import Sweeper

    hydras = getattr(Sweeper.validate_batch_is_legal, "hydras", Sweeper.validate_batch_is_legal)

    def validate_batch_is_legal(self: Sweeper, batch: Any) -> None:
        if not all(tuple(job) in validated for job in batch):
            hydras(self, batch)

    validate_batch_is_legal.hydras = hydras  # type: ignore[attr-defined]
    Sweeper.validate_batch_is_legal = validate_batch_is_legal  # type: ignore[method-assign]
