"""The entrypoint: ``python -m rllab3 [group=option ...] [key=value ...] [-m]``.

1. Every job's config is composed and validated *before* Hydra starts (all jobs of a sweep
   included), and what it would do with its directory is decided (:func:`rllab3.sweep.plan_run`,
   :func:`rllab3.sweep.plan_job`), so a bad value or a refused directory is one line on stderr,
   exit status 2, and nothing written (Hydra writes ``.hydra/`` before :func:`run` is called).
2. Hydra composes the run; :func:`run` validates it into typed dataclasses, takes the run
   directory's lock for the whole run (:func:`rllab3.rundir.locked`), prepares the directory
   and dispatches ``algo.name`` through the registry (``rllab3.algorithms``).
3. The trainer writes its CSVs and models; the summary is written here, whatever happens:
   ``completed``, ``interrupted`` (SIGINT/SIGTERM: checkpoint, then exit 130/143) or
   ``failed`` (the message in ``summary.json``, the traceback in ``error.log``).

In a sweep (``-m``) a job first looks at its directory (skip, resume, or start: see
:mod:`rllab3.sweep`), a failed job is recorded and the sweep goes on, and the last line counts
the failures.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3 import sweep
from rllab3.checkpoint import CheckpointError
from rllab3.config import ConfigError, RunConfig, to_container, validate, with_added_keys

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


if not OmegaConf.has_resolver("rllab3_job_dirname"):
    OmegaConf.register_new_resolver("rllab3_job_dirname", job_dirname)


def conf_dir() -> Path:
    """``rllab3/conf`` inside an installed wheel, else the checkout's top-level ``conf/``."""
    packaged = Path(__file__).resolve().parent / "conf"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "conf"


def error_exit(message: str, status: int = EXIT_BAD_CONFIG) -> None:
    print(f"rllab3: error: {message}", file=sys.stderr, flush=True)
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
        all_overrides = parser.parse_overrides(from_config) + parsed
        swept = [o.get_key_element().lstrip("+~") for o in all_overrides if o.is_sweep_override()]
        os.environ[SWEPT_KEYS_ENV] = ",".join(swept)
        batches = BasicSweeper.split_arguments(all_overrides, max_batch_size=None)
        return [list(job) for batch in batches for job in batch], base


def prevalidate(argv: list[str]) -> sweep.JobPlan | None:
    """Compose and validate every job, and check what each would do with its directory;
    raise ConfigError on the first bad one. A single run's plan is returned (None: no check)."""
    from hydra import initialize_config_dir
    from hydra.core.utils import setup_globals
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    setup_globals()  # the ${now:...} resolver of the output directories
    try:
        planned = _plan_jobs(argv)
        if planned is None:
            return None
        jobs, controller = planned
        composed = []
        sweeping = controller is not None  # the jobs' hydra node names their directories
        multirun = any(a in ("-m", "--multirun") for a in argv)
        out_key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
        with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
            for overrides in jobs:
                cfg = compose_job(overrides)
                composed.append((cfg, validate(cfg)))
                out = OmegaConf.select(cfg, out_key, throw_on_resolution_failure=False)
                if out is not None and multirun:
                    check_writable(Path(str(out)), out_key)
            if multirun or out is None:
                plan = None
            else:  # the directory's own checks first: a refused run must not touch it
                plan = _check_run_dir(Path(str(out)), composed[0][1], jobs[0])
                if plan.action is not sweep.Action.skip:
                    check_writable(Path(str(out)), out_key)
    except (HydraException, OmegaConfBaseException) as err:  # e.g. a sweep override's syntax
        raise ConfigError("", _one_line(err)) from None
    if sweeping:
        _check_sweep(controller, composed)
    return plan


def _check_run_dir(out: Path, run_cfg: RunConfig, overrides: list[str]) -> sweep.JobPlan:
    """Before Hydra writes into ``out``: refuse what :func:`sweep.plan_run` refuses, a locked
    directory, and (``resume=true``) overrides that would change the run."""
    rundir = rd.RunDir(out)
    holder = rd.lock_holder(out)
    if holder is not None:
        raise ConfigError("hydra.run.dir", rd.busy_message(out, holder))
    plan = sweep.plan_run(rundir, run_cfg.resume, run_cfg.overwrite)
    if plan.action is sweep.Action.refuse:
        raise ConfigError("", plan.reason)
    if run_cfg.resume and rundir.is_run() and plan.action is not sweep.Action.skip:
        try:
            started = to_container(load_run_config(out))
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
    except (HydraException, OmegaConfBaseException, ValueError) as err:
        raise _composition_error(err, overrides) from None


def _composition_error(err: Exception, overrides: list[str]) -> ConfigError:
    """Hydra's multi-line composition error as one line naming the key and what is allowed."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError

    if isinstance(err, MissingConfigException) and err.missing_cfg_file:
        group, _, option = err.missing_cfg_file.rpartition("/")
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
    except HydraException:
        return None  # a syntax error: Hydra's own sentence says where
    for override in parsed:
        group = override.key_or_group.lstrip("+~")
        options = loader.get_group_options(group)
        value = override.value()
        if options and not isinstance(value, str | list):
            return ConfigError(group, f"got {value!r}; choose one of: {', '.join(options)}")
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
    return " ".join(prefix + sentences) or type(err).__name__


def _check_sweep(controller: DictConfig, jobs: list[tuple[DictConfig, RunConfig]]) -> None:
    """Before a sweep starts: refuse it over another config's results; prepare the workers."""
    from omegaconf.errors import OmegaConfBaseException

    # Workers (loky, submitit, sbatch) inherit the environment: BLAS/OpenMP read these when
    # torch is first imported there, before a job's own _pin_threads runs.
    threads = {run_cfg.threads for _, run_cfg in jobs}
    if len(threads) == 1:
        os.environ.update(dict.fromkeys(_THREAD_ENV, str(threads.pop())))

    launcher = OmegaConf.select(controller, "hydra.runtime.choices", default={})
    launcher = launcher.get("hydra/launcher")
    late = {cfg.hydra.runtime.choices.get("hydra/launcher") for cfg, _ in jobs} - {launcher}
    if late:
        print(
            f"rllab3: warning: a swept config selects hydra/launcher={sorted(map(str, late))[0]}, "
            f"but the sweep is launched by hydra/launcher={launcher} (Hydra picks the launcher "
            "before composing the jobs); put hydra/launcher=... on the command line",
            file=sys.stderr,
            flush=True,
        )

    refused: list[tuple[Path, sweep.JobPlan]] = []
    for cfg, run_cfg in jobs:
        try:
            path = Path(str(cfg.hydra.sweep.dir)) / str(cfg.hydra.sweep.subdir)
        except OmegaConfBaseException:
            return  # a job dir only the job can name (e.g. ${hydra.job.num}): it checks itself
        holder = rd.lock_holder(path)
        if holder is not None:
            raise ConfigError("hydra.sweep.dir", rd.busy_message(path, holder))
        plan = sweep.plan_job(rd.RunDir(path), to_container(run_cfg), run_cfg.overwrite)
        if plan.action is sweep.Action.refuse:
            refused.append((path, plan))
    if refused:
        raise ConfigError("", sweep.refusal([p for p, _ in refused], refused[0][1]))


def check_writable(path: Path, key: str) -> None:
    """The output directory can be created and written (checked on its nearest ancestor)."""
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
    hydra_main()


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
def hydra_main(cfg: DictConfig) -> Any:
    return run(cfg)


# ----------------------------------------------------------------------------- one run
class _StopFlag:
    """Set by SIGINT/SIGTERM; trainers poll it at safe points (an episode boundary)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None

    def handler(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:  # a second signal: stop now
            raise KeyboardInterrupt
        self.signum = signum
        print(
            f"\nrllab3: {signal.Signals(signum).name} received, stopping at the next safe "
            "point (checkpoint first)...",
            file=sys.stderr,
            flush=True,
        )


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


def load_run_config(path: Path) -> RunConfig:
    """The validated config a run directory was started with (for resume and re-evaluation)."""
    return validate(OmegaConf.create(with_added_keys(rd.RunDir(path).read_config())))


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
            run_cfg = load_run_config(out)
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
    from rllab3.algorithms import ALGORITHMS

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
        rundir.write_start(config, _command(out, in_sweep))

    algo = ALGORITHMS[run_cfg.algo.name]
    identity = {
        "algo": run_cfg.algo.name,
        "baseline": run_cfg.baseline.name,
        "env": run_cfg.env.name,
        "seed": run_cfg.seed,
    }
    stop = _StopFlag()
    stop_signals = [signal.SIGINT, signal.SIGTERM]
    scheduled = in_sweep and sweep.in_submitit_job()
    if scheduled:  # the scheduler's warning before the time limit: checkpoint and stop too
        stop_signals.append(sweep.time_limit_signal())
    previous = {s: signal.signal(s, stop.handler) for s in stop_signals}
    t0 = time.perf_counter()
    try:
        summary = algo.load_trainer()(run_cfg, rundir, resume=run_cfg.resume, stop_requested=stop)
    except (CheckpointError, rd.ResumeError) as err:  # bad input, not a failure of the run
        if not in_sweep:
            error_exit(str(err))
        # One job's refusal leaves its directory as it was and the sweep goes on; the sweep's
        # last line counts the job as not completed.
        print(f"rllab3: job refused: {err}", file=sys.stderr, flush=True)
        return {}
    except Exception as err:  # record the failure in the run directory, then report it
        failed = {
            "status": "failed",
            **identity,
            "error": f"{type(err).__name__}: {err}",
            "wall_time_s": time.perf_counter() - t0,
        }
        where = _record_failure(rundir, failed)
        if in_sweep:  # one line, and the sweep goes on; its last line counts the failures
            print(
                f"rllab3: job failed: {out}: {sweep.first_line(failed['error'])} ({where})",
                file=sys.stderr,
                flush=True,
            )
            return failed
        error_exit(f"run failed: {sweep.first_line(failed['error'])} ({where})", EXIT_FAILED)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)

    summary = {**summary, **identity}
    summary = {"status": summary.pop("status"), **identity, **summary}
    rundir.write_summary(summary)
    if summary["status"] == "interrupted":
        sig = stop.signum or signal.SIGINT
        how = f"python -m rllab3 resume=true {shlex.quote(f'hydra.run.dir={out}')}"
        if in_sweep:
            how = f"the same sweep command with hydra.sweep.dir={HydraConfig.get().sweep.dir}"
        print(
            f"rllab3: interrupted after {summary.get('train_episodes', '?')} episodes / "
            f"{summary.get('train_timesteps', '?')} steps; resume with: {how}",
            file=sys.stderr,
            flush=True,
        )
        if scheduled:  # one job of many stopped by its scheduler: the sweep's tally counts it
            return summary
        sys.exit(128 + int(sig))
    _print_result(summary, out)
    return summary


def _record_failure(rundir: rd.RunDir, failed: dict[str, Any]) -> str:
    """The traceback into error.log, ``failed`` into summary.json, each as far as the disk
    allows (a full disk is one way to fail); says where the traceback is, for the message."""
    log = rundir.file(sweep.ERROR_LOG)
    where = f"traceback in {log}"
    try:
        log.write_text(traceback.format_exc(), encoding="utf-8")
    except OSError as err:
        where = f"no {sweep.ERROR_LOG} written: {err.strerror or err}"
    try:
        rundir.write_summary(failed)
    except OSError as err:
        where += f"; no {rd.SUMMARY} written: {err.strerror or err}"
    return where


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
