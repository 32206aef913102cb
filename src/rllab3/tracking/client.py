"""The trainer's side of tracking: :class:`Tracking` buffers the Runner's rows and sends them to
the sender process (:mod:`rllab3.tracking.sender`); which trackers a ``logger`` config turns on,
and where they write outside the run directory."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd
from rllab3.tracking.mlflow_backend import sqlite_path
from rllab3.tracking.sender import _Interrupted, _sender

SERIES = ("episode", "losses", "evaluation", "progress")
# The run directory's files a finished run attaches (what exists of them).
ARTIFACTS = (
    rd.CONFIG,
    rd.COMMAND,
    rd.META,
    rd.REWARDS,
    rd.LOSSES,
    rd.EVALUATIONS,
    rd.EVAL,
    rd.SUMMARY,
    rd.ERROR_LOG,
    rd.VIDEO,
    *rd.MODELS,
)
# The series whose rows are counted in the end-of-run report (progress rows are per send).
COUNTED = {"episode": "episodes", "losses": "losses rows", "evaluation": "evaluations"}


def trackers(logger: Any) -> list[str]:
    """The trackers a ``logger`` config turns on, in a fixed order."""
    on = {"tensorboard": logger.tensorboard, "mlflow": logger.mlflow, "wandb": logger.wandb}
    return [name for name, value in on.items() if value]


def local_dirs(logger: Any) -> list[tuple[str, Path]]:
    """Where the chosen trackers write outside the run directory (relative paths from the
    working directory), each with the key that says so: checked before the run starts."""
    dirs = []
    database = sqlite_path(logger.mlflow.tracking_uri) if logger.mlflow is not None else None
    if database is not None:
        dirs.append(("logger.mlflow.tracking_uri", database.parent))
    if logger.wandb is not None and logger.wandb.mode != "disabled":
        dirs.append(("logger.wandb.dir", Path(logger.wandb.dir)))
    return dirs


def sweep_group(sweep_dir: str | Path | None) -> str | None:
    """A sweep's group name: its directory's ``<experiment_name>/<time>``."""
    if not sweep_dir:
        return None
    path = Path(sweep_dir)
    return f"{path.parent.name}/{path.name}" if path.parent.name else path.name


class Tracking:
    """What the Runner calls: rows buffered, sent per ``send_every`` episodes to the sender."""

    def __init__(self, run: Any, rundir: rd.RunDir, group: str | None = None) -> None:
        self.run, self.rundir, self.group = run, rundir, group
        self.names = trackers(run.logger)
        self.every = run.logger.send_every
        self.key = str(rundir.path.resolve())
        self.rows: dict[str, list[tuple]] = {s: [] for s in SERIES}
        self.sent: dict[str, int] = {}  # per counted series, the index past the last row sent
        # this run's, to its end (a dead one drops what it is sent)
        self.sender = _sender(run.logger.finish_timeout_s)

    def open(self, config: dict[str, Any], resumed: bool) -> None:
        """Start (or, ``resumed``, continue) this run's tracker runs."""
        from omegaconf import OmegaConf

        meta = {}
        with contextlib.suppress(OSError, ValueError):
            meta = self.rundir.read_meta()
        run = self.run
        spec = {
            "trackers": self.names,
            "run_dir": self.key,
            "cwd": os.getcwd(),
            "config": config,
            # the validated section (an old config.yaml may lack keys added since)
            "logger": OmegaConf.to_container(OmegaConf.structured(run.logger), enum_to_str=True),
            "group": self.group,
            "name": self.rundir.path.name,
            "tags": {
                "algo": run.algo.name,
                "baseline": run.baseline.name,
                "env": run.env.name,
                "env_id": str(run.env.id),  # what really ran (env is the preset's name)
                "seed": str(run.seed),
            },
            "git": meta.get("git", {}),
            "resumed": resumed,
        }
        self.sender.send(("start", self.key, spec))

    # ---- the hot path: one tuple per row
    def episode(self, index: int, timesteps: int, episode_return: float, length: int) -> bool:
        """A training episode's row; True: a send is due (call :meth:`send`)."""
        rows = self.rows["episode"]
        rows.append((index, timesteps, time.time(), episode_return, length))
        return len(rows) >= self.every

    def losses(self, index: int, timesteps: int, row: dict[str, Any]) -> None:
        self.rows["losses"].append((index, timesteps, time.time(), row))

    def evaluation(self, index: int, timesteps: int, row: dict[str, Any]) -> None:
        self.rows["evaluation"].append((index, timesteps, time.time(), row))

    def send(
        self, index: int = -1, timesteps: int = 0, progress: dict[str, float] | None = None
    ) -> None:
        """Everything buffered to the sender; ``progress``: the per-send numbers after episode
        ``index`` at ``timesteps``."""
        if progress:
            self.rows["progress"].append((index, timesteps, time.time(), progress))
        batch = {s: rows for s, rows in self.rows.items() if rows}
        if batch:
            self.sender.send(("rows", self.key, batch))
            for series, rows in batch.items():
                if series in COUNTED:
                    self.sent[series] = max(self.sent.get(series, 0), rows[-1][0] + 1)
            self.rows = {s: [] for s in SERIES}

    def finish(self, summary: dict[str, Any]) -> list[str]:
        """After summary.json: final metrics, artifacts, the tracker runs ended. Waits for the
        sender ``logger.finish_timeout_s`` at most and returns one line per tracker that did
        not get everything (a tracker's failure never fails the run). A SIGINT/SIGTERM during
        the wait ends it: the lines are printed, then the signal takes its course."""
        self.send()
        files = [str(self.rundir.file(n)) for n in ARTIFACTS if self.rundir.file(n).is_file()]
        self.sender.send(("finish", self.key, {"summary": summary, "files": files}))
        timeout = self.run.logger.finish_timeout_s
        with _signals_interrupt() as caught:
            state, why = self.sender.wait(self.key, timeout)
        if state is None:  # the sender is ended, or died: what it last wrote
            state = self._recorded()
            lines = self.unsent(state, why, len(files))
            for name in self.names:  # and tracking.json says why the rest is missing
                entry = state.setdefault(name, {"sent": {}})
                if not entry.get("ended") and not entry.get("error"):
                    entry["error"] = why
            with contextlib.suppress(OSError):
                self.rundir.write_tracking({**state, "sender": None})
        else:
            lines = self.unsent(state, why, len(files))
        if caught:
            warn(lines)
            _resume_signal(*caught[0])
        return lines

    def _recorded(self) -> dict[str, Any]:
        """tracking.json as the sender left it: the rows each tracker has; whether it ended
        (or failed) only if this run's sender wrote it (a resumed run's may be the attempt
        before's)."""
        state = self.rundir.read_tracking()
        ours = state.get("sender") == self.sender.pid
        return {
            name: entry if ours else {k: v for k, v in entry.items() if k not in ("ended", "error")}
            for name, entry in state.items()
            if isinstance(entry, dict)
        }

    def unsent(self, state: dict[str, Any], why: str, n_files: int) -> list[str]:
        """One line per tracker that lacks rows or the run's end: what it lacks and why
        (its error from ``state``, the sender's, else ``why``)."""
        lines = []
        for name in self.names:
            entry = state.get(name) if isinstance(state.get(name), dict) else {}
            sent = entry.get("sent") if isinstance(entry.get("sent"), dict) else {}
            missing = []
            for series, label in COUNTED.items():
                n = self.sent.get(series, 0) - max(int(sent.get(series, 0)), 0)
                if n > 0:
                    missing.append(f"{n} {label}")
            if not entry.get("ended"):
                missing.append(f"the summary and {n_files} files")
            error = entry.get("error")
            if missing:
                reason = f"{name} {error}" if error else f"{name}: {why or 'not confirmed'}"
                lines.append(f"{reason}; not sent: {', '.join(missing)} (all in the run directory)")
            elif error:
                lines.append(f"{name} {error}")
        wandb = state.get("wandb") if isinstance(state.get("wandb"), dict) else {}
        asked = self.run.logger.wandb
        where = [os.path.realpath(str(wandb.get(k))) for k in ("dir", "requested")]
        if asked is not None and wandb.get("dir") and where[0] != where[1]:
            lines.append(f"wandb wrote to {wandb['dir']}, not to logger.wandb.dir={asked.dir}")
        return lines


def warn(lines: list[str]) -> None:
    for line in lines:
        print(f"rllab3: warning: tracking: {line}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def _signals_interrupt():
    """SIGINT and SIGTERM interrupt the block (``_Interrupted``); the list it yields gets the
    signal and the handler it replaced. Only in the main thread (where handlers run)."""
    import signal
    import threading

    caught: list[tuple[int, Any]] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.getsignal(s) for s in signals}

    def handler(signum: int, _frame: Any) -> None:
        if not caught:
            caught.append((signum, previous[signum]))
            raise _Interrupted(signum)

    for s in signals:
        signal.signal(s, handler)
    try:
        yield caught
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _resume_signal(signum: int, previous: Any) -> None:
    """A signal caught during the final send, to the handler it would have gone to (the
    Runner's stop flag), else the process ends as an interrupted run does (128 + signum)."""
    import signal

    if previous is signal.SIG_IGN:
        return
    if callable(previous) and previous is not signal.default_int_handler:
        previous(signum, None)
        return
    raise SystemExit(128 + signum)
