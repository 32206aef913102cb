"""The report's statistics: small pure functions over per-seed numbers and learning curves.

Across seeds the unit is one run (one seed): a run's score is the mean return over its test
episodes. Intervals are percentile bootstraps over those scores (as rliable does), with a fixed
seed so the same runs always give the same table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

BOOTSTRAP_SEED = 0
BOOTSTRAP_RESAMPLES = 10_000
CONFIDENCE = 0.95
IQM_CUT = 0.25  # trim 25% at each end: the interquartile mean


@dataclass(frozen=True)
class SeedStats:
    """Summary over seeds of one score per seed."""

    n: int
    mean: float
    std: float  # sample std across seeds (ddof=1); NaN with one seed
    ci_low: float  # 95% percentile bootstrap CI of the mean; NaN with one seed
    ci_high: float
    iqm: float


def bootstrap_ci(
    values: np.ndarray, confidence: float = CONFIDENCE, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean over ``values``; (NaN, NaN) for fewer than 2."""
    values = np.asarray(values, dtype=np.float64)
    if values.size < 2:
        return float("nan"), float("nan")
    if np.all(values == values[0]):  # no spread: every resample has the same mean
        return float(values[0]), float(values[0])
    res = stats.bootstrap(
        (values,),
        np.mean,
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy's 25% trimmed mean)."""
    values = np.asarray(values, dtype=np.float64)
    return float(stats.trim_mean(values, IQM_CUT)) if values.size else float("nan")


def seed_stats(values: np.ndarray) -> SeedStats:
    values = np.asarray(values, dtype=np.float64)
    low, high = bootstrap_ci(values)
    return SeedStats(
        n=int(values.size),
        mean=float(values.mean()) if values.size else float("nan"),
        std=float(values.std(ddof=1)) if values.size > 1 else float("nan"),
        ci_low=low,
        ci_high=high,
        iqm=iqm(values),
    )


def mean_std(values: np.ndarray) -> tuple[float, float]:
    """Mean and sample std (NaN std for a single value)."""
    values = np.asarray(values, dtype=np.float64)
    if not values.size:
        return float("nan"), float("nan")
    return float(values.mean()), float(values.std(ddof=1)) if values.size > 1 else float("nan")


# ----------------------------------------------------------------------------- curves
def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` points along the last axis.

    The first ``window - 1`` points average what exists so far (as the lab's plots and SB3's
    ``ep_rew_mean`` do), so the curve starts at the first episode instead of after a gap.
    """
    import pandas as pd

    x = np.asarray(x, dtype=np.float64)
    rows = x.reshape(-1, x.shape[-1]) if x.ndim else x.reshape(1, 1)
    means = pd.DataFrame(rows.T).rolling(window, min_periods=1).mean().to_numpy().T
    return means.reshape(x.shape)


def stack_aligned(curves: list[np.ndarray]) -> np.ndarray:
    """Seeds x points, cut to the shortest curve (runs of one group share a budget)."""
    n = min(len(c) for c in curves)
    return np.stack([np.asarray(c[:n], dtype=np.float64) for c in curves])


def on_common_grid(
    xs: list[np.ndarray], ys: list[np.ndarray], points: int = 300
) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate each (x, y) curve onto one grid spanning the range all curves cover."""
    start = max(float(x[0]) for x in xs)
    stop = min(float(x[-1]) for x in xs)
    if stop <= start:
        stop = start
        points = 1
    grid = np.linspace(start, stop, points)
    return grid, np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys, strict=True)])


def band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Mean over seeds (axis 0) and mean -+ one sample std (None, None with a single seed)."""
    mean = curves.mean(axis=0)
    if curves.shape[0] < 2:
        return mean, None, None
    std = curves.std(axis=0, ddof=1)
    return mean, mean - std, mean + std


def thin(x: np.ndarray, *ys: np.ndarray, max_points: int = 1000) -> tuple[np.ndarray, ...]:
    """Every k-th point (the last one kept): for smooth curves, and for even subsamples of noisy
    ones. Drawing 10000 episodes x seeds point by point is slow and makes heavy PDFs; a column
    has fewer pixels than that anyway."""
    n = len(x)
    if n <= max_points:
        return (x, *ys)
    idx = np.unique(np.r_[np.arange(0, n, int(np.ceil(n / max_points))), n - 1])
    return (x[idx], *(y[idx] if y is not None else None for y in ys))
