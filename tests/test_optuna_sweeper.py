"""``hydra/sweeper=optuna``: the search grammar, seeds per trial, pruning, continued studies.

The unit tests build the pieces (search space, objective, the job's reporter) against a journal
file in ``tmp_path``; the end-to-end tests run ``python -m rllab3 -m hydra/sweeper=optuna ...`` on
tiny REINFORCE budgets. A trial is pruned on purpose by capping its episodes at 10 steps
(``env.max_episode_steps=10``: every training return <= 10) after a trial that was not capped.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import subprocess
from pathlib import Path

import optuna
import pytest
import yaml
from omegaconf import OmegaConf
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

from rllab3 import rundir as rd
from rllab3.config import ConfigError
from rllab3.launch.compose import job_overrides
from rllab3.registry import validate
from rllab3.report.runs import Skipped, load_run
from rllab3.report.tuning import tuning_tables
from rllab3.rundir import RunDir
from rllab3.sweep import SweepTally
from rllab3.tuning import results
from rllab3.tuning.settings import check_settings
from rllab3.tuning.space import parse_space, probe_jobs
from rllab3.tuning.study import make_pruner, make_sampler, objective, open_storage, trial_outcome
from rllab3.tuning.trial import PRUNED_ATTR, TrialLink, TrialReporter

TINY = ["algo.episodes=20", "eval.episodes=2", "progress=off"]
TUNE = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.seeds=[0,1]", *TINY]
DEFAULTS = {
    "n_trials": 20,
    "direction": "maximize",
    "sampler": "tpe",
    "sampler_seed": 0,
    "seeds": [0, 1, 2],
    "objective": "mean",
    "storage": None,
    "study_name": "rllab3",
    "pruner": "median",
    "n_startup_trials": 5,
    "n_warmup": 0,
    "report_every": 10,
    "allow_space_change": False,
}


# ----------------------------------------------------------------------------- the grammar
def test_every_form_of_the_grammar_becomes_its_distribution():
    space = parse_space(
        [
            "algo.lr=tag(log, interval(1e-4, 1e-2))",
            "algo.policy.std=interval(0.5, 3)",
            "algo.policy.hidden_size=int(interval(8, 64))",
            "baseline.value=range(10, 40, 10)",
            "algo.gamma=range(0.9, 1.0, 0.05)",
            "baseline=choice(none, constant)",
            "+algo.net=[64,64],[32]",
            "eval.episodes=2",
        ]
    )
    d = space.distributions()
    assert d["algo.lr"] == FloatDistribution(1e-4, 1e-2, log=True)
    assert d["algo.policy.std"] == FloatDistribution(0.5, 3.0)
    assert d["algo.policy.hidden_size"] == IntDistribution(8, 64)
    assert d["baseline.value"] == IntDistribution(10, 30, step=10)
    assert d["algo.gamma"] == CategoricalDistribution([0.9, 0.95])
    assert d["baseline"] == CategoricalDistribution(["none", "constant"])
    assert d["algo.net"] == CategoricalDistribution(["[64,64]", "[32]"])
    assert space.fixed == ["eval.episodes=2"]  # a fixed value passes through
    values = {"algo.lr": 1e-3, "algo.policy.std": 1.5, "algo.policy.hidden_size": 9}
    values |= {"baseline.value": 20, "algo.gamma": 0.95, "baseline": "none", "algo.net": "[32]"}
    assert space.overrides(values) == [
        "eval.episodes=2",
        "algo.lr=0.001",
        "algo.policy.std=1.5",
        "algo.policy.hidden_size=9",
        "baseline.value=20",
        "algo.gamma=0.95",
        "baseline=none",
        "+algo.net=[32]",
    ]


def test_probe_jobs_cover_every_option_and_both_ends():
    space = parse_space(["algo.lr=interval(0.001, 0.01)", "baseline=choice(none, constant)"])
    jobs = probe_jobs(space, seed=7)
    assert ["algo.lr=0.001", "baseline=none", "seed=7"] in jobs
    assert ["algo.lr=0.01", "baseline=none", "seed=7"] in jobs
    assert ["algo.lr=0.001", "baseline=constant", "seed=7"] in jobs
    assert len(jobs) == 3


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("algo.lr=interval(0.1, 0.01)", "algo.lr"),  # the ends the wrong way round
        ("algo.lr=tag(log, interval(0, 1))", "algo.lr"),  # log of 0
        ("algo.lr=tag(log, choice(1, 2))", "algo.lr"),  # log is for intervals
        ("algo.lr=tag(exp, interval(1e-4, 1e-2))", "algo.lr"),  # an unknown tag
        ("algo.lr=tag(lg, interval(1e-4, 1e-2))", "algo.lr"),  # a typo of log
    ],
)
def test_a_space_optuna_cannot_search_names_its_key(line, key):
    with pytest.raises(ConfigError) as err:
        parse_space([line])
    assert err.value.key == key


def test_an_unknown_tag_is_one_line_listing_the_tags_before_anything_runs(cli, tmp_path):
    res = cli(*TUNE, "algo.lr=tag(lg, interval(1e-4, 1e-2))", "hydra.sweep.dir=sweep")
    assert res.returncode == 2
    assert res.stderr == (
        "rllab3: error: algo.lr: unknown tag 'lg' in tag(lg, interval(1e-4, 1e-2)); the tags "
        "are: log (tag(log, interval(a, b)): log-uniform)\n"
    )
    assert not (tmp_path / "sweep").exists()


def test_grid_needs_finite_parameters():
    space = parse_space(["algo.lr=interval(0.001, 0.01)", "baseline=none,constant"])
    with pytest.raises(ConfigError, match="grid needs choice"):
        space.grid()
    assert parse_space(["baseline=none,constant", "seed=range(0,3)"]).grid_size() == 6


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("objective", "median"),
        ("sampler", "cmaes"),
        ("pruner", "hyperband"),
        ("direction", "up"),
        ("n_trials", 0),
        ("seeds", []),
        ("seeds", [0, 0]),
    ],
)
def test_bad_settings_name_the_key(key, value):
    with pytest.raises(ConfigError) as err:
        check_settings({**DEFAULTS, key: value})
    assert err.value.key == f"hydra.sweeper.{key}"
    check_settings(DEFAULTS)  # the dataclass's defaults pass


# ----------------------------------------------------------------------------- the objective
def test_the_objective_over_the_seeds_test_returns():
    returns = [10.0, 20.0, 30.0, 100.0]
    assert objective(returns, "mean") == 40.0
    assert objective(returns, "iqm") == 25.0  # the middle two
    assert objective(returns, "min") == 10.0


def test_a_trial_is_failed_by_any_failed_seed_and_pruned_by_any_pruned_one():
    done = {"status": "completed", "eval_return_mean": 4.0}
    assert trial_outcome([done, {**done, "eval_return_mean": 2.0}], "mean") == ("complete", 3.0)
    state, value = trial_outcome([done, {"status": "pruned"}], "mean")
    assert state == "pruned" and math.isnan(value)
    assert trial_outcome([done, {"status": "failed"}], "mean")[0] == "fail"
    assert trial_outcome([done, None], "mean")[0] == "fail"  # a job that left no summary


# ----------------------------------------------------------------------------- pruning
def _link(storage: str, trial: int, seed_index: int) -> TrialLink:
    return TrialLink(storage, "s", trial, seed_index, 2, "median", 1, 0, 5)


def test_a_job_reports_per_seed_steps_and_the_median_pruner_stops_a_worse_trial(tmp_path):
    spec = str(tmp_path / "optuna.journal")
    study = optuna.create_study(
        storage=open_storage(spec),
        study_name="s",
        direction="maximize",
        pruner=make_pruner("median", 1, 0, 2),
    )
    first = study.ask()
    for seed_index, value in ((0, 30.0), (1, 40.0)):
        assert not TrialReporter(_link(spec, first.number, seed_index)).report(5, value)
    study.tell(first, 35.0)
    assert study.trials[0].intermediate_values == {10: 30.0, 11: 40.0}  # 5 episodes x 2 + seed

    second = study.ask()
    assert not TrialReporter(_link(spec, second.number, 0)).report(5, 31.0)  # above seed 0's
    worse = TrialReporter(_link(spec, second.number, 1))
    assert worse.report(5, 10.0)  # below seed 1's 40 at the same step: pruned
    assert study.trials[1].user_attrs[PRUNED_ATTR] == {"seed_index": 1, "progress": 5}
    assert TrialReporter(_link(spec, second.number, 0)).report(10, 99.0)  # the trial is pruned


# ----------------------------------------------------------------------------- end to end
def _summaries(sweep_dir: Path, trial: int, seeds: list[int]) -> list[dict]:
    return [RunDir(sweep_dir / f"trial_{trial:04d}" / f"seed={s}").read_summary() for s in seeds]


def _tune(cli, *args: str) -> subprocess.CompletedProcess:
    res = cli(*TUNE, "algo.lr=tag(log, interval(1e-3, 1e-2))", *args, "hydra.sweep.dir=sweep")
    assert res.returncode == 0, res.stderr
    return res


def test_a_study_runs_trials_of_seeds_and_writes_its_results(cli, tmp_path):
    sweep = tmp_path / "sweep"
    _tune(cli, "hydra.sweeper.n_trials=2", "hydra.sweeper.pruner=none")
    assert sorted(p.relative_to(sweep).as_posix() for p in sweep.glob("trial_*/seed=*")) == [
        "trial_0000/seed=0", "trial_0000/seed=1", "trial_0001/seed=0", "trial_0001/seed=1",
    ]  # fmt: skip
    found = yaml.safe_load((sweep / results.RESULTS).read_text())
    assert found["n_trials"] == 2 and found["objective"] == "mean"
    assert found["states"] == {"complete": 2} and set(found["best_params"]) == {"algo.lr"}
    for row in found["trials"]:
        assert set(row) == {"number", "state", "value", "params", "run_dirs"}
        assert row["run_dirs"] == [f"trial_{row['number']:04d}/seed={s}" for s in (0, 1)]
        returns = [s["eval_return_mean"] for s in _summaries(sweep, row["number"], [0, 1])]
        assert row["value"] == pytest.approx(sum(returns) / 2) and row["state"] == "complete"
    best = max(found["trials"], key=lambda r: r["value"])
    assert found["best_value"] == best["value"] and found["best_params"] == best["params"]
    assert found["best_trial"] == best["number"]
    assert (sweep / results.HISTORY_PLOT).is_file()
    best_yaml = yaml.safe_load((sweep / results.BEST).read_text())
    assert best_yaml["algo"]["lr"] == best["params"]["algo.lr"] and "seed" not in best_yaml
    assert best_yaml["hydra"]["sweeper"]["params"] == {"seed": results.HELD_OUT_SEEDS}
    assert {"override /hydra/sweeper": "basic"} in best_yaml["defaults"]


@pytest.mark.slow
def test_the_same_command_continues_the_study_and_the_pruner_stops_a_worse_trial(cli, tmp_path):
    sweep = tmp_path / "sweep"
    _tune(cli, "hydra.sweeper.n_trials=2")
    done = {p: p.stat().st_mtime_ns for p in sweep.glob("trial_*/seed=*/summary.json")}
    assert len(done) == 4
    # n_trials=3 in all: one more trial, its episodes capped at 10 steps (returns <= 10), so it
    # falls below the first trials' moving average at the same step and is pruned
    again = _tune(
        cli, "hydra.sweeper.n_trials=3", "hydra.sweeper.n_startup_trials=1",
        "hydra.sweeper.report_every=5", "env.max_episode_steps=10",
    )  # fmt: skip
    assert {p: p.stat().st_mtime_ns for p in done} == done  # trials 0 and 1 not run again
    found = yaml.safe_load((sweep / results.RESULTS).read_text())
    assert [r["state"] for r in found["trials"]] == ["complete", "complete", "pruned"]
    pruned = _summaries(sweep, 2, [0, 1])
    assert {s["status"] for s in pruned} == {"pruned"}
    assert all(s["train_episodes"] < 20 for s in pruned)
    tally = SweepTally.scan(sweep)
    assert (len(tally.completed), len(tally.pruned), tally.all_completed) == (4, 2, True)
    assert "4 completed, 0 failed, 2 pruned" in again.stdout
    third = _tune(cli, "hydra.sweeper.n_trials=3")  # a complete study: nothing more to run
    assert "Launching" not in third.stdout + third.stderr


def test_a_bad_sweeper_key_is_one_line_and_starts_nothing(cli, tmp_path):
    res = cli(*TUNE, "hydra.sweeper.objective=median", "algo.lr=interval(1e-3, 1e-2)",
              "hydra.sweep.dir=sweep")  # fmt: skip
    assert res.returncode == 2
    assert res.stderr.strip() == (
        "rllab3: error: hydra.sweeper.objective: got 'median'; choose one of: mean, iqm, min"
    )
    assert not (tmp_path / "sweep").exists()


def test_a_searched_value_that_fails_validation_is_refused_before_the_study(cli, tmp_path):
    res = cli(*TUNE, "algo.lr=0.001", "eval.model=choice(best, worst)", "hydra.sweep.dir=sweep")
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "eval.model" in res.stderr and "worst" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "sweep").exists()


@pytest.mark.slow
def test_a_failing_trial_is_recorded_and_the_study_goes_on_with_joblib(cli, tmp_path):
    res = cli(
        "-m", "hydra/sweeper=optuna", "hydra.sweeper.seeds=[0]", *TINY,
        "hydra.sweeper.sampler=grid", "hydra.sweeper.n_trials=5", "algo.lr=choice(1e-3, 1e30)",
        "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweep.dir=sweep",
    )  # fmt: skip
    assert res.returncode == 1, res.stderr  # a failed job: the sweep's usual exit status
    assert "Joblib.Parallel(n_jobs=2" in res.stdout  # both trials in one batch
    found = yaml.safe_load((tmp_path / "sweep" / results.RESULTS).read_text())
    assert found["n_trials"] == 2  # the grid's size, not n_trials
    states = {r["params"]["algo.lr"]: r["state"] for r in found["trials"]}
    assert states == {1e-3: "complete", 1e30: "fail"}
    assert found["best_params"] == {"algo.lr": 1e-3}


@pytest.mark.slow
def test_best_yaml_reruns_the_best_trial_on_more_seeds(cli, tmp_path):
    res = cli(*TUNE, "hydra.sweeper.n_trials=1", "algo.lr=interval(1e-3, 1e-2)",
              "hydra.sweep.dir=sweep")  # fmt: skip
    assert res.returncode == 0, res.stderr
    (tmp_path / "conf" / "experiment").mkdir(parents=True)
    shutil.copy(tmp_path / "sweep" / results.BEST, tmp_path / "conf" / "experiment" / "best.yaml")
    rerun = cli("-m", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "+experiment=best",
                "seed=100,101", "hydra.sweep.dir=rerun")  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    tuned = _summaries(tmp_path / "sweep", 0, [0])[0]
    config = yaml.safe_load((tmp_path / "rerun" / "seed=100" / "config.yaml").read_text())
    assert (
        config["algo"]["lr"]
        == yaml.safe_load(
            (tmp_path / "sweep" / "trial_0000" / "seed=0" / "config.yaml").read_text()
        )["algo"]["lr"]
    )
    assert tuned["status"] == "completed"


@pytest.mark.slow
def test_a_trial_of_seeds_trains_as_one_group_with_the_vectorized_launcher(cli, tmp_path):
    res = cli(*TUNE, "hydra.sweeper.n_trials=2", "algo.lr=interval(1e-3, 1e-2)",
              "hydra/launcher=vectorized", "hydra.launcher.n_jobs=2",
              "hydra.sweep.dir=sweep")  # fmt: skip
    assert res.returncode == 0, res.stderr
    meta = RunDir(tmp_path / "sweep" / "trial_0000" / "seed=1").read_meta()
    assert meta["group"]["seeds"] == [0, 1]
    found = yaml.safe_load((tmp_path / "sweep" / results.RESULTS).read_text())
    assert [r["state"] for r in found["trials"]] == ["complete", "complete"]


@pytest.mark.parametrize("name", ["tune_reinforce", "tune_sac"])
def test_the_tuning_experiments_compose_and_validate_at_every_probe(name, compose_cfg):
    jobs = job_overrides(["-m", f"+experiment={name}"])
    assert jobs and all(job[-1] == "seed=0" for job in jobs)
    for job in jobs:
        validate(OmegaConf.masked_copy(cfg := compose_cfg(job), [k for k in cfg if k != "hydra"]))
    swept = {line.split("=", 1)[0] for job in jobs for line in job} - {"seed"}
    expected = {
        "tune_reinforce": {"algo.lr", "algo.policy.std", "baseline.value"},
        "tune_sac": {"algo.learning_rate", "algo.tau", "algo.batch_size"},
    }[name]
    assert expected <= swept


def test_the_report_lists_a_pruned_run_as_skipped_and_tabulates_the_trials(tmp_path):
    run = RunDir(tmp_path / "sweep" / "trial_0001" / "seed=0")
    run.ensure_writable()
    run.write_summary({"status": "pruned", "train_episodes": 10})
    skipped = load_run(run)
    assert isinstance(skipped, Skipped) and "pruned" in skipped.reason
    rows = [
        {"number": 0, "state": "complete", "value": 50.0, "params": {"algo.lr": 0.001},
         "run_dirs": ["trial_0000/seed=0"]},
        {"number": 1, "state": "pruned", "value": None, "params": {"algo.lr": 0.01},
         "run_dirs": ["trial_0001/seed=0"]},
    ]  # fmt: skip
    study = {"study_name": "s", "objective": "mean", "seeds": [0], "direction": "maximize"}
    (tmp_path / "sweep" / results.RESULTS).write_text(
        yaml.safe_dump({**study, "best_trial": 0, "trials": rows})
    )
    (table,) = tuning_tables([tmp_path])
    assert table.header == ["Trial", "State", "Value", "algo.lr", "Runs"]
    assert table.cells == [["0", "complete", "50", "0.001", "1"], ["1", "pruned", "—", "0.01", "1"]]


@pytest.mark.slow
def test_a_trial_a_stopped_sweep_left_running_is_finished_skipping_its_completed_seeds(
    cli, tmp_path
):
    from hydra_plugins.rllab3_optuna_sweeper.optuna_sweeper import SWEEP_DIR_ATTR

    sweep = tmp_path / "sweep"
    _tune(cli, "hydra.sweeper.n_trials=1")
    # As a sweep killed in trial 1 leaves it: running in the storage, one seed completed
    storage = open_storage(str(sweep / "optuna.journal"))
    study = optuna.load_study(study_name="rllab3", storage=storage)
    study.enqueue_trial(study.trials[0].params)  # trial 0's config: its seed 0 run is valid
    trial = study.ask(parse_space(["algo.lr=tag(log, interval(1e-3, 1e-2))"]).distributions())
    trial.set_user_attr(SWEEP_DIR_ATTR, str(sweep))
    trial.set_user_attr(results.RUN_DIRS_ATTR, ["trial_0001/seed=0", "trial_0001/seed=1"])
    shutil.copytree(sweep / "trial_0000" / "seed=0", sweep / "trial_0001" / "seed=0")
    done = (sweep / "trial_0001" / "seed=0" / "summary.json").stat().st_mtime_ns
    again = _tune(cli, "hydra.sweeper.n_trials=2")
    assert "continuing 1 unfinished" in again.stdout + again.stderr
    assert (sweep / "trial_0001" / "seed=0" / "summary.json").stat().st_mtime_ns == done
    assert "skip" in again.stdout
    found = yaml.safe_load((sweep / results.RESULTS).read_text())
    assert [r["state"] for r in found["trials"]] == ["complete", "complete"]


def test_an_rdb_storage_holds_the_study_and_the_same_command_continues_it(cli, tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    _tune(cli, "hydra.sweeper.n_trials=1", "hydra.sweeper.pruner=none",
          f"hydra.sweeper.storage={url}")  # fmt: skip
    _tune(cli, "hydra.sweeper.n_trials=2", "hydra.sweeper.pruner=none",
          f"hydra.sweeper.storage={url}")  # fmt: skip
    assert not (tmp_path / "sweep" / "optuna.journal").exists()  # the URL, not the default
    study = optuna.load_study(study_name="rllab3", storage=url)
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE"]
    found = yaml.safe_load((tmp_path / "sweep" / results.RESULTS).read_text())
    assert [r["value"] for r in found["trials"]] == [t.value for t in study.trials]


@pytest.mark.slow
def test_an_sb3_trial_is_pruned_at_a_model_selection_evaluation(cli, tmp_path):
    """PPO reports each model-selection evaluation; a trial whose evaluations fall below the
    earlier trial's at the same step (its episodes capped at 5 steps) stops there."""
    ppo = ["algo=ppo", "algo.total_timesteps=2048", "algo.n_steps=256", "algo.eval_freq=256",
           "algo.eval_episodes=3", "eval.episodes=2", "progress=off"]  # fmt: skip
    base = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.seeds=[0]", *ppo,
            "algo.learning_rate=tag(log, interval(1e-4, 1e-3))", "hydra.sweep.dir=sweep",
            "hydra.sweeper.n_startup_trials=1"]  # fmt: skip
    res = cli(*base, "hydra.sweeper.n_trials=1")
    assert res.returncode == 0, res.stderr
    res = cli(*base, "hydra.sweeper.n_trials=2", "env.max_episode_steps=5")
    assert res.returncode == 0, res.stderr
    found = yaml.safe_load((tmp_path / "sweep" / results.RESULTS).read_text())
    assert [r["state"] for r in found["trials"]] == ["complete", "pruned"]
    (pruned,) = _summaries(tmp_path / "sweep", 1, [0])
    assert pruned["status"] == "pruned" and pruned["train_timesteps"] < 2048


# ----------------------------------------------------------------------------- one driver a study
# The sweeper in this process, its launcher replaced by one that writes each job's summary (its
# value from the job's algo.lr, or failed): the sweeper's own logic, without training.
class _SummaryLauncher:
    def __init__(self, sweep_dir: Path, fail: bool = False) -> None:
        self.sweep_dir, self.fail, self.jobs = sweep_dir, fail, 0

    def launch(self, jobs: list[list[str]], initial_job_idx: int) -> None:
        for job in jobs:
            over = dict(line.split("=", 1) for line in job)
            run = RunDir(self.sweep_dir / over["hydra.sweep.subdir"].strip("'"))
            run.ensure_writable()
            value = 1000 * float(over["algo.lr"])
            run.write_summary(
                {"status": "failed"}
                if self.fail
                else {"status": "completed", "eval_return_mean": value}
            )
        self.jobs += len(jobs)


def _sweep(sweep_dir: Path, space: list[str], fail: bool = False, **settings):
    """Run a study of ``space`` in ``sweep_dir`` (one seed; no plots); the sweeper."""
    from hydra_plugins.rllab3_optuna_sweeper.optuna_sweeper import OptunaSweeper

    sweeper = OptunaSweeper(**{**DEFAULTS, "seeds": [0], "pruner": "none", **settings})
    sweeper.config = OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep_dir)}}})
    sweeper.launcher = _SummaryLauncher(sweep_dir, fail)
    sweeper.sweep(space)
    return sweeper


@pytest.fixture
def no_plots(monkeypatch):
    monkeypatch.setattr(results, "write_plots", lambda study, sweep_dir: [])


def _refused(capsys, run) -> str:
    """``run()``'s one error line (it must exit with status 2)."""
    with pytest.raises(SystemExit) as stop:
        run()
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rllab3: error: "), err
    return err.strip()


def test_a_second_sweeper_on_a_driven_sweep_directory_is_refused_and_changes_nothing(cli, tmp_path):
    """Issue 28 item 2: the second sweeper "continued" the first's running trial and failed it."""
    from hydra_plugins.rllab3_optuna_sweeper.optuna_sweeper import SWEEP_DIR_ATTR

    sweep = tmp_path / "sweep"
    space = "algo.lr=tag(log, interval(1e-3, 1e-2))"
    study = optuna.create_study(
        storage=open_storage(str(sweep / "optuna.journal")), study_name="rllab3"
    )
    running = study.ask(parse_space([space]).distributions())  # the first sweeper's trial 0
    running.set_user_attr(SWEEP_DIR_ATTR, str(sweep))
    with rd.locked(sweep):  # the first sweeper, as it holds the directory
        before = {p: p.read_bytes() for p in sweep.rglob("*")}
        res = cli(*TUNE, space, "hydra.sweeper.n_trials=2", "hydra.sweep.dir=sweep")
        assert res.returncode == 2, res.stderr
        assert res.stderr.startswith(
            f"rllab3: error: hydra.sweep.dir: sweep is in use by another Optuna sweeper "
            f"(pid {os.getpid()} on "
        )
        assert res.stderr.count("\n") == 1 and "Launching" not in res.stdout
        assert {p: p.read_bytes() for p in sweep.rglob("*")} == before  # nothing written
    (trial,) = optuna.load_study(
        study_name="rllab3", storage=open_storage(str(sweep / "optuna.journal"))
    ).trials
    assert trial.state.name == "RUNNING"  # the first sweeper's trial, untouched


def test_the_lock_is_held_for_the_sweepers_whole_life(tmp_path, no_plots):
    sweep = tmp_path / "sweep"
    holders = []

    class Watching(_SummaryLauncher):
        def launch(self, jobs, initial_job_idx):
            holders.append(rd.lock_holder(sweep))
            super().launch(jobs, initial_job_idx)

    from hydra_plugins.rllab3_optuna_sweeper.optuna_sweeper import OptunaSweeper

    sweeper = OptunaSweeper(**{**DEFAULTS, "seeds": [0], "n_trials": 2})
    sweeper.config = OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}})
    sweeper.launcher = Watching(sweep)
    sweeper.sweep(["algo.lr=interval(1e-3, 1e-2)"])
    assert len(holders) == 2 and all(f"pid {os.getpid()} on " in h for h in holders)
    assert rd.lock_holder(sweep) is None  # released at the end


def test_a_worker_that_loses_the_race_to_create_the_study_joins_it(tmp_path, monkeypatch, no_plots):
    real = optuna.create_study

    def racing(**kwargs):
        real(**kwargs)  # another worker on the shared storage creates the study first
        return real(**kwargs)

    monkeypatch.setattr(optuna, "create_study", racing)
    sweeper = _sweep(tmp_path / "b", ["algo.lr=interval(1e-3, 1e-2)"], n_trials=1)
    assert sweeper.launcher.jobs == 1


@pytest.mark.parametrize("sampler", ["tpe", "random"])
def test_a_continued_study_and_two_workers_never_replay_a_draw(tmp_path, sampler):
    """Issue 28 item 4: with sampler_seed fixed, a continued study's trial repeated trial 0."""
    spec = str(tmp_path / "optuna.journal")
    space = {"algo.lr": FloatDistribution(1e-4, 1e-2, log=True)}

    def driver(storage: str = spec) -> optuna.Study:  # as a sweeper process opens the study
        return optuna.create_study(
            storage=open_storage(storage), study_name="s", direction="maximize",
            sampler=make_sampler(sampler, 0, None), load_if_exists=True,
        )  # fmt: skip

    first = driver()
    trial_0 = first.ask(space)
    first.tell(trial_0, 1.0)
    again = driver()  # the same command again: the study continues
    trial_1 = again.ask(space)
    again.tell(trial_1, 2.0)
    worker_a, worker_b = driver(), driver()  # two workers open the study in the same state
    drawn = [trial_0, trial_1, worker_a.ask(space), worker_b.ask(space)]
    assert len({t.params["algo.lr"] for t in drawn}) == 4
    assert driver(str(tmp_path / "other.journal")).ask(space).params == trial_0.params  # seeded


def test_continuing_with_another_search_space_is_refused_unless_allowed(tmp_path, capsys, no_plots):
    sweep = tmp_path / "sweep"
    _sweep(sweep, ["algo.lr=tag(log, interval(1e-3, 1e-2))"], n_trials=1)
    journal = (sweep / "optuna.journal").read_bytes()
    changed = ["algo.lr=tag(log, interval(1e-3, 1e-1))", "baseline.value=int(interval(0, 9))"]
    err = _refused(capsys, lambda: _sweep(sweep, changed, n_trials=2))
    assert err.startswith("rllab3: error: hydra.sweeper.params: the study 'rllab3' in ")
    assert (
        "(1 trials) was searched over another space: algo.lr was tag(log, interval(0.001, 0.01)), "
        "now tag(log, interval(0.001, 0.1)); baseline.value is new (int(interval(0, 9))); "
    ) in err
    assert "hydra.sweeper.allow_space_change=true" in err
    assert (sweep / "optuna.journal").read_bytes() == journal  # nothing told, nothing recorded
    allowed = _sweep(sweep, changed, n_trials=2, allow_space_change=True)
    assert allowed.launcher.jobs == 1
    assert _sweep(sweep, changed, n_trials=3).launcher.jobs == 1  # the space it now records
    linear = ["algo.lr=interval(1e-3, 1e-1)", "baseline.value=int(interval(0, 9))"]
    err = _refused(capsys, lambda: _sweep(sweep, linear, n_trials=4, allow_space_change=True))
    assert err.startswith("rllab3: error: algo.lr: the study 'rllab3' in ")
    assert "cannot set different log configuration to the same parameter name (Optuna)" in err
    err = _refused(capsys, lambda: _sweep(sweep, changed, n_trials=4, direction="minimize"))
    assert err.startswith("rllab3: error: hydra.sweeper.direction: got 'minimize', but the study")
    found = yaml.safe_load((sweep / results.RESULTS).read_text())
    assert [set(r["params"]) for r in found["trials"]] == [
        {"algo.lr"}, {"algo.lr", "baseline.value"}, {"algo.lr", "baseline.value"},
    ]  # fmt: skip


def test_a_shared_storage_workers_log_and_results_agree_and_name_the_other_sweep_dir(
    tmp_path, caplog, no_plots
):
    caplog.set_level(logging.INFO)
    storage = str(tmp_path / "shared.journal")
    space = ["algo.lr=interval(1e-3, 1e-2)"]
    _sweep(tmp_path / "a", space, n_trials=2, storage=storage)
    caplog.clear()
    _sweep(tmp_path / "b", space, n_trials=3, storage=storage)
    found = yaml.safe_load((tmp_path / "b" / results.RESULTS).read_text())
    assert [r.get("sweep_dir") for r in found["trials"]] == [str(tmp_path / "a")] * 2 + [None]
    best = found["trials"][found["best_trial"]]
    assert found["best_value"] == best["value"] == max(r["value"] for r in found["trials"])
    (line,) = [r.getMessage() for r in caplog.records if r.getMessage().startswith("best trial")]
    run_by = f" (run by {tmp_path / 'a'})" if "sweep_dir" in best else ""
    assert line.startswith(f"best trial {found['best_trial']}{run_by}: {found['best_value']:.4g} ")


def test_a_failed_trial_is_named_with_its_params_and_run_directories(tmp_path, caplog, no_plots):
    caplog.set_level(logging.INFO)
    _sweep(tmp_path / "sweep", ["algo.lr=choice(0.001, 0.002)"], fail=True, n_trials=2)
    lines = [r.getMessage() for r in caplog.records if ": fail with " in r.getMessage()]
    assert sorted(lines) == [
        "trial 0: fail with {'algo.lr': 0.001} (error.log in trial_0000/seed=0)",
        "trial 1: fail with {'algo.lr': 0.002} (error.log in trial_0001/seed=0)",
    ] or sorted(lines) == [
        "trial 0: fail with {'algo.lr': 0.002} (error.log in trial_0000/seed=0)",
        "trial 1: fail with {'algo.lr': 0.001} (error.log in trial_0001/seed=0)",
    ]
    tally = SweepTally.scan(tmp_path / "sweep")  # the sweep's last line: each trial's seed dir
    assert f"(see error.log in {tmp_path / 'sweep'}/: trial_0000/seed=0, trial_0001/seed=0)" in (
        tally.line()
    )


# ----------------------------------------------------------------------------- bad storages
def _bad_storage(tmp_path: Path, case: str) -> tuple[str, str]:
    """A storage of ``case`` and the message's expected part."""
    (tmp_path / "a_file").write_text("x")
    if case == "directory":
        return str(tmp_path), f"{tmp_path} is a directory; give a journal file's path"
    if case == "no driver":
        return "mysql://user:secret@nohost/db", "mysql://user:***@nohost/db: no database driver"
    if case == "under a file":
        return str(tmp_path / "a_file" / "x.journal"), f"{tmp_path / 'a_file'} is not a directory"
    if case == "unwritable":
        if os.geteuid() == 0:
            pytest.skip("root writes into a read-only directory ('under a file' covers it)")
        (tmp_path / "ro").mkdir(mode=0o500)
        return str(tmp_path / "ro" / "sub" / "x.journal"), "Permission denied"
    if case == "corrupt journal (bytes)":
        (tmp_path / "bad.journal").write_bytes(b"\xff\n")
        return str(tmp_path / "bad.journal"), "is not a readable Optuna journal (UnicodeDecodeError"
    if case == "corrupt journal (json)":
        (tmp_path / "bad.journal").write_bytes(b"\xff\xfe\x00bad")
        return str(tmp_path / "bad.journal"), "is not a readable Optuna journal (AssertionError"
    assert case == "corrupt sqlite"
    (tmp_path / "bad.db").write_text("not a database")
    return f"sqlite:///{tmp_path / 'bad.db'}", "file is not a database"


@pytest.mark.parametrize(
    "case",
    ["directory", "no driver", "under a file", "unwritable", "corrupt journal (bytes)",
     "corrupt journal (json)", "corrupt sqlite"],
)  # fmt: skip
def test_a_bad_storage_is_one_line_and_leaves_no_sweep_directory(tmp_path, capsys, case):
    storage, expected = _bad_storage(tmp_path, case)
    sweep = tmp_path / "outputs" / "opt"
    err = _refused(capsys, lambda: _sweep(sweep, ["algo.lr=interval(1e-3, 1e-2)"], storage=storage))
    assert err.startswith("rllab3: error: hydra.sweeper.storage: ") and expected in err, err
    assert not (tmp_path / "outputs").exists()


def test_a_bad_storage_on_the_command_line_is_one_line(cli, tmp_path):
    res = cli(*TUNE, "algo.lr=interval(1e-3, 1e-2)", f"hydra.sweeper.storage={tmp_path}",
              "hydra.sweep.dir=sweep")  # fmt: skip
    assert res.returncode == 2
    assert res.stderr == (
        f"rllab3: error: hydra.sweeper.storage: {tmp_path} is a directory; give a journal file's "
        f"path (e.g. {tmp_path}/optuna.journal) or an RDB URL (sqlite:///study.db)\n"
    )
    assert not (tmp_path / "sweep").exists()
