"""MLflow: one run per rllab3 run, the sweep's group as its experiment; the SQLite store's lock
(a sweep's jobs opening a new store together)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from pathlib import Path
from typing import Any

from rllab3.tracking.metrics import final_metrics, flat_params, row_values

MLFLOW_STATUS = {"completed": "FINISHED", "pruned": "FINISHED", "interrupted": "KILLED"}
# MLflow 3's UI opens an experiment without this tag on its GenAI pages (traces, prompts): this
# kind opens it on the runs, their parameters and metric charts.
_MLFLOW_EXPERIMENT_TAGS = {"mlflow.experimentKind": "custom_model_development"}
_MLFLOW_BATCH = 1000  # MLflow's limit of metrics per log_batch (100 for params)


def _absolute_uri(uri: str, cwd: str) -> str:
    """A relative ``sqlite:///`` path made absolute (from the run's working directory), so a
    resume from elsewhere finds the same store."""
    prefix = "sqlite:///"
    if uri.startswith(prefix) and not uri.startswith(prefix + "/"):
        path = Path(cwd) / uri[len(prefix) :]
        path.parent.mkdir(parents=True, exist_ok=True)
        return prefix + str(path)
    return uri


def sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:///`` tracking URI (None for a server's URI)."""
    prefix = "sqlite:///"
    return Path(uri[len(prefix) :]) if uri.startswith(prefix) else None


@contextlib.contextmanager
def _store_lock(uri: str):
    """One process at a time opens a SQLite store: the first use of a new store creates its
    tables (MLflow's migrations, which fail in every process but one when a sweep's jobs start
    together), and two jobs must not both create the sweep's experiment. ``<db>.lock`` beside
    the database, held with ``flock`` (released if the process dies)."""
    path = sqlite_path(uri)
    if path is None:  # a tracking server serialises its own store
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


class MlflowTracker:
    """An MLflow run: the experiment is the sweep's group (or ``logger.mlflow.experiment``)."""

    def __init__(self, spec: dict[str, Any], old: dict[str, Any]) -> None:
        from mlflow.tracking import MlflowClient

        cfg = spec["logger"]["mlflow"]
        # MLflow's own knobs, read at each request (the config's values, not MLflow's 120 s
        # and 7 retries: a server that never answers would hold a call 20 minutes)
        for var, key in (("TIMEOUT", "timeout_s"), ("MAX_RETRIES", "retries")):
            if key in cfg:
                os.environ[f"MLFLOW_HTTP_REQUEST_{var}"] = str(cfg[key])
        uri = old.get("tracking_uri") or _absolute_uri(cfg["tracking_uri"], spec["cwd"])
        self._last: dict[str, tuple[int, int]] = {}  # key -> (step, timestamp) of its last metric
        with _store_lock(uri):
            self.client = client = MlflowClient(tracking_uri=uri)
            client.search_experiments(max_results=1)  # the store opened (its tables made) here
            if spec["resumed"] and old.get("run_id"):
                self.run_id = old["run_id"]
                client.update_run(self.run_id, status="RUNNING")
            else:
                if old.get("run_id"):  # a fresh start over an earlier attempt: one run, not two
                    with contextlib.suppress(Exception):
                        client.delete_run(old["run_id"])
                self.run_id = self._create(spec, cfg, uri)
        self.state = {"run_id": self.run_id, "tracking_uri": uri}

    def _create(self, spec: dict[str, Any], cfg: dict[str, Any], uri: str) -> str:
        from mlflow.entities import Param

        name = cfg.get("experiment") or spec["group"] or "rllab3"
        experiment = self.client.get_experiment_by_name(name)
        if experiment is not None:
            experiment_id = experiment.experiment_id
        else:
            location = None
            database = sqlite_path(uri)
            if database is not None:  # artifacts beside the database, not in ./mlruns
                root = database.parent / "mlflow-artifacts"
                location = (root / name.replace("/", "_")).as_uri()
            try:
                experiment_id = self.client.create_experiment(
                    name, artifact_location=location, tags=_MLFLOW_EXPERIMENT_TAGS
                )
            except Exception:  # another job made it meanwhile (a tracking server's store)
                experiment = self.client.get_experiment_by_name(name)
                if experiment is None:
                    raise
                experiment_id = experiment.experiment_id
        run_dir = spec["run_dir"]
        tags = {
            **{f"rllab3.{k}": v for k, v in spec["tags"].items()},
            "rllab3.run_dir": run_dir,
            "mlflow.note.content": f"rllab3 run directory: {Path(run_dir).as_uri()}",
            "mlflow.source.name": "python -m rllab3",
            "mlflow.source.type": "LOCAL",
        }
        if spec["group"]:
            tags["rllab3.group"] = spec["group"]
        if spec["git"].get("commit"):
            tags["mlflow.source.git.commit"] = spec["git"]["commit"]
            tags["rllab3.git_dirty"] = str(spec["git"].get("dirty"))
        run = self.client.create_run(experiment_id, run_name=spec["name"], tags=tags)
        params = [Param(k, v[:6000]) for k, v in flat_params(spec["config"]).items()]
        for i in range(0, len(params), 100):
            self.client.log_batch(run.info.run_id, params=params[i : i + 100])
        return run.info.run_id

    def _metrics(self, series: str, rows: list[tuple]) -> list[Any]:
        from mlflow.entities import Metric

        metrics = []
        for row in rows:
            step, ms = int(row[1]), int(row[2] * 1000)
            for key, value in row_values(series, row).items():
                last = self._last.get(key)
                if last is not None and last[0] == step and ms <= last[1]:
                    ms = last[1] + 1  # same step twice (n_envs > 1): a row of its own
                self._last[key] = (step, ms)
                metrics.append(Metric(key, value, ms, step))
        return metrics

    def log_batch(self, batch: dict[str, list[tuple]]) -> None:
        """A send's rows of every series in as few ``log_batch`` calls as MLflow allows (each
        is one database transaction with its latest-metrics bookkeeping)."""
        metrics = [m for series, rows in batch.items() for m in self._metrics(series, rows)]
        for i in range(0, len(metrics), _MLFLOW_BATCH):
            self.client.log_batch(self.run_id, metrics=metrics[i : i + _MLFLOW_BATCH])

    def finish(self, summary: dict[str, Any], files: list[str], status: str) -> None:
        from mlflow.entities import Metric

        step, ms = int(summary.get("train_timesteps") or 0), int(time.time() * 1000)
        final = [Metric(k, v, ms, step) for k, v in final_metrics(summary).items()]
        if final:
            self.client.log_batch(self.run_id, metrics=final)
        self.client.set_tag(self.run_id, "rllab3.status", status)
        for path in files:
            self.client.log_artifact(self.run_id, path)
        self.client.set_terminated(self.run_id, MLFLOW_STATUS.get(status, "FAILED"))

    def close(self) -> None:
        pass
