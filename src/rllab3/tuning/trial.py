"""How a sweep job finds its trial, and reports to it so that the pruner can stop it.

The sweeper hands each job a :class:`TrialLink` (JSON in ``hydra.job.env_set.RLLAB3_TRIAL``: a
``hydra`` override, so it is not part of the run's config and a trial's run directory compares
equal to the same config run outside tuning). The job opens the study's storage itself, which
works for any launcher (another process, another machine on a shared file system or database).

Several seeds per trial: every seed's job reports to the one trial, at its own steps
``progress * n_seeds + seed_index``. Optuna's pruners compare a trial's value at a step with
other trials' values at the same step, so each seed is compared with the same seed of earlier
trials after the same number of episodes (paired by seed, which is what the seeds share: the
same env seeds). An aggregate (the mean over seeds at each point) would need every seed at the
same point at once, which a launcher that runs the seeds one after another never gives. Once one
seed is pruned the trial is: the job marks the trial (user attribute ``rllab3_pruned``) and the
trial's other jobs stop at their next report.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

TRIAL_ENV = "RLLAB3_TRIAL"  # the hydra.job.env_set key that carries the link
PRUNED_ATTR = "rllab3_pruned"  # user attribute: which seed pruned the trial, and when


@dataclass(frozen=True)
class TrialLink:
    """Everything a job needs to report to its trial."""

    storage: str  # a journal file's absolute path, or an RDB URL (sqlite:///...)
    study_name: str
    trial: int  # the trial's number in the study
    seed_index: int  # this job's seed among the trial's seeds
    n_seeds: int
    pruner: str  # "median" | "none"
    n_startup_trials: int
    n_warmup: int  # episodes (or env steps) before the pruner may stop a run
    report_every: int  # episodes between reports of the training return's moving average

    def dumps(self) -> str:
        return json.dumps(asdict(self), separators=(",", ":"))

    @classmethod
    def loads(cls, text: str) -> TrialLink:
        return cls(**json.loads(text))


def link_of(env_set: Any) -> TrialLink | None:
    """The job's link from its ``hydra.job.env_set`` (None: not a tuning trial's job)."""
    text = env_set.get(TRIAL_ENV) if env_set else None
    return TrialLink.loads(str(text)) if text else None


class TrialReporter:
    """The Runner's ``IntermediateReporter`` for one job of a trial (opens the study lazily:
    at the first report)."""

    def __init__(self, link: TrialLink) -> None:
        self.link = link
        self.every = link.report_every
        self._trial: Any = None
        self._storage: Any = None
        self._trial_id = -1

    def _open(self) -> Any:
        if self._trial is None:
            import optuna

            from rllab3.tuning.study import make_pruner, open_storage

            optuna.logging.set_verbosity(optuna.logging.WARNING)
            link = self.link
            self._storage = open_storage(link.storage)
            study = optuna.load_study(
                study_name=link.study_name,
                storage=self._storage,
                sampler=optuna.samplers.RandomSampler(),  # never asked: jobs do not sample
                pruner=make_pruner(link.pruner, link.n_startup_trials, link.n_warmup, link.n_seeds),
            )
            study_id = self._storage.get_study_id_from_name(link.study_name)
            self._trial_id = self._storage.get_trial_id_from_study_id_trial_number(
                study_id, link.trial
            )
            self._trial = optuna.trial.Trial(study, self._trial_id)
        return self._trial

    def report(self, progress: int, value: float) -> bool:
        trial, link = self._open(), self.link
        if PRUNED_ATTR in self._storage.get_trial(self._trial_id).user_attrs:
            return True  # another seed of this trial was pruned
        trial.report(value, progress * link.n_seeds + link.seed_index)
        if not trial.should_prune():
            return False
        trial.set_user_attr(PRUNED_ATTR, {"seed_index": link.seed_index, "progress": progress})
        return True
