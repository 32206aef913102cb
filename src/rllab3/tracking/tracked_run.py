"""One run's trackers inside the sender: each backend started (or why not), the rows past what
each has, and their state in ``tracking.json`` (run ids and rows sent), which a resumed run
continues from. A tracker's failure drops that tracker, never the run."""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd
from rllab3.tracking.mlflow_backend import MlflowTracker
from rllab3.tracking.tensorboard_backend import TensorBoardTracker
from rllab3.tracking.wandb_backend import WandbTracker

BACKENDS = {"tensorboard": TensorBoardTracker, "mlflow": MlflowTracker, "wandb": WandbTracker}


class _TrackedRun:
    """One run's trackers in the sender: rows past what each tracker has, state on disk."""

    def __init__(self, spec: dict[str, Any]) -> None:
        self.spec, self.rundir = spec, rd.RunDir(Path(spec["run_dir"]))
        # read here, not by the trainer: every earlier message of this run has been handled
        previous = _wait_for_earlier_sender(self.rundir)
        self.state: dict[str, Any] = {}
        self.backends: dict[str, Any] = {}
        for name in spec["trackers"]:
            old = previous.get(name) if isinstance(previous.get(name), dict) else {}
            sent = dict(old.get("sent", {})) if spec["resumed"] else {}
            try:
                backend = BACKENDS[name](spec, old)
            except Exception as err:  # a tracker that cannot start: the run goes on without it
                # a resumed run keeps the tracker run's id, for the next attempt to continue
                kept = {k: v for k, v in old.items() if k not in ("error", "ended")}
                kept = kept if spec["resumed"] else {}
                self.state[name] = {**kept, "sent": sent, "error": self._error(name, err, "start")}
                continue
            self.backends[name] = backend
            self.state[name] = {**backend.state, "sent": sent}
        self._save()

    def _save(self, final: bool = False) -> None:
        """The state on disk; ``sender``: this process, while it may still write it."""
        with contextlib.suppress(OSError):
            self.rundir.write_tracking({**self.state, "sender": None if final else os.getpid()})

    def log(self, batch: dict[str, list[tuple]]) -> None:
        for name, backend in list(self.backends.items()):
            sent = self.state[name]["sent"]
            try:
                new = {}
                for series, rows in batch.items():  # only rows past what the tracker has
                    rows = [r for r in rows if r[0] >= max(sent.get(series, 0), 0)]
                    if rows:
                        new[series] = rows
                backend.log_batch(new)
                for series, rows in new.items():
                    sent[series] = rows[-1][0] + 1
            except Exception as err:
                self._drop(name, "send", err)
        self._save()

    def finish(self, summary: dict[str, Any], files: list[str]) -> None:
        status = str(summary.get("status", "failed"))
        for name, backend in list(self.backends.items()):
            try:
                backend.finish(summary, files if status != "interrupted" else [], status)
                self.state[name]["ended"] = True
            except Exception as err:
                self._drop(name, "finish", err)
        self._save(final=True)

    def _drop(self, name: str, what: str, err: Exception) -> None:
        self.state[name]["error"] = self._error(name, err, what)
        backend = self.backends.pop(name)
        with contextlib.suppress(Exception):
            backend.close()

    def _error(self, name: str, err: Exception, what: str) -> str:
        """One line: what ``name`` could not do (``start``, ``send``, ``finish``) and why."""
        verb = {"start": "did not start", "send": "stopped sending", "finish": "did not finish"}
        return f"{verb[what]}: {explain(name, self.spec['logger'], err)}"


def explain(name: str, logger: dict[str, Any], err: BaseException) -> str:
    """A tracker's error in one line: a timeout or refused connection said as such, with the
    keys that set it, anything else as its first line (SQLAlchemy's run to three: the
    statement and a link)."""
    text = str(err)
    cfg = logger.get(name) if isinstance(logger.get(name), dict) else {}
    if name == "mlflow" and ("Read timed out" in text or "Failed to establish" in text):
        uri, tries = cfg.get("tracking_uri"), int(cfg.get("retries", 0)) + 1
        tried = f"{tries} tr{'y' if tries == 1 else 'ies'}"
        if "Read timed out" in text:
            return (
                f"no answer from {uri} within {cfg.get('timeout_s')} s, {tried} "
                "(logger.mlflow.timeout_s, logger.mlflow.retries)"
            )
        return f"cannot connect to {uri}, {tried} (logger.mlflow.retries)"
    line = text.strip().splitlines()[0] if text.strip() else ""
    line = line if len(line) <= 200 else line[:197] + "..."
    return f"{type(err).__name__}: {line}" if line else type(err).__name__


def _wait_for_earlier_sender(rundir: rd.RunDir, limit_s: float = 120.0) -> dict[str, Any]:
    """The run's tracking state once the sender of a killed trainer (which drains what it was
    sent, then ends its runs) has written its last of it."""
    deadline = time.monotonic() + limit_s
    while True:
        state = rundir.read_tracking()
        pid = state.get("sender")
        if not isinstance(pid, int) or pid == os.getpid() or time.monotonic() > deadline:
            return state
        try:
            os.kill(pid, 0)
        except OSError:  # gone (or not ours): its state is final
            return rundir.read_tracking()
        time.sleep(0.2)
