"""What a report is reporting: the lab's study, or any other experiment, and so where it goes.

A run belongs to the lab's study when its ``experiment_name`` (``conf/experiment/``) is one of
the study's experiments (``reference.yaml``'s ``study.experiments``) and it ran on the lab's
continuous CartPole; those runs get the lab's tables, figures, reference numbers and findings.
Every other run is reported per env and algorithm, with nothing of the lab's in it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rllab3.envs import LAB_IDS
from rllab3.report.runs import Run


def study_experiments(reference: Mapping[str, Any]) -> tuple[str, ...]:
    return tuple(str(e) for e in (reference.get("study") or {}).get("experiments", ()))


def in_lab_study(run: Run, experiments: Iterable[str]) -> bool:
    """The run is one of the lab's study (a lab experiment, on the lab's env)."""
    env = run.config.get("env") or {}
    env_id = env.get("id") if isinstance(env, Mapping) else None
    on_lab_env = env_id is None or str(env_id) in LAB_IDS  # no env.id: before other envs
    return on_lab_env and run.config.get("experiment_name") in set(experiments)


def split_study(runs: list[Run], reference: Mapping[str, Any]) -> tuple[list[Run], list[Run]]:
    """The runs of the lab's study, and the others."""
    experiments = study_experiments(reference)
    lab = [r for r in runs if in_lab_study(r, experiments)]
    return lab, [r for r in runs if not in_lab_study(r, experiments)]


REPORTS = Path("outputs/report")  # the default --out: outputs/report/<experiment>/


def experiment_of(runs: list[Run]) -> str:
    """The experiment the runs share, as its sweeps' directories name it
    (``outputs/multirun/<experiment>/``: ``adhoc`` for runs of none); ``all`` for several."""
    names = {str(r.config.get("experiment_name") or "adhoc") for r in runs}
    return names.pop() if len(names) == 1 else "all"


def default_out(runs: list[Run]) -> Path:
    """``outputs/report/<experiment>/`` of the runs (:func:`experiment_of`)."""
    return REPORTS / experiment_of(runs)
