"""One job's life in its run directory, whoever launched it (a single run, a sweep's worker, a
SLURM job, a group): validated, the directory locked and prepared, trained by the Runner, and
how it ended said in one line. A single run's bad input ends the process (exit 2, a failure 1,
an interruption 128 + the signal); a sweep job's is its own line, and the sweep goes on."""

from __future__ import annotations

import contextlib
import os
import shlex
import signal
import sys
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.config import ConfigError, RunConfig, to_container
from rllab3.launch import plan
from rllab3.launch.compose import job_config, run_config
from rllab3.messages import EXIT_FAILED, error_exit, first_line
from rllab3.registry import ALGORITHMS, load_run_config
from rllab3.threads import pin_threads


def run_job(cfg: DictConfig, checked: Any = None) -> dict[str, Any]:
    """Validate the composed job (or take what pre-flight, ``checked``, validated and built),
    take its directory's lock, prepare it, train, summarise."""
    out = Path(HydraConfig.get().runtime.output_dir)
    had_files = rd.RunDir(out).holds_data()
    try:
        cfg = job_config(cfg)  # its preset, as pre-flight applied it
        run_cfg, learner = checked.validated(cfg) if checked is not None else (None, None)
        run_cfg = run_cfg or run_config(cfg)
    except ConfigError as err:
        discard_hydra_files(out, had_files)
        error_exit(str(err))
    in_sweep = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        with rd.locked(out):
            return _run_locked(run_cfg, rd.RunDir(out), in_sweep, learner)
    except rd.RunDirError as err:
        if not in_sweep:
            error_exit(str(err))
        refused(err)
        return {}


def refused(why: object) -> None:
    """A sweep job that will not run: its line; the sweep's last line counts it."""
    print(f"rllab3: job refused: {why}", file=sys.stderr, flush=True)


def discard_hydra_files(path: Path, had_files: bool) -> None:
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


def in_submitit_job() -> bool:
    """True in a job that hydra-submitit-launcher started (on SLURM or ``submitit_local``)."""
    return "SUBMITIT_EXECUTOR" in os.environ


def scheduler_signals() -> list[signal.Signals]:
    """In a SLURM job, what submitit sends ``signal_delay_s`` before the time limit (USR2 unless
    set): the job checkpoints at the next episode and ends ``interrupted``, to be resumed."""
    if not in_submitit_job():
        return []
    name = os.environ.get("SUBMITIT_PREEMPT_SIGNAL", "USR2")
    return [getattr(signal, f"SIG{name}", signal.SIGUSR2)]


def _prepare(run_cfg: RunConfig, rundir: rd.RunDir, in_sweep: bool) -> RunConfig | None:
    """Decide (under the lock) what to do with the directory and clear it for a fresh start;
    the config to run (the run's own when resuming), None if there is nothing to do."""
    out = rundir.path
    if in_sweep:
        job_plan = plan.plan_job(rundir, to_container(run_cfg), run_cfg.overwrite)
    else:
        job_plan = plan.plan_run(rundir, run_cfg.resume, run_cfg.overwrite)
    if job_plan.action is plan.Action.skip:
        _notice(f"skip {out}: {job_plan.reason}" if in_sweep else job_plan.reason, in_sweep)
        return None
    if job_plan.action is plan.Action.refuse:  # pre-flight refuses these before Hydra starts
        if not in_sweep:
            error_exit(job_plan.reason)
        refused(plan.refusal([out], job_plan))
        return None
    if job_plan.reason:
        _notice(f"{out}: {job_plan.reason}" if in_sweep else job_plan.reason, in_sweep)
    if run_cfg.resume and not in_sweep and rundir.is_run():
        # Progress and trust are the command line's: a run directory cannot trust itself.
        progress, trust = run_cfg.progress, run_cfg.trust_pickles
        try:
            run_cfg = load_run_config(out, trust=trust)
        except (ConfigError, OSError, ValueError) as err:
            error_exit(f"resume=true: cannot read {out / rd.CONFIG}: {err}")
        run_cfg.progress, run_cfg.trust_pickles = progress, trust
    run_cfg.resume = job_plan.action is plan.Action.resume
    if not run_cfg.resume and rundir.holds_data():
        rundir.clear()  # a fresh start over rllab3's own files (overwrite, or no checkpoint)
    return run_cfg


def _notice(text: str, in_sweep: bool) -> None:
    """A job's line goes with the sweep's output; a single run's notice to stderr."""
    print(f"rllab3: {text}", file=sys.stdout if in_sweep else sys.stderr, flush=True)


def make_runner(
    run_cfg: RunConfig, rundir: rd.RunDir, sweep_dir: str, reporter: Any, learner: Any = None
) -> Any:
    """The Runner of one job with its algorithm's learner (``learner``: one pre-flight built),
    reporting to a tuning trial."""
    from rllab3.runner import Runner  # numpy, torch, gymnasium: only once a run starts
    from rllab3.tracking import sweep_group

    learner = learner or ALGORITHMS[run_cfg.algo.name].make_learner(run_cfg)
    runner = Runner(run_cfg, rundir, learner, run_cfg.resume, tracking_group=sweep_group(sweep_dir))
    runner.ctx.reporter = reporter
    return runner


def _run_locked(
    run_cfg: RunConfig, rundir: rd.RunDir, in_sweep: bool, learner: Any = None
) -> dict[str, Any]:
    started = start_job(run_cfg, rundir, in_sweep)
    if not isinstance(started, RunConfig):
        return started
    if started.resume:
        learner = None  # built for a fresh start; a resumed run restores its own
    sweep_dir = str(HydraConfig.get().sweep.dir) if in_sweep else ""
    reporter = trial_reporter() if in_sweep else None
    runner = make_runner(started, rundir, sweep_dir, reporter, learner)
    extra = scheduler_signals() if in_sweep else []
    try:
        outcome: dict[str, Any] | Exception = runner.execute(extra)
    except (CheckpointError, rd.ResumeError) as err:  # bad input, not a failure of the run
        outcome = err
    summary, status = job_result(outcome, runner.stop.signum, rundir.path, in_sweep, sweep_dir)
    if status is not None and not extra:
        sys.exit(status)
    return summary


def start_job(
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

    pin_threads(run_cfg.threads)
    rundir.file(rd.ERROR_LOG).unlink(missing_ok=True)  # a previous attempt's
    config = to_container(run_cfg)
    config.pop("resume", None)
    config.pop("trust_pickles", None)  # trust is given per command, never read from a run dir
    if not run_cfg.resume:
        rundir.write_start(config, _command(out, in_sweep), meta)
    return run_cfg


def job_result(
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
        refused(outcome)  # the job's directory stays as it was; the sweep goes on
        return {}, None
    summary = outcome
    done = f"{summary.get('train_episodes', '?')} episodes / {summary.get('train_timesteps', '?')}"
    if summary["status"] == "pruned":  # the tuner's verdict on a sweep job: nothing went wrong
        print(f"rllab3: job pruned after {done} steps | {out}", flush=True)
        return summary, None
    if summary["status"] == "failed":
        why = f"{first_line(summary['error'])} ({summary.pop('where')})"
        if not in_sweep:
            error_exit(f"run failed: {why}", EXIT_FAILED)
        # one line, and the sweep goes on; its last line counts the failures
        print(f"rllab3: job failed: {out}: {why}", file=sys.stderr, flush=True)
        return summary, None
    if summary["status"] == "interrupted":
        how = f"python -m rllab3 resume=true {shlex.quote(f'hydra.run.dir={out}')}"
        if in_sweep:
            how = f"the same sweep command with hydra.sweep.dir={sweep_dir}"
        print(
            f"rllab3: interrupted after {done} steps; resume with: {how}",
            file=sys.stderr,
            flush=True,
        )
        return summary, 128 + int(signum or signal.SIGINT)
    print(result_line(summary, out), flush=True)
    return summary, None


def trial_reporter() -> Any:
    """A tuning trial's job (its link in ``hydra.job.env_set``): what reports to the trial."""
    from rllab3.tuning.trial import TrialReporter, link_of

    link = link_of(HydraConfig.get().job.env_set)
    return None if link is None else TrialReporter(link)


def _command(out: Path, in_sweep: bool) -> list[str]:
    """The command that runs this job: a sweep job's process may be a loky or submitit worker,
    whose argv is not the sweep's, so a job records its own overrides and directory."""
    if not in_sweep:
        return ["python", "-m", "rllab3", *sys.argv[1:]]
    overrides = [str(o) for o in HydraConfig.get().overrides.task]
    return ["python", "-m", "rllab3", *overrides, f"hydra.run.dir={out}"]


def result_line(summary: dict[str, Any], out: Path) -> str:
    """A completed run in one line: what ran, its test return, its speed, where it is."""
    mean, std = summary.get("eval_return_mean"), summary.get("eval_return_std")
    env = summary.get("env_id") or summary.get("env")
    line = (
        f"rllab3: {summary['algo']}"
        + (f" ({summary['baseline']} baseline)" if summary["algo"] == "reinforce" else "")
        + f" on {env} seed {summary['seed']}: test return {mean:.2f} +- {std:.2f} over "
        f"{summary.get('eval_episodes')} episodes ({summary.get('selected_model')} model) | "
        f"train {summary.get('train_time_s', 0):.1f} s"
    )
    if summary.get("steps_per_s"):
        line += f", {summary['steps_per_s']:,.0f} steps/s"
    return line + f" | {out}"
