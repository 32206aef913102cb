"""The report's statistics: small pure functions over per-seed numbers and learning curves.

Across seeds the unit is one run (one seed): a run's score is the mean return over its test
episodes. Intervals are percentile bootstraps over those scores (as rliable does), with a fixed
seed so the same runs always give the same table.

The comparisons follow rliable (Agarwal et al. 2021, "Deep RL at the edge of the statistical
precipice") on score matrices of runs x tasks: the aggregate mean, median and IQM, the
probability of improvement and performance profiles, with stratified bootstrap intervals
(runs resampled within each task, every method independently). rliable itself is not a
dependency: its last release (1.2.0) needs ``arch<8``, whose releases before 8 do not import
with pandas 3, and arch 8 refuses the ``random_state`` rliable passes it; these functions are
checked against rliable's own test vectors instead (tests/test_stats.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

BOOTSTRAP_SEED = 0
BOOTSTRAP_RESAMPLES = 10_000
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Resampling:
    """How a percentile bootstrap resamples: how many times, the interval's confidence, and the
    seed of its RNG (fixed, so a report's intervals are the same bytes every time)."""

    reps: int = BOOTSTRAP_RESAMPLES
    confidence: float = CONFIDENCE
    seed: int = BOOTSTRAP_SEED


DEFAULT_RESAMPLING = Resampling()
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
    values: np.ndarray,
    confidence: float = CONFIDENCE,
    seed: int = BOOTSTRAP_SEED,
    statistic: Callable[..., Any] = np.mean,
) -> tuple[float, float]:
    """Percentile bootstrap CI of ``statistic`` (the mean) over ``values``; (NaN, NaN) for
    fewer than 2."""
    values = np.asarray(values, dtype=np.float64)
    if values.size < 2:
        return float("nan"), float("nan")
    if np.all(values == values[0]):  # no spread: every resample has the same mean
        return float(values[0]), float(values[0])
    res = stats.bootstrap(
        (values,),
        statistic,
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


# ----------------------------------------------------------------------------- rliable's metrics
def _matrix(scores: np.ndarray) -> np.ndarray:
    """Scores as runs x tasks (a vector is one task's runs)."""
    scores = np.asarray(scores, dtype=np.float64)
    return scores[:, None] if scores.ndim == 1 else scores


def aggregate_mean(scores: np.ndarray) -> float:
    """Mean over tasks of each task's mean over runs (rliable's ``aggregate_mean``)."""
    return float(np.mean(np.mean(_matrix(scores), axis=0)))


def aggregate_median(scores: np.ndarray) -> float:
    """Median over runs of each run's mean over tasks (rliable's ``aggregate_median``)."""
    return float(np.median(np.mean(_matrix(scores), axis=1)))


def aggregate_iqm(scores: np.ndarray) -> float:
    """Interquartile mean of every score of every run and task (rliable's ``aggregate_iqm``)."""
    return iqm(_matrix(scores).reshape(-1))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y): per task the Mann-Whitney U statistic of x's runs against y's over n x m (ties
    count one half), averaged over tasks (rliable's ``probability_of_improvement``)."""
    return float(_wins(x, y).mean(axis=(0, 1)).mean())


def _wins(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """n x m x tasks: 1 where x's run beats y's, 0.5 for a tie, 0 otherwise."""
    x, y = _matrix(x), _matrix(y)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y have {x.shape[1]} and {y.shape[1]} tasks")
    return (x[:, None, :] > y[None, :, :]) + 0.5 * (x[:, None, :] == y[None, :, :])


def _percentiles(values: np.ndarray, confidence: float) -> tuple[Any, Any]:
    """The percentile interval of bootstrap values (along axis 0)."""
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(values, [alpha, 1.0 - alpha], axis=0)
    return low, high


def _resampled_indices(n: int, tasks: int, reps: int, rng: np.random.Generator) -> np.ndarray:
    """reps x n x tasks run indices, drawn with replacement within each task (stratified)."""
    return rng.integers(0, n, size=(reps, n, tasks))


def _resample(scores: np.ndarray, reps: int, rng: np.random.Generator) -> np.ndarray:
    """reps bootstrap copies (reps x runs x tasks) of a runs x tasks matrix."""
    n, tasks = scores.shape
    idx = _resampled_indices(n, tasks, reps, rng)
    return np.take_along_axis(scores[None, :, :], idx, axis=1)


def interval_estimate(
    scores: np.ndarray,
    metric: Any,
    how: Resampling = DEFAULT_RESAMPLING,
) -> tuple[float, float, float]:
    """Point estimate and percentile stratified-bootstrap CI of ``metric`` (a function of a
    runs x tasks matrix, e.g. :func:`aggregate_iqm`); as rliable's ``get_interval_estimates``
    with ``method="percentile"``, but on numpy's seeded ``default_rng``."""
    scores = _matrix(scores)
    point = float(metric(scores))
    if scores.shape[0] < 2:
        return point, float("nan"), float("nan")
    copies = _resample(scores, how.reps, np.random.default_rng(how.seed))
    low, high = _percentiles(np.array([metric(c) for c in copies]), how.confidence)
    return point, float(low), float(high)


def poi_interval(
    x: np.ndarray,
    y: np.ndarray,
    how: Resampling = DEFAULT_RESAMPLING,
) -> tuple[float, float, float]:
    """P(X > Y) and its percentile bootstrap CI: x's and y's runs resampled independently
    within each task (rliable's ``StratifiedIndependentBootstrap``). Vectorised: the n x m
    comparisons are made once and each resample only picks rows and columns of them."""
    x, y = _matrix(x), _matrix(y)
    point = probability_of_improvement(x, y)
    if min(len(x), len(y)) < 2:
        return point, float("nan"), float("nan")
    rng = np.random.default_rng(how.seed)
    wins = _wins(x, y)
    tasks = x.shape[1]
    ix = _resampled_indices(len(x), tasks, how.reps, rng)
    iy = _resampled_indices(len(y), tasks, how.reps, rng)
    values = np.zeros(how.reps)
    for task in range(tasks):
        rows, cols = ix[:, :, task][:, :, None], iy[:, :, task][:, None, :]
        values += wins[:, :, task][rows, cols].mean(axis=(1, 2))
    low, high = _percentiles(values / tasks, how.confidence)
    return point, float(low), float(high)


def performance_profile(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """The fraction of runs scoring above each tau (averaged over tasks; rliable's score
    distribution, ``use_score_distribution=False``: one score per run and task)."""
    scores = _matrix(scores)
    taus = np.asarray(taus, dtype=np.float64)
    return (scores[None, :, :] > taus[:, None, None]).mean(axis=1).mean(axis=-1)


def profile_band(
    scores: np.ndarray,
    taus: np.ndarray,
    how: Resampling = DEFAULT_RESAMPLING,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The performance profile and its pointwise percentile-bootstrap band (None with a single
    run), as rliable's ``create_performance_profile``."""
    scores = _matrix(scores)
    taus = np.asarray(taus, dtype=np.float64)
    profile = performance_profile(scores, taus)
    if scores.shape[0] < 2:
        return profile, None, None
    copies = _resample(scores, how.reps, np.random.default_rng(how.seed))  # reps, runs, tasks
    above = (copies[:, None, :, :] > taus[None, :, None, None]).mean(axis=2).mean(axis=-1)
    low, high = _percentiles(above, how.confidence)
    return profile, low, high


# ----------------------------------------------------------------------------- two samples
@dataclass(frozen=True)
class Difference:
    """Mean(x) - mean(y) of per-seed scores: two independent samples (:func:`difference`) or
    pairs of the same seeds (:func:`paired_difference`)."""

    diff: float
    ci_low: float  # 95% percentile bootstrap CI of the difference
    ci_high: float
    p_value: float  # two-sided rank test (NaN with fewer than 2 runs a sample)


def _bootstrap_means(values: np.ndarray, reps: int, rng: np.random.Generator) -> np.ndarray:
    """The means of ``reps`` resamples (with replacement) of a 1-D sample."""
    return values[rng.integers(0, values.size, size=(reps, values.size))].mean(axis=1)


def difference(x: np.ndarray, y: np.ndarray) -> Difference:
    """The difference of means with its bootstrap CI and the two-sided Mann-Whitney U p-value
    (returns are bounded and often bimodal across seeds, so a rank test rather than a t-test)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    diff = float(x.mean() - y.mean()) if x.size and y.size else float("nan")
    if min(x.size, y.size) < 2:
        return Difference(diff, float("nan"), float("nan"), float("nan"))
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    bx = _bootstrap_means(x, BOOTSTRAP_RESAMPLES, rng)
    low, high = _percentiles(bx - _bootstrap_means(y, BOOTSTRAP_RESAMPLES, rng), CONFIDENCE)
    if np.all(x == x[0]) and np.all(y == x[0]):
        p = 1.0  # identical constant samples (e.g. every seed at the 500-step optimum)
    else:
        p = float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)
    return Difference(diff, float(low), float(high), p)


def paired_difference(x: np.ndarray, y: np.ndarray) -> Difference:
    """Mean(x - y) over pairs (x[i], y[i]: the same seed under two settings) with the
    percentile-bootstrap CI of the mean difference (pairs resampled) and the two-sided Wilcoxon
    signed-rank p-value (1 when every pair is equal: nothing to rank)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"paired samples need equal lengths, got {x.size} and {y.size}")
    d = x - y
    if d.size < 2:
        return Difference(float(d.mean()) if d.size else float("nan"), *[float("nan")] * 3)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    low, high = _percentiles(_bootstrap_means(d, BOOTSTRAP_RESAMPLES, rng), CONFIDENCE)
    p = 1.0 if np.all(d == 0) else float(stats.wilcoxon(d, alternative="two-sided").pvalue)
    return Difference(float(d.mean()), float(low), float(high), p)


def percentile_of(value: float, scores: np.ndarray) -> float:
    """The share of ``scores`` (in %) below ``value``, ties counting one half (the mid-rank
    percentile): where a single number falls among our seeds."""
    scores = np.asarray(scores, dtype=np.float64)
    if not scores.size:
        return float("nan")
    return float(100.0 * ((scores < value).mean() + 0.5 * (scores == value).mean()))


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
