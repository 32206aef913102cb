"""The study's pieces: its storage, sampler and pruner, and a trial's value from its seeds."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

JOURNAL = "optuna.journal"  # the default storage: an Optuna journal file in the sweep directory
OBJECTIVES = ("mean", "iqm", "min")
SAMPLERS = ("tpe", "random", "grid")
PRUNERS = ("median", "none")


def is_rdb_url(storage: str) -> bool:
    return "://" in storage


def storage_spec(storage: str | None, sweep_dir: Path) -> str:
    """What jobs and the sweeper open: an RDB URL as given, a journal file as an absolute path
    (the jobs may run in another working directory)."""
    if storage is None:
        return str((sweep_dir / JOURNAL).absolute())
    return storage if is_rdb_url(storage) else str(Path(storage).absolute())


STORAGE_KEY = "hydra.sweeper.storage"


def storage_file(spec: str) -> Path | None:
    """The file that holds the study: the journal, or an ``sqlite:///`` URL's database
    (None: a database server's)."""
    if not is_rdb_url(spec):
        return Path(spec)
    if spec.startswith("sqlite:///") and len(spec) > len("sqlite:///"):
        return Path(spec[len("sqlite:///") :])
    return None


def shown_storage(spec: str) -> str:
    """``spec`` as messages show it: an RDB URL without its password."""
    if not is_rdb_url(spec):
        return spec
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        return make_url(spec).render_as_string(hide_password=True)
    except (ArgumentError, ValueError):
        return spec.split("://", 1)[0] + "://..."


def open_storage(spec: str) -> Any:
    """Optuna's storage for ``spec`` (:func:`storage_spec`): an RDB URL, or a journal file,
    which several processes can append to at once (file locks) and which needs no server.
    A storage that cannot be opened is a ConfigError on ``hydra.sweeper.storage``."""
    import optuna
    from optuna.storages.journal import JournalFileBackend

    try:
        if is_rdb_url(spec):
            return optuna.storages.RDBStorage(spec)
        Path(spec).parent.mkdir(parents=True, exist_ok=True)
        return optuna.storages.JournalStorage(JournalFileBackend(spec))
    except Exception as err:  # drivers, SQLAlchemy and the journal's replay raise anything
        raise storage_error(spec, err) from None


def storage_error(spec: str, err: BaseException) -> Exception:
    """The one line for a storage Optuna could not open or read (``err``)."""
    from rllab3.config import ConfigError
    from rllab3.messages import first_line

    shown = shown_storage(spec)
    if isinstance(err, IsADirectoryError):
        why = (
            f"{shown} is a directory; give a journal file's path (e.g. {Path(shown) / JOURNAL}) "
            "or an RDB URL (sqlite:///study.db)"
        )
    elif isinstance(err, OSError) and not is_rdb_url(spec):
        above = Path(spec).parent
        while not above.exists() and above != above.parent:
            above = above.parent
        reason = f"{above} is not a directory" if not above.is_dir() else err.strerror or err
        why = f"cannot write the journal {shown}: {reason}"
    elif isinstance(err, ImportError):
        scheme = spec.split("://", 1)[0]
        why = (
            f"{shown}: no database driver for {scheme!r} is installed; install one (e.g. "
            "PyMySQL, with mysql+pymysql://...) or use a journal file or sqlite:///"
        )
    elif not is_rdb_url(spec):  # the replay of a file that is not an Optuna journal
        why = (
            f"{shown} is not a readable Optuna journal ({type(err).__name__}: "
            f"{first_line(str(err)) or 'no message'}); move it away, or choose another storage"
        )
    else:
        why = f"cannot open {shown}: {type(err).__name__}: {first_line(str(err))}"
    return ConfigError(STORAGE_KEY, why)


def make_pruner(name: str, n_startup_trials: int, n_warmup: int, n_seeds: int) -> Any:
    """``median``: Optuna's MedianPruner on the per-seed steps (``rllab3.tuning.trial``), so
    its warm-up, given in episodes (or env steps), is scaled to steps; ``none``: never prunes."""
    import optuna

    if name == "none":
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(
        n_startup_trials=n_startup_trials, n_warmup_steps=n_warmup * n_seeds
    )


def make_sampler(name: str, seed: int | None, grid: Mapping[str, Sequence[Any]] | None) -> Any:
    """The study's sampler; with a ``seed``, seeded per trial from ``(seed, trial number)``
    (:mod:`rllab3.tuning.sampler`: a continued or shared study never replays a draw)."""
    import optuna

    def build(seed: int | None) -> Any:
        if name == "grid":
            return optuna.samplers.GridSampler(dict(grid or {}), seed=seed)
        if name == "random":
            return optuna.samplers.RandomSampler(seed=seed)
        return optuna.samplers.TPESampler(seed=seed)

    if seed is None:
        return build(None)
    from rllab3.tuning.sampler import TrialSeededSampler

    return TrialSeededSampler(build, seed)


def objective(returns: Sequence[float], name: str) -> float:
    """A trial's value from its seeds' test returns: their ``mean``, interquartile mean
    (``iqm``: rliable's, the mean of the middle 50%: scipy's trim_mean at 25% a side, which
    trims nothing from fewer than 4 seeds) or the worst seed (``min``)."""
    values = np.asarray(returns, dtype=float)
    if name == "min":
        return float(values.min())
    if name == "iqm":
        from scipy.stats import trim_mean

        return float(trim_mean(values, 0.25))
    return float(values.mean())


def trial_outcome(summaries: Sequence[Mapping[str, Any] | None], name: str) -> tuple[str, float]:
    """The trial's state (``complete``, ``pruned``, ``fail``) and value from its seeds' summaries
    (None: the job left none). Any failed or missing seed fails the trial; any pruned seed
    prunes it; only a trial whose every seed completed has a value."""
    statuses = [s.get("status") if s else None for s in summaries]
    if any(st not in ("completed", "pruned") for st in statuses):
        return "fail", math.nan
    if "pruned" in statuses:
        return "pruned", math.nan
    returns = [float(s["eval_return_mean"]) for s in summaries if s]
    return "complete", objective(returns, name)
