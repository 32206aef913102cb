"""Experiment trackers beside the CSVs: TensorBoard, MLflow, Weights & Biases (``conf/logger/``).

The Runner reports every row it writes to one :class:`Tracking` (None when ``logger=none``),
whatever the algorithm, so REINFORCE, PPO, SAC, ... send the same keys to every tracker::

    params     the resolved config, flattened (algo.lr, env.id, ...; W&B: the nested config)
    group      a sweep's <experiment_name>/<time> (MLflow: the experiment, W&B: the group)
    rollout/episode_return, rollout/episode_length   each training episode (rewards.csv)
    train/<column>                                   each losses.csv row, every column
    eval/mean_reward, eval/std_reward, eval/mean_ep_length, eval/best   evaluations.csv
    rollout/ep_rew_mean, time/fps                    once per send (the last 100 episodes)
    summary/<field>                                  summary.json's numbers, at the end
    artifacts  the run directory's files (config, CSVs, summary, models, test video)
    tags       algo, baseline, env, seed, git commit, the run directory (a link back)

Steps are env steps (``timesteps``) everywhere, as in SB3's logger and TensorBoard.

Overhead. MLflow writes about 0.2 ms per metric into SQLite and ``wandb.log`` costs about
0.15 ms per call: on the training thread that would cost REINFORCE (~0.3 ms per early
episode) a large part of its speed. So the hot path only appends a tuple per row; every
``logger.send_every`` episodes the buffered rows go down a pipe to one sender process per
training process (:func:`_serve`, started on the first run that tracks and kept for the next
runs of a sweep), which owns the tracker clients and drains the pipe as fast as it is written.
The Runner waits for the sender only when a run ends (final metrics and artifacts).

Resume. ``tracking.json`` in the run directory (written by the sender) holds each tracker's
run id and how many rows of each series it has; a resumed run sends to the same tracker run,
and only the rows past those (resume is exact, so the rows before are the ones it has). A run
that starts afresh over an old one deletes the old MLflow run first: no duplicate runs.

Bounded. Every tracker call has a time limit (``logger.mlflow.timeout_s``/``retries``, MLflow's
own MLFLOW_HTTP_REQUEST_* variables; ``logger.wandb.timeout_s``), the run's end waits for the
sender ``logger.finish_timeout_s`` at most, then ends it, and one line per tracker says what it
did not get (:meth:`Tracking.unsent`); the sender never outlives its trainer (:func:`_watch`).

Offline first: MLflow's default store is ``sqlite:///outputs/mlflow.db`` relative to the
working directory (artifacts in ``outputs/mlflow-artifacts/``), W&B runs offline into
``outputs/wandb/`` unless ``logger.wandb.mode=online``; neither contacts the network then
(MLflow's telemetry and W&B's error reports are turned off unless the environment says
otherwise).
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import numbers
import os
import queue
import socket
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd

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
MLFLOW_STATUS = {"completed": "FINISHED", "pruned": "FINISHED", "interrupted": "KILLED"}
# The series whose rows are counted in the end-of-run report (progress rows are per send).
COUNTED = {"episode": "episodes", "losses": "losses rows", "evaluation": "evaluations"}
FINISH_TIMEOUT_S = 120.0  # logger.finish_timeout_s's default (a sender that has seen no run)
# The pipe to the sender holds about 150 sends: a trainer never waits on a busy sender.
PIPE_BYTES = 1 << 20
# MLflow 3's UI opens an experiment without this tag on its GenAI pages (traces, prompts): this
# kind opens it on the runs, their parameters and metric charts.
_MLFLOW_EXPERIMENT_TAGS = {"mlflow.experimentKind": "custom_model_development"}
_MLFLOW_BATCH = 1000  # MLflow's limit of metrics per log_batch (100 for params)


def trackers(logger: Any) -> list[str]:
    """The trackers a ``logger`` config turns on, in a fixed order."""
    on = {"tensorboard": logger.tensorboard, "mlflow": logger.mlflow, "wandb": logger.wandb}
    return [name for name, value in on.items() if value]


def local_dirs(logger: Any) -> list[tuple[str, Path]]:
    """Where the chosen trackers write outside the run directory (relative paths from the
    working directory), each with the key that says so: checked before the run starts."""
    dirs = []
    database = _sqlite_path(logger.mlflow.tracking_uri) if logger.mlflow is not None else None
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


# ----------------------------------------------------------------------------- the Runner's side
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


class _Interrupted(Exception):
    """A SIGINT/SIGTERM during the wait for the sender."""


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


# ----------------------------------------------------------------------------- the sender process
class _Sender:
    """The process that owns the tracker clients, one per training process.

    A plain ``python -c`` child (not multiprocessing's spawn, which would import the trainer's
    ``__main__`` and everything behind it again): it imports only this module and the tracker
    libraries, and talks over two pipes with multiprocessing's ``Connection``.
    """

    def __init__(self, grace_s: float) -> None:
        import subprocess
        from multiprocessing.connection import Connection

        to_child, self_writer = os.pipe()
        self_reader, from_child = os.pipe()
        with contextlib.suppress(OSError, AttributeError):  # Linux: 1 MiB, not 64 KiB
            import fcntl

            fcntl.fcntl(self_writer, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        # the child imports rllab3 from where this process did (a checkout on PYTHONPATH too)
        paths = [str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p)}
        self.process: Any = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(to_child), str(from_child), str(grace_s)],
            pass_fds=(to_child, from_child),
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,  # the terminal's Ctrl-C is for the trainer (and wandb-core)
        )
        os.close(to_child)
        os.close(from_child)
        self._writer = Connection(self_writer, readable=False)
        self._replies = Connection(self_reader, writable=False)
        self.dead, self.pid = False, self.process.pid
        self.grace_s = grace_s  # logger.finish_timeout_s
        atexit.register(self.close)

    def send(self, message: tuple) -> None:
        if self.dead:
            return
        try:
            self._writer.send(message)
        except (OSError, EOFError):
            self.dead = True

    def wait(self, key: str, timeout_s: float) -> tuple[dict[str, Any] | None, str]:
        """The tracker state of run ``key`` once the sender has finished it, and ``""``; or
        None and why not: it did not within ``timeout_s`` (it is then ended, what it was
        doing with it), it died, or a signal interrupted the wait (it is ended too)."""
        import signal

        deadline = time.monotonic() + timeout_s
        try:
            while not self.dead:
                left = deadline - time.monotonic()
                if left <= 0 or not self._replies.poll(left):
                    self.kill()
                    return None, f"the sender did not finish within {timeout_s:g} s " + (
                        "(logger.finish_timeout_s)"
                    )
                done, state = self._replies.recv()
                if done == key:
                    return state, "" if state is not None else "the sender never started it"
        except _Interrupted as err:
            self.kill()
            return None, f"{signal.Signals(err.args[0]).name} received during the final send"
        except (OSError, EOFError):
            pass
        self.dead = True
        return None, "the sender process ended early"

    def kill(self) -> None:
        """End the sender now (stuck in a tracker's call): what it has not sent is lost."""
        self.dead = True
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process = None

    def close(self) -> None:
        """End the sender (at exit: it finishes what it has, then stops)."""
        if self.process is None:
            return
        with contextlib.suppress(OSError):
            self._writer.close()
        try:
            self.process.wait(timeout=self.grace_s)
        except Exception:
            self.process.kill()
        self.process = None


_CHILD = "import sys; from rllab3.tracking import _serve_fds; _serve_fds(*sys.argv[1:])"


def _serve_fds(reader: str, writer: str, grace_s: str = str(FINISH_TIMEOUT_S)) -> None:
    from multiprocessing.connection import Connection

    _serve(
        Connection(int(reader), writable=False),
        Connection(int(writer), readable=False),
        float(grace_s),
    )


_SENDER: _Sender | None = None


def _sender(grace_s: float = FINISH_TIMEOUT_S) -> _Sender:
    global _SENDER
    if _SENDER is None or _SENDER.dead or _SENDER.process is None:
        _SENDER = _Sender(grace_s)
    _SENDER.grace_s = grace_s
    return _SENDER


def _serve(conn: Any, replies: Any, grace_s: float = FINISH_TIMEOUT_S) -> None:
    """The sender's loop: a thread drains the pipe (the trainer never waits on a full pipe),
    this one sends to the trackers. On EOF (the trainer ended, or died) runs still open end
    as killed. It never outlives its trainer by more than ``logger.finish_timeout_s``
    (:func:`_watch`), and ends at a SIGTERM once its trainer is gone."""
    import logging
    import signal

    # A scheduler signals every process of a job: the trainer stops, then tells us to finish
    # (a SIGTERM gives the sender logger.finish_timeout_s); Ctrl-C is the trainer's alone.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The watchdog hears a SIGTERM through the wakeup fd: Python runs handlers in the main
    # thread only, which may be stuck in a tracker's call when another thread gets it.
    wakeup, wakeup_writer = socket.socketpair()
    wakeup_writer.setblocking(False)
    signal.signal(signal.SIGTERM, lambda *_: None)
    signal.set_wakeup_fd(wakeup_writer.fileno(), warn_on_full_buffer=False)
    ending = threading.Event()  # EOF: the trainer has gone
    grace = [grace_s]  # the latest run's logger.finish_timeout_s
    threading.Thread(target=_watch, args=(os.getppid(), wakeup, ending, grace), daemon=True).start()
    # Below the trainers in the scheduler's eyes (wandb-core inherits it): on a busy machine
    # the sending waits for idle CPU rather than slowing training; the backlog is sent by the
    # end of the run, which waits for it.
    with contextlib.suppress(OSError):
        os.nice(10)
    os.environ.setdefault("MLFLOW_LOGGING_LEVEL", "WARNING")  # not its database set-up lines
    # MLflow 3 posts usage telemetry to config.mlflow-telemetry.io unless told not to; offline
    # first means no connection at all (checked with strace: none left).
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    logging.getLogger("alembic").setLevel(logging.WARNING)
    inbox: queue.Queue = queue.Queue()

    def drain() -> None:
        while True:
            try:
                inbox.put(conn.recv())
            except (EOFError, OSError):
                inbox.put(None)
                ending.set()
                return

    threading.Thread(target=drain, daemon=True).start()
    runs: dict[str, _TrackedRun] = {}
    pending: list[Any] = []
    while (message := pending.pop() if pending else inbox.get()) is not None:
        kind, key, payload = message
        if kind == "rows":  # the sends queued behind it for the same run, as one batch
            payload, pending = _coalesce(inbox, key, payload)
        if kind == "start":
            if key in runs:  # an attempt that never finished (its trainer raised)
                runs.pop(key).finish({"status": "interrupted"}, [])
            grace[0] = float(payload["logger"].get("finish_timeout_s", FINISH_TIMEOUT_S))
            runs[key] = _TrackedRun(payload)
        elif kind == "rows" and key in runs:
            runs[key].log(payload)
        elif kind == "finish":
            run = runs.pop(key, None)
            if run is not None:
                run.finish(payload["summary"], payload["files"])
            with contextlib.suppress(OSError):
                replies.send((key, run.state if run is not None else None))
    for run in runs.values():
        run.finish({"status": "interrupted"}, [])


def _watch(parent: int, wakeup: Any, ending: threading.Event, grace: list[float]) -> None:
    """The sender's end, whatever its main thread is stuck in (a tracker's call): once the
    trainer has gone (EOF on the pipe, or this process re-parented: it died) or a SIGTERM
    came, ``grace[0]`` seconds to finish what it has; at once for a SIGTERM with no
    trainer."""
    import select
    import signal

    terminated, since = False, None
    while True:
        if select.select([wakeup], [], [], 0.2)[0]:
            terminated = terminated or signal.SIGTERM in wakeup.recv(64)
        orphan = os.getppid() != parent
        if since is None and (terminated or orphan or ending.is_set()):
            since = time.monotonic()
        if since is not None and ((terminated and orphan) or time.monotonic() > since + grace[0]):
            os._exit(1)


def _coalesce(inbox: queue.Queue, key: str, batch: dict[str, list[tuple]]) -> tuple[dict, list]:
    """``batch`` with the "rows" messages of run ``key`` already waiting behind it appended, in
    order (a busy sender catches up in fewer, larger tracker calls: each call's fixed cost, an
    MLflow transaction, is paid once); the first other message, if any, to handle next."""
    merged = {series: list(rows) for series, rows in batch.items()}
    while True:
        try:
            message = inbox.get_nowait()
        except queue.Empty:
            return merged, []
        if message is None or message[0] != "rows" or message[1] != key:
            return merged, [message]
        for series, rows in message[2].items():
            merged.setdefault(series, []).extend(rows)


# ----------------------------------------------------------------------------- one run's trackers
def row_values(series: str, row: tuple) -> dict[str, float]:
    """The metrics of one buffered row (the keys every tracker gets)."""
    if series == "episode":
        return {"rollout/episode_return": float(row[3]), "rollout/episode_length": float(row[4])}
    values = row[3]
    if series == "losses":
        return {
            f"train/{k}": float(v)
            for k, v in values.items()
            if k not in ("update", "timesteps") and isinstance(v, numbers.Real)
        }
    return {k: float(v) for k, v in values.items()}


def final_metrics(summary: dict[str, Any]) -> dict[str, float]:
    """summary.json's numbers (nested ones dotted), as ``summary/<field>``."""
    out: dict[str, float] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[f"summary/{prefix}"] = float(value)

    walk("", summary)
    return out


def flat_params(config: dict[str, Any]) -> dict[str, str]:
    """The resolved config as flat ``key.sub: value`` strings (pandas' json_normalize)."""
    import pandas as pd

    flat = pd.json_normalize(config, sep=".").iloc[0].to_dict() if config else {}
    return {k: "null" if v is None else str(v) for k, v in flat.items()}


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


class TensorBoardTracker:
    """``<run dir>/tensorboard/`` event files (tensorboard's own writer, which torch's
    SummaryWriter wraps; the sender need not import torch)."""

    def __init__(self, spec: dict[str, Any], old: dict[str, Any]) -> None:
        from tensorboard.summary.writer.event_file_writer import EventFileWriter

        self.writer = EventFileWriter(str(Path(spec["run_dir"]) / rd.TENSORBOARD))
        self.state: dict[str, Any] = {}

    def _scalars(self, values: dict[str, float], step: int, wall_time: float) -> None:
        from tensorboard.compat.proto.event_pb2 import Event
        from tensorboard.compat.proto.summary_pb2 import Summary

        summary = Summary(value=[Summary.Value(tag=k, simple_value=v) for k, v in values.items()])
        self.writer.add_event(Event(wall_time=wall_time, step=step, summary=summary))

    def log_batch(self, batch: dict[str, list[tuple]]) -> None:
        for series, rows in batch.items():
            for row in rows:
                self._scalars(row_values(series, row), int(row[1]), row[2])

    def finish(self, summary: dict[str, Any], files: list[str], status: str) -> None:
        step = int(summary.get("train_timesteps") or 0)
        self._scalars(final_metrics(summary), step, time.time())
        self.close()

    def close(self) -> None:
        self.writer.close()


def _absolute_uri(uri: str, cwd: str) -> str:
    """A relative ``sqlite:///`` path made absolute (from the run's working directory), so a
    resume from elsewhere finds the same store."""
    prefix = "sqlite:///"
    if uri.startswith(prefix) and not uri.startswith(prefix + "/"):
        path = Path(cwd) / uri[len(prefix) :]
        path.parent.mkdir(parents=True, exist_ok=True)
        return prefix + str(path)
    return uri


def _sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:///`` tracking URI (None for a server's URI)."""
    prefix = "sqlite:///"
    return Path(uri[len(prefix) :]) if uri.startswith(prefix) else None


@contextlib.contextmanager
def _store_lock(uri: str):
    """One process at a time opens a SQLite store: the first use of a new store creates its
    tables (MLflow's migrations, which fail in every process but one when a sweep's jobs start
    together), and two jobs must not both create the sweep's experiment. ``<db>.lock`` beside
    the database, held with ``flock`` (released if the process dies)."""
    path = _sqlite_path(uri)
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
            database = _sqlite_path(uri)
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


class WandbTracker:
    """A W&B run (offline by default): the sweep's group, ``global_step`` as every x-axis."""

    def __init__(self, spec: dict[str, Any], old: dict[str, Any]) -> None:
        cfg = spec["logger"]["wandb"]
        os.environ.setdefault("WANDB_SILENT", "true")
        os.environ.setdefault("WANDB_ERROR_REPORTING", "false")  # no Sentry reports
        import wandb

        if "timeout_s" in cfg:  # each HTTP request's limit (online), read by wandb's setup
            os.environ["WANDB_HTTP_TIMEOUT"] = str(cfg["timeout_s"])
        root = Path(spec["cwd"]) / cfg["dir"] if not Path(cfg["dir"]).is_absolute() else None
        root = root or Path(cfg["dir"])
        try:  # W&B itself would fall back to the system's temp dir without a word
            root.mkdir(parents=True, exist_ok=True)
            rd.probe_writable(root)
        except OSError as err:
            raise OSError(f"logger.wandb.dir: cannot write to {root} ({err.strerror})") from None
        run_id = old.get("run_id") if spec["resumed"] else None
        timeouts: dict[str, float] = {}
        if "timeout_s" in cfg:
            timeouts["init_timeout"] = float(cfg["timeout_s"])
        if "finish_timeout_s" in spec["logger"]:  # W&B's own upload at finish, bounded too
            timeouts["finish_timeout"] = float(spec["logger"]["finish_timeout_s"])
        self.run = wandb.init(
            project=cfg["project"],
            entity=cfg.get("entity"),
            mode=cfg["mode"],
            dir=str(root),
            group=spec["group"],
            name=spec["name"],
            job_type=spec["tags"]["algo"],
            tags=[f"{k}={v}" for k, v in spec["tags"].items()],
            notes=f"rllab3 run directory: {Path(spec['run_dir']).as_uri()}",
            config={
                **spec["config"],
                "rllab3": {"run_dir": spec["run_dir"], "git": spec["git"]},
            },
            id=run_id or uuid.uuid4().hex[:8],
            resume="allow" if run_id else None,
            reinit="create_new",
            settings=wandb.Settings(
                console="off", save_code=False, x_disable_stats=True, **timeouts
            ),
        )
        self.run.define_metric("global_step")
        self.run.define_metric("*", step_metric="global_step")
        # where W&B really writes (its root_dir: the one asked for, unless it fell back)
        settings = self.run.settings
        self.state = {
            "run_id": self.run.id,
            "dir": str(settings.root_dir),
            "requested": os.path.abspath(root),
            "sync_dir": str(settings.sync_dir),
            "mode": cfg["mode"],
        }

    def log_batch(self, batch: dict[str, list[tuple]]) -> None:
        """A send's rows of every series, one ``log`` call per env step (an episode and its
        update share one: half the calls of REINFORCE's rows)."""
        merged: dict[int, dict[str, float]] = {}
        for series, rows in batch.items():
            for row in rows:
                merged.setdefault(int(row[1]), {}).update(row_values(series, row))
        for step in sorted(merged):
            self.run.log({"global_step": step, **merged[step]})

    def finish(self, summary: dict[str, Any], files: list[str], status: str) -> None:
        import wandb

        self.run.summary.update(final_metrics(summary))
        self.run.summary["status"] = status
        video = [f for f in files if f.endswith(rd.VIDEO)]
        if video:
            self.run.log(
                {
                    "global_step": int(summary.get("train_timesteps") or 0),
                    "test/video": wandb.Video(video[0], format="mp4"),
                }
            )
        if files:
            artifact = wandb.Artifact(f"run-{self.run.id}", type="rllab3-run")
            for path in files:
                artifact.add_file(path)
            self.run.log_artifact(artifact)
        self.run.finish(exit_code=0 if status in ("completed", "pruned") else 1)

    def close(self) -> None:
        self.run.finish(exit_code=1)


BACKENDS = {"tensorboard": TensorBoardTracker, "mlflow": MlflowTracker, "wandb": WandbTracker}
