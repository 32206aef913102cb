"""What a job does with its run directory: start, skip, resume or refuse.

A single run (:func:`plan_run`) never starts over files it did not write, and replaces a
completed run only with ``overwrite=true``; ``resume=true`` continues an unfinished one, keeping
the config it started with (:func:`check_run_dir` refuses overrides that would change it). A
sweep job (:func:`plan_job`) skips a completed run of the same config, resumes an unfinished one
and refuses another config's. "The same config" leaves out :data:`rllab3.config.NOT_COMPARED`.
The whole table: docs/guides/run-directories.md.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from rllab3 import rundir as rd
from rllab3.config import NOT_COMPARED, ConfigError, RunConfig, to_container, with_added_keys
from rllab3.registry import load_run_config, validate
from rllab3.sweep import status_of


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
    if status_of(run) == "pruned":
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


def _unfinished(run: rd.RunDir) -> str:
    status = status_of(run)
    return str(status) if status else f"no {rd.SUMMARY}: killed, or still running"


def refusal(paths: list[Path], plan: JobPlan) -> str:
    """The one line that refuses a sweep over other results (``paths``: the job dirs)."""
    more = len(paths) - 1
    others = f" (and {more} more job director{'ies' if more > 1 else 'y'})" if more else ""
    hint = "use another hydra.sweep.dir"
    if plan.overwritable:
        hint += f", or pass overwrite=true to re-run {'them' if more else 'it'}"
    return f"{paths[0]}{others} {plan.reason}; {hint}"


def check_run_dir(out: Path, run_cfg: RunConfig, overrides: list[str]) -> JobPlan:
    """Before Hydra writes into ``out``: refuse what :func:`plan_run` refuses, a locked
    directory, and (``resume=true``) overrides that would change the run."""
    problem = rd.path_problem(out)
    if problem:
        raise ConfigError("hydra.run.dir", f"cannot use {problem}")
    rundir = rd.RunDir(out)
    holder = rd.lock_holder(out)
    if holder is not None:
        raise ConfigError("hydra.run.dir", rd.busy_message(out, holder))
    plan = plan_run(rundir, run_cfg.resume, run_cfg.overwrite)
    if plan.action is Action.refuse:
        raise ConfigError("", plan.reason)
    if run_cfg.resume and rundir.is_run() and plan.action is not Action.skip:
        try:
            started = to_container(load_run_config(out, trust=run_cfg.trust_pickles))
        except (ConfigError, OSError, ValueError) as err:
            raise ConfigError("", f"resume=true: cannot read {out / rd.CONFIG}: {err}") from None
        given = to_container(run_cfg)
        changed = _changed_by(overrides, given, started)
        if changed:
            new, old = OmegaConf.create(given), OmegaConf.create(started)
            shown = ", ".join(
                f"{k}={OmegaConf.select(new, k)} (the run has {OmegaConf.select(old, k)})"
                for k in changed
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
    value differs from the run's config.yaml (``started``); ``NOT_COMPARED`` aside."""
    from hydra import compose
    from hydra.core.override_parser.overrides_parser import OverridesParser

    touched = set()
    for override in OverridesParser.create().parse_overrides(overrides):
        key = override.key_or_group.lstrip("+~")
        if key.split(".")[0].split("/")[0] != "hydra":
            touched.add(key.replace("/", "."))
    default = to_container(validate(compose("config", return_hydra_config=True)))
    touched.update(changed_keys(default, given))
    differ = changed_keys(comparable(started), comparable(given))

    def set_by_command(key: str) -> bool:
        return any(key == t or key.startswith(f"{t}.") or t.startswith(f"{key}.") for t in touched)

    return [k for k in differ if set_by_command(k)]
