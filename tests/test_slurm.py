"""``hydra/launcher=slurm`` against a real SLURM: the one-node cluster of scripts/slurm-local.sh.

``make slurm-up`` starts the cluster, ``make test-slurm`` runs these tests (``-m slurm``; ``make
test`` and ``make test-slow`` leave them out) and prints ``sinfo`` and the jobs' ``sacct``
states, ``make slurm-down`` stops it (docs/guides/slurm.md). Without a cluster they skip,
saying why. Every sweep goes through sbatch, SLURM's job arrays, its environment, signals and
accounting.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import run_cli
from inprocess import wait_for
from rllab3.launch import plan
from rllab3.tuning import results
from sweep_results import assert_same_results, job_dirs, last_line, summary_stamps

TINY = ["algo.episodes=20", "eval.episodes=3", "progress=off"]
SLURM = ["hydra/launcher=slurm"]
DIVERGING_LR = "1e30"  # as in test_sweeps: the policy's parameters overflow, the job raises


def _why_no_slurm() -> str | None:
    """Why these tests cannot run here (None: a cluster answers and has an idle node)."""
    start = "start the one-node cluster with `make slurm-up` (docs/guides/slurm.md)"
    if not os.environ.get("SLURM_CONF"):
        return f"SLURM_CONF is not set: {start}"
    if shutil.which("sinfo") is None:
        return f"no sinfo on PATH: {start}"
    try:
        res = subprocess.run(
            ["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, timeout=30
        )
    except subprocess.TimeoutExpired:
        return f"sinfo did not answer in 30 s: {start}"
    states = res.stdout.split()
    if res.returncode != 0 or not {"idle", "mix"} & set(states):
        said = (res.stderr.strip().splitlines() or [f"node states {states}"])[-1]
        return f"no idle SLURM node ({said}): {start}"
    return None


pytestmark = pytest.mark.slurm


@pytest.fixture(autouse=True, scope="module")
def _slurm_is_up() -> None:
    """Skip (before any other fixture submits) where no cluster answers; asked only when a
    slurm test is selected, so ``make test`` never calls sinfo."""
    why = _why_no_slurm()
    if why is not None:
        pytest.skip(why)


def _job_logs(sweep_dir: Path) -> str:
    """Every job's stdout and stderr that submitit kept (``.submitit/<job id>/``)."""
    logs = sorted((sweep_dir / ".submitit").glob("*/*_log.*"))
    return "\n".join(p.read_text(errors="replace") for p in logs)


# ----------------------------------------------------------------------------- a sweep
@pytest.fixture(scope="module")
def four_jobs(tmp_path_factory):
    """A 4-job REINFORCE sweep through SLURM: its working directory and result."""
    cwd = tmp_path_factory.mktemp("four")
    args = ["-m", "seed=0,1,2,3", *TINY, *SLURM, "hydra.sweep.dir=sweep"]
    return cwd, args, _run(cwd, args)


# A safety net against a hung sweep, not a speed check: with a long study on the same 2 cores a
# 4-job sweep of 20 episodes each took more than 300 s (its jobs 1.5-4 min each; 10-20 s idle).
TIMEOUT_S = 900


def _run(cwd: Path, args: list[str], timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
    return run_cli(args, cwd, timeout=timeout)


def test_a_four_job_sweep_completes_through_sbatch(four_jobs):
    cwd, _, res = four_jobs
    assert res.returncode == 0, res.stderr
    jobs = job_dirs(cwd / "sweep")
    assert sorted(jobs) == [f"seed={s}" for s in range(4)]
    assert all(run.is_completed() for run in jobs.values())
    assert last_line(res) == "rllab3: sweep finished: 4 completed, 0 failed (sweep)"
    # With accounting (slurmdbd), submitit reads the jobs' states from sacct: no warnings.
    assert "Bypassing sacct error" not in res.stdout + res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    logs = _job_logs(cwd / "sweep")
    assert logs.count("test return") == 4


def test_completed_jobs_are_skipped_on_a_rerun(four_jobs):
    cwd, args, first = four_jobs
    assert first.returncode == 0, first.stderr
    stamps = summary_stamps(cwd / "sweep")
    again = _run(cwd, args)
    assert again.returncode == 0, again.stderr
    assert last_line(again) == "rllab3: sweep finished: 4 completed, 0 failed (sweep)"
    assert summary_stamps(cwd / "sweep") == stamps
    logs = _job_logs(cwd / "sweep")
    assert logs.count("already completed with the same config") == 4  # the array's tasks said so


def test_cpus_per_task_binds_each_job_to_its_threads(four_jobs, tmp_path):
    # threads=1 (the default): SLURM binds each job to one of the node's two cores.
    cwd, _, first = four_jobs
    assert first.returncode == 0, first.stderr
    for run in job_dirs(cwd / "sweep").values():
        assert len(run.read_meta()["machine"]["cpu_affinity"]) == 1
    for script in (cwd / "sweep" / ".submitit").glob("*/*_submission.sh"):
        assert "#SBATCH --cpus-per-task=1" in script.read_text().splitlines()
    # threads=2: both cores, and the job's config says so (its torch/OMP/MKL threads)
    res = _run(tmp_path, ["-m", "seed=0", *TINY, "threads=2", *SLURM, "hydra.sweep.dir=two"])
    assert res.returncode == 0, res.stderr
    (run,) = job_dirs(tmp_path / "two").values()
    assert run.read_meta()["machine"]["cpu_affinity"] == [0, 1]
    assert yaml.safe_load(run.file("config.yaml").read_text())["threads"] == 2


# ----------------------------------------------------------------------------- failures
def test_a_failed_job_is_recorded_and_the_others_finish(tmp_path):
    res = _run(tmp_path, ["-m", f"algo.lr=0.005,{DIVERGING_LR},0.001", *TINY, *SLURM,
                          "hydra.sweep.dir=sweep"])  # fmt: skip
    assert res.returncode == 1, res.stderr
    jobs = job_dirs(tmp_path / "sweep")
    assert jobs["algo.lr=0.001"].is_completed() and jobs["algo.lr=0.005"].is_completed()
    summary = jobs["algo.lr=1e+30"].read_summary()
    assert summary["status"] == "failed" and summary["error"]
    assert "Traceback" not in res.stdout + res.stderr
    log = Path("sweep", "algo.lr=1e+30", "error.log")
    assert last_line(res) == f"rllab3: sweep finished: 2 completed, 1 failed (see {log})"
    assert "rllab3: job failed:" in _job_logs(tmp_path / "sweep")


def test_a_request_the_cluster_cannot_meet_is_one_line(tmp_path):
    # more memory than the node has: sbatch refuses the array, nothing runs
    res = _run(tmp_path, ["-m", "seed=0,1", *TINY, *SLURM, "hydra.launcher.mem_gb=100000",
                          "hydra.sweep.dir=sweep"])  # fmt: skip
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("rllab3: error: hydra.launcher.mem_gb: sbatch refused")
    assert "Memory specification can not be satisfied" in lines[0]


def test_a_job_slurm_kills_is_one_line_that_says_how_to_continue(tmp_path):
    # SIGKILL, as SLURM's out-of-memory killer or a node failure: no result, no summary
    budget = ["algo.episodes=30000", "eval.episodes=3", "progress=off"]
    budget.append("checkpoint.every_episodes=200")
    args = ["-m", "seed=0", *budget, *SLURM, "hydra.sweep.dir=sweep"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "rllab3", *args], cwd=tmp_path, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip

    def checkpointed() -> bool:
        return any((tmp_path / "sweep").glob("*/checkpoints/*"))

    try:
        wait_for(checkpointed, proc, "the job's first checkpoint", limit=600)
    finally:  # SIGKILL to submitit's srun step (0) itself, as the OOM killer would: no handler runs
        (job_id,) = [p.name for p in (tmp_path / "sweep" / ".submitit").glob("[0-9]*")]
        subprocess.run(["scancel", "--signal=KILL", f"{job_id}.0"], check=True)
    out, err = proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 1, out + err
    assert "Traceback" not in err
    line = err.strip().splitlines()[-1] if err.strip() else out
    assert line.startswith("rllab3: error: a job ended without a result: Job ")
    assert "has not produced any output" in line and "hydra.sweep.dir=sweep" in line
    (run,) = job_dirs(tmp_path / "sweep").values()
    assert run.read_summary() is None and plan.has_checkpoint(run)  # the re-run resumes it


# ----------------------------------------------------------------------------- time limit
def test_a_job_at_its_time_limit_checkpoints_and_the_rerun_completes_it(tmp_path):
    # SLURM's 1-minute limit, its warning (USR2) 5 s before it: SLURM checks every 30 s, so the
    # signal comes 25-55 s after the start, while training runs; the job checkpoints, ends
    # interrupted, and the re-run (default limit) continues it to the uninterrupted results.
    # The training must outlast the signal whatever the trainer's speed: the value baseline with
    # 20 critic steps an episode costs about 4 ms an episode (5000 episodes in 19 s idle), so
    # 30000 episodes train for about 2 minutes (a budget of plain b = 20 episodes did not: 60000
    # finished in under 55 s once single runs ran compiled, a CI failure; 30000 earlier).
    episodes = 30_000
    budget = [f"algo.episodes={episodes}", "eval.episodes=3", "progress=off"]
    budget += ["checkpoint.every_episodes=500", "baseline=value", "baseline.epochs=20"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    ref = subprocess.Popen(  # the uninterrupted run, on the node's other core meanwhile
        [sys.executable, "-m", "rllab3", "seed=0", *budget, "hydra.run.dir=ref"],
        cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    args = ["-m", "seed=0", *budget, *SLURM, "hydra.sweep.dir=sweep"]
    limited = ["hydra.launcher.timeout_min=1", "hydra.launcher.signal_delay_s=5"]
    first = _run(tmp_path, [*args, *limited])
    assert first.returncode == 1, first.stderr
    (run,) = job_dirs(tmp_path / "sweep").values()
    summary = run.read_summary()
    assert summary["status"] == "interrupted" and 0 < summary["train_episodes"] < episodes
    assert plan.has_checkpoint(run)
    assert "SIGUSR2 received" in _job_logs(tmp_path / "sweep")
    assert "1 interrupted" in last_line(first) and "re-run the sweep" in last_line(first)

    again = _run(tmp_path, args)
    assert again.returncode == 0, again.stderr
    assert "resuming from its checkpoint" in _job_logs(tmp_path / "sweep")
    assert last_line(again) == "rllab3: sweep finished: 1 completed, 0 failed (sweep)"
    _, err = ref.communicate(timeout=TIMEOUT_S)
    assert ref.returncode == 0, err
    assert_same_results(run, tmp_path / "ref")


# ----------------------------------------------------------------------------- tuning
def test_a_tuning_study_runs_on_slurm_and_continues_from_its_journal(tmp_path):
    tune = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.seeds=[0,1]", *TINY, *SLURM]
    tune += ["algo.lr=tag(log, interval(1e-3, 1e-2))", "hydra.sweeper.pruner=none"]
    first = _run(tmp_path, [*tune, "hydra.sweeper.n_trials=4", "hydra.sweep.dir=sweep"])
    assert first.returncode == 0, first.stderr
    sweep_dir = tmp_path / "sweep"
    found = yaml.safe_load((sweep_dir / results.RESULTS).read_text())
    assert found["states"] == {"complete": 4}
    assert len(list(sweep_dir.glob("trial_*/seed=*/summary.json"))) == 8
    done = {p: p.stat().st_mtime_ns for p in sweep_dir.glob("trial_*/seed=*/summary.json")}

    more = _run(tmp_path, [*tune, "hydra.sweeper.n_trials=5", "hydra.sweep.dir=sweep"])
    assert more.returncode == 0, more.stderr
    found = yaml.safe_load((sweep_dir / results.RESULTS).read_text())
    assert found["states"] == {"complete": 5} and len(found["trials"]) == 5
    assert {p: p.stat().st_mtime_ns for p in done} == done  # the first 4 trials not run again
    assert (
        json.loads((sweep_dir / "trial_0004" / "seed=1" / "summary.json").read_text())["status"]
        == "completed"
    )
