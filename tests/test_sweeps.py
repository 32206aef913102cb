"""Sweeps: parallel launchers, failures that stay in their job, sweeps that continue.

End-to-end tests run ``python -m rllab3 -m ...`` on tiny budgets; a job fails on purpose with a
learning rate that makes the policy's parameters overflow (``algo.lr=1e30``).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from inprocess import wait_for
from inprocess import without_wall_time as _without_timing
from rllab3 import sweep
from rllab3.algorithms.reinforce_checkpoint import load_reinforce_checkpoint
from rllab3.launch import plan
from rllab3.launch.compose import SWEPT_KEYS_ENV, job_dirname
from rllab3.rundir import RunDir
from sweep_results import assert_same_results
from sweep_results import job_dirs as _jobs
from sweep_results import last_line as _last_line
from sweep_results import summary_stamps as _stamps

TINY = ["algo.episodes=20", "eval.episodes=3", "progress=off"]
DIVERGING_LR = "1e30"  # the policy's parameters overflow: the job raises


# ----------------------------------------------------------------------------- launchers
def test_joblib_runs_a_four_job_sweep_two_at_a_time(cli, tmp_path):
    res = cli(
        "-m", "seed=0,1,2,3", *TINY, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
        "hydra.sweep.dir=sweep", timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "Joblib.Parallel(n_jobs=2" in res.stdout
    jobs = _jobs(tmp_path / "sweep")
    assert sorted(jobs) == [f"seed={s}" for s in range(4)]
    assert all(run.is_completed() for run in jobs.values())
    assert _last_line(res) == "rllab3: sweep finished: 4 completed, 0 failed (sweep)"
    # A loky worker's argv is not the sweep's: each job records the command that runs it alone.
    command = jobs["seed=2"].file("command.txt").read_text()
    assert command.startswith("python -m rllab3 seed=2 algo.episodes=20")
    assert "hydra.run.dir=" in command


def test_submitit_local_runs_a_two_job_sweep(cli, tmp_path):
    res = cli(
        "-m", "seed=0,1", *TINY, "hydra/launcher=submitit_local", "hydra.sweep.dir=sweep",
        timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    jobs = _jobs(tmp_path / "sweep")
    assert sorted(jobs) == ["seed=0", "seed=1"]  # the subdir resolver reached the job processes
    assert all(run.is_completed() for run in jobs.values())
    assert (tmp_path / "sweep" / ".submitit").is_dir()
    command = jobs["seed=1"].file("command.txt").read_text()
    assert command.startswith("python -m rllab3 seed=1 ") and "%j" not in command
    assert _last_line(res) == "rllab3: sweep finished: 2 completed, 0 failed (sweep)"


def test_slurm_launcher_writes_the_batch_script(cli, tmp_path):
    # No cluster here: a fake sbatch keeps the script submitit writes, then refuses it.
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = '#!/bin/sh\ncp "$1" "$SBATCH_RECORD"\n'
    fake += 'echo "$SRUN_CPUS_PER_TASK" >"$SBATCH_RECORD.cpus"\nexit 1\n'
    (bin_dir / "sbatch").write_text(fake)
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 1\n")
    for tool in ("sbatch", "srun"):
        (bin_dir / tool).chmod(0o755)
    record = tmp_path / "job.sbatch"
    res = cli(
        "-m", "seed=0,1,2", "threads=2", "hydra/launcher=slurm", "hydra.launcher.partition=cpu",
        "hydra.launcher.array_parallelism=2", 'hydra.launcher.setup=["module load python/3.11"]',
        "hydra.sweep.dir=sweep",
        env={"PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "SBATCH_RECORD": str(record)},
        timeout=120,
    )  # fmt: skip
    assert res.returncode == 2  # the fake sbatch refused the submission: one line
    assert res.stderr.strip().splitlines() == [
        "rllab3: error: hydra.launcher: sbatch refused the sweep's jobs: it failed without a "
        "message (asked for partition=cpu, cpus_per_task=2, mem_gb=4, timeout_min=240)"
    ]
    # SLURM >= 22.05: the srun inside the script reads the CPU count from the environment
    assert Path(f"{record}.cpus").read_text().strip() == "2"
    script = record.read_text()
    for line in (
        "#SBATCH --partition=cpu",
        "#SBATCH --cpus-per-task=2",  # = threads, which each job pins torch/OMP/MKL to
        "#SBATCH --time=240",
        "#SBATCH --mem=4GB",
        "#SBATCH --array=0-2%2",
        "module load python/3.11",
    ):
        assert line in script.splitlines(), line


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["threads=1,2"],
            "rllab3: error: hydra.launcher.cpus_per_task: is 1 for every job of the sweep (one "
            "SLURM job array), but a job has threads=2: set hydra.launcher.cpus_per_task=2, or "
            "sweep threads in separate commands",
        ),
        (
            ["seed=0,1", "hydra.launcher.timeout_min=1"],
            "rllab3: error: hydra.launcher.signal_delay_s: got 120 with timeout_min=1: SLURM may "
            "send the signal up to 30 s earlier than asked, before the job has started training; "
            "use at most timeout_min*60 - 50 (here 10)",
        ),
    ],
)
def test_a_slurm_request_the_jobs_cannot_use_is_refused_before_submitting(cli, args, message):
    res = cli("-m", *args, "hydra/launcher=slurm", "hydra.sweep.dir=sweep", timeout=120)
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [message]


# ----------------------------------------------------------------------------- failures
@pytest.mark.parametrize(
    "launcher", ["basic", "joblib", pytest.param("submitit_local", marks=pytest.mark.slow)]
)
def test_a_failed_job_is_recorded_and_the_others_finish(cli, tmp_path, launcher):
    res = cli(
        "-m", f"algo.lr=0.005,{DIVERGING_LR},0.001", *TINY, f"hydra/launcher={launcher}",
        "hydra.sweep.dir=sweep", timeout=300,
    )  # fmt: skip
    assert res.returncode == 1, res.stderr
    jobs = _jobs(tmp_path / "sweep")
    assert sorted(jobs) == ["algo.lr=0.001", "algo.lr=0.005", "algo.lr=1e+30"]
    assert jobs["algo.lr=0.001"].is_completed() and jobs["algo.lr=0.005"].is_completed()
    failed = jobs["algo.lr=1e+30"]
    summary = failed.read_summary()
    assert summary["status"] == "failed" and summary["error"]
    assert "Traceback" in failed.file("error.log").read_text()
    assert "Traceback" not in res.stdout + res.stderr
    log = Path("sweep", "algo.lr=1e+30", "error.log")
    assert _last_line(res) == f"rllab3: sweep finished: 2 completed, 1 failed (see {log})"


def test_tally_names_failed_runs_and_unfinished_ones(tmp_path):
    for name, status in (("a", "completed"), ("b", "failed"), ("c", "failed"), ("d", None)):
        run = RunDir(tmp_path / name)
        run.ensure_writable()
        run.write_start({"seed": 0}, ["python"])
        if status:
            run.write_summary({"status": status})
    tally = sweep.SweepTally.scan(tmp_path)
    assert not tally.all_completed
    assert tally.line() == (
        f"rllab3: sweep finished: 1 completed, 2 failed, 1 unfinished (see error.log in "
        f"{tmp_path}/: b, c); to continue, re-run the sweep with hydra.sweep.dir={tmp_path}"
    )


# ----------------------------------------------------------------------------- resuming
def test_rerunning_a_sweep_runs_only_what_is_missing(cli, tmp_path):
    args = ["-m", "seed=0,1,2", *TINY, "hydra.sweep.dir=sweep"]
    first = cli(*args, timeout=300)
    assert first.returncode == 0, first.stderr
    before = _stamps(tmp_path / "sweep")

    again = cli(*args, timeout=300)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("already completed with the same config") == 3
    assert "test return" not in again.stdout  # nothing trained
    assert _stamps(tmp_path / "sweep") == before
    assert _last_line(again) == "rllab3: sweep finished: 3 completed, 0 failed (sweep)"

    shutil.rmtree(tmp_path / "sweep" / "seed=1")
    third = cli(*args, timeout=300)
    assert third.returncode == 0, third.stderr
    assert third.stdout.count("already completed with the same config") == 2
    assert third.stdout.count("test return") == 1 and "/sweep/seed=1" in third.stdout
    after = _stamps(tmp_path / "sweep")
    assert {k: v for k, v in after.items() if k != "seed=1"} == {
        k: v for k, v in before.items() if k != "seed=1"
    }
    assert RunDir(tmp_path / "sweep" / "seed=1").is_completed()


def test_unfinished_job_resumes_from_its_checkpoint(cli, tmp_path):
    # Checkpoints at episodes 7 and 14 of 20: the resumed job retrains episodes 14-19.
    args = ["-m", "seed=0,1", *TINY, "checkpoint.every_episodes=7", "hydra.sweep.dir=sweep"]
    assert cli(*args, timeout=300).returncode == 0
    run = RunDir(tmp_path / "sweep" / "seed=0")
    eval_before = run.file("eval.csv").read_bytes()
    csvs_before = {n: _without_timing(run.file(n)) for n in ("rewards.csv", "losses.csv")}
    assert load_reinforce_checkpoint(run)["counters"].episodes == 14
    # As a job killed after its last checkpoint leaves it: no summary, no models, no test.
    for name in ("summary.json", "eval.csv", "best_model.pt", "final_model.pt"):
        run.file(name).unlink()
    res = cli(*args, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "seed=0: unfinished, same config: resuming from its checkpoint" in res.stdout
    assert "seed=1: already completed" in res.stdout
    assert run.is_completed() and run.file("eval.csv").read_bytes() == eval_before
    assert len(pd.read_csv(run.file("rewards.csv"))) == 20
    assert {n: _without_timing(run.file(n)) for n in csvs_before} == csvs_before


def test_completed_run_of_another_config_is_not_replaced(cli, tmp_path):
    assert cli("-m", "seed=0,1", *TINY, "hydra.sweep.dir=sweep", timeout=300).returncode == 0
    before = _stamps(tmp_path / "sweep")
    changed = [a for a in TINY if not a.startswith("eval.")] + ["eval.episodes=4"]
    res = cli("-m", "seed=0,1", *changed, "hydra.sweep.dir=sweep", timeout=300)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "(and 1 more job directory)" in lines[0], res.stderr
    assert "holds a completed run of a different config (differs in eval.episodes)" in lines[0]
    assert _stamps(tmp_path / "sweep") == before

    res = cli("-m", "seed=0,1", *changed, "overwrite=true", "hydra.sweep.dir=sweep", timeout=300)
    assert res.returncode == 0, res.stderr
    for run in _jobs(tmp_path / "sweep").values():
        assert len(pd.read_csv(run.file("eval.csv"))) == 4


def test_plan_job_decisions(tmp_path):
    config = {"seed": 0, "algo": {"lr": 0.005}, "progress": "off", "overwrite": False}
    run = RunDir(tmp_path / "job")
    assert plan.plan_job(run, config).action is plan.Action.run
    run.ensure_writable()
    run.write_start(config, ["python"])
    assert plan.plan_job(run, config).action is plan.Action.run  # no checkpoint to resume
    run.checkpoint_dir.mkdir()
    (run.checkpoint_dir / "reinforce.pt").write_bytes(b"")
    assert plan.plan_job(run, config).action is plan.Action.resume
    other_seed = plan.plan_job(run, {**config, "seed": 1})  # an unfinished run is not cleared
    assert other_seed.action is plan.Action.refuse and "an unfinished run" in other_seed.reason
    run.write_summary({"status": "completed"})
    shown_differently = {**config, "progress": "lines"}
    assert plan.plan_job(run, shown_differently).action is plan.Action.skip
    other = plan.plan_job(run, {**config, "algo": {"lr": 0.01}})
    assert other.action is plan.Action.refuse and "algo.lr" in other.reason
    assert plan.plan_job(run, {**config, "seed": 1}, overwrite=True).action is plan.Action.run


# ----------------------------------------------------------------------------- experiments
EXPERIMENT = """\
{header}
defaults:
  - override {launcher}: joblib
experiment_name: {name}
algo:
  episodes: 20
eval:
  episodes: 3
progress: "off"
hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      seed: 0,1
"""


def _experiments(tmp_path: Path, **launchers: str) -> str:
    """Experiment files in a search path of their own: ``name="/hydra/launcher"`` etc."""
    folder = tmp_path / "extra" / "experiment"
    folder.mkdir(parents=True)
    for name, launcher in launchers.items():
        header = "# (no package header)" if name == "noglobal" else "# @package _global_"
        text = EXPERIMENT.format(header=header, launcher=launcher, name=name)
        (folder / f"{name}.yaml").write_text(text)
    return f"hydra.searchpath=[file://{tmp_path / 'extra'}]"


def test_an_experiment_file_selects_the_launcher(cli, tmp_path):
    searchpath = _experiments(
        tmp_path, par="/hydra/launcher", rel="hydra/launcher", noglobal="/hydra/launcher"
    )
    res = cli("-m", "+experiment=par", searchpath, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "Joblib.Parallel(n_jobs=2" in res.stdout
    (stamp,) = (tmp_path / "outputs" / "multirun" / "par").iterdir()
    assert sorted(_jobs(stamp)) == ["seed=0", "seed=1"]

    res = cli("-m", "+experiment=rel", searchpath, timeout=120)  # without the leading slash
    assert res.returncode != 0
    assert "Could not override 'experiment/hydra/launcher@hydra.launcher'" in res.stderr

    res = cli("-m", "+experiment=noglobal", searchpath, timeout=120)  # without @package _global_
    assert res.returncode != 0
    assert "Could not override 'hydra/launcher@experiment.hydra.launcher'" in res.stderr


def test_sweeping_over_experiments_warns_that_their_launcher_is_not_used(cli, tmp_path):
    searchpath = _experiments(tmp_path, a="/hydra/launcher", b="/hydra/launcher")
    res = cli("-m", "+experiment=a,b", searchpath, "hydra.sweep.dir=sweep", timeout=300)
    assert res.returncode == 0, res.stderr
    assert "rllab3: warning: a swept config selects hydra/launcher=joblib" in res.stderr
    assert "Joblib.Parallel" not in res.stdout + res.stderr
    assert sorted(_jobs(tmp_path / "sweep")) == ["experiment=a", "experiment=b"]


def test_job_dirname_names_swept_keys_only(monkeypatch):
    monkeypatch.setenv(SWEPT_KEYS_ENV, "experiment,seed")
    assert job_dirname(["+experiment=a", "seed=3", "algo.episodes=20"]) == "experiment=a,seed=3"
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")
    assert job_dirname(["+experiment=a", "seed=3", "progress=off"]) == "seed=3"


# ----------------------------------------------------------------------------- slow: signals
def _wait_for_rows(path: Path, rows: int, proc: subprocess.Popen, limit: float = 120) -> None:
    def enough() -> bool:
        return path.exists() and path.read_text().count("\n") > rows

    wait_for(enough, proc, f"{path} has {rows} rows", limit)


@pytest.mark.slow
def test_interrupted_sweep_resumes_to_the_same_results(tmp_path):
    budget = ["algo.episodes=1500", "eval.episodes=3", "progress=off"]
    budget.append("checkpoint.every_episodes=50")
    cmd = [sys.executable, "-m", "rllab3", "-m", "seed=0,1", *budget, "hydra.sweep.dir=sweep"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    _wait_for_rows(tmp_path / "sweep" / "seed=0" / "rewards.csv", 120, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    run = RunDir(tmp_path / "sweep" / "seed=0")
    assert run.status() == "interrupted" and not (tmp_path / "sweep" / "seed=1").exists()

    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "seed=0: unfinished, same config: resuming from its checkpoint" in res.stdout
    ref = subprocess.run(
        [sys.executable, "-m", "rllab3", *budget, "seed=0", "hydra.run.dir=ref"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert ref.returncode == 0, ref.stderr
    assert_same_results(run, tmp_path / "ref")


@pytest.mark.slow
def test_submitit_time_limit_stops_a_job_with_a_checkpoint(cli, tmp_path):
    # submitit_local sends USR2 30 s before timeout_min: the job checkpoints and ends interrupted.
    res = cli(
        "-m", "seed=0", "algo.episodes=100000", "eval.episodes=3", "progress=off",
        "checkpoint.every_episodes=100", "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=1", "hydra.sweep.dir=sweep", timeout=300,
    )  # fmt: skip
    assert res.returncode == 1, res.stderr
    (run,) = _jobs(tmp_path / "sweep").values()
    summary = run.read_summary()
    assert summary["status"] == "interrupted" and 0 < summary["train_episodes"] < 100000
    assert plan.has_checkpoint(run)
    assert "1 interrupted" in _last_line(res) and "re-run the sweep" in _last_line(res)
    assert json.loads(run.file("summary.json").read_text())["status"] == "interrupted"


# ----------------------------------------------------------------------------- pre-validation
def _count_validations(monkeypatch) -> list[int]:
    from rllab3.launch import preflight

    calls: list[int] = []
    validate = preflight.validate

    def counted(cfg):
        calls.append(1)
        return validate(cfg)

    monkeypatch.setattr(preflight, "validate", counted)
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")
    return calls


def test_a_sweep_of_many_seeds_is_validated_once_per_setting(monkeypatch, tmp_path):
    from hydra import initialize_config_dir

    from rllab3.launch import preflight
    from rllab3.launch.compose import compose_job, conf_dir
    from rllab3.launch.groups import group_keys

    calls = _count_validations(monkeypatch)
    argv = [
        "-m", "hydra/launcher=vectorized", "baseline=none,constant", "seed=range(0,3000)",
        f"hydra.sweep.dir={tmp_path}/sweep",
    ]  # fmt: skip
    checked = preflight.prevalidate(argv)
    assert len(calls) == 2  # one per baseline, not 6000
    tasks = [list(job.task) for job in checked.jobs]
    assert len(tasks) == 6000 and tasks[2999] == ["baseline=none", "seed=2999"]
    # the launcher's grouping: one composition per setting too, and one key per baseline
    composed: list[int] = []

    def compose(i: int):
        composed.append(i)
        return compose_job([*tasks[i], f"hydra.sweep.dir={tmp_path}/sweep"])

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
        keys = group_keys(tasks, compose)
    assert composed == [0, 3000] and len(set(keys)) == 2 and None not in keys
    assert keys[:3000] == [keys[0]] * 3000 and keys[3000:] == [keys[3000]] * 3000


def test_each_seed_of_a_setting_still_gets_its_range_check(monkeypatch, tmp_path):
    from rllab3.config import ConfigError
    from rllab3.launch import preflight

    calls = _count_validations(monkeypatch)
    argv = ["-m", "seed=0,1,4294967296", f"hydra.sweep.dir={tmp_path}/sweep"]
    with pytest.raises(ConfigError, match=r"^seed: got 4294967296, expected an integer in \[0"):
        preflight.prevalidate(argv)
    assert len(calls) == 2  # the setting's, then the out-of-range seed's own (its message)


def test_a_config_that_interpolates_the_seed_validates_every_job(monkeypatch, tmp_path):
    from rllab3.launch import preflight

    calls = _count_validations(monkeypatch)
    preflight.prevalidate(
        ["-m", "seed=0,1,2", "eval.seed=${seed}", f"hydra.sweep.dir={tmp_path}/s"]
    )
    assert len(calls) == 3


def test_a_sibling_seeds_existing_directory_is_still_checked(monkeypatch, tmp_path):
    from rllab3.config import ConfigError
    from rllab3.launch import preflight

    _count_validations(monkeypatch)
    (tmp_path / "sweep" / "seed=7").mkdir(parents=True)
    (tmp_path / "sweep" / "seed=7" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"seed=7.*holds no rllab3 run"):
        preflight.prevalidate(["-m", "seed=range(0,10)", f"hydra.sweep.dir={tmp_path}/sweep"])
