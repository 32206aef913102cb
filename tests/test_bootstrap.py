"""The report's percentile bootstrap CI, checked without scipy's bootstrap: an exact enumeration
on a tiny sample, a bootstrap written out in numpy, and coverage on a known distribution."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rllab3.report.stats import bootstrap_ci


def _exact_percentiles(x: np.ndarray, q: tuple[float, float]) -> tuple[float, float]:
    """Percentiles of the exact bootstrap distribution of the mean (all n^n resamples)."""
    means = np.array(
        [np.mean(x[list(idx)]) for idx in itertools.product(range(len(x)), repeat=len(x))]
    )
    return tuple(np.percentile(means, q))


def test_tiny_sample_against_the_exact_bootstrap_distribution():
    # n = 4: 256 equally likely resamples; 10,000 random ones give the same 2.5/97.5 percentiles
    # to within a small fraction of the spread.
    x = np.array([0.0, 1.0, 3.0, 10.0])
    low, high = _exact_percentiles(x, (2.5, 97.5))
    got = bootstrap_ci(x)
    assert got == pytest.approx((low, high), abs=0.25)
    # By hand: sorted, the 256 means start 0 (x1: sum 0), 0.25 (x4: {0,0,0,1}), 0.5 (x6:
    # {0,0,1,1}), so position 0.025 * 255 = 6.4 is 0.5; they end 7.5 (x4: {10,10,10,0}),
    # 7.75 (x4: {10,10,10,1}), 8.25 (x4), 10 (x1), so position 0.975 * 255 = 248.6 is 7.75.
    assert (low, high) == (0.5, 7.75)


def test_against_a_numpy_percentile_bootstrap():
    x = np.random.default_rng(11).exponential(50.0, size=12)
    rng = np.random.default_rng(12)
    means = x[rng.integers(0, len(x), size=(20_000, len(x)))].mean(axis=1)
    want = np.percentile(means, [2.5, 97.5])
    spread = np.std(x) / np.sqrt(len(x))
    np.testing.assert_allclose(bootstrap_ci(x), want, atol=0.05 * spread)
    ninety = np.percentile(means, [5, 95])
    np.testing.assert_allclose(bootstrap_ci(x, confidence=0.9), ninety, atol=0.05 * spread)


def test_coverage_of_a_known_mean():
    # 200 samples of 15 from N(3, 2^2): a 95% percentile interval holds 3 in about 92-94% of them
    # (the percentile bootstrap undercovers a little at small n); far from 90% or 100%.
    rng = np.random.default_rng(13)
    hits = 0
    for _ in range(200):
        low, high = bootstrap_ci(rng.normal(3.0, 2.0, size=15))
        hits += low <= 3.0 <= high
    assert 0.88 <= hits / 200 <= 0.98, hits
