"""``hydra/sweeper=optuna``: an Optuna study whose every trial runs several seeds as Hydra jobs.

    python -m rllab3 -m hydra/sweeper=optuna hydra.sweeper.n_trials=20 \\
        'algo.lr=tag(log, interval(1e-4, 1e-2))' 'algo.policy.std=interval(0.5, 3)'

Each trial's seeds (``seeds``, default [0, 1, 2]) are jobs launched through the configured
launcher (basic, joblib, submitit, vectorized), ``n_jobs // len(seeds)`` trials at a time; a
trial's value is the ``objective`` over its seeds' test returns. Jobs report to the study's
storage (default: a journal file in the sweep directory) and the pruner stops the hopeless
ones (``rllab3.tuning.trial``). Re-running the command into the same ``hydra.sweep.dir``
continues the study up to ``n_trials`` trials in all (with the same search space, unless
``allow_space_change``). One sweeper drives a sweep directory: it holds the directory's lock
(``rllab3.rundir.locked``) for its whole life, and drives only the trials it asked for (several
sweep directories on one storage are workers of one study). See docs/guides/tuning.md.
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

from rllab3.tuning.results import SWEEP_DIR_ATTR

log = logging.getLogger(__name__)

SPACE_ATTR = "rllab3_space"  # study user attribute: the searched parameters' distributions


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
    allow_space_change: bool = False  # continue a study whose searched parameters differ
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
        self._created_files: list[Path] = []  # by a study that is starting (see _study)

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config, self.hydra_context = config, hydra_context
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    # ---- the study
    def sweep(self, arguments: list[str]) -> Any:
        """Run the study; a study that cannot start (bad settings, space or storage, a sweep
        directory another sweeper drives) is one ``rllab3: error:`` line and exit status 2,
        with nothing left behind (no trial told, no file written)."""
        from rllab3 import rundir as rd
        from rllab3.config import ConfigError
        from rllab3.messages import error_exit
        from rllab3.tuning.settings import check_settings
        from rllab3.tuning.space import parse_space

        assert self.config is not None
        self.sweep_dir = Path(str(self.config.hydra.sweep.dir))
        try:
            check_settings(self.settings)  # pre-flight checked it already; a plain Hydra app too
            space = parse_space([*(f"{k}={v}" for k, v in self.params.items()), *arguments])
            created = _missing_dirs(self.sweep_dir)
            with rd.locked(self.sweep_dir):
                try:
                    study = self._study(space)
                except ConfigError:
                    _remove_created(self.sweep_dir, created, self._created_files)
                    raise
                OmegaConf.save(self.config, self.sweep_dir / "multirun.yaml")
                self._run(study, space)
        except rd.RunDirBusy as busy:
            error_exit(
                "hydra.sweep.dir: "
                + rd.busy_message(self.sweep_dir, busy.holder, "Optuna sweeper", _ANOTHER_DIR)
            )
        except (ConfigError, rd.RunDirError) as err:
            error_exit(str(err))
        return None

    def _run(self, study: Any, space: Any) -> None:
        from rllab3.tuning import results

        s = self.settings
        n_trials = s["n_trials"]
        if s["sampler"] == "grid":
            n_trials = min(n_trials, space.grid_size())
        per_batch = self._trials_per_batch()
        stale = self._stale_trials(study, space)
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
            for number, params in batch:
                self._tell(study, number, params)
            results.write_results(study, self.sweep_dir, s)
        self._finish(study)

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
        """The study, created or loaded, its search space checked against the one it was
        searched with (``allow_space_change``: recorded anew). Files this creates are noted in
        ``_created_files`` (removed again if the study cannot start)."""
        import optuna

        from rllab3.config import ConfigError
        from rllab3.tuning.study import (
            make_pruner,
            make_sampler,
            open_storage,
            storage_error,
            storage_file,
            storage_spec,
        )

        s = self.settings
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.storage = storage_spec(s["storage"], self.sweep_dir)
        file = storage_file(self.storage)
        self._created_files = [file] if file is not None and not file.exists() else []
        grid = space.grid() if s["sampler"] == "grid" else None
        storage = open_storage(self.storage)
        sampler = make_sampler(s["sampler"], s["sampler_seed"], grid)
        pruner = make_pruner(s["pruner"], s["n_startup_trials"], s["n_warmup"], len(s["seeds"]))
        name = s["study_name"]

        def load() -> Any:
            return optuna.load_study(
                study_name=name, storage=storage, sampler=sampler, pruner=pruner
            )

        try:  # load_study writes nothing (create_study's load_if_exists logs a creation first)
            if name in {study.study_name for study in storage.get_all_studies()}:
                study = load()
            else:
                try:
                    study = optuna.create_study(
                        storage=storage,
                        study_name=name,
                        direction=s["direction"],
                        sampler=sampler,
                        pruner=pruner,
                    )
                except optuna.exceptions.DuplicatedStudyError:  # a worker created it meanwhile
                    study = load()
        except Exception as err:  # SQLAlchemy's errors of a database that is not a study's
            raise storage_error(self.storage, err) from None
        if study.direction.name.lower() != s["direction"]:
            raise ConfigError(
                "hydra.sweeper.direction",
                f"got {s['direction']!r}, but the study {name!r} in {self.storage} is to "
                f"{study.direction.name.lower()}; keep its direction or start another study",
            )
        self._check_space(study, space)
        return study

    def _check_space(self, study: Any, space: Any) -> None:
        """A continued (or shared) study keeps its searched parameters: a change is refused,
        naming it, unless ``allow_space_change`` (then the new space is recorded)."""
        from optuna.distributions import (
            check_distribution_compatibility,
            distribution_to_json,
            json_to_distribution,
        )

        from rllab3.config import ConfigError
        from rllab3.tuning.space import describe, space_changes, space_record

        recorded = study.user_attrs.get(SPACE_ATTR)
        trials = study.get_trials(deepcopy=False)
        if recorded is None and trials:  # a study rllab3 did not record: its latest trial's
            recorded = {k: distribution_to_json(d) for k, d in trials[-1].distributions.items()}
        changes = space_changes(recorded, space) if recorded is not None else []
        for key, distribution in space.distributions().items():
            try:  # what Optuna refuses within one study, whatever allow_space_change says
                if key in (recorded or {}):
                    check_distribution_compatibility(
                        json_to_distribution(recorded[key]), distribution
                    )
            except ValueError as err:
                was = describe(json_to_distribution(recorded[key]))
                raise ConfigError(
                    key,
                    f"the study {study.study_name!r} in {self.storage} searched it as {was}, "
                    f"now {describe(distribution)}: {str(err).rstrip('.').lower()} (Optuna); "
                    "start another study "
                    "(hydra.sweep.dir or hydra.sweeper.study_name)",
                ) from None
        if changes and not self.settings["allow_space_change"]:
            raise ConfigError(
                "hydra.sweeper.params",
                f"the study {study.study_name!r} in {self.storage} ({len(trials)} trials) was "
                f"searched over another space: {'; '.join(changes)}; search the same space, "
                "start another study (hydra.sweep.dir or hydra.sweeper.study_name), or pass "
                "hydra.sweeper.allow_space_change=true to continue it",
            )
        if recorded is None or changes:
            study.set_user_attr(SPACE_ATTR, space_record(space))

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

    def _stale_trials(self, study: Any, space: Any) -> list[tuple]:
        """Trials a stopped run of this sweep directory left running: run again, their
        completed jobs are skipped and their interrupted ones resumed (``rllab3.launch.plan``). The
        lock makes them stale: no other sweeper drives this directory. One whose parameters
        are not the (changed: ``allow_space_change``) space's is failed instead."""
        from optuna.trial import TrialState

        here, keys = str(self.sweep_dir.absolute()), set(space.distributions())
        stale = []
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if t.user_attrs.get(SWEEP_DIR_ATTR) != here:
                continue  # another worker's (a shared storage): its own sweeper drives it
            if set(t.params) == keys:
                stale.append((t.number, dict(t.params)))
            else:
                study.tell(t.number, state=TrialState.FAIL)
                log.info(f"trial {t.number}: fail (left running with {t.params}: not this space)")
        return stale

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

    def _tell(self, study: Any, number: int, params: dict[str, Any]) -> None:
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
        if state == "fail":  # which trial, with what, and where its seeds' error.log are
            runs = ", ".join(trial_subdir(number, seed) for seed in self.settings["seeds"])
            log.info(f"trial {number}: fail with {params} (error.log in {runs})")
        else:
            log.info(
                f"trial {number}: {state}" + (f", value {value:.4g}" if state == "complete" else "")
            )

    def _finish(self, study: Any) -> None:
        """The results, ``best.yaml`` and the plots; the log's best trial is the results'."""
        from rllab3.tuning import results

        summary = results.write_results(study, self.sweep_dir, self.settings)
        for note in results.write_plots(study, self.sweep_dir):
            log.info(note)
        if summary["best_trial"] is None:
            log.info(f"no completed trial yet: {self.sweep_dir / results.RESULTS}")
            return
        row = next(r for r in summary["trials"] if r["number"] == summary["best_trial"])
        source = Path(row.get("sweep_dir", self.sweep_dir))  # another worker's trial: its dir
        run = source / trial_subdir(row["number"], self.settings["seeds"][0]) / ".hydra"
        try:  # the best trial's composition, as Hydra recorded it in its first seed's run
            job_config = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"))
            choices = OmegaConf.to_container(
                OmegaConf.load(run / "hydra.yaml").hydra.runtime.choices
            )
        except OSError as err:
            log.info(f"no {results.BEST}: cannot read {run}: {err}")
        else:
            results.write_best(summary, self.sweep_dir, job_config, choices)
        where = f" (run by {source})" if "sweep_dir" in row else ""
        log.info(
            f"best trial {summary['best_trial']}{where}: {summary['best_value']:.4g} with "
            f"{summary['best_params']} -> {self.sweep_dir / results.RESULTS}, {results.BEST}"
        )


# a sweep directory has one driver; workers of one study share its storage from their own
_ANOTHER_DIR = "hydra.sweep.dir (each worker of a shared study has its own: docs/guides/tuning.md)"


def _missing_dirs(path: Path) -> list[Path]:
    """``path`` and its ancestors that do not exist yet, deepest first."""
    missing = []
    path = path.absolute()
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _remove_created(sweep_dir: Path, dirs: list[Path], files: list[Path]) -> None:
    """Undo a study that could not start: the files it created (the lock file, a new
    journal or SQLite file) and the directories, while empty."""
    import contextlib

    from rllab3 import rundir as rd

    if dirs:
        files = [*files, sweep_dir / rd.LOCK]
    for file in files:
        with contextlib.suppress(OSError):
            file.unlink(missing_ok=True)
    for folder in dirs:
        with contextlib.suppress(OSError):
            folder.rmdir()
