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


def open_storage(spec: str) -> Any:
    """Optuna's storage for ``spec`` (:func:`storage_spec`): an RDB URL, or a journal file,
    which several processes can append to at once (file locks) and which needs no server."""
    import optuna
    from optuna.storages.journal import JournalFileBackend

    if is_rdb_url(spec):
        return optuna.storages.RDBStorage(spec)
    Path(spec).parent.mkdir(parents=True, exist_ok=True)
    return optuna.storages.JournalStorage(JournalFileBackend(spec))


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
    import optuna

    if name == "grid":
        return optuna.samplers.GridSampler(dict(grid or {}), seed=seed)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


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
