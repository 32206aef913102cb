"""What a run does with its directory (single runs and sweep jobs), and a sweep's tally.

A single run (``python -m rllab3 ... hydra.run.dir=<dir>``), :func:`plan_run`:

=====================================  =====================================================
the directory holds                    the run
=====================================  =====================================================
nothing (or Hydra's start-up files)    starts (with ``resume=true``: a notice says so)
files, but no rllab3 run               is refused, whatever the flags: rllab3 never deletes
                                       what it did not write
a completed run                        is refused; ``overwrite=true`` replaces it;
                                       ``resume=true`` says there is nothing to resume
an unfinished run (failed,             is refused, naming ``resume=true`` (continue it) and
interrupted, killed)                   ``overwrite=true`` (start afresh); ``resume=true``
                                       resumes its checkpoint, or starts afresh with a
                                       notice if it has none yet (killed during start-up)
=====================================  =====================================================

A sweep directory (``hydra.sweep.dir``) holds one run directory per job. Running the same sweep
command into the same directory again continues it; every job looks at its directory first
(:func:`plan_job`):

=====================================================  ========================================
the job directory holds                                the job
=====================================================  ========================================
nothing                                                runs
a completed run with the same config                   is skipped (one line says so)
a run a tuning study pruned (``status: pruned``)       is skipped: the pruner's verdict stands
an unfinished run with the same config and a           resumes from the checkpoint
checkpoint (failed, interrupted, killed)
an unfinished run with the same config and no          starts afresh (its files are cleared)
checkpoint yet
a run (completed or unfinished) of a different         is refused before any job starts
config                                                 (``overwrite=true`` re-runs it)
files, but no rllab3 run                               is refused before any job starts
=====================================================  ========================================

"The same config" is the validated config of ``config.yaml`` except :data:`NOT_COMPARED`, the
keys that say how a run is started or shown, not what it computes. A directory another process
is writing (its lock is held, see :func:`rllab3.rundir.locked`) is refused in both cases.

A job that raises records ``status: failed`` in its ``summary.json`` and the traceback in
``error.log``, prints one line and returns normally, so the launcher runs the others. When the
sweep ends, :class:`SweepSummary` (a Hydra callback, ``hydra.callbacks`` in conf/config.yaml)
counts the run directories, prints one line and exits with status 1 if any is not completed
(a run a tuning study pruned is finished: counted as ``pruned``, not against the sweep).
"""

from __future__ import annotations

import enum
import os
import signal
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from rllab3 import rundir as rd
from rllab3.config import with_added_keys

NOT_COMPARED = ("resume", "overwrite", "progress", "trust_pickles")
ERROR_LOG = rd.ERROR_LOG
EXIT_NOT_ALL_COMPLETED = 1
_MAX_NAMED = 5  # failed runs named on the final line; the rest are counted


class Action(enum.StrEnum):
    run = "run"  # start afresh (clearing whatever an unfinished run left)
    skip = "skip"
    resume = "resume"
    refuse = "refuse"


@dataclass(frozen=True)
class JobPlan:
    action: Action
    reason: str = ""
    overwritable: bool = True  # a refusal that overwrite=true would lift


def comparable(config: dict[str, Any]) -> dict[str, Any]:
    """What two runs must share to be "the same config": an old run's config.yaml with the keys
    added since filled in as it ran (``rllab3.config.with_added_keys``), bookkeeping aside."""
    return {k: v for k, v in with_added_keys(config).items() if k not in NOT_COMPARED}


def changed_keys(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested config dicts."""
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return [] if old == new else [prefix or "<config>"]
    keys: list[str] = []
    for k in sorted(set(old) | set(new), key=str):
        where = f"{prefix}.{k}" if prefix else str(k)
        if k not in old or k not in new:
            keys.append(where)
        else:
            keys.extend(changed_keys(old[k], new[k], where))
    return keys


def has_checkpoint(run: rd.RunDir) -> bool:
    """A checkpoint in force: not only the temporary file or the folder of one whose writing
    was cut short (SB3 writes its pointer last), nor someone else's file."""
    return any(run.checkpoint_dir.joinpath(name).is_file() for name in rd.CHECKPOINT_FILES)


def not_a_run(run: rd.RunDir) -> JobPlan:
    names = run.foreign_entries() or sorted(p.name for p in run.path.iterdir())
    shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
    return JobPlan(
        Action.refuse,
        f"is not empty and holds no rllab3 run ({shown}); rllab3 starts only into a new or "
        "empty directory or an rllab3 run directory",
        overwritable=False,
    )


def plan_job(run: rd.RunDir, config: dict[str, Any], overwrite: bool = False) -> JobPlan:
    """What a sweep job with the validated ``config`` (``to_container``) does with ``run``."""
    if not run.holds_data():
        return JobPlan(Action.run)
    if not run.is_run():
        return not_a_run(run)
    if overwrite:
        return JobPlan(Action.run, "overwrite=true: starting afresh")
    try:
        changed = changed_keys(comparable(run.read_config()), comparable(config))
    except (OSError, ValueError) as err:  # yaml's errors are ValueErrors too
        changed = [f"<unreadable {rd.CONFIG}: {type(err).__name__}>"]
    completed = run.is_completed()
    if changed:
        shown = "differs in " + ", ".join(changed[:3])
        shown += f" and {len(changed) - 3} more keys" if len(changed) > 3 else ""
        state = "a completed" if completed else "an unfinished"
        return JobPlan(Action.refuse, f"holds {state} run of a different config ({shown})")
    if completed:
        return JobPlan(Action.skip, "already completed with the same config")
    if _status(run) == "pruned":
        return JobPlan(Action.skip, "pruned by the tuning study")
    if has_checkpoint(run):
        return JobPlan(Action.resume, "unfinished, same config: resuming from its checkpoint")
    return JobPlan(Action.run, "unfinished, same config, no checkpoint yet: starting afresh")


def plan_run(run: rd.RunDir, resume: bool, overwrite: bool) -> JobPlan:
    """What a single run does with its directory ``run`` (the table above); reasons are whole
    sentences naming the directory."""
    where = run.path
    if not run.holds_data():
        notice = f"resume=true: {where} holds no run yet; starting it" if resume else ""
        return JobPlan(Action.run, notice)
    if not run.is_run():
        plan = not_a_run(run)
        return JobPlan(plan.action, f"{where} {plan.reason}: choose another hydra.run.dir", False)
    if resume and overwrite:
        return JobPlan(Action.refuse, "resume=true and overwrite=true contradict each other")
    completed = run.is_completed()
    if resume:
        if completed:
            return JobPlan(Action.skip, f"{where} is already completed; nothing to resume")
        if not has_checkpoint(run):
            return JobPlan(
                Action.run,
                f"resume=true: {where} holds no checkpoint yet (stopped before its first one); "
                "starting it afresh",
            )
        return JobPlan(Action.resume)
    if overwrite:
        return JobPlan(Action.run)
    if completed:
        return JobPlan(
            Action.refuse,
            f"{where} already holds a completed run; choose another hydra.run.dir, or pass "
            "overwrite=true to replace it",
        )
    return JobPlan(
        Action.refuse,
        f"{where} holds an unfinished run ({_unfinished(run)}); continue it with resume=true, "
        "or pass overwrite=true to start it afresh",
    )


def _status(run: rd.RunDir) -> str | None:
    """The summary's status; None without a readable summary."""
    try:
        return run.status()
    except (OSError, ValueError):
        return None


def _unfinished(run: rd.RunDir) -> str:
    status = _status(run)
    return str(status) if status else f"no {rd.SUMMARY}: killed, or still running"


def refusal(paths: list[Path], plan: JobPlan) -> str:
    """The one line that refuses a sweep over other results (``paths``: the job dirs)."""
    more = len(paths) - 1
    others = f" (and {more} more job director{'ies' if more > 1 else 'y'})" if more else ""
    hint = "use another hydra.sweep.dir"
    if plan.overwritable:
        hint += f", or pass overwrite=true to re-run {'them' if more else 'it'}"
    return f"{paths[0]}{others} {plan.reason}; {hint}"


def in_submitit_job() -> bool:
    """True in a job that hydra-submitit-launcher started (on SLURM or ``submitit_local``)."""
    return "SUBMITIT_EXECUTOR" in os.environ


def time_limit_signal() -> signal.Signals:
    """What submitit sends a job ``signal_delay_s`` before its time limit (USR2 unless set).

    submitit's own handler would raise inside the training loop; rllab3's instead checkpoints
    at the next episode and ends the job as ``interrupted``, which the next run resumes.
    """
    name = os.environ.get("SUBMITIT_PREEMPT_SIGNAL", "USR2")
    return getattr(signal, f"SIG{name}", signal.SIGUSR2)


def first_line(text: str, limit: int = 200) -> str:
    line = text.strip().splitlines()[0] if text.strip() else ""
    return line if len(line) <= limit else line[: limit - 3] + "..."


# ----------------------------------------------------------------------------- the tally
@dataclass
class SweepTally:
    """The state of every run directory below a sweep directory."""

    sweep_dir: Path
    completed: list[rd.RunDir] = field(default_factory=list)
    failed: list[rd.RunDir] = field(default_factory=list)
    interrupted: list[rd.RunDir] = field(default_factory=list)
    pruned: list[rd.RunDir] = field(default_factory=list)  # a tuning study's pruner stopped them
    unfinished: list[rd.RunDir] = field(default_factory=list)  # no summary: killed, or running

    @classmethod
    def scan(cls, sweep_dir: Path) -> SweepTally:
        tally = cls(Path(sweep_dir))
        for run in rd.find_runs(tally.sweep_dir):
            bucket = {
                "completed": tally.completed,
                "failed": tally.failed,
                "interrupted": tally.interrupted,
                "pruned": tally.pruned,
            }.get(_status(run) or "", tally.unfinished)
            bucket.append(run)
        return tally

    @property
    def all_completed(self) -> bool:
        return not (self.failed or self.interrupted or self.unfinished)

    def _below(self, run: rd.RunDir) -> str:
        try:
            return run.path.relative_to(self.sweep_dir).as_posix()
        except ValueError:
            return run.path.name

    def line(self) -> str:
        counts = [f"{len(self.completed)} completed", f"{len(self.failed)} failed"]
        if self.pruned:
            counts.append(f"{len(self.pruned)} pruned")
        if self.interrupted:
            counts.append(f"{len(self.interrupted)} interrupted")
        if self.unfinished:
            counts.append(f"{len(self.unfinished)} unfinished")
        text = f"rllab3: sweep finished: {', '.join(counts)}"
        if len(self.failed) == 1:
            text += f" (see {self.failed[0].file(ERROR_LOG)})"
        elif self.failed:
            # by the path below the sweep directory: a tuning trial's seeds share their names
            names = [self._below(r) for r in self.failed[:_MAX_NAMED]]
            more = len(self.failed) - len(names)
            text += (
                f" (see {ERROR_LOG} in {self.sweep_dir}/: {', '.join(names)}"
                f"{f' and {more} more' if more else ''})"
            )
        else:
            text += f" ({self.sweep_dir})"
        if self.interrupted or self.unfinished:
            text += f"; to continue, re-run the sweep with hydra.sweep.dir={self.sweep_dir}"
        return text


class SweepSummary(Callback):
    """Hydra callback: the last line of a sweep, and its exit status.

    Runs in the process that launched the sweep (whatever the launcher: the jobs' own
    processes never see ``on_multirun_end``), so it counts run directories, not job returns.
    """

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        tally = SweepTally.scan(Path(str(config.hydra.sweep.dir)))
        print(tally.line(), file=sys.stderr if tally.failed else sys.stdout, flush=True)
        if not tally.all_completed:
            # SystemExit passes through Hydra's callback guard (it catches Exception only).
            sys.exit(EXIT_NOT_ALL_COMPLETED)
