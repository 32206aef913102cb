"""``hydra/sweeper=optuna``: an Optuna study whose every trial runs several seeds as Hydra jobs.

    python -m rllab3 -m hydra/sweeper=optuna hydra.sweeper.n_trials=20 \\
        'algo.lr=tag(log, interval(1e-4, 1e-2))' 'algo.policy.std=interval(0.5, 3)'

Each trial's seeds (``seeds``, default [0, 1, 2]) are jobs launched through the configured
launcher (basic, joblib, submitit, vectorized), ``n_jobs // len(seeds)`` trials at a time; a
trial's value is the ``objective`` over its seeds' test returns. Jobs report to the study's
storage (default: a journal file in the sweep directory) and the pruner stops the hopeless
ones (``rllab3.tuning.trial``). Re-running the command into the same ``hydra.sweep.dir``
continues the study up to ``n_trials`` trials in all. See docs/tuning.md.
"""

# No ``from __future__ import annotations``: Hydra executes plugin modules before they are in
# sys.modules, where dataclasses look string annotations up.
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional  # noqa: UP035 (see the import note)

from hydra.core.config_store import ConfigStore
from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

SWEEP_DIR_ATTR = "rllab3_sweep_dir"  # user attribute: the sweep directory that runs the trial


@dataclass
class OptunaSweeperConf:
    _target_: str = "hydra_plugins.rllab3_optuna_sweeper.optuna_sweeper.OptunaSweeper"
    n_trials: int = 20  # trials in the study in all (a continued study runs the rest)
    direction: str = "maximize"  # maximize | minimize
    sampler: str = "tpe"  # tpe | random | grid
    sampler_seed: Optional[int] = 0  # noqa: UP045 (null: a different sample every time)
    seeds: List[int] = field(default_factory=lambda: [0, 1, 2])  # noqa: UP006
    objective: str = "mean"  # over the seeds' test returns: mean | iqm | min
    storage: Optional[str] = None  # noqa: UP045 (null: <sweep dir>/optuna.journal)
    study_name: str = "rllab3"
    pruner: str = "median"  # median | none
    n_startup_trials: int = 5  # completed trials before the pruner stops any
    n_warmup: int = 0  # episodes (SB3: env steps) of a run before it may be pruned
    report_every: int = 10  # episodes between reports (SB3 selecting by evaluation: each one)
    params: Dict[str, str] = field(default_factory=dict)  # noqa: UP006


ConfigStore.instance().store(
    group="hydra/sweeper", name="optuna", node=OptunaSweeperConf, provider="rllab3"
)


def _quoted(text: str) -> str:
    """``text`` as a quoted value of Hydra's override grammar."""
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def trial_subdir(number: int, seed: int) -> str:
    return f"trial_{number:04d}/seed={seed}"


class OptunaSweeper(Sweeper):
    def __init__(self, **settings: Any) -> None:
        self.settings = settings
        self.params: dict[str, str] = dict(settings.pop("params", None) or {})
        self.config: DictConfig | None = None
        self.hydra_context: HydraContext | None = None
        self.launcher: Any = None

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config, self.hydra_context = config, hydra_context
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    # ---- the study
    def sweep(self, arguments: list[str]) -> Any:
        from rllab3.tuning import results
        from rllab3.tuning.settings import check_settings
        from rllab3.tuning.space import parse_space

        assert self.config is not None
        check_settings(self.settings)  # rllab3.cli checked it already; a plain Hydra app too
        s = self.settings
        space = parse_space([*(f"{k}={v}" for k, v in self.params.items()), *arguments])
        self.sweep_dir = Path(str(self.config.hydra.sweep.dir))
        self.sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, self.sweep_dir / "multirun.yaml")
        study = self._study(space)
        n_trials = s["n_trials"]
        if s["sampler"] == "grid":
            n_trials = min(n_trials, space.grid_size())
        per_batch = self._trials_per_batch()
        stale = self._stale_trials(study)
        log.info(
            f"Optuna study {study.study_name!r} ({self.storage}): "
            f"{len(study.get_trials(deepcopy=False))} trials so far, {n_trials} in all, "
            f"{per_batch} at a time x {len(s['seeds'])} seeds"
            + (f"; continuing {len(stale)} unfinished" if stale else "")
        )
        job_idx = 0
        while batch := self._next_batch(study, space, stale, per_batch, n_trials):
            jobs = [job for number, params in batch for job in self._jobs(space, number, params)]
            self.launcher.launch(jobs, initial_job_idx=job_idx)
            job_idx += len(jobs)
            for number, _ in batch:
                self._tell(study, number)
            results.write_results(study, self.sweep_dir, s)
        self._finish(study)
        return None

    def _next_batch(
        self,
        study: Any,
        space: Any,
        stale: list[tuple],
        per_batch: int,
        n_trials: int,
    ) -> list[tuple]:
        """The next trials to run, (number, params) each: unfinished ones first (taken from
        ``stale``), then new ones asked of the study while it has fewer than ``n_trials``."""
        from rllab3.tuning.results import RUN_DIRS_ATTR

        batch = [stale.pop(0) for _ in range(min(per_batch, len(stale)))]
        room = min(per_batch - len(batch), n_trials - len(study.get_trials(deepcopy=False)))
        for _ in range(max(0, room)):
            trial = study.ask(space.distributions())
            trial.set_user_attr(SWEEP_DIR_ATTR, str(self.sweep_dir.absolute()))
            dirs = [trial_subdir(trial.number, seed) for seed in self.settings["seeds"]]
            trial.set_user_attr(RUN_DIRS_ATTR, dirs)
            batch.append((trial.number, dict(trial.params)))
        return batch

    def _study(self, space: Any) -> Any:
        import optuna

        from rllab3.tuning.study import make_pruner, make_sampler, open_storage, storage_spec

        s = self.settings
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.storage = storage_spec(s["storage"], self.sweep_dir)
        grid = space.grid() if s["sampler"] == "grid" else None
        return optuna.create_study(
            storage=open_storage(self.storage),
            study_name=s["study_name"],
            direction=s["direction"],
            sampler=make_sampler(s["sampler"], s["sampler_seed"], grid),
            pruner=make_pruner(s["pruner"], s["n_startup_trials"], s["n_warmup"], len(s["seeds"])),
            load_if_exists=True,
        )

    def _trials_per_batch(self) -> int:
        """``hydra.launcher.n_jobs // len(seeds)`` trials at a time (at least one; a launcher
        without ``n_jobs``, the basic one, runs its jobs one after another: one)."""
        assert self.config is not None
        n_jobs = OmegaConf.select(self.config, "hydra.launcher.n_jobs", default=None)
        if not isinstance(n_jobs, int):
            return 1
        if n_jobs < 0:
            from joblib import effective_n_jobs

            n_jobs = effective_n_jobs(n_jobs)
        return max(1, n_jobs // len(self.settings["seeds"]))

    def _stale_trials(self, study: Any) -> list[tuple]:
        """Trials a stopped run of this sweep directory left running: run again, their
        completed jobs are skipped and their interrupted ones resumed (``rllab3.sweep``)."""
        from optuna.trial import TrialState

        here = str(self.sweep_dir.absolute())
        return [
            (t.number, dict(t.params))
            for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if t.user_attrs.get(SWEEP_DIR_ATTR) == here
        ]

    def _jobs(self, space: Any, number: int, params: dict[str, Any]) -> list[list[str]]:
        """The trial's jobs: its overrides, one seed each, its run directory, and the link
        by which the job reports to its trial (a hydra override: not part of the run's config)."""
        from rllab3.tuning.trial import TRIAL_ENV, TrialLink

        s = self.settings
        jobs = []
        for index, seed in enumerate(s["seeds"]):
            link = TrialLink(
                storage=self.storage,
                study_name=s["study_name"],
                trial=number,
                seed_index=index,
                n_seeds=len(s["seeds"]),
                pruner=s["pruner"],
                n_startup_trials=s["n_startup_trials"],
                n_warmup=s["n_warmup"],
                report_every=s["report_every"],
            )
            jobs.append(
                [
                    *space.overrides(params),
                    f"seed={seed}",
                    f"hydra.sweep.subdir={_quoted(trial_subdir(number, seed))}",
                    f"++hydra.job.env_set.{TRIAL_ENV}={_quoted(link.dumps())}",
                ]
            )
        return jobs

    def _tell(self, study: Any, number: int) -> None:
        """The trial's state and value from its run directories' summaries."""
        from optuna.trial import TrialState

        from rllab3 import rundir as rd
        from rllab3.tuning.study import trial_outcome

        summaries = []
        for seed in self.settings["seeds"]:
            try:
                summaries.append(
                    rd.RunDir(self.sweep_dir / trial_subdir(number, seed)).read_summary()
                )
            except (OSError, ValueError):
                summaries.append(None)
        state, value = trial_outcome(summaries, self.settings["objective"])
        states = {"complete": TrialState.COMPLETE, "pruned": TrialState.PRUNED}
        values = value if state == "complete" else None
        try:
            study.tell(number, values, states.get(state, TrialState.FAIL), skip_if_finished=True)
        except RuntimeError as err:
            # The grid sampler calls study.stop() after the grid's last trial, which only
            # study.optimize() allows; Optuna has stored the trial by then (a finally block).
            if "Study.stop" not in str(err):
                raise
        log.info(
            f"trial {number}: {state}" + (f", value {value:.4g}" if state == "complete" else "")
        )

    def _finish(self, study: Any) -> None:
        """The results, ``best.yaml`` and the plots."""
        from rllab3.tuning import results

        summary = results.write_results(study, self.sweep_dir, self.settings)
        for note in results.write_plots(study, self.sweep_dir):
            log.info(note)
        best = results.best_trial(study)
        if best is None:
            log.info(f"no completed trial yet: {self.sweep_dir / results.RESULTS}")
            return
        run = self.sweep_dir / trial_subdir(best.number, self.settings["seeds"][0]) / ".hydra"
        try:  # the best trial's composition, as Hydra recorded it in its first seed's run
            job_config = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"))
            choices = OmegaConf.to_container(
                OmegaConf.load(run / "hydra.yaml").hydra.runtime.choices
            )
        except OSError as err:
            log.info(f"no {results.BEST}: cannot read {run}: {err}")
        else:
            results.write_best(study, self.sweep_dir, job_config, choices)
        log.info(
            f"best trial {best.number}: {summary['best_value']:.4g} with {summary['best_params']}"
            f" -> {self.sweep_dir / results.RESULTS}, {results.BEST}"
        )
