"""A run's CSV logs: appended in whole lines, flushed as training goes; read back dropping a
torn last line (an interrupted write), with every required column checked to hold numbers."""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rllab3.rundir import files

if TYPE_CHECKING:
    import pandas as pd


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
    # the common cells first (``csv_value``'s text for them, which needs no quoting)
    if type(v) is float:
        return repr(v)
    if type(v) is int:
        return str(v)
    v = csv_value(v)
    if v is None:
        return ""
    text = str(v)
    if any(c in text for c in ',"\n\r'):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="").writerow([text])
        return buf.getvalue()
    return text


def csv_value(v: Any) -> Any:
    if isinstance(v, float):  # np.float64 too, which numpy 2 would repr as "np.float64(..)"
        return repr(float(v))  # shortest round-trip representation: identical runs, identical bytes
    if hasattr(v, "item"):  # numpy / torch scalars
        return csv_value(v.item())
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
    files.atomic_write_bytes(path, b"".join(lines[: 1 + keep]))
