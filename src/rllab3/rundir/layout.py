"""The run directory's layout, and :class:`RunDir`, through which its files are written and
read; :func:`find_runs` finds run directories below a root.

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
      final_model.*    the weights at the end of training (SB3 with env.normalize: and
                       VecNormalize's statistics, *_model.vecnormalize.json)
      checkpoints/     what resume=true continues from
      tensorboard/     TensorBoard events (logger=tensorboard or many)
      tracking.json    the tracker runs (MLflow/W&B ids) and the rows each has (rllab3.tracking)
      test_episode.mp4 logger.video=true: the test episode sent to the trackers
      error.log        the traceback of a failed run
      .hydra/          Hydra's own record of the composition (and rllab3.log, its job log)
      .rllab3.lock     held (``flock``) by the one process writing the run

rllab3 deletes only the files of this layout (:meth:`RunDir.clear`), never a directory it did
not write.
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rllab3.provenance import provenance
from rllab3.rundir.csvlog import CsvLog, csv_value, read_csv_frame, read_csv_rows
from rllab3.rundir.files import (
    atomic_write_json,
    atomic_write_text,
    dump_yaml,
    read_json,
    read_yaml,
)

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
# SB3's VecNormalize statistics beside a model zip (best_model.vecnormalize.json)
NORMALIZATION_SUFFIX = ".vecnormalize.json"
MODEL_SUFFIXES = (".pt", ".zip", NORMALIZATION_SUFFIX)
MODELS = tuple(f"{w}_model{s}" for w in ("best", "final") for s in MODEL_SUFFIXES)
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
            f"{i},{csv_value(float(r))},{int(n)}\n"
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
