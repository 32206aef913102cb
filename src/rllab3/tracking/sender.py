"""The sender process: it owns the tracker clients, one per training process, so the trainer's
hot path only appends a tuple per row (an MLflow metric costs ~0.2 ms in SQLite, ``wandb.log``
~0.15 ms: a large part of a REINFORCE episode). A thread drains the pipe as fast as it is
written (a trainer never waits on a busy sender); the sends of a run queued behind each other go
to the trackers as one batch; the process never outlives its trainer (:func:`_watch`)."""

from __future__ import annotations

import atexit
import contextlib
import os
import queue
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

from rllab3.tracking.tracked_run import _TrackedRun

FINISH_TIMEOUT_S = 120.0  # logger.finish_timeout_s's default (a sender that has seen no run)
# The pipe to the sender holds about 150 sends: a trainer never waits on a busy sender.
PIPE_BYTES = 1 << 20


class _Interrupted(Exception):
    """A SIGINT/SIGTERM during the wait for the sender."""


class _Sender:
    """The process that owns the tracker clients, one per training process.

    A plain ``python -c`` child (not multiprocessing's spawn, which would import the trainer's
    ``__main__`` and everything behind it again): it imports only rllab3.tracking and the tracker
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
        paths = [str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH", "")]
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


_CHILD = "import sys; from rllab3.tracking.sender import _serve_fds; _serve_fds(*sys.argv[1:])"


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
    grace = [grace_s]  # the latest run's logger.finish_timeout_s
    # the wakeup fd's socket stays referenced (open) while serving: closed, the watchdog's
    # select would spin on its peer's EOF and the fd number go to another file
    ending, _wakeup_writer = _prepare(grace)
    inbox = _drain(conn, ending)
    runs: dict[str, _TrackedRun] = {}
    pending: list[Any] = []
    while (message := pending.pop() if pending else inbox.get()) is not None:
        kind, key, payload = message
        if kind == "rows":  # the sends queued behind it for the same run, as one batch
            payload, pending = _coalesce(inbox, key, payload)
        _handle(runs, replies, grace, kind, key, payload)
    for run in runs.values():
        run.finish({"status": "interrupted"}, [])


def _prepare(grace: list[float]) -> tuple[threading.Event, socket.socket]:
    """The sender's signals, watchdog, priority and tracker settings; the event its drain sets
    at EOF (the trainer has gone), and the socket signals wake the watchdog through."""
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
    return ending, wakeup_writer


def _drain(conn: Any, ending: threading.Event) -> queue.Queue:
    """The queue a daemon thread fills from the pipe as fast as it is written; None at EOF."""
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
    return inbox


def _handle(
    runs: dict[str, _TrackedRun],
    replies: Any,
    grace: list[float],
    kind: str,
    key: str,
    payload: Any,
) -> None:
    """One message: a run's start, its rows, or its finish (answered on ``replies``)."""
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
