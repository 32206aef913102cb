"""The ``logger`` group (rllab3.tracking) with the real MLflow and W&B, offline, tiny budgets.

Every tracker writes under the test's tmp_path: MLflow's SQLite store and W&B's offline runs
into ``<cwd>/outputs/`` (the CLI runs in tmp_path), W&B's caches into tmp_path too.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import struct
import sys
import time
import zlib
from pathlib import Path

import pandas as pd
import pytest

from rllab3 import validation
from rllab3.config import ConfigError
from rllab3.registry import validate
from rllab3.validation import check_logger

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")  # this process reads the store too
pytest.importorskip("mlflow")
pytest.importorskip("wandb")

TINY = ["algo.episodes=60", "eval.episodes=3", "progress=off", "logger.send_every=25"]
PPO = ["algo=ppo", "algo.total_timesteps=1024", "algo.n_steps=256", "algo.eval_freq=512"]
PPO += ["algo.eval_episodes=2", "eval.episodes=2", "progress=off"]


@pytest.fixture(scope="session")
def empty_store(tmp_path_factory) -> Path:
    """An MLflow SQLite store with its tables made (MLflow's migrations take seconds)."""
    from mlflow.tracking import MlflowClient

    path = tmp_path_factory.mktemp("mlflow") / "mlflow.db"
    MlflowClient(f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture
def store(tmp_path, empty_store) -> Path:
    """``outputs/`` of the test's working directory, holding a copy of the empty store."""
    import shutil

    (tmp_path / "outputs").mkdir()
    shutil.copyfile(empty_store, tmp_path / "outputs" / "mlflow.db")
    return tmp_path / "outputs"


@pytest.fixture
def wandb_env(tmp_path, monkeypatch):
    """W&B's own caches and settings under tmp_path (for this process and its children)."""
    env = {f"WANDB_{k}_DIR": str(tmp_path / f"wandb-{k.lower()}") for k in ("DATA", "CACHE")}
    env["WANDB_CONFIG_DIR"] = str(tmp_path / "wandb-config")
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    return env


# ----------------------------------------------------------------------------- composition
@pytest.mark.parametrize("option", ["none", "tensorboard", "mlflow", "wandb", "many"])
def test_each_logger_option_composes_and_validates(compose_cfg, option):
    run = validate(compose_cfg([f"logger={option}"]))
    on = {
        "none": set(),
        "tensorboard": {"tensorboard"},
        "mlflow": {"mlflow"},
        "wandb": {"wandb"},
        "many": {"tensorboard", "mlflow", "wandb"},
    }[option]
    from rllab3.tracking import trackers

    assert set(trackers(run.logger)) == on
    if run.logger.mlflow is not None:
        assert run.logger.mlflow.tracking_uri == "sqlite:///outputs/mlflow.db"
    if run.logger.wandb is not None:
        assert run.logger.wandb.mode.value == "offline"


def test_trackers_combine_and_the_old_tensorboard_key_still_works(compose_cfg):
    run = validate(compose_cfg(["logger=mlflow", "logger.tensorboard=true"]))
    assert run.logger.tensorboard and run.logger.mlflow is not None and run.logger.wandb is None
    assert validate(compose_cfg(["logger.tensorboard=true"])).logger.tensorboard
    run = validate(compose_cfg(["logger=wandb", "logger.wandb.mode=online", "logger.video=true"]))
    assert run.logger.wandb.mode.value == "online" and run.logger.video


@pytest.mark.parametrize(
    ("overrides", "key", "says"),
    [
        (["logger=mlflow", "+logger.mlflow.uri=x"], "logger.mlflow.uri", "tracking_uri"),
        (["logger=wandb", "logger.wandb.mode=sometimes"], "logger.wandb.mode", "offline"),
        (["logger.send_every=0"], "logger.send_every", "positive"),
        (["logger.video=true"], "logger.video", "logger=mlflow, wandb or many"),
        (["logger.mlflow=3"], "logger.mlflow", "mapping"),
        (["logger=mlflow", "logger.mlflow.timeout_s=0"], "logger.mlflow.timeout_s", "positive"),
        (["logger=mlflow", "logger.mlflow.retries=11"], "logger.mlflow.retries", "[0, 10]"),
        (["logger=wandb", "logger.wandb.timeout_s=-1"], "logger.wandb.timeout_s", "positive"),
        (["logger.finish_timeout_s=0"], "logger.finish_timeout_s", "positive"),
        (["logger.finish_timeout_s=inf"], "logger.finish_timeout_s", "inf and nan"),
    ],
)
def test_bad_logger_values_name_the_key(compose_cfg, overrides, key, says):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == key and says in str(err.value)


def test_an_old_logger_section_gets_the_timeouts_at_their_defaults(compose_cfg):
    """A config.yaml from before the timeouts: the same config as today's defaults (a sweep
    continued after the upgrade is not refused as a different config)."""
    from rllab3.config import to_container, with_added_keys

    new = to_container(validate(compose_cfg(["logger=many"])))["logger"]
    old = {k: v for k, v in new.items() if k != "finish_timeout_s"}
    old["mlflow"] = {"tracking_uri": new["mlflow"]["tracking_uri"], "experiment": None}
    old["wandb"] = {k: v for k, v in new["wandb"].items() if k != "timeout_s"}
    assert with_added_keys({"logger": old})["logger"] == new
    assert new["mlflow"]["timeout_s"] == 10 and new["mlflow"]["retries"] == 2
    assert new["wandb"]["timeout_s"] == 30 and new["finish_timeout_s"] == 120


def test_a_missing_tracker_package_names_the_extra(compose_cfg, monkeypatch):
    run = validate(compose_cfg(["logger=many"]))
    real = validation.importlib.util.find_spec
    monkeypatch.setattr(
        validation.importlib.util,
        "find_spec",
        lambda name, *a: None if name == "wandb" else real(name, *a),
    )
    with pytest.raises(ConfigError) as err:
        check_logger(run.logger)
    assert str(err.value) == (
        "logger.wandb: the wandb package needs the tracking extra: make setup EXTRAS=tracking "
        "(or uv sync --extra tracking; pip install 'rllab3[tracking]')"
    )


def test_a_bad_logger_key_is_one_line_and_no_run_dir(cli, tmp_path):
    res = cli("logger=wandb", "logger.wandb.mode=sometimes", "hydra.run.dir=run")
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "rllab3: error: logger.wandb.mode: got 'sometimes', expected one of offline, online, "
        "disabled"
    ]
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_an_unwritable_wandb_dir_is_refused_before_the_run(cli, tmp_path):
    """Beneath a regular file: unwritable for root too (CI runs as root)."""
    (tmp_path / "file").write_text("")
    res = cli("logger=wandb", f"logger.wandb.dir={tmp_path}/file/w", "hydra.run.dir=run")
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"rllab3: error: logger.wandb.dir: cannot create {tmp_path}/file/w: {tmp_path}/file is "
        "not a directory"
    ]
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_the_sender_refuses_an_unwritable_wandb_dir_rather_than_falling_back(tmp_path):
    """A resumed run's own config is not checked before the run: W&B, given a directory it
    cannot write, would write to the system's temp dir; the tracker does not start instead."""
    from rllab3.tracking import WandbTracker

    (tmp_path / "file").write_text("")
    spec = {"cwd": str(tmp_path), "logger": {"wandb": {"dir": "file/w"}}}
    with pytest.raises(OSError, match=r"logger.wandb.dir: cannot write to .*/file/w \(Not a dir"):
        WandbTracker(spec, {})


def test_the_sender_merges_queued_sends_of_a_run_in_order_and_stops_at_anything_else():
    import queue

    from rllab3.tracking import _coalesce

    inbox: queue.Queue = queue.Queue()
    for message in [
        ("rows", "a", {"episode": [(1,), (2,)]}),
        ("rows", "a", {"losses": [(2,)], "episode": [(3,)]}),
        ("rows", "b", {"episode": [(0,)]}),  # another run's: handled next, not merged
        ("rows", "a", {"episode": [(4,)]}),
    ]:
        inbox.put(message)
    first = {"episode": [(0,)]}
    merged, pending = _coalesce(inbox, "a", first)
    assert merged == {"episode": [(0,), (1,), (2,), (3,)], "losses": [(2,)]}
    assert first == {"episode": [(0,)]}  # the message itself is not changed
    assert pending == [("rows", "b", {"episode": [(0,)]})]
    assert inbox.get_nowait() == ("rows", "a", {"episode": [(4,)]})
    inbox.put(("finish", "a", {}))
    assert _coalesce(inbox, "a", {"episode": []})[1] == [("finish", "a", {})]
    inbox.put(None)  # the trainer's end
    assert _coalesce(inbox, "a", {})[1] == [None]
    assert _coalesce(inbox, "a", {}) == ({}, [])  # nothing waiting


# ----------------------------------------------------------------------------- readers
def mlflow_runs(outputs: Path) -> pd.DataFrame:
    import mlflow

    mlflow.set_tracking_uri(f"sqlite:///{outputs / 'mlflow.db'}")
    try:
        return mlflow.search_runs(search_all_experiments=True)
    finally:
        mlflow.set_tracking_uri(None)


def mlflow_history(outputs: Path, run_id: str, key: str) -> list:
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{outputs / 'mlflow.db'}").get_metric_history(run_id, key)


def mlflow_artifacts(outputs: Path, run_id: str) -> set[str]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{outputs / 'mlflow.db'}")
    return {a.path for a in client.list_artifacts(run_id)}


def leveldb_log_records(path: Path) -> list[bytes]:
    """The records of a LevelDB-format log (leveldb's doc/log_format.md), which W&B's offline
    ``.wandb`` transaction log is: a 7-byte file header, then 32 KiB blocks of records (crc32,
    length, type: FULL, or FIRST MIDDLE* LAST), a block's last < 7 bytes zero padding. Read here
    rather than through W&B's reader, a private module that wandb 0.31 removed."""
    data = path.read_bytes()
    ident, magic, version = struct.unpack_from("<4sHB", data)
    assert (ident, magic, version) == (b":W&B", 0xBEE1, 0), f"{path}: not a W&B log"
    records, pending, pos, block = [], b"", 7, 32768
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # the block's trailer
            pos += block - pos % block
            continue
        checksum, length, kind = struct.unpack_from("<IHB", data, pos)
        chunk = data[pos + 7 : pos + 7 + length]
        assert checksum == zlib.crc32(chunk, zlib.crc32(bytes([kind]))), f"{path}: bad crc"
        pos += 7 + length
        pending = chunk if kind in (1, 2) else pending + chunk
        if kind in (1, 4):  # FULL or LAST: a whole record
            records.append(pending)
    return records


def wandb_records(offline_dir: Path) -> list:
    """The records of an offline run's ``.wandb`` transaction logs."""
    from wandb.proto import wandb_internal_pb2 as pb

    records = []
    for path in sorted(offline_dir.glob("*.wandb")):
        for data in leveldb_log_records(path):
            record = pb.Record()
            record.ParseFromString(data)
            records.append(record)
    return records


def wandb_history(offline_dirs: list[Path]) -> list[dict]:
    rows = []
    for folder in offline_dirs:
        for record in wandb_records(folder):
            if record.WhichOneof("record_type") == "history":
                rows.append(
                    {
                        "/".join(i.nested_key) or i.key: json.loads(i.value_json)
                        for i in record.history.item
                    }
                )
    return rows


def wandb_run(offline_dirs: list[Path]) -> dict:
    """The run record's id, group and config keys, and the artifact files (every dir)."""
    out: dict = {"ids": set(), "groups": set(), "config": {}, "files": set(), "summary": {}}
    for folder in offline_dirs:
        for record in wandb_records(folder):
            kind = record.WhichOneof("record_type")
            if kind == "run":
                out["ids"].add(record.run.run_id)
                out["groups"].add(record.run.run_group)
                out["config"].update(
                    {u.key: json.loads(u.value_json) for u in record.run.config.update}
                )
            elif kind == "artifact":
                out["files"] |= {Path(e.path).name for e in record.artifact.manifest.contents}
            elif kind == "summary":
                for u in record.summary.update:
                    out["summary"]["/".join(u.nested_key) or u.key] = json.loads(u.value_json)
    return out


def offline_dirs(outputs: Path, run_id: str) -> list[Path]:
    """W&B's offline directories of one run id, oldest first: ``offline-run-<time>-<id>``, and
    ``...-<id>-1`` when a second attempt starts within the same second."""
    pattern = re.compile(rf"offline-run-\d{{8}}_\d{{6}}-{re.escape(run_id)}(-\d+)?")
    found = [d for d in (outputs / "wandb").iterdir() if pattern.fullmatch(d.name)]
    return sorted(found)


def count(rows: list[dict], key: str) -> int:
    return sum(key in row for row in rows)


# ----------------------------------------------------------------------------- end to end
def check_tracked_run(run: Path, outputs: Path, evaluations: bool, attempts: int = 1) -> None:
    """The run's tracker runs hold what its directory holds (row for row); ``attempts``: the
    processes that trained it (W&B writes one offline directory each, of the same run id)."""
    rewards, losses = pd.read_csv(run / "rewards.csv"), pd.read_csv(run / "losses.csv")
    summary = json.loads((run / "summary.json").read_text())
    meta = json.loads((run / "meta.json").read_text())
    state = json.loads((run / "tracking.json").read_text())
    loss_keys = [f"train/{c}" for c in losses.columns if c not in ("update", "timesteps")]
    n_eval = len(pd.read_csv(run / "evaluations.csv")) if evaluations else 0

    # MLflow: found through search_runs with params, metrics, tags and artifacts
    runs = mlflow_runs(outputs)
    assert len(runs) == 1
    found = runs.iloc[0]
    run_id = found["run_id"]
    assert run_id == state["mlflow"]["run_id"] and found["status"] == "FINISHED"
    assert found["params.algo.name"] == summary["algo"] and found["params.seed"] == "0"
    assert found["tags.rllab3.run_dir"] == str(run.resolve())
    assert found["tags.mlflow.source.git.commit"] == meta["git"]["commit"]
    assert found["metrics.summary/eval_return_mean"] == pytest.approx(summary["eval_return_mean"])
    for key, rows in [
        ("rollout/episode_return", len(rewards)),
        ("rollout/episode_length", len(rewards)),
        *[(k, len(losses)) for k in loss_keys],
        ("eval/mean_reward", n_eval),
    ]:
        assert len(mlflow_history(outputs, run_id, key)) == rows, key
    history = mlflow_history(outputs, run_id, "rollout/episode_return")
    assert [m.value for m in history] == list(rewards["return"])
    assert [m.step for m in history] == list(rewards["timesteps"])
    files = {"config.yaml", "rewards.csv", "losses.csv", "eval.csv", "summary.json", "meta.json"}
    suffix = ".pt" if summary["algo"] == "reinforce" else ".zip"
    files |= {f"best_model{suffix}", f"final_model{suffix}"}
    assert files <= mlflow_artifacts(outputs, run_id)

    # W&B offline: the offline run directory holds the history, config and artifact
    folders = offline_dirs(outputs, state["wandb"]["run_id"])
    assert len(folders) == attempts
    rows = wandb_history(folders)
    assert count(rows, "rollout/episode_return") == len(rewards)
    for key in loss_keys:
        assert count(rows, key) == len(losses), key
    assert count(rows, "eval/mean_reward") == n_eval
    returns = [r["rollout/episode_return"] for r in rows if "rollout/episode_return" in r]
    assert returns == pytest.approx(list(rewards["return"]))
    info = wandb_run(folders)
    assert info["ids"] == {state["wandb"]["run_id"]}
    assert info["config"]["algo"]["name"] == summary["algo"]
    assert info["config"]["rllab3"]["run_dir"] == str(run.resolve())
    assert files <= info["files"]
    assert info["summary"]["summary/eval_return_mean"] == pytest.approx(summary["eval_return_mean"])


def test_reinforce_with_mlflow_and_wandb_and_its_video(cli, tmp_path, store, wandb_env):
    res = cli(*TINY, "logger=many", "logger.video=true", "hydra.run.dir=run", env=wandb_env)
    assert res.returncode == 0, res.stderr
    assert "warning" not in res.stderr, res.stderr
    check_tracked_run(tmp_path / "run", store, evaluations=False)
    assert list((tmp_path / "run" / "tensorboard").glob("events.out.tfevents.*"))
    # the test episode as an mp4, attached to both trackers
    video = tmp_path / "run" / "test_episode.mp4"
    assert video.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    run_id = mlflow_runs(store).iloc[0]["run_id"]
    assert "test_episode.mp4" in mlflow_artifacts(store, run_id)
    state = json.loads((tmp_path / "run" / "tracking.json").read_text())
    folders = offline_dirs(store, state["wandb"]["run_id"])
    assert "test_episode.mp4" in wandb_run(folders)["files"]
    # tracking.json says where W&B's files are (its own settings: the truth if it fell back)
    assert Path(state["wandb"]["sync_dir"]) == folders[0]
    assert Path(state["wandb"]["dir"]) == store and state["wandb"]["requested"] == str(store)
    assert list(folders[0].glob("files/media/videos/test/*.mp4"))
    # and the evaluate command's own --video
    import subprocess

    res = subprocess.run(
        [sys.executable, "-m", "rllab3.evaluate", "run", "--episodes", "2", "--video", "out.mp4"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert "wrote out.mp4" in res.stdout
    assert (tmp_path / "out.mp4").read_bytes()[4:8] == b"ftyp"


def test_ppo_logs_the_same_keys_through_the_same_path(cli, tmp_path, store, wandb_env):
    res = cli(*PPO, "logger=many", "logger.send_every=2", "hydra.run.dir=run", env=wandb_env)
    assert res.returncode == 0, res.stderr
    assert "warning" not in res.stderr, res.stderr
    check_tracked_run(tmp_path / "run", store, evaluations=True)
    runs = mlflow_runs(store)
    assert {"metrics.train/loss", "metrics.train/value_loss", "metrics.eval/mean_reward"} <= set(
        runs.columns
    )


def test_a_crashed_run_resumes_into_the_same_tracker_runs(tmp_path, store, wandb_env, monkeypatch):
    """Killed between checkpoints after its rows went out, then resumed: one MLflow run, one
    W&B run id, every row once (the rows after the checkpoint are not sent twice)."""
    from inprocess import run_config
    from rllab3.config import to_container
    from rllab3.registry import ALGORITHMS
    from rllab3.rundir import RunDir
    from rllab3.runner import Runner

    monkeypatch.chdir(tmp_path)
    overrides = [*TINY, "logger=many", "logger.send_every=10", "checkpoint.every_episodes=15"]
    run, path = run_config(overrides), tmp_path / "run"
    rundir = RunDir(path)
    rundir.ensure_writable()
    rundir.write_start(to_container(run), ["pytest"])

    def crash() -> bool:  # after 37 rows (all sent), the checkpoint at 30
        rewards = path / "rewards.csv"
        if rewards.exists() and len(rewards.read_text().splitlines()) > 37:
            raise KeyboardInterrupt
        return False

    learner = ALGORITHMS["reinforce"].make_learner(run)
    with pytest.raises(KeyboardInterrupt):
        Runner(run, rundir, learner, stop_requested=crash).train()
    runner = Runner(run, rundir, ALGORITHMS["reinforce"].make_learner(run), resume=True)
    summary = runner.completed(runner.train())
    assert summary["status"] == "completed" and summary["train_episodes"] == 60
    check_tracked_run(path, tmp_path / "outputs", evaluations=False, attempts=2)


@pytest.mark.slow
def test_a_killed_run_resumes_into_the_same_tracker_runs(tmp_path, store, wandb_env):
    """SIGKILL (the trainer's buffer is lost, the sender ends the runs as killed), resume."""
    import signal
    import subprocess

    from inprocess import wait_for

    args = ["algo.episodes=600", "eval.episodes=3", "progress=off", "logger=mlflow"]
    args += ["logger.send_every=20", "checkpoint.every_episodes=100"]
    env = {**os.environ, **wandb_env, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "rllab3", *args, "hydra.run.dir=run"], cwd=tmp_path, env=env
    )
    rewards = tmp_path / "run" / "rewards.csv"
    wait_for(lambda: rewards.exists() and len(rewards.read_text().splitlines()) > 250, proc, "rows")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    res = subprocess.run(
        [sys.executable, "-m", "rllab3", "resume=true", "hydra.run.dir=run"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    runs = mlflow_runs(tmp_path / "outputs")
    assert len(runs) == 1 and runs.iloc[0]["status"] == "FINISHED"
    run_id = runs.iloc[0]["run_id"]
    history = mlflow_history(tmp_path / "outputs", run_id, "rollout/episode_return")
    assert [m.step for m in history] == list(pd.read_csv(rewards)["timesteps"])


def test_a_sweeps_jobs_share_a_group(cli, tmp_path, store, wandb_env):
    res = cli("-m", "seed=0,1", *TINY, "algo.episodes=20", "logger=many", env=wandb_env)
    assert res.returncode == 0, res.stderr
    sweep = next((tmp_path / "outputs" / "multirun" / "adhoc").iterdir())
    group = f"adhoc/{sweep.name}"
    runs = mlflow_runs(tmp_path / "outputs")
    assert len(runs) == 2 and set(runs["tags.rllab3.group"]) == {group}
    assert set(runs["tags.mlflow.runName"]) == {"seed=0", "seed=1"}
    import mlflow

    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    try:
        experiment = mlflow.get_experiment_by_name(group)
        assert experiment.experiment_id == runs.iloc[0]["experiment_id"]
        # MLflow's UI opens it on its runs, not on its GenAI pages
        assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    finally:
        mlflow.set_tracking_uri(None)
    groups = set()
    for job in ("seed=0", "seed=1"):
        state = json.loads((sweep / job / "tracking.json").read_text())
        groups |= wandb_run(offline_dirs(tmp_path / "outputs", state["wandb"]["run_id"]))["groups"]
    assert groups == {group}


def test_find_runs_skips_the_trackers_copies(tmp_path):
    from rllab3.rundir import find_runs

    run = tmp_path / "outputs" / "runs" / "r"
    copies = [
        tmp_path / "outputs" / "mlflow-artifacts" / "rllab3" / "abc" / "artifacts",
        tmp_path / "outputs" / "wandb" / "offline-run-20261215_104820-ez6ypnpq" / "files",
    ]
    for folder in (run, *copies):
        folder.mkdir(parents=True)
        (folder / "config.yaml").write_text("seed: 0\n")
        (folder / "summary.json").write_text("{}")
    assert [r.path for r in find_runs(tmp_path / "outputs")] == [run]


def _open_mlflow_run(uri: str, run_dir: str, start) -> str:
    """A sweep job's sender opening its MLflow run (in a process of its own)."""
    from rllab3.tracking import MlflowTracker

    spec = {
        "run_dir": run_dir,
        "cwd": str(Path(run_dir).parent),
        "config": {"seed": Path(run_dir).name},
        "logger": {"mlflow": {"tracking_uri": uri, "experiment": None}},
        "group": "adhoc/sweep",
        "name": Path(run_dir).name,
        "tags": {"algo": "reinforce", "baseline": "none", "env": "cartpole", "seed": "0"},
        "git": {},
        "resumed": False,
    }
    start.wait()
    return MlflowTracker(spec, {}).run_id


def test_jobs_starting_together_on_a_new_store_all_get_their_runs(tmp_path):
    """A sweep's first jobs open a store that does not exist yet at the same moment: MLflow's
    table creation (and the sweep's experiment) raced, and all but one job went untracked."""
    import multiprocessing as mp

    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}"
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        start = manager.Event()
        with ctx.Pool(3) as pool:
            jobs = [
                pool.apply_async(_open_mlflow_run, (uri, str(tmp_path / f"seed={i}"), start))
                for i in range(3)
            ]
            time.sleep(3)  # every process imported mlflow and waits
            start.set()
            run_ids = [job.get(timeout=120) for job in jobs]
    client = MlflowClient(uri)
    (experiment,) = [e for e in client.search_experiments() if e.name == "adhoc/sweep"]
    runs = client.search_runs([experiment.experiment_id])
    assert sorted(r.info.run_id for r in runs) == sorted(run_ids)
    assert {r.info.run_name for r in runs} == {"seed=0", "seed=1", "seed=2"}


# ----------------------------------------------------------------------------- failures, hangs
def test_a_tracker_failure_is_one_line_saying_what_was_not_sent(cli, tmp_path):
    """A corrupt SQLite store: SQLAlchemy's three-line message (statement, link) in one line,
    with what the tracker did not get; the run itself completes."""
    (tmp_path / "bad.db").write_bytes(b"not a database" * 300)
    args = [*TINY, "algo.episodes=20", "logger=mlflow", "hydra.run.dir=run"]
    res = cli(*args, f"logger.mlflow.tracking_uri=sqlite:///{tmp_path}/bad.db", timeout=300)
    assert res.returncode == 0, res.stderr
    warnings = [line for line in res.stderr.splitlines() if "warning" in line]
    assert warnings == [
        "rllab3: warning: tracking: mlflow did not start: DatabaseError: (sqlite3.DatabaseError) "
        "file is not a database; not sent: 20 episodes, 20 losses rows, the summary and 9 files "
        "(all in the run directory)"
    ], res.stderr
    state = json.loads((tmp_path / "run" / "tracking.json").read_text())
    assert (
        state["mlflow"]["error"].startswith("did not start: DatabaseError")
        and not state["mlflow"]["sent"]
    )


@pytest.fixture
def silent_server():
    """A "tracking server" on 127.0.0.1 that accepts connections (the kernel's backlog) and
    never answers; closed at the test's end."""
    import socket

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(64)
        yield f"http://127.0.0.1:{server.getsockname()[1]}"


@pytest.fixture
def own_processes(tmp_path):
    """The processes working in tmp_path (the trainer, its sender): those left are killed at
    the end (a hang on the old code)."""
    import signal

    def find() -> list[int]:
        found = []
        for proc in Path("/proc").iterdir():
            with contextlib.suppress(OSError):
                if proc.name.isdigit() and Path(os.readlink(proc / "cwd")) == tmp_path.resolve():
                    found.append(int(proc.name))
        return found

    yield find
    for pid in find():
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


HANG = [*TINY, "algo.episodes=20", "logger=mlflow", "hydra.run.dir=run"]


def test_an_unanswering_server_costs_its_timeout_then_one_line(
    cli, tmp_path, silent_server, own_processes
):
    res = cli(
        *HANG,
        f"logger.mlflow.tracking_uri={silent_server}",
        "logger.mlflow.timeout_s=1",
        "logger.mlflow.retries=0",
        timeout=120,  # the old code: MLflow's 120 s, 8 tries, then the sender's 900 s
    )
    assert res.returncode == 0, res.stderr
    assert [line for line in res.stderr.splitlines() if "warning" in line] == [
        f"rllab3: warning: tracking: mlflow did not start: no answer from {silent_server} within "
        "1 s, 1 try (logger.mlflow.timeout_s, logger.mlflow.retries); not sent: 20 episodes, "
        "20 losses rows, the summary and 9 files (all in the run directory)"
    ]
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "completed"
    assert own_processes() == []  # the sender ended with the run


def test_the_final_send_is_bounded_then_the_sender_is_ended(
    cli, tmp_path, silent_server, own_processes
):
    res = cli(
        *HANG,
        f"logger.mlflow.tracking_uri={silent_server}",
        "logger.mlflow.timeout_s=600",
        "logger.finish_timeout_s=2",
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert [line for line in res.stderr.splitlines() if "warning" in line] == [
        "rllab3: warning: tracking: mlflow: the sender did not finish within 2 s "
        "(logger.finish_timeout_s); not sent: 20 episodes, 20 losses rows, the summary and 9 "
        "files (all in the run directory)"
    ]
    assert own_processes() == []
    state = json.loads((tmp_path / "run" / "tracking.json").read_text())  # written for it
    assert state == {
        "mlflow": {
            "sent": {},
            "error": "the sender did not finish within 2 s (logger.finish_timeout_s)",
        },
        "sender": None,
    }


def _start_hanging_run(tmp_path: Path, uri: str, *args: str):
    """The CLI against ``uri`` in the background; returns once its files are complete and it
    waits for the sender (it catches SIGTERM again: the Runner's handler is gone by then)."""
    import subprocess

    from inprocess import wait_for

    with open(tmp_path / "stderr.txt", "w") as stderr:  # a file: the sender has it open too
        proc = subprocess.Popen(
            [sys.executable, "-m", "rllab3", *HANG, f"logger.mlflow.tracking_uri={uri}", *args],
            cwd=tmp_path,
            env={**os.environ, "MPLBACKEND": "Agg"},
            stdout=subprocess.DEVNULL,
            stderr=stderr,
        )

    def waiting() -> bool:
        if not (tmp_path / "run" / "summary.json").exists():
            return False
        status = Path(f"/proc/{proc.pid}/status").read_text()
        caught = int(re.search(r"SigCgt:\s*([0-9a-f]+)", status).group(1), 16)
        return bool(caught & (1 << (15 - 1)))  # SIGTERM

    wait_for(waiting, proc, "the run's wait for its sender", limit=120)
    return proc


def test_sigterm_during_the_final_send_ends_the_run_with_a_line(
    tmp_path, silent_server, own_processes
):
    import signal

    proc = _start_hanging_run(
        tmp_path, silent_server, "logger.mlflow.timeout_s=600", "logger.finish_timeout_s=600"
    )
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    stderr = (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert stderr.strip().splitlines()[-1] == (
        "rllab3: warning: tracking: mlflow: SIGTERM received during the final send; not sent: "
        "20 episodes, 20 losses rows, the summary and 9 files (all in the run directory)"
    )
    assert own_processes() == []


@pytest.mark.parametrize("how", ["sigterm", "on its own"])
def test_the_sender_does_not_outlive_its_trainer(tmp_path, silent_server, own_processes, how):
    """The trainer SIGKILLed while its sender hangs in a call: the sender ends by itself
    within logger.finish_timeout_s, and at once at a SIGTERM."""
    import signal

    grace = "600" if how == "sigterm" else "3"
    proc = _start_hanging_run(
        tmp_path, silent_server, "logger.mlflow.timeout_s=600", f"logger.finish_timeout_s={grace}"
    )
    (sender,) = [pid for pid in own_processes() if pid != proc.pid]
    proc.kill()
    proc.wait()
    if how == "sigterm":
        os.kill(sender, signal.SIGTERM)
    deadline = time.monotonic() + 60  # a safety bound: 3 s (or at once), here
    while sender in own_processes() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sender not in own_processes()
