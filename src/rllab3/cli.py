"""The entrypoint: ``python -m rllab3 [group=option ...] [key=value ...] [-m]``.

1. Every job's config is composed and validated *before* Hydra starts (all jobs of a sweep
   included), and what it would do with its directory is decided (:func:`rllab3.sweep.plan_run`,
   :func:`rllab3.sweep.plan_job`), so a bad value or a refused directory is one line on stderr,
   exit status 2, and nothing written (Hydra writes ``.hydra/`` before :func:`run` is called).
2. Hydra composes the run; :func:`run` validates it into typed dataclasses, takes the run
   directory's lock for the whole run (:func:`rllab3.rundir.locked`), prepares the directory
   and hands the learner that ``algo.name`` names in the registry (:mod:`rllab3.registry`)
   to the Runner (:mod:`rllab3.runner`).
3. The Runner trains, tests and writes the summary, whatever happens: ``completed``,
   ``interrupted`` (SIGINT/SIGTERM: checkpoint, then exit 130/143) or ``failed`` (the
   message in ``summary.json``, the traceback in ``error.log``); this module prints the
   result and sets the exit status.

In a sweep (``-m``) a job first looks at its directory (skip, resume, or start: see
:mod:`rllab3.sweep`), a failed job is recorded and the sweep goes on, and the last line counts
the failures. A tuning sweep (``hydra/sweeper=optuna``, :mod:`rllab3.tuning`) checks its
sweeper keys and a job for every option of its search space the same way before its study
starts; its jobs report to their trial and may end ``pruned``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import shlex
import signal
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3 import sweep
from rllab3.checkpoint import CheckpointError
from rllab3.config import ConfigError, RunConfig, to_container
from rllab3.extras import PLUGIN_OPTIONS, needs_extra
from rllab3.messages import shorten_words, shown
from rllab3.registry import ALGORITHMS, load_run_config, validate

# Hydra flags after which argv is not a list of overrides (or that only print something).
_PASSTHROUGH_FLAGS = {
    "--help",
    "-h",
    "--hydra-help",
    "--version",
    "--cfg",
    "-c",
    "--info",
    "-i",
    "--shell-completion",
    "-sc",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--package",
    "-p",
    "--experimental-rerun",
}
EXIT_BAD_CONFIG = 2
EXIT_FAILED = 1
SWEPT_KEYS_ENV = "RLLAB3_SWEPT_KEYS"  # set by main() for the sweep's jobs (inherited by workers)
_NEVER_IN_DIRNAME = ("hydra", "experiment", "progress")  # unless swept
_THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def job_dirname(task_overrides: Any) -> str:
    """A sweep job's directory name from its swept keys: ``baseline=none,seed=3``.

    Used as ``hydra.sweep.subdir``. Only the keys that vary across the sweep name the folder
    (the fixed ones are in every job's config.yaml anyway); without that knowledge (a sweep
    not started through ``rllab3.cli.main``) every override except Hydra's own names it.
    """
    swept = [k for k in os.environ.get(SWEPT_KEYS_ENV, "").split(",") if k]
    parts = []
    for item in task_overrides:
        key = str(item).split("=", 1)[0].lstrip("+~")
        if key in swept or (not swept and key.split(".")[0].split("/")[0] not in _NEVER_IN_DIRNAME):
            parts.append(str(item).lstrip("+~").replace("/", "_"))
    return ",".join(parts) or "job"


def experiment_dirname(name: Any) -> str:
    """A sweep directory's experiment part (``hydra.sweep.dir``): ``experiment_name``, or
    ``adhoc`` while it is null."""
    return "adhoc" if name is None else str(name)


if not OmegaConf.has_resolver("rllab3_job_dirname"):
    OmegaConf.register_new_resolver("rllab3_job_dirname", job_dirname)
if not OmegaConf.has_resolver("rllab3_experiment"):
    OmegaConf.register_new_resolver("rllab3_experiment", experiment_dirname)


def conf_dir() -> Path:
    """``rllab3/conf`` inside an installed wheel, else the checkout's top-level ``conf/``."""
    packaged = Path(__file__).resolve().parent / "conf"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "conf"


def error_exit(message: str, status: int = EXIT_BAD_CONFIG) -> None:
    print(f"rllab3: error: {shorten_words(message)}", file=sys.stderr, flush=True)
    sys.exit(status)


# ----------------------------------------------------------------------------- pre-validation
def job_overrides(argv: list[str]) -> list[list[str]] | None:
    """The override list of every job ``argv`` would launch (None: leave it to Hydra)."""
    planned = _plan_jobs(argv)
    return None if planned is None else planned[0]


def _plan_jobs(argv: list[str]) -> tuple[list[list[str]], DictConfig | None] | None:
    """Every job's overrides, and (sweeps) the config the launching process composes."""
    from hydra import initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if any(a.split("=")[0] in _PASSTHROUGH_FLAGS for a in argv):
        return None
    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = [a for a in argv if not a.startswith("-")]
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
        if not multirun:
            return [overrides], None
        parser = OverridesParser.create()
        parsed = parser.parse_overrides(overrides)
        fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
        base = compose_job(fixed)
        params = OmegaConf.select(base, "hydra.sweeper.params") or {}
        # As Hydra's BasicSweeper: the config's sweeper.params first, the command line after.
        from_config = [f"{k}={v}" for k, v in params.items()]
        if is_tuning(base):
            return _tuning_jobs(base, [*from_config, *overrides]), base
        all_overrides = parser.parse_overrides(from_config) + parsed
        swept = [o.get_key_element().lstrip("+~") for o in all_overrides if o.is_sweep_override()]
        os.environ[SWEPT_KEYS_ENV] = ",".join(swept)
        batches = BasicSweeper.split_arguments(all_overrides, max_batch_size=None)
        return [list(job) for batch in batches for job in batch], base


def is_tuning(controller: DictConfig | None) -> bool:
    """The sweep is an Optuna study (``hydra/sweeper=optuna``, rllab3's sweeper plugin)."""
    choices = OmegaConf.select(controller, "hydra.runtime.choices", default=None) or {}
    return choices.get("hydra/sweeper") == "optuna"


def _tuning_jobs(controller: DictConfig, lines: list[str]) -> list[list[str]]:
    """A study's sweeper keys and search space checked; the jobs that between them compose
    every option of the space (:func:`rllab3.tuning.space.probe_jobs`), to validate."""
    from rllab3.tuning.settings import check_settings, check_space_keys
    from rllab3.tuning.space import parse_space, probe_jobs

    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError("hydra/sweeper", needs_extra("optuna (Optuna 5)", "tune")) from None
    settings = OmegaConf.to_container(controller.hydra.sweeper)
    check_settings(settings)
    space = parse_space(lines)
    fixed = [line.split("=", 1)[0].lstrip("+~") for line in space.fixed]
    check_space_keys([p.key for p in space.params] + fixed)
    if settings["sampler"] == "grid":
        space.grid()
    return probe_jobs(space, settings["seeds"][0])


def prevalidate(argv: list[str]) -> sweep.JobPlan | None:
    """Compose and validate every job, and check what each would do with its directory;
    raise ConfigError on the first bad one. A single run's plan is returned (None: no check).

    A sweep's jobs that differ only in their seed (:data:`SEED_KEY`) share one setting: its
    first job is composed and validated, the others get the seed's own check (its schema field)
    and their directory's; so a sweep over many seeds costs one validation per setting."""
    from hydra import initialize_config_dir
    from hydra.core.utils import setup_globals
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from rllab3.tracking import local_dirs

    setup_globals()  # the ${now:...} resolver of the output directories
    try:
        planned = _plan_jobs(argv)
        if planned is None:
            return None
        jobs, controller = planned
        sweeping = controller is not None  # the jobs' hydra node names their directories
        multirun = any(a in ("-m", "--multirun") for a in argv)
        out_key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
        tracker_dirs: set[tuple[str, Path]] = set()
        with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
            checked = _validate_jobs(jobs, out_key if multirun else None)
            out = OmegaConf.select(checked[0].cfg, out_key, throw_on_resolution_failure=False)
            for job in {id(c.setting): c for c in checked}.values():  # once per setting
                tracker_dirs.update(local_dirs(job.setting.logger))
            if multirun or out is None:
                plan = None
            else:  # the directory's own checks first: a refused run must not touch it
                plan = _check_run_dir(Path(str(out)), checked[0].run_cfg, jobs[0])
                if plan.action is not sweep.Action.skip:
                    check_writable(Path(str(out)), out_key)
            if plan is None or plan.action is not sweep.Action.skip:
                for key, path in sorted(tracker_dirs):  # trackers never write elsewhere
                    check_writable(path, key)
    except (HydraException, OmegaConfBaseException) as err:  # e.g. a sweep override's syntax
        raise ConfigError("", _one_line(err)) from None
    if sweeping:
        _check_sweep(controller, checked)
        for job in checked:
            GROUP_KEYS[job.task] = job.group_key
    return plan


# What the jobs of a vectorized group differ in (group_key), and so what pre-validation checks
# per job by its own schema field (an integer in range) rather than by a whole validation.
SEED_KEY = "seed"
# Hydra's parser reads these as the int itself; longer ones go through the full validation,
# whose error names them (Python converts at most 4300 digits)
_PLAIN_INT = re.compile(r"0|[1-9][0-9]{0,99}")
_SEED_INTERPOLATION = re.compile(r"\$\{[^}]*\bseed\b")  # (eval.seed too: erring on the safe side)
_DEFAULT_SUBDIR = "${rllab3_job_dirname:${hydra.overrides.task}}"  # conf/config.yaml
PROGRESS_AFTER_S = 3.0  # pre-validation that takes longer says what it is doing


@dataclass
class _Checked:
    """A validated job: its composed config and validated setting (a seed-only sibling shares
    its setting's first job's), the seed that replaces the setting's, its directory's name."""

    cfg: DictConfig
    setting: RunConfig
    group_key: str | None
    task: tuple[str, ...]  # its overrides as Hydra hands them to the launcher
    seed: int | None = None
    sweep_dir: str | None = None  # a seed-only sibling's directory, sweep_dir/dirname
    dirname: str = ""

    @property
    def run_cfg(self) -> RunConfig:
        if self.seed is None:
            return self.setting
        return dataclasses.replace(self.setting, seed=self.seed)


def _seed_apart(overrides: list[str]) -> tuple[tuple[Any, ...], int | None]:
    """A job's overrides without its plain ``seed=<int>`` (the setting's key), and that seed."""
    found = [i for i, o in enumerate(overrides) if o.partition("=")[0] == SEED_KEY]
    if len(found) != 1 or not _PLAIN_INT.fullmatch(overrides[found[0]].partition("=")[2]):
        return tuple(overrides), None
    i = found[0]
    return (*overrides[:i], i, *overrides[i + 1 :]), int(overrides[i].partition("=")[2])


def _task_overrides(overrides: list[str]) -> tuple[str, ...]:
    """A job's overrides without Hydra's own (``hydra.overrides.task``: what the launcher gets;
    Hydra's ``Override.is_hydra_override`` on the key)."""

    def hydras(override: str) -> bool:
        return override.split("=", 1)[0].lstrip("+~").split("@")[0].startswith(("hydra.", "hydra/"))

    return tuple(o for o in overrides if not hydras(o))


def _seed_only(cfg: DictConfig, out_key: str | None) -> bool:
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


def _validate_jobs(jobs: list[list[str]], out_key: str | None) -> list[_Checked]:
    """Every job validated (:func:`prevalidate`): one full validation per setting."""
    import time

    seed_field = next(f for f in dataclasses.fields(RunConfig) if f.name == SEED_KEY)
    seed_ok, _ = seed_field.metadata["check"]
    settings: dict[tuple[Any, ...], tuple[_Checked, str | None] | None] = {}
    apart = [_seed_apart(overrides) for overrides in jobs]
    n_settings = len({key for key, _ in apart})
    next_line, shown = time.monotonic() + PROGRESS_AFTER_S, False
    checked: list[_Checked] = []
    writable: set[str] = set()
    for n, (overrides, (key, seed)) in enumerate(zip(jobs, apart, strict=True)):
        if time.monotonic() > next_line:  # the first line, then one every 10 times as long
            line = (
                f"checked {n} of {len(jobs)} jobs"
                if shown
                else f"checking {len(jobs)} jobs ({n_settings} distinct settings)"
            )
            print(f"rllab3: {line} ...", file=sys.stderr, flush=True)
            next_line, shown = time.monotonic() + 10 * PROGRESS_AFTER_S, True
        first = settings.get(key)
        if first is not None and seed is not None and seed_ok(seed):
            job, out = first
            task = _task_overrides(overrides)
            named = "" if out is None else job_dirname(task)
            checked.append(_Checked(job.cfg, job.setting, job.group_key, task, seed, out, named))
            continue
        cfg = compose_job(overrides)
        run_cfg = validate(cfg)
        task = tuple(str(o) for o in cfg.hydra.overrides.task)
        job = _Checked(cfg, run_cfg, group_key(run_cfg), task)
        checked.append(job)
        out = None
        if out_key is not None:
            out = OmegaConf.select(cfg, out_key, throw_on_resolution_failure=False)
            out = None if out is None else str(out)
            if out is not None and out not in writable:
                check_writable(Path(out), out_key)
                writable.add(out)
        if key not in settings:  # seed-only siblings may follow this job's validation
            alike = seed is not None and task == _task_overrides(overrides)
            settings[key] = (job, out) if alike and _seed_only(cfg, out_key) else None
    return checked


def _check_run_dir(out: Path, run_cfg: RunConfig, overrides: list[str]) -> sweep.JobPlan:
    """Before Hydra writes into ``out``: refuse what :func:`sweep.plan_run` refuses, a locked
    directory, and (``resume=true``) overrides that would change the run."""
    problem = rd.path_problem(out)
    if problem:
        raise ConfigError("hydra.run.dir", f"cannot use {problem}")
    rundir = rd.RunDir(out)
    holder = rd.lock_holder(out)
    if holder is not None:
        raise ConfigError("hydra.run.dir", rd.busy_message(out, holder))
    plan = sweep.plan_run(rundir, run_cfg.resume, run_cfg.overwrite)
    if plan.action is sweep.Action.refuse:
        raise ConfigError("", plan.reason)
    if run_cfg.resume and rundir.is_run() and plan.action is not sweep.Action.skip:
        try:
            started = to_container(load_run_config(out, trust=run_cfg.trust_pickles))
        except (ConfigError, OSError, ValueError) as err:
            raise ConfigError("", f"resume=true: cannot read {out / rd.CONFIG}: {err}") from None
        changed = _changed_by(overrides, to_container(run_cfg), started)
        if changed:
            given = to_container(run_cfg)
            shown = ", ".join(
                f"{k}={_at(given, k)} (the run has {_at(started, k)})" for k in changed
            )
            raise ConfigError(
                "",
                f"resume=true: {shown} would change the run in {out}; a resumed run keeps the "
                f"config it was started with ({rd.CONFIG}): drop the override, or start a new "
                "run in another hydra.run.dir",
            )
    return plan


def _changed_by(overrides: list[str], given: dict[str, Any], started: dict[str, Any]) -> list[str]:
    """Keys the command line sets (``overrides``, or the defaults a group choice brings) whose
    value differs from the run's config.yaml (``started``); ``sweep.NOT_COMPARED`` aside."""
    from hydra import compose
    from hydra.core.override_parser.overrides_parser import OverridesParser

    touched = set()
    for override in OverridesParser.create().parse_overrides(overrides):
        key = override.key_or_group.lstrip("+~")
        if key.split(".")[0].split("/")[0] != "hydra":
            touched.add(key.replace("/", "."))
    default = to_container(validate(compose("config", return_hydra_config=True)))
    touched.update(sweep.changed_keys(default, given))
    differ = sweep.changed_keys(sweep.comparable(started), sweep.comparable(given))

    def set_by_command(key: str) -> bool:
        return any(key == t or key.startswith(f"{t}.") or t.startswith(f"{key}.") for t in touched)

    return [k for k in differ if set_by_command(k)]


def _at(config: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(config, dict) or part not in config:
            return None
        config = config[part]
    return config


def compose_job(overrides: list[str]) -> DictConfig:
    """Hydra's compose (inside an initialised Hydra), its errors as one :class:`ConfigError`."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        return compose("config", overrides=overrides, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException, ValueError, OSError) as err:
        # ValueError: e.g. an integer of more digits than Python converts; OSError: a group
        # option whose name is too long for a file name
        raise _composition_error(err, overrides) from None


def _composition_error(err: Exception, overrides: list[str]) -> ConfigError:
    """Hydra's multi-line composition error as one line naming the key and what is allowed."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError

    if isinstance(err, ValueError) and "integer string conversion" in str(err):
        longest = max(overrides, key=len, default="")
        key, _, value = longest.partition("=")
        return ConfigError(
            key.lstrip("+~"), f"got an integer of {len(value)} digits, too long to be read"
        )
    if isinstance(err, MissingConfigException) and err.missing_cfg_file:
        group, _, option = err.missing_cfg_file.rpartition("/")
        if (group, option) in PLUGIN_OPTIONS:  # e.g. hydra/launcher=slurm builds on submitit's
            chosen = next((o for o in overrides if o.startswith(f"{group}=")), f"{group}={option}")
            return ConfigError(group, needs_extra(chosen, PLUGIN_OPTIONS[group, option]))
        options = err.options or GlobalHydra.instance().config_loader().get_group_options(group)
        return ConfigError(group, f"no option {option!r}; choose one of: {', '.join(options)}")
    cause = err.__cause__
    if isinstance(cause, ConfigAttributeError | ConfigKeyError) and cause.full_key:
        return _unknown_key_error(str(cause.full_key), overrides) or ConfigError("", _one_line(err))
    return _group_value_error(overrides) or ConfigError("", _one_line(err))


def _group_value_error(overrides: list[str]) -> ConfigError | None:
    """``env=3``: a config group given something that is not an option's name."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    loader = GlobalHydra.instance().config_loader()
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except (HydraException, ValueError):
        return None  # a syntax error: Hydra's own sentence says where
    for override in parsed:
        group = override.key_or_group.lstrip("+~")
        options = loader.get_group_options(group)
        value = override.value()
        if options and not isinstance(value, str | list):
            return ConfigError(group, f"got {shown(value)}; choose one of: {', '.join(options)}")
    return None


def _unknown_key_error(key: str, overrides: list[str]) -> ConfigError | None:
    """``algo.foo=1`` for a key the config lacks: what ``+algo.foo=1`` would say (the section's
    keys, from the schemas), or how to add it where the schema accepts it (e.g. policy_kwargs)."""
    from hydra import compose
    from hydra.errors import HydraException

    line = next((o for o in overrides if o.split("=", 1)[0] == key), None)
    if line is None:
        return None
    added = [f"+{o}" if o is line else o for o in overrides]
    try:
        validate(compose("config", overrides=added, return_hydra_config=True))
    except ConfigError as err:
        return err
    except HydraException:
        return None
    return ConfigError(key, f"not in the config yet; add it with +{line}")


def _one_line(err: Exception) -> str:
    """Hydra's message on one line, without its config search path listing."""
    text = str(err).split("\nConfig search path:")[0]
    lines = [part.strip() for part in text.splitlines() if part.strip()]
    sentences = [line if line[-1] in ".?!:" else f"{line}." for line in lines]
    override = getattr(err, "override", None)  # OverrideParseException: name what failed
    prefix = [f"cannot parse {override!r}:"] if isinstance(override, str) else []
    return shorten_words(" ".join(prefix + sentences)) or type(err).__name__


def _check_sweep(controller: DictConfig, jobs: list[_Checked]) -> None:
    """Before a sweep starts: refuse it over another config's results; prepare the workers."""
    from omegaconf.errors import OmegaConfBaseException

    # Workers (loky, submitit, sbatch) inherit the environment: BLAS/OpenMP read these when
    # torch is first imported there, before a job's own _pin_threads runs.
    threads = {job.setting.threads for job in jobs}
    if len(threads) == 1:
        os.environ.update(dict.fromkeys(_THREAD_ENV, str(threads.pop())))

    launcher = OmegaConf.select(controller, "hydra.runtime.choices", default={})
    launcher = launcher.get("hydra/launcher")
    if launcher == "vectorized":
        _check_vectorized(controller.hydra.launcher)
    if launcher in ("slurm", "submitit_slurm"):
        _check_slurm(controller.hydra.launcher, [job.setting for job in jobs])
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

    if is_tuning(controller):  # a study's trial directories are its own (plan_job in each job)
        return
    refused: list[tuple[Path, sweep.JobPlan]] = []
    listed: dict[str, set[str]] = {}  # a sweep directory's entries, listed once
    for job in jobs:
        if job.sweep_dir is not None:  # a seed-only sibling: only an existing directory counts
            names = listed.get(job.sweep_dir)
            if names is None:
                names = listed[job.sweep_dir] = _entries(job.sweep_dir)
            if job.dirname not in names:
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
        run_cfg = job.run_cfg
        plan = sweep.plan_job(run, to_container(run_cfg), run_cfg.overwrite)
        if plan.action is sweep.Action.refuse:
            refused.append((path, plan))
    if refused:
        raise ConfigError("", sweep.refusal([p for p, _ in refused], refused[0][1]))


def _entries(folder: str) -> set[str]:
    try:
        return set(os.listdir(folder))
    except OSError:  # none yet (a new sweep), or unreadable: each job's own check decides
        return set()


def _check_vectorized(launcher: DictConfig) -> None:
    """hydra/launcher=vectorized's own keys, before its processes start."""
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


# SLURM checks time limits every 30 s: the warning signal can come that much before
# signal_delay_s; a job then still needs time to start training (and handle the signal).
SLURM_CHECK_S, JOB_START_S = 30, 20


def _check_slurm(launcher: DictConfig, jobs: list[RunConfig]) -> None:
    """hydra/launcher=slurm's keys against the jobs, before anything is submitted: one array
    job asks for one ``cpus_per_task`` for all, and a warning signal must come after the start."""
    cpus = launcher.get("cpus_per_task")
    most = max(run_cfg.threads for run_cfg in jobs)
    if isinstance(cpus, int) and most > cpus:
        raise ConfigError(
            "hydra.launcher.cpus_per_task",
            f"is {cpus} for every job of the sweep (one SLURM job array), but a job has "
            f"threads={most}: set hydra.launcher.cpus_per_task={most}, or sweep threads in "
            "separate commands",
        )
    timeout, delay = launcher.get("timeout_min"), launcher.get("signal_delay_s")
    if isinstance(timeout, int) and isinstance(delay, int):
        latest = timeout * 60 - SLURM_CHECK_S - JOB_START_S
        if delay > latest:
            raise ConfigError(
                "hydra.launcher.signal_delay_s",
                f"got {delay} with timeout_min={timeout}: SLURM may send the signal up to "
                f"{SLURM_CHECK_S} s earlier than asked, before the job has started training; "
                f"use at most timeout_min*60 - {SLURM_CHECK_S + JOB_START_S} (here {latest})",
            )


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


def main() -> None:
    argv = sys.argv[1:]
    try:
        plan = prevalidate(argv)
    except ConfigError as err:
        error_exit(str(err))
    if plan is not None and plan.action is sweep.Action.skip:
        print(f"rllab3: {plan.reason}", file=sys.stderr, flush=True)
        return
    resuming = plan is not None and plan.action is sweep.Action.resume
    if resuming and not any(a.startswith("hydra.output_subdir=") for a in argv):
        # The run's .hydra/ records the composition that started it (which config.yaml is);
        # the resume command's own (the defaults) would replace it with a misleading one.
        sys.argv.append("hydra.output_subdir=null")
    _skip_hydras_second_composition()
    hydra_main()


def _skip_hydras_second_composition() -> None:
    """Hydra's basic sweeper composes every job of a batch again before launching it
    (``validate_batch_is_legal``, "can be a bit slow for large jobs"): 0.1 s a job, hours for
    10^5 seeds. A batch whose every job :func:`prevalidate` validated (its group key is known)
    is not composed a second time; any other batch is, as Hydra does."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    hydras = BasicSweeper.validate_batch_is_legal
    if getattr(hydras, "rllab3", False):
        return

    def validate_batch_is_legal(self: BasicSweeper, batch: Any) -> None:
        if not all(tuple(job) in GROUP_KEYS for job in batch):
            hydras(self, batch)

    validate_batch_is_legal.rllab3 = True  # type: ignore[attr-defined]
    BasicSweeper.validate_batch_is_legal = validate_batch_is_legal  # type: ignore[method-assign]


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
def hydra_main(cfg: DictConfig) -> Any:
    return run(cfg)


# ----------------------------------------------------------------------------- one run
def _discard_hydra_files(path: Path, had_files: bool) -> None:
    """Remove what Hydra itself created in a fresh directory of a run that never started."""
    if had_files:
        return
    hydra_dir, log = (path / name for name in rd.HYDRA_OWN)
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        (hydra_dir / name).unlink(missing_ok=True)
    log.unlink(missing_ok=True)
    for folder in (hydra_dir, path):
        with contextlib.suppress(OSError):  # only if nothing else is in it
            folder.rmdir()


def _pin_threads(threads: int) -> None:
    """One job, ``threads`` threads: torch, and the env vars children (BLAS, JAX) read."""
    for var in _THREAD_ENV:  # before torch's first import in this process (a fresh worker)
        os.environ[var] = str(threads)
    os.environ.setdefault(
        "XLA_FLAGS",
        f"--xla_cpu_multi_thread_eigen={str(threads > 1).lower()}"
        f" intra_op_parallelism_threads={threads}",
    )
    import torch

    torch.set_num_threads(threads)
    with contextlib.suppress(RuntimeError):  # only settable before the first parallel work
        torch.set_num_interop_threads(threads)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Validate, take the run directory's lock, prepare it, train, write the summary."""
    out = Path(HydraConfig.get().runtime.output_dir)
    had_files = rd.RunDir(out).holds_data()
    try:
        run_cfg = validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
    except ConfigError as err:
        _discard_hydra_files(out, had_files)
        error_exit(str(err))
    in_sweep = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        with rd.locked(out):
            return _run_locked(run_cfg, rd.RunDir(out), in_sweep)
    except rd.RunDirError as err:
        if not in_sweep:
            error_exit(str(err))
        print(f"rllab3: job refused: {err}", file=sys.stderr, flush=True)
        return {}


def _prepare(run_cfg: RunConfig, rundir: rd.RunDir, in_sweep: bool) -> RunConfig | None:
    """Decide (under the lock) what to do with the directory and clear it for a fresh start;
    the config to run (the run's own when resuming), None if there is nothing to do."""
    out = rundir.path
    if in_sweep:
        plan = sweep.plan_job(rundir, to_container(run_cfg), run_cfg.overwrite)
    else:
        plan = sweep.plan_run(rundir, run_cfg.resume, run_cfg.overwrite)
    if plan.action is sweep.Action.skip:
        _notice(f"skip {out}: {plan.reason}" if in_sweep else plan.reason, in_sweep)
        return None
    if plan.action is sweep.Action.refuse:  # main() refuses these before Hydra starts
        reason = sweep.refusal([out], plan) if in_sweep else plan.reason
        if not in_sweep:
            error_exit(reason)
        print(f"rllab3: job refused: {reason}", file=sys.stderr, flush=True)
        return None
    if plan.reason:
        _notice(f"{out}: {plan.reason}" if in_sweep else plan.reason, in_sweep)
    if run_cfg.resume and not in_sweep and rundir.is_run():
        # Progress and trust are the command line's: a run directory cannot trust itself.
        progress, trust = run_cfg.progress, run_cfg.trust_pickles
        try:
            run_cfg = load_run_config(out, trust=trust)
        except (ConfigError, OSError, ValueError) as err:
            error_exit(f"resume=true: cannot read {out / rd.CONFIG}: {err}")
        run_cfg.progress, run_cfg.trust_pickles = progress, trust
    run_cfg.resume = plan.action is sweep.Action.resume
    if not run_cfg.resume and rundir.holds_data():
        rundir.clear()  # a fresh start over rllab3's own files (overwrite, or no checkpoint)
    return run_cfg


def _notice(text: str, in_sweep: bool) -> None:
    """A job's line goes with the sweep's output; a single run's notice to stderr."""
    print(f"rllab3: {text}", file=sys.stdout if in_sweep else sys.stderr, flush=True)


def _run_locked(run_cfg: RunConfig, rundir: rd.RunDir, in_sweep: bool) -> dict[str, Any]:
    started = _start_job(run_cfg, rundir, in_sweep)
    if not isinstance(started, RunConfig):
        return started
    from rllab3.runner import Runner  # numpy, torch, gymnasium: only once a run starts
    from rllab3.tracking import sweep_group

    sweep_dir = str(HydraConfig.get().sweep.dir) if in_sweep else ""
    runner = Runner(
        started,
        rundir,
        ALGORITHMS[started.algo.name].make_learner(started),
        started.resume,
        tracking_group=sweep_group(sweep_dir),
    )
    runner.ctx.reporter = _trial_reporter() if in_sweep else None
    scheduled = in_sweep and sweep.in_submitit_job()
    # In a SLURM job, the scheduler's warning before the time limit: checkpoint and stop too.
    extra = [sweep.time_limit_signal()] if scheduled else []
    try:
        outcome: dict[str, Any] | Exception = runner.execute(extra)
    except (CheckpointError, rd.ResumeError) as err:  # bad input, not a failure of the run
        outcome = err
    summary, status = _job_result(outcome, runner.stop.signum, rundir.path, in_sweep, sweep_dir)
    if status is not None and not scheduled:
        sys.exit(status)
    return summary


def _start_job(
    run_cfg: RunConfig, rundir: rd.RunDir, in_sweep: bool, meta: dict[str, Any] | None = None
) -> RunConfig | dict[str, Any]:
    """Prepare the (locked) directory and write the run's start files: the config to run,
    or the summary of a job that has nothing to do (skipped, refused)."""
    out = rundir.path
    prepared = _prepare(run_cfg, rundir, in_sweep)
    if prepared is None:
        return rundir.read_summary() or {}
    run_cfg = prepared
    try:
        rundir.ensure_writable()
    except OSError as err:
        error_exit(f"cannot write to the run directory {out}: {err.strerror or err}")

    _pin_threads(run_cfg.threads)
    rundir.file(rd.ERROR_LOG).unlink(missing_ok=True)  # a previous attempt's
    config = to_container(run_cfg)
    config.pop("resume", None)
    config.pop("trust_pickles", None)  # trust is given per command, never read from a run dir
    if not run_cfg.resume:
        rundir.write_start(config, _command(out, in_sweep), meta)
    return run_cfg


def _job_result(
    outcome: dict[str, Any] | Exception,
    signum: int | None,
    out: Path,
    in_sweep: bool,
    sweep_dir: str,
) -> tuple[dict[str, Any], int | None]:
    """Say how a run ended; its summary and, for an interrupted run, the exit status the
    process should end with (a sweep's jobs: only if the scheduler did not stop it)."""
    if isinstance(outcome, Exception):  # CheckpointError / ResumeError: refused, untouched
        if not in_sweep:
            error_exit(str(outcome))
        # One job's refusal leaves its directory as it was and the sweep goes on; the sweep's
        # last line counts the job as not completed.
        print(f"rllab3: job refused: {outcome}", file=sys.stderr, flush=True)
        return {}, None
    summary = outcome
    if summary["status"] == "pruned":  # the tuner's verdict on a sweep job: nothing went wrong
        print(
            f"rllab3: job pruned after {summary.get('train_episodes', '?')} episodes / "
            f"{summary.get('train_timesteps', '?')} steps | {out}",
            flush=True,
        )
        return summary, None
    if summary["status"] == "failed":
        where = summary.pop("where")
        if in_sweep:  # one line, and the sweep goes on; its last line counts the failures
            print(
                f"rllab3: job failed: {out}: {sweep.first_line(summary['error'])} ({where})",
                file=sys.stderr,
                flush=True,
            )
            return summary, None
        error_exit(f"run failed: {sweep.first_line(summary['error'])} ({where})", EXIT_FAILED)
    if summary["status"] == "interrupted":
        how = f"python -m rllab3 resume=true {shlex.quote(f'hydra.run.dir={out}')}"
        if in_sweep:
            how = f"the same sweep command with hydra.sweep.dir={sweep_dir}"
        print(
            f"rllab3: interrupted after {summary.get('train_episodes', '?')} episodes / "
            f"{summary.get('train_timesteps', '?')} steps; resume with: {how}",
            file=sys.stderr,
            flush=True,
        )
        return summary, 128 + int(signum or signal.SIGINT)
    _print_result(summary, out)
    return summary, None


def _trial_reporter() -> Any:
    """A tuning trial's job (its link in ``hydra.job.env_set``): what reports to the trial."""
    from rllab3.tuning.trial import TrialReporter, link_of

    link = link_of(HydraConfig.get().job.env_set)
    return None if link is None else TrialReporter(link)


# ----------------------------------------------------------------------------- groups
# hydra/launcher=vectorized (hydra_plugins.rllab3_launcher) trains the jobs of a sweep whose
# validated configs differ only in the seed, for an algorithm with a group learner, together.
GROUP_KEYS: dict[tuple[str, ...], str | None] = {}  # job overrides -> group key (prevalidate)


def group_key(run_cfg: RunConfig) -> str | None:
    """What jobs must share to train as one group (None: this job runs alone)."""
    import json

    if ALGORITHMS[run_cfg.algo.name].group_learner is None:
        return None
    if getattr(run_cfg.algo, "update", None) == "autograd":  # the reference runs alone
        return None
    config = sweep.comparable(to_container(run_cfg))
    config.pop(SEED_KEY, None)
    return json.dumps(config, sort_keys=True, default=str)


def job_group_key(overrides: list[str], compose: Callable[[], DictConfig]) -> str | None:
    """:func:`group_key` of a sweep job, from what :func:`prevalidate` validated, else from
    its config (``compose()``: Hydra's node too) validated here."""
    key = tuple(overrides)
    if key not in GROUP_KEYS:
        try:
            cfg = compose()
            GROUP_KEYS[key] = group_key(
                validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
            )
        except ConfigError:
            GROUP_KEYS[key] = None  # its own job says what is wrong
    return GROUP_KEYS[key]


class _GroupJob:
    def __init__(self, run_cfg: RunConfig, rundir: rd.RunDir, sweep_dir: str, scheduled: bool):
        self.run_cfg, self.rundir, self.sweep_dir, self.scheduled = (
            run_cfg,
            rundir,
            sweep_dir,
            scheduled,
        )
        self.reporter = _trial_reporter()  # read while Hydra's job config is current


def run_group(hydra_context: Any, configs: list[DictConfig]) -> list[Any]:
    """Run sweep jobs that differ only in their seed as one group in this process; a Hydra
    ``JobReturn`` per job, in order. Each job's directory is set up by Hydra's ``run_job``
    (its ``.hydra/`` files, callbacks) and locked for the whole group."""
    from hydra.core.utils import JobStatus, run_job

    seeds = [int(c.seed) for c in configs]
    meta = {
        "group": {
            "launcher": "vectorized",
            "size": len(configs),
            "seeds": seeds,
            "jobs": [str(c.hydra.sweep.subdir) for c in configs],
        }
    }
    returns, jobs = [], []
    with contextlib.ExitStack() as locks:
        for cfg in configs:
            found: list[_GroupJob] = []

            def enter(task_cfg: DictConfig, found: list[_GroupJob] = found) -> dict[str, Any]:
                return _enter_group_job(task_cfg, locks, meta, found)

            ret = run_job(
                hydra_context=hydra_context,
                config=cfg,
                task_function=enter,
                job_dir_key="hydra.sweep.dir",
                job_subdir_key="hydra.sweep.subdir",
            )
            returns.append(ret)
            jobs.append(found[0] if found else None)
        training = [(i, j) for i, j in enumerate(jobs) if j is not None]
        if training:
            results, status = _train_group([j for _, j in training])
            for (i, _), summary in zip(training, results, strict=True):
                returns[i].return_value, returns[i].status = summary, JobStatus.COMPLETED
                # an interrupted group: the launching process exits with 128 + the signal
                returns[i].rllab3_exit_status = status  # (a worker must not exit itself)
    return returns


def _enter_group_job(
    cfg: DictConfig, locks: contextlib.ExitStack, meta: dict[str, Any], found: list[_GroupJob]
) -> dict[str, Any]:
    """``run``'s start for one job of a group: validate, lock, prepare; a job to train goes
    into ``found`` (its summary comes later), one with nothing to do returns its summary."""
    out = Path(HydraConfig.get().runtime.output_dir)
    try:
        run_cfg = validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
    except ConfigError as err:
        print(f"rllab3: job refused: {err}", file=sys.stderr, flush=True)
        return {}
    try:
        locks.enter_context(rd.locked(out))
    except rd.RunDirError as err:
        print(f"rllab3: job refused: {err}", file=sys.stderr, flush=True)
        return {}
    started = _start_job(run_cfg, rd.RunDir(out), True, meta)
    if not isinstance(started, RunConfig):
        return started
    found.append(
        _GroupJob(
            started, rd.RunDir(out), str(HydraConfig.get().sweep.dir), sweep.in_submitit_job()
        )
    )
    return {}


def _train_group(jobs: list[_GroupJob]) -> tuple[list[dict[str, Any]], int | None]:
    from rllab3.runner import GroupRunner, Runner
    from rllab3.tracking import sweep_group

    algorithm = ALGORITHMS[jobs[0].run_cfg.algo.name]
    runners = [
        Runner(
            j.run_cfg,
            j.rundir,
            algorithm.make_learner(j.run_cfg),
            j.run_cfg.resume,
            tracking_group=sweep_group(j.sweep_dir),
        )
        for j in jobs
    ]
    for runner, job in zip(runners, jobs, strict=True):
        runner.ctx.reporter = job.reporter
    group = algorithm.make_group([r.learner for r in runners])
    for line in group.align_checkpoints([j.rundir for j in jobs], [j.run_cfg.resume for j in jobs]):
        print(f"rllab3: {line}", flush=True)
    scheduled = jobs[0].scheduled
    extra = [sweep.time_limit_signal()] if scheduled else []
    group_runner = GroupRunner(runners, group.learn)
    outcomes = group_runner.execute(extra)
    results, exit_status = [], None
    for job, outcome in zip(jobs, outcomes, strict=True):
        summary, status = _job_result(
            outcome, group_runner.stop.signum, job.rundir.path, True, job.sweep_dir
        )
        results.append(summary)
        if status is not None and not scheduled:
            exit_status = status
    return results, exit_status


def _command(out: Path, in_sweep: bool) -> list[str]:
    """The command that runs this job: a sweep job's process may be a loky or submitit worker,
    whose argv is not the sweep's, so a job records its own overrides and directory."""
    if not in_sweep:
        return ["python", "-m", "rllab3", *sys.argv[1:]]
    overrides = [str(o) for o in HydraConfig.get().overrides.task]
    return ["python", "-m", "rllab3", *overrides, f"hydra.run.dir={out}"]


def _print_result(summary: dict[str, Any], out: Path) -> None:
    mean, std = summary.get("eval_return_mean"), summary.get("eval_return_std")
    line = (
        f"rllab3: {summary['algo']}"
        + (f" ({summary['baseline']} baseline)" if summary["algo"] == "reinforce" else "")
        + f" seed {summary['seed']}: test return {mean:.2f} +- {std:.2f} over "
        f"{summary.get('eval_episodes')} episodes ({summary.get('selected_model')} model) | "
        f"train {summary.get('train_time_s', 0):.1f} s"
    )
    if summary.get("steps_per_s"):
        line += f", {summary['steps_per_s']:,.0f} steps/s"
    print(line + f" | {out}", flush=True)
