"""The run directory: the one package that writes and reads a run's files.

``summary.json`` and the models are written atomically and CSV rows are whole lines (a reader
drops a torn last line), so an interrupted run never leaves a file that cannot be read. Callers
use ``from rllab3 import rundir as rd`` and ``rd.X``; the modules: ``layout`` (the file names,
:class:`RunDir`, :func:`find_runs`), ``files`` (safe reads, atomic writes), ``csvlog`` (the CSV
logs), ``resume`` (a resumed run's checks), ``lock`` (one writer per directory).
"""

import sys
import time as time  # rd.time: the clock the CSV logs flush by (tests patch rd.time.monotonic)
import types

from rllab3.rundir import csvlog, files, layout, lock, resume
from rllab3.rundir.csvlog import (
    CsvLog,
    csv_value,
    drop_torn_last_line,
    read_csv_frame,
    read_csv_rows,
    truncate_csv,
)
from rllab3.rundir.files import (
    _UMASK,
    MAX_FILE_BYTES,
    RunDirLoader,
    atomic_path,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    dump_yaml,
    path_problem,
    probe_writable,
    read_json,
    read_small_text,
    read_yaml,
)
from rllab3.rundir.layout import (
    CHECKPOINT_FILES,
    CHECKPOINT_NAMES,
    CHECKPOINTS,
    COMMAND,
    CONFIG,
    ERROR_LOG,
    EVAL,
    EVAL_FIELDS,
    EVALUATION_FIELDS,
    EVALUATIONS,
    HYDRA_OWN,
    LAYOUT,
    LOCK,
    LOSSES,
    META,
    MODELS,
    REINFORCE_CHECKPOINT,
    REINFORCE_PREVIOUS,
    REQUIRED_FIELDS,
    REWARD_FIELDS,
    REWARDS,
    SB3_CHECKPOINT_POINTER,
    SUMMARY,
    TENSORBOARD,
    TRACKING,
    VIDEO,
    RunDir,
    find_runs,
    now_iso,
)
from rllab3.rundir.lock import RunDirBusy, RunDirError, busy_message, lock_holder, locked
from rllab3.rundir.resume import ResumeError, check_budget, resume_logs

__all__ = [
    "CHECKPOINTS",
    "CHECKPOINT_FILES",
    "CHECKPOINT_NAMES",
    "COMMAND",
    "CONFIG",
    "ERROR_LOG",
    "EVAL",
    "EVALUATIONS",
    "EVALUATION_FIELDS",
    "EVAL_FIELDS",
    "HYDRA_OWN",
    "LAYOUT",
    "LOCK",
    "LOSSES",
    "MAX_FILE_BYTES",
    "META",
    "MODELS",
    "REINFORCE_CHECKPOINT",
    "REINFORCE_PREVIOUS",
    "REQUIRED_FIELDS",
    "REWARDS",
    "REWARD_FIELDS",
    "SB3_CHECKPOINT_POINTER",
    "SUMMARY",
    "TENSORBOARD",
    "TRACKING",
    "VIDEO",
    "_UMASK",
    "CsvLog",
    "ResumeError",
    "RunDir",
    "RunDirBusy",
    "RunDirError",
    "RunDirLoader",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "busy_message",
    "check_budget",
    "csv_value",
    "drop_torn_last_line",
    "dump_yaml",
    "find_runs",
    "lock_holder",
    "locked",
    "now_iso",
    "path_problem",
    "probe_writable",
    "read_csv_frame",
    "read_csv_rows",
    "read_json",
    "read_small_text",
    "read_yaml",
    "resume_logs",
    "truncate_csv",
]


class _Package(types.ModuleType):
    """``rd.X = value`` (a test's monkeypatch, e.g. a full disk's ``atomic_write_bytes``) also
    rebinds ``X`` in the modules that use it, as it did when ``rundir`` was one module."""

    def __setattr__(self, name: str, value: object) -> None:
        missing = object()
        old = self.__dict__.get(name, missing)
        super().__setattr__(name, value)
        if old is missing:
            return
        for module in (csvlog, files, layout, lock, resume):
            if module.__dict__.get(name, missing) is old:
                setattr(module, name, value)


sys.modules[__name__].__class__ = _Package
