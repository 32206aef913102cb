"""Run directories are safe (issue 12, sections 2-4): nothing is lost by starting into an
existing directory, one process writes a run, and resume checks what it resumes.

Most directories are built through ``RunDir``'s writers (no training); the CLI runs on tiny
budgets where the behaviour needs the real entrypoint (Hydra writes before rllab3 runs).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from rllab3 import rundir as rd
from rllab3.config import ConfigError, to_container
from rllab3.launch import compose, plan, preflight
from rllab3.registry import validate
from rllab3.report.runs import Run, load_run

TINY = ["algo.episodes=20", "eval.episodes=3", "progress=off"]


def _config(compose_cfg, *overrides: str) -> dict:
    config = to_container(validate(compose_cfg(list(overrides))))
    config.pop("resume", None)
    return config


def _fake_run(path: Path, config: dict, episodes: int = 5, status: str | None = None) -> Path:
    """A run directory as a run of ``config`` leaves it after ``episodes`` episodes."""
    run = rd.RunDir(path)
    run.ensure_writable()
    run.write_start(config, ["python", "-m", "rllab3"])
    with run.csv(rd.REWARDS, rd.REWARD_FIELDS) as log:
        for i in range(episodes):
            row = {"episode": i, "timesteps": 10 * i, "return": 10.0, "length": 10}
            log.write({**row, "wall_time_s": 0.1 * i})
    run.checkpoint_dir.mkdir()
    (run.checkpoint_dir / "reinforce.pt").write_bytes(b"a checkpoint")
    if status:
        run.write_summary({"status": status})
    return path


def _snapshot(path: Path) -> dict[str, tuple[bytes, int]]:
    """Every entry below ``path`` (the directory itself included) with its bytes and mtime."""
    entries = {".": (b"", path.stat().st_mtime_ns)}
    for p in sorted(path.rglob("*")):
        data = p.read_bytes() if p.is_file() else b""
        entries[str(p.relative_to(path))] = (data, p.stat().st_mtime_ns)
    return entries


def _one_error_line(res: subprocess.CompletedProcess) -> str:
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert lines[0].startswith("rllab3: error: ") and "Traceback" not in res.stderr
    return lines[0]


# ----------------------------------------------------------------------------- 2. data loss
@pytest.mark.parametrize("case", ["unfinished", "foreign+overwrite"])
def test_a_refused_start_leaves_the_directory_as_it_was(cli, tmp_path, compose_cfg, case):
    run = tmp_path / "run"
    if case.startswith("foreign"):  # another tool's files, with names rllab3 also uses
        (run / "checkpoints").mkdir(parents=True)
        (run / "checkpoints" / "epoch3.ckpt").write_bytes(b"weights")
        (run / "config.yaml").write_text("lr: 0.1\n")
    else:
        _fake_run(run, _config(compose_cfg))  # killed: no summary.json
    before = _snapshot(run)
    time.sleep(0.01)  # a later write would get a later mtime
    extra = ["overwrite=true"] if case.endswith("overwrite") else []
    line = _one_error_line(cli(*TINY, *extra, "hydra.run.dir=run"))
    if case.startswith("foreign"):
        assert "holds no rllab3 run (checkpoints, config.yaml)" in line
    else:
        assert "unfinished run" in line and "resume=true" in line and "overwrite=true" in line
    assert _snapshot(run) == before  # no .hydra/, no log, no lock, nothing rewritten


def test_refused_resume_and_a_resume_on_a_completed_run_write_nothing(cli, tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("not a run")
    line = _one_error_line(cli("resume=true", "hydra.run.dir=mine"))
    assert "holds no rllab3 run (notes.txt)" in line
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["notes.txt"]

    done = _fake_run(tmp_path / "done", {"seed": 0}, status="completed")
    before = _snapshot(done)
    res = cli("resume=true", "hydra.run.dir=done")
    assert res.returncode == 0 and "already completed; nothing to resume" in res.stderr
    assert _snapshot(done) == before


def test_overwrite_removes_only_rllab3s_own_files(tmp_path, compose_cfg):
    path = _fake_run(tmp_path / "run", _config(compose_cfg), status="completed")
    run = rd.RunDir(path)
    for name in (
        "best_model.pt",
        "error.log",
        ".hydra/config.yaml",
        "tensorboard/events.out.tfevents.1",
    ):
        run.file(name).parent.mkdir(exist_ok=True)
        run.file(name).write_text("x")
    (run.checkpoint_dir / "sb3_2048").mkdir()
    (run.checkpoint_dir / "sb3_2048" / "model.zip").write_text("x")
    (run.checkpoint_dir / ".reinforce.abc.tmp.pt").write_text("x")  # a save cut short
    mine = ["notes.txt", "checkpoints/my_analysis.ipynb", "tensorboard/mine/readme"]
    for name in mine:
        run.file(name).parent.mkdir(parents=True, exist_ok=True)
        run.file(name).write_text("mine")
    assert run.foreign_entries() == ["notes.txt"]
    run.clear()
    left = sorted(str(p.relative_to(path)) for p in path.rglob("*") if p.is_file())
    assert left == sorted([".hydra/config.yaml", *mine])


def test_plans_of_single_runs_and_sweep_jobs(tmp_path, compose_cfg):
    config = _config(compose_cfg)
    empty = rd.RunDir(tmp_path / "empty")
    assert plan.plan_run(empty, resume=False, overwrite=False).action is plan.Action.run
    assert "holds no run yet" in plan.plan_run(empty, resume=True, overwrite=False).reason
    (tmp_path / "empty" / ".hydra").mkdir(parents=True)  # what a start killed at once leaves
    assert plan.plan_job(empty, config).action is plan.Action.run

    run = rd.RunDir(_fake_run(tmp_path / "run", config))
    assert plan.plan_run(run, resume=True, overwrite=False).action is plan.Action.resume
    assert plan.plan_run(run, resume=False, overwrite=True).action is plan.Action.run
    assert plan.plan_run(run, resume=True, overwrite=True).action is plan.Action.refuse
    run.write_summary({"status": "interrupted"})
    start = plan.plan_run(run, resume=False, overwrite=False)
    assert start.action is plan.Action.refuse and "unfinished run (interrupted)" in start.reason
    assert "resume=true" in start.reason and "overwrite=true" in start.reason
    run.file(rd.SUMMARY).unlink()
    (run.checkpoint_dir / "reinforce.pt").unlink()
    (run.checkpoint_dir / ".reinforce.x.tmp.pt").write_bytes(b"")  # not a checkpoint
    fresh = plan.plan_run(run, resume=True, overwrite=False)
    assert fresh.action is plan.Action.run and "no checkpoint yet" in fresh.reason
    assert plan.plan_job(run, config).action is plan.Action.run

    foreign = rd.RunDir(tmp_path / "foreign")
    foreign.path.mkdir()
    (foreign.path / "config.yaml").write_text("x: 1\n")
    job = plan.plan_job(foreign, config, overwrite=True)
    assert job.action is plan.Action.refuse and not job.overwritable
    assert "overwrite=true" not in plan.refusal([foreign.path], job)


def test_a_sweep_over_an_unfinished_run_of_another_config_is_refused(tmp_path, compose_cfg):
    _fake_run(tmp_path / "sweep" / "seed=0", _config(compose_cfg, "seed=0", "algo.lr=0.01"))
    argv = ["-m", "seed=0,1", *TINY, f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    with pytest.raises(ConfigError, match="holds an unfinished run of a different config"):
        preflight.prevalidate(argv)


# ----------------------------------------------------------------------------- 3. one writer
def test_the_lock_admits_one_holder_and_names_it(tmp_path):
    assert rd.lock_holder(tmp_path / "run") is None and not (tmp_path / "run").exists()
    with rd.locked(tmp_path / "run"):
        holder = rd.lock_holder(tmp_path / "run")
        assert holder is not None and f"pid {os.getpid()}" in holder
        with (
            pytest.raises(
                rd.RunDirBusy, match=f"in use by another rllab3 run \\(pid {os.getpid()}"
            ),
            rd.locked(tmp_path / "run"),
        ):
            pass
    assert rd.lock_holder(tmp_path / "run") is None  # released, and the file stays
    assert (tmp_path / "run" / rd.LOCK).exists()


def test_a_sweep_into_a_locked_job_directory_is_refused(tmp_path):
    argv = ["-m", "seed=0,1", *TINY, f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    busy = pytest.raises(ConfigError, match="seed=1 is in use by another rllab3 run")
    with rd.locked(tmp_path / "sweep" / "seed=1"), busy:
        preflight.prevalidate(argv)


def test_a_second_run_into_a_running_directory_is_refused(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    args = [sys.executable, "-m", "rllab3", "algo.episodes=100000", "progress=off"]
    first = subprocess.Popen(
        [*args, "checkpoint.every_episodes=50", "hydra.run.dir=run"],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    rewards = tmp_path / "run" / rd.REWARDS
    deadline = time.monotonic() + 60
    while not (rewards.exists() and rewards.read_bytes().count(b"\n") > 20):
        assert first.poll() is None and time.monotonic() < deadline, first.stderr.read()
        time.sleep(0.05)
    hydra_record = (tmp_path / "run" / ".hydra" / "overrides.yaml").read_bytes()
    second = subprocess.run(
        [*args, "seed=1", "overwrite=true", "hydra.run.dir=run"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    line = _one_error_line(second)
    assert f"in use by another rllab3 run (pid {first.pid} on" in line
    first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=60) == 128 + signal.SIGTERM
    summary = json.loads((tmp_path / "run" / rd.SUMMARY).read_text())
    episodes = pd.read_csv(rewards)["episode"].tolist()
    assert summary["status"] == "interrupted" and episodes == list(range(len(episodes)))
    assert summary["train_episodes"] == len(episodes) and summary["seed"] == 0
    assert (tmp_path / "run" / ".hydra" / "overrides.yaml").read_bytes() == hydra_record


def test_atomic_writes_use_unique_temporary_names(tmp_path):
    target = tmp_path / "model.zip"
    with rd.atomic_path(target) as one, rd.atomic_path(target) as two:
        assert one != two and one.suffix == two.suffix == ".zip"
        one.write_text("first")
        two.write_text("second")
    # each block renamed its own file: the outer one, ending last, wins; no temporary is left
    assert target.read_text() == "first" and not list(tmp_path.glob(".*tmp*"))
    assert target.stat().st_mode & 0o777 == 0o666 & ~rd._UMASK


# ----------------------------------------------------------------------------- 4. resume
def test_resume_checks_the_csvs_and_the_budget_against_the_checkpoint(cli, tmp_path):
    res = cli(*TINY, "checkpoint.every_episodes=10", "hydra.run.dir=run")
    assert res.returncode == 0, res.stderr
    run = tmp_path / "run"
    (run / rd.SUMMARY).unlink()  # as if killed after its last checkpoint (episode 20)
    rewards = (run / rd.REWARDS).read_bytes()
    (run / rd.REWARDS).write_bytes(b"".join(rewards.splitlines(keepends=True)[:8]))
    before = _snapshot(run)
    line = _one_error_line(cli("resume=true", "hydra.run.dir=run"))
    assert f"{run / rd.REWARDS} holds 7 rows, the checkpoint 20" in line, line
    after = _snapshot(run)
    # Nothing changed but the lock's holder line and the directory's mtime (the lock was
    # taken and the write probe ran before the trainer read the checkpoint).
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    assert changed <= {".", rd.LOCK}, changed
    (run / rd.REWARDS).write_bytes(rewards)
    config = (run / rd.CONFIG).read_text()
    (run / rd.CONFIG).write_text(config.replace("episodes: 20", "episodes: 10", 1))
    line = _one_error_line(cli("resume=true", "hydra.run.dir=run"))
    assert "algo.episodes=10, but the checkpoint is at 20 episodes" in line
    assert not (run / rd.SUMMARY).exists()


def test_resume_logs_refuses_a_missing_csv_and_keeps_what_the_checkpoint_holds(tmp_path):
    run = rd.RunDir(tmp_path)
    with pytest.raises(
        rd.ResumeError, match=r"rewards\.csv is missing, the checkpoint holds 3 rows"
    ):
        rd.resume_logs(run, {rd.REWARDS: ("episode", 3)})
    rd.resume_logs(run, {rd.REWARDS: ("episode", 0)})  # nothing written yet: nothing lost
    run.file(rd.REWARDS).write_text("episode,return\n0,1.0\n1,2.0\n2,3.0\n3,4.0\n")
    renumbered = "episode,return\n0,1.0\n2,2.0\n3,3.0\n"
    run.file(rd.REWARDS).write_text(renumbered)
    with pytest.raises(rd.ResumeError, match="line 3: episode '2', expected 1"):
        rd.resume_logs(run, {rd.REWARDS: ("episode", 2)})
    assert run.file(rd.REWARDS).read_text() == renumbered  # refused before anything is cut
    run.file(rd.REWARDS).write_text("episode,return\n0,1.0\n1,2.0\n2,3.0\n3,4.0\n")
    rd.resume_logs(run, {rd.REWARDS: ("episode", 2)})
    assert run.file(rd.REWARDS).read_text() == "episode,return\n0,1.0\n1,2.0\n"
    with pytest.raises(rd.ResumeError, match=r"algo\.total_timesteps=100, but the checkpoint"):
        rd.check_budget("algo.total_timesteps", 100, 2048, "steps", slack=1024)
    rd.check_budget("algo.total_timesteps", 1500, 2048, "steps", slack=1024)  # PPO's rollout


def test_resume_refuses_overrides_that_change_the_run(cli, tmp_path, compose_cfg):
    _fake_run(tmp_path / "run", _config(compose_cfg, "seed=7", "baseline=value"))
    before = _snapshot(tmp_path / "run")
    line = _one_error_line(cli("resume=true", "seed=99", "hydra.run.dir=run"))
    assert "resume=true: seed=99 (the run has 7) would change the run" in line
    assert _snapshot(tmp_path / "run") == before


def test_overrides_that_repeat_the_run_or_only_show_it_are_accepted(tmp_path, compose_cfg):
    started = _config(compose_cfg, "seed=7", "baseline=value")
    cases = [
        ["seed=7", "baseline=value"],
        ["progress=off", "hydra.run.dir=x"],
        [],
        ["algo.lr=0.01"],  # these two would change the run
        ["baseline=none"],
    ]
    given = [_config(compose_cfg, "seed=7", "baseline=value", *c) for c in cases]
    with _hydra():
        changed = [plan._changed_by(c, g, started) for c, g in zip(cases, given, strict=True)]
    assert changed[:4] == [[], [], [], ["algo.lr"]]
    assert "baseline.name" in changed[4]


def _hydra():
    from hydra import initialize_config_dir

    return initialize_config_dir(str(compose.conf_dir()), version_base="1.3", job_name="test")


@pytest.mark.parametrize("state", ["nothing", "no checkpoint yet"])
def test_resume_without_a_checkpoint_starts_afresh_with_a_notice(cli, tmp_path, compose_cfg, state):
    if state != "nothing":  # killed before its first checkpoint, 5 episodes in
        _fake_run(tmp_path / "run", _config(compose_cfg, *TINY))
        (tmp_path / "run" / "checkpoints" / "reinforce.pt").unlink()
    res = cli("resume=true", *TINY, "hydra.run.dir=run")
    assert res.returncode == 0, res.stderr
    notice = "holds no run yet; starting it" if state == "nothing" else "no checkpoint yet"
    assert notice in res.stderr
    assert pd.read_csv(tmp_path / "run" / rd.REWARDS)["episode"].tolist() == list(range(20))
    assert rd.RunDir(tmp_path / "run").is_completed()


# ----------------------------------------------------------------------------- 4. the report
def _reported_run(path: Path, compose_cfg, returns=(100.0, 200.0)) -> rd.RunDir:
    config = _config(compose_cfg, "algo.episodes=4", f"eval.episodes={len(returns)}")
    _fake_run(path, config, episodes=4)
    run = rd.RunDir(path)
    with run.csv(rd.LOSSES, ["update", "timesteps", "loss"]) as log:
        for i in range(4):
            log.write({"update": i, "timesteps": i, "loss": 0.5})
    run.write_eval(list(returns), [int(r) for r in returns])
    summary = {"status": "completed", "algo": "reinforce", "baseline": "constant"}
    summary |= {"env": "continuous_cartpole", "seed": 0, "train_episodes": 4}
    summary |= {"eval_episodes": len(returns), "eval_return_mean": sum(returns) / len(returns)}
    run.write_summary(summary)
    return run


def _edit(path: Path, old: str, new: str) -> None:
    path.write_text(path.read_text().replace(old, new, 1))


def test_the_report_cross_checks_summary_config_and_csvs(tmp_path, compose_cfg):
    def reason(name: str, damage) -> str:
        run = _reported_run(tmp_path / name, compose_cfg)
        damage(run)
        result = load_run(run)
        assert not isinstance(result, Run), name
        return result.reason

    assert isinstance(load_run(_reported_run(tmp_path / "good", compose_cfg)), Run)
    gap = reason("gap", lambda r: _edit(r.file(rd.REWARDS), "\n2,", "\n3,"))
    assert gap == "rewards.csv: line 4: episode is not 2 (rows missing or repeated)"
    inf = reason("inf", lambda r: _edit(r.file(rd.EVAL), "200.0", "inf"))
    assert "line 3: no finite number in column 'return'" in inf
    forged = reason(
        "forged", lambda r: rd.atomic_write_json(r.file(rd.SUMMARY), {"status": "completed"})
    )
    assert forged == "summary.json has no train_episodes (a count of rewards.csv's rows)"
    longer = reason(
        "longer", lambda r: _edit(r.file(rd.SUMMARY), '"train_episodes": 4', '"train_episodes": 3')
    )
    assert longer == "rewards.csv does not match the summary: 4 rows, the summary says 3"
    other = reason("other", lambda r: _edit(r.file(rd.CONFIG), "seed: 0", "seed: 5"))
    assert other == "summary.json says seed 0, config.yaml seed 5"
    mean = reason("mean", lambda r: _edit(r.file(rd.EVAL), "200.0", "300.0"))
    assert mean == "summary.json's eval_return_mean 150.0 is not the mean of eval.csv"
    missing = reason("missing", lambda r: r.file(rd.REWARDS).unlink())
    assert missing == "no rewards.csv"
    # A config.yaml whose budget the files do not hold (all of them agreeing with each other).
    budget = reason("budget", lambda r: _edit(r.file(rd.CONFIG), "episodes: 4", "episodes: 10000"))
    assert budget == "summary.json says train_episodes 4, but config.yaml asks algo.episodes=10000"
    tests = reason("tests", lambda r: _edit(r.file(rd.CONFIG), "episodes: 2", "episodes: 100"))
    assert tests == "summary.json says eval_episodes 2, but config.yaml asks eval.episodes=100"


@pytest.mark.slow
def test_ppo_resume_checks_its_csvs_and_budget(cli, tmp_path):
    ppo = ["algo=ppo", "algo.total_timesteps=1024", "algo.n_steps=512", "algo.eval_freq=512"]
    res = cli(
        *ppo, "checkpoint.every_steps=512", "eval.episodes=2", "progress=off", "hydra.run.dir=run"
    )
    assert res.returncode == 0, res.stderr
    run = tmp_path / "run"
    (run / rd.SUMMARY).unlink()  # killed after its last checkpoint (1024 steps)
    evaluations = (run / rd.EVALUATIONS).read_text()
    (run / rd.EVALUATIONS).write_text(evaluations.splitlines(keepends=True)[0])
    best = run / "best_model.zip"
    best.write_bytes(b"not the checkpoint's")  # a refused resume must not put its copy back
    line = _one_error_line(cli("resume=true", "hydra.run.dir=run"))
    assert f"{run / rd.EVALUATIONS} holds 0 rows, the checkpoint 2" in line
    assert best.read_bytes() == b"not the checkpoint's"
    (run / rd.EVALUATIONS).write_text(evaluations)
    config = (run / rd.CONFIG).read_text()
    (run / rd.CONFIG).write_text(config.replace("total_timesteps: 1024", "total_timesteps: 100"))
    line = _one_error_line(cli("resume=true", "hydra.run.dir=run"))
    assert "algo.total_timesteps=100, but the checkpoint is at 1024 steps" in line
    assert not (run / rd.SUMMARY).exists()
