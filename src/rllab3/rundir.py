"""The run directory: the one module that writes and reads a run's files.

Layout (every algorithm)::

    <run dir>/
      config.yaml      resolved config of the run (validated, every default filled in)
      command.txt      the command line that started it
      meta.json        git commit, package versions, the environment against uv.lock, host,
                       start time
      rewards.csv      one row per training episode, flushed as training goes (every
                       half second, and before every checkpoint)
      losses.csv       one row per update (REINFORCE) / SB3 training log step
      eval.csv         one row per test episode of the selected model
      evaluations.csv  PPO/SAC: one row per model-selection evaluation during training
      summary.json     status ("completed", "failed", "interrupted", "pruned"), results, timings
      best_model.*     the lab's best model (.pt for REINFORCE, SB3 .zip for PPO/SAC)
      final_model.*    the weights at the end of training
      checkpoints/     what resume=true continues from
      tensorboard/     TensorBoard events (logger=tensorboard or many)
      tracking.json    the tracker runs (MLflow/W&B ids) and the rows each has (rllab3.tracking)
      test_episode.mp4 logger.video=true: the test episode sent to the trackers
      error.log        the traceback of a failed run
      .hydra/          Hydra's own record of the composition (and rllab3.log, its job log)
      .rllab3.lock     held (``flock``) by the one process writing the run

``summary.json`` and the models are written atomically (a temporary file of a unique name, then
a rename), and CSV rows are whole lines: a reader drops a torn last line, so an interrupted run
never leaves a file that cannot be read. rllab3 deletes only the files of this layout
(:meth:`RunDir.clear`), never a directory it did not write.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import io
import itertools
import json
import os
import socket
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from rllab3.messages import shorten
from rllab3.provenance import provenance

if TYPE_CHECKING:
    import pandas as pd

REWARDS = "rewards.csv"
LOSSES = "losses.csv"
EVAL = "eval.csv"
EVALUATIONS = "evaluations.csv"
SUMMARY = "summary.json"
CONFIG = "config.yaml"
COMMAND = "command.txt"
META = "meta.json"
ERROR_LOG = "error.log"
TRACKING = "tracking.json"
VIDEO = "test_episode.mp4"
LOCK = ".rllab3.lock"
CHECKPOINTS = "checkpoints"
TENSORBOARD = "tensorboard"
HYDRA_OWN = (".hydra", "rllab3.log")  # what Hydra writes before rllab3 runs (job name rllab3)
MODELS = tuple(f"{w}_model{s}" for w in ("best", "final") for s in (".pt", ".zip"))
# Every top-level name a run directory holds; anything else is someone else's.
_FILES = (
    *(CONFIG, COMMAND, META, REWARDS, LOSSES, EVAL, EVALUATIONS, SUMMARY, ERROR_LOG, LOCK),
    *(TRACKING, VIDEO),
)
LAYOUT = frozenset((*_FILES, CHECKPOINTS, TENSORBOARD, ".write-test", *HYDRA_OWN, *MODELS))
# Inside checkpoints/: REINFORCE's file or SB3's pointer (a checkpoint is in force), and SB3's
# per-checkpoint folders.
REINFORCE_CHECKPOINT = "reinforce.pt"
REINFORCE_PREVIOUS = "reinforce.prev.pt"  # the one before it (a group's resume may go back)
SB3_CHECKPOINT_POINTER = "sb3_latest.json"
CHECKPOINT_FILES = (REINFORCE_CHECKPOINT, SB3_CHECKPOINT_POINTER)
CHECKPOINT_NAMES = (*CHECKPOINT_FILES, REINFORCE_PREVIOUS, "sb3_[0-9]*")
_TEMP_GLOB = ".*.tmp*"  # atomic writes' temporary files

REWARD_FIELDS = ("episode", "timesteps", "return", "length", "wall_time_s")
EVAL_FIELDS = ("episode", "return", "length")
EVALUATION_FIELDS = ("evaluation", "timesteps", "return_mean", "return_std", "length_mean", "best")
# Columns every row of a file must hold a number in (losses.csv varies by algorithm).
REQUIRED_FIELDS = {REWARDS: REWARD_FIELDS, EVAL: EVAL_FIELDS, LOSSES: ()}

# ----------------------------------------------------------------------------- reading
# config.yaml, summary.json, meta.json and tracking.json are a few kB; one this large is not
# a run's own, and is refused before it is parsed.
MAX_FILE_BYTES = 1 << 20


def read_small_text(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """The text of a run's small file; ``ValueError`` if it is larger than ``limit`` bytes."""
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"larger than {limit >> 10} KiB; a run's own file is a few kB")
    return data.decode("utf-8")


def read_json(path: Path) -> Any:
    """A run's JSON file, bounded (:func:`read_small_text`); ``ValueError`` if unreadable."""
    text = read_small_text(path)
    try:
        return json.loads(text)
    except RecursionError:  # "[[[[..." nested past the parser's depth
        raise ValueError("nested too deeply to be a run's file") from None


class RunDirLoader(yaml.SafeLoader):
    """``yaml.safe_load`` (no tags that build Python objects) that also refuses aliases.

    rllab3 never writes an anchor or alias (:class:`_PlainDumper`); a ~1 kB file of aliases
    of aliases expands to billions of nodes once read, which no reader of the config survives.
    """

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None,
                None,
                f"an alias (*{event.anchor}), which rllab3 never writes",
                event.start_mark,
            )
        return super().compose_node(parent, index)


def dump_yaml(data: Any, **kwargs: Any) -> str:
    """YAML as rllab3 writes it into run and sweep directories: safe, never an alias."""
    return yaml.dump(data, Dumper=_PlainDumper, **kwargs)


class _PlainDumper(yaml.SafeDumper):
    """``yaml.safe_dump`` that writes a value met twice out twice, never as an alias."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def read_yaml(path: Path) -> Any:
    """A YAML file of a run directory: bounded (:func:`read_small_text`), safe, no aliases;
    ``ValueError`` (one line) if it is anything else."""
    loader = RunDirLoader(read_small_text(path))
    try:
        return loader.get_single_data()
    except yaml.YAMLError as err:  # a syntax error, an alias, a tag such as !!python/object
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ValueError(f"not plain YAML: {problem}{where}") from None
    except RecursionError:
        raise ValueError("not plain YAML: nested too deeply to be a run's file") from None
    finally:
        loader.dispose()


# ----------------------------------------------------------------------------- atomic writes
_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (never half a file)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=str) + "\n")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it over ``path`` if the block succeeds.

    For writers that insist on a file name (``torch.save``, SB3's ``model.save``). The name is
    unique (``mkstemp``), so two writers never share a temporary file; it keeps ``path``'s
    suffix, which SB3 would otherwise append.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    finally:
        # OSError, not only FileNotFoundError: on a read-only or full filesystem the clean-up
        # fails as well, and its error must not replace the one that says why.
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def path_problem(path: Path) -> str | None:
    """Why ``path`` cannot become a directory, found without creating anything: a symbolic
    link on it that loops or leads nowhere, a name too long (None: none of these)."""
    path = Path(path)
    try:
        os.stat(path)  # follows links, as mkdir would
    except FileNotFoundError:
        if os.path.islink(path):
            target = shorten(os.readlink(path))
            return f"{shorten(str(path))}: a symbolic link to {target}, which does not exist"
        return None if path.parent == path else path_problem(path.parent)
    except NotADirectoryError:
        return None  # a file where a directory should be: the callers say which file
    except OSError as err:  # ELOOP, ENAMETOOLONG, EACCES on a component
        return f"{shorten(str(path))}: {err.strerror}"
    return None


def probe_writable(path: Path) -> None:
    """Raise the OSError that creating a directory or file below ``path`` would raise.

    Tried on the nearest existing ancestor with a temporary directory, removed at once: unlike
    ``os.access``, this sees read-only mounts, ``/proc`` and files in place of directories.
    """
    probe = Path(path).absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rllab3-probe.", dir=probe))
    except OSError as err:
        raise type(err)(err.errno, err.strerror, str(probe)) from None


# ----------------------------------------------------------------------------- CSV logs
class CsvLog:
    """Append-only CSV, whole lines only, flushed as training goes.

    Rows are written to the file ``FLUSH_EVERY_S`` seconds apart at most (a flush per row costs
    a system call, more than a REINFORCE update's row itself), at :meth:`flush` (the Runner
    calls it before every checkpoint, so the file always holds the rows a checkpoint counts)
    and at :meth:`close`. A killed process loses at most the rows of its last half second,
    which resuming from the checkpoint trains again. Opening an existing file appends to it
    (after dropping a torn last line), so a resumed run continues the same file; the header is
    written once.
    """

    FLUSH_EVERY_S = 0.5

    def __init__(self, path: Path, fieldnames: Iterable[str]) -> None:
        self.path = Path(path)
        self.fieldnames = list(fieldnames)
        self._known = set(self.fieldnames)
        self._pending: list[str] = []
        self._flushed_at = time.monotonic()
        exists = self.path.exists() and self.path.stat().st_size > 0
        if exists:
            drop_torn_last_line(self.path)
        self._fh = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115
        self._writer = csv.DictWriter(
            self._fh, fieldnames=self.fieldnames, extrasaction="raise", lineterminator="\n"
        )
        if not exists:
            self._writer.writeheader()
            self._fh.flush()

    def write(self, row: dict[str, Any]) -> None:
        """Append one row (a dict over ``fieldnames``) as one whole line."""
        unknown = row.keys() - self._known
        if unknown:
            raise ValueError(f"{self.path.name}: unknown columns {sorted(unknown)}")
        # numbers need no quoting; anything else goes through the csv module
        self._pending.append(",".join([_cell(row.get(k, "")) for k in self.fieldnames]) + "\n")
        if time.monotonic() - self._flushed_at >= self.FLUSH_EVERY_S:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows to the file now (whole lines, one write call)."""
        if self._pending:
            lines, self._pending = "".join(self._pending), []
            self._fh.write(lines)
            self._fh.flush()
        self._flushed_at = time.monotonic()

    def close(self) -> None:
        if not self._fh.closed:
            self.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()

    def __enter__(self) -> CsvLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _cell(v: Any) -> str:
    # the common cells first (``_fmt``'s text for them, which needs no quoting)
    if type(v) is float:
        return repr(v)
    if type(v) is int:
        return str(v)
    v = _fmt(v)
    if v is None:
        return ""
    text = str(v)
    if any(c in text for c in ',"\n\r'):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="").writerow([text])
        return buf.getvalue()
    return text


def _fmt(v: Any) -> Any:
    if isinstance(v, float):  # np.float64 too, which numpy 2 would repr as "np.float64(..)"
        return repr(float(v))  # shortest round-trip representation: identical runs, identical bytes
    if hasattr(v, "item"):  # numpy / torch scalars
        return _fmt(v.item())
    return v


def drop_torn_last_line(path: Path) -> bool:
    """Cut a last line that lacks its newline (a write torn by a crash). True if one was cut."""
    path = Path(path)
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return False
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return False
        # Find the last newline and cut after it.
        chunk = min(size, 1 << 16)
        fh.seek(size - chunk)
        data = fh.read(chunk)
        cut = data.rfind(b"\n")
        fh.truncate(size - chunk + cut + 1 if cut >= 0 else 0)
        return True


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """Rows of a run CSV as dicts, ignoring a torn last line (without touching the file)."""
    text = Path(path).read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return list(csv.DictReader(io.StringIO(text)))


def read_csv_frame(
    path: Path, required: Iterable[str] = (), max_bytes: int | None = None
) -> pd.DataFrame:
    """A run CSV as a DataFrame, ignoring a torn last line (without touching the file).

    ``required`` columns must exist and hold a number on every row. Anything else wrong with
    the file (no header, ragged rows, text where a number belongs, more than ``max_bytes``)
    raises ``ValueError`` naming the file and the line, so a reader can list the run as corrupt
    instead of crashing (or running out of memory: a file is read whole, its size checked first).
    """
    import numpy as np
    import pandas as pd  # only readers need pandas; the trainers import this module too

    path = Path(path)
    size = path.stat().st_size
    if max_bytes is not None and size > max_bytes:
        raise ValueError(f"{path}: {size:,} bytes, more than its rows can hold ({max_bytes:,})")
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    if not text.strip():
        raise ValueError(f"{path}: empty file (no header)")
    try:
        frame = pd.read_csv(io.StringIO(text))
    except (pd.errors.ParserError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: {str(err).strip().splitlines()[-1]}") from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ValueError(
            f"{path}: missing column(s) {', '.join(missing)} (has {', '.join(frame.columns)})"
        )
    for column in required:
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = (~np.isfinite(values.to_numpy(dtype=float))).nonzero()[0]  # NaN, text and inf
        if len(bad):
            line = int(bad[0]) + 2  # +1 for the header, +1 for 1-based line numbers
            raise ValueError(f"{path}: line {line}: no finite number in column {column!r}")
        frame[column] = values
    return frame


def truncate_csv(path: Path, keep: int) -> None:
    """Keep the header and the first ``keep`` whole rows (used when resuming from a checkpoint)."""
    path = Path(path)
    if not path.exists():
        return
    drop_torn_last_line(path)
    with open(path, "rb") as fh:
        lines = fh.readlines()
    atomic_write_bytes(path, b"".join(lines[: 1 + keep]))


# ----------------------------------------------------------------------------- resuming
class ResumeError(ValueError):
    """The run directory does not hold what its checkpoint says was written: resuming it
    would leave a gap, so the run is refused (one line) rather than completed."""


def check_budget(key: str, budget: int, reached: int, unit: str, slack: int = 0) -> None:
    """The run's budget (``config.yaml``'s ``key``) is not below the checkpoint's progress."""
    if reached > budget + slack:
        raise ResumeError(
            f"resume=true: {CONFIG} says {key}={budget}, but the checkpoint is at {reached} "
            f"{unit}; a config.yaml that contradicts its checkpoint cannot be resumed"
        )


def resume_logs(run: RunDir, logs: dict[str, tuple[str, int]]) -> None:
    """Check that each CSV ``name`` holds the checkpoint's ``rows`` rows numbered 0..rows-1 in
    ``column``, then drop the rows written after the checkpoint."""
    for name, (column, rows) in logs.items():
        _check_rows(run.file(name), column, rows)
    for name, (_, rows) in logs.items():
        truncate_csv(run.file(name), rows)


def _check_rows(path: Path, column: str, rows: int) -> None:
    if rows == 0:
        return
    fix = "it cannot be resumed without a gap (overwrite=true starts it afresh)"
    if not path.is_file():
        raise ResumeError(
            f"resume=true: {path} is missing, the checkpoint holds {rows} rows; {fix}"
        )
    try:
        values = [row.get(column) for row in read_csv_rows(path)[:rows]]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ResumeError(f"resume=true: {path} is unreadable ({err}); {fix}") from None
    if len(values) < rows:
        raise ResumeError(
            f"resume=true: {path} holds {len(values)} rows, the checkpoint {rows}; {fix}"
        )
    for i, value in enumerate(values):
        if value != str(i):
            raise ResumeError(
                f"resume=true: {path}: line {i + 2}: {column} {value!r}, expected {i}; {fix}"
            )


# ----------------------------------------------------------------------------- one writer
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


def now_iso() -> str:
    return datetime.now(UTC).astimezone().isoformat(timespec="seconds")


# ----------------------------------------------------------------------------- the run dir
@dataclass
class RunDir:
    """A run's directory. Writers and readers (the report) both go through this class."""

    path: Path

    def __post_init__(self) -> None:
        self.path = Path(self.path)

    # -- paths
    def file(self, name: str) -> Path:
        return self.path / name

    def model_path(self, which: str, suffix: str) -> Path:
        """``best_model.pt`` / ``final_model.zip`` etc."""
        return self.path / f"{which}_model{suffix}"

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / "checkpoints"

    # -- writing
    def ensure_writable(self) -> None:
        """Create the directory and prove we can write into it, before any training starts."""
        self.path.mkdir(parents=True, exist_ok=True)
        probe = self.path / ".write-test"
        probe.write_text("ok")
        probe.unlink()

    def write_start(
        self, config: dict[str, Any], command: list[str], meta: dict[str, Any] | None = None
    ) -> None:
        """config.yaml, command.txt and meta.json (``meta``: more fields, e.g. the group)."""
        atomic_write_text(self.file(CONFIG), dump_yaml(config, sort_keys=False))
        atomic_write_text(self.file(COMMAND), " ".join(_shell_quote(a) for a in command) + "\n")
        atomic_write_json(
            self.file(META),
            {
                "started_at": now_iso(),
                **provenance(),
                "argv": command,
                "cwd": os.getcwd(),
                **(meta or {}),
            },
        )

    def csv(self, name: str, fieldnames: Iterable[str]) -> CsvLog:
        return CsvLog(self.file(name), fieldnames)

    def write_eval(self, returns: Iterable[float], lengths: Iterable[int]) -> None:
        rows = ["episode,return,length\n"] + [
            f"{i},{_fmt(float(r))},{int(n)}\n"
            for i, (r, n) in enumerate(zip(returns, lengths, strict=False))
        ]
        atomic_write_text(self.file(EVAL), "".join(rows))

    def write_summary(self, summary: dict[str, Any]) -> None:
        atomic_write_json(self.file(SUMMARY), {"finished_at": now_iso(), **summary})

    def write_tracking(self, state: dict[str, Any]) -> None:
        atomic_write_json(self.file(TRACKING), state)

    def read_tracking(self) -> dict[str, Any]:
        """The tracker runs of this run (``{}``: none yet, or an unreadable file)."""
        try:
            data = read_json(self.file(TRACKING))
        except (OSError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def clear(self) -> None:
        """Delete this run's files, those of the layout only (anything else stays), so that a
        run can start afresh here. Hydra's record of the current start and the lock stay."""
        keep = {LOCK, *HYDRA_OWN}
        for name in sorted(LAYOUT - keep - {CHECKPOINTS, TENSORBOARD}):
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                self.file(name).unlink()
        for pattern in (*CHECKPOINT_NAMES, _TEMP_GLOB):
            for entry in self.checkpoint_dir.glob(pattern):
                _remove(entry)
        for temp in self.path.glob(_TEMP_GLOB):
            _remove(temp)
        with contextlib.suppress(OSError):  # only if empty: what is left is not ours
            self.checkpoint_dir.rmdir()
        self.clear_tensorboard()

    def clear_tensorboard(self) -> None:
        """Delete the TensorBoard event files (and the folders they leave empty)."""
        root = self.file(TENSORBOARD)
        for events in root.rglob("events.out.tfevents.*"):
            events.unlink()
        for folder in [*sorted(root.rglob("*"), reverse=True), root]:
            with contextlib.suppress(OSError):  # only if empty: what is left is not ours
                folder.rmdir()

    # -- reading
    def is_run(self) -> bool:
        """An rllab3 run: the files a start writes first (``config.yaml``, ``meta.json``)."""
        return self.file(CONFIG).is_file() and self.file(META).is_file()

    def holds_data(self) -> bool:
        """Anything besides Hydra's own start-up files, the lock and temporary files."""
        if not self.path.is_dir():
            return False
        ignored = {LOCK, *HYDRA_OWN}
        return any(p.name not in ignored and not p.match(_TEMP_GLOB) for p in self.path.iterdir())

    def foreign_entries(self) -> list[str]:
        """Top-level names that are not part of a run directory's layout."""
        if not self.path.is_dir():
            return []
        return sorted(
            p.name for p in self.path.iterdir() if p.name not in LAYOUT and not p.match(_TEMP_GLOB)
        )

    def read_summary(self) -> dict[str, Any] | None:
        """The summary (None: none yet); ``ValueError`` if it is not a JSON object."""
        try:
            data = read_json(self.file(SUMMARY))
        except FileNotFoundError:
            return None
        if not isinstance(data, dict):
            raise ValueError(f"{self.file(SUMMARY)}: not a JSON object ({type(data).__name__})")
        return data

    def read_config(self) -> dict[str, Any]:
        """The run's config; ``ValueError`` (one line) if it is not a plain YAML mapping."""
        data = read_yaml(self.file(CONFIG))
        if not isinstance(data, dict):
            raise ValueError(f"not a mapping ({type(data).__name__})")
        return data

    def read_meta(self) -> dict[str, Any]:
        return read_json(self.file(META))

    def read_csv(self, name: str) -> list[dict[str, str]]:
        return read_csv_rows(self.file(name))

    def read_frame(self, name: str, max_bytes: int | None = None) -> pd.DataFrame:
        """``name`` as a DataFrame, checked against the layout (``read_csv_frame``)."""
        return read_csv_frame(self.file(name), REQUIRED_FIELDS.get(name, ()), max_bytes)

    def status(self) -> str | None:
        summary = self.read_summary()
        return None if summary is None else summary.get("status")

    def is_completed(self) -> bool:
        try:
            return self.status() == "completed"
        except (OSError, ValueError):
            return False


def _remove(entry: Path) -> None:
    import shutil

    if entry.is_dir() and not entry.is_symlink():
        shutil.rmtree(entry)
    else:
        entry.unlink(missing_ok=True)


def find_runs(*roots: Path) -> list[RunDir]:
    """Every run directory below ``roots`` (single runs and sweep jobs), sorted by path."""
    found: set[Path] = set()
    for root in roots:
        root = Path(root)
        if not root.exists():
            continue
        for marker in (CONFIG, SUMMARY):
            for p in root.rglob(marker):
                if ".hydra" in p.parts or "checkpoints" in p.parts or _in_tracker_store(p):
                    continue
                found.add(p.parent)
    return [RunDir(p) for p in sorted(found)]


def _in_tracker_store(path: Path) -> bool:
    """A copy a tracker keeps under outputs/ (MLflow's artifacts, a W&B run's files), not a run."""
    parts = path.parts
    if any(part in ("mlflow-artifacts", "mlruns") for part in parts):
        return True
    return any(
        parent == "wandb" and part.startswith(("offline-run-", "run-"))
        for parent, part in itertools.pairwise(parts)
    )


def _shell_quote(arg: str) -> str:
    import shlex

    return shlex.quote(arg)
