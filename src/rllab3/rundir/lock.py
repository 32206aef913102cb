"""One writer per run directory: an exclusive ``flock`` on its ``.rllab3.lock``, and who
holds it."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import socket
import sys
from collections.abc import Iterator
from pathlib import Path

from rllab3.rundir.layout import LOCK, now_iso


class RunDirError(RuntimeError):
    """The run directory cannot be taken (one line for the user)."""


class RunDirBusy(RunDirError):
    """Another process holds the run directory's lock (``holder``: its lock file's line)."""

    def __init__(self, message: str, holder: str = "another process") -> None:
        super().__init__(message)
        self.holder = holder


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold the exclusive lock of the run directory ``path`` (created if need be) for the block.

    ``fcntl.flock`` on ``.rllab3.lock``: the kernel drops the lock when its process ends,
    ``kill -9`` included, so a dead run never blocks its own resume; on NFS, Linux maps it to
    POSIX locks, which NFS v4 shares between hosts. The file is never deleted (unlinking a
    lock file lets a third process lock a new file while the second still holds the old one).
    Raises :class:`RunDirBusy` at once if another process holds it.
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as err:
        raise RunDirError(f"cannot write to the run directory {path}: {err.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            raise RunDirBusy(busy_message(path, holder), holder) from None
        except OSError as err:  # a filesystem without locks (e.g. Lustre without -o flock)
            if err.errno not in (errno.ENOLCK, errno.ENOSYS, errno.EOPNOTSUPP, errno.EINVAL):
                raise
            print(
                f"rllab3: warning: {path / LOCK}: the filesystem cannot lock files "
                f"({err.strerror}); nothing stops a second run from writing here",
                file=sys.stderr,
                flush=True,
            )
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()} since {now_iso()}\n".encode())
        yield
    finally:
        os.close(fd)  # releases the lock


def lock_holder(path: Path) -> str | None:
    """Who holds the lock of run directory ``path`` (None: nobody), without creating anything.

    A probe takes the lock for an instant; a run starting in that instant is refused as if
    the prober were running, and the prober then takes the lock itself: one of them runs.
    """
    try:
        fd = os.open(Path(path) / LOCK, os.O_RDWR)
    except OSError:
        return None  # no lock file (no run yet), or none we may open: the run itself decides
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return _holder(fd)
    except OSError:
        return None
    finally:
        os.close(fd)
    return None


def _holder(fd: int) -> str:
    with contextlib.suppress(OSError):
        return os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
    return "another process"


def busy_message(
    path: Path, holder: str, what: str = "rllab3 run", key: str = "hydra.run.dir"
) -> str:
    return (
        f"{path} is in use by another {what} ({holder}); wait for it to end, or choose "
        f"another {key}"
    )
