"""The comparison statistics (rllab3.report.stats) against rliable's own test vectors
(google-research/rliable tests/rliable/metrics_test.py and tests/library_test.py) and values
worked out by hand."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats as sps

from rllab3.report import stats

# rliable's metrics_test.py: score matrices are runs x tasks
X = np.array([[1, 2], [2, 2], [1, 1], [2, 1]], dtype=float)
Y = np.array([[1, 1], [2, 2], [3, 3]], dtype=float)


def test_aggregates_match_rliables_vectors():
    for metric in (stats.aggregate_mean, stats.aggregate_median, stats.aggregate_iqm):
        assert metric(X) == 1.5
        assert metric(Y) == 2
    assert stats.probability_of_improvement(X, Y) == pytest.approx(1 / 3)
    assert stats.aggregate_iqm(np.array([1, 2, 3, 4, 100.0])) == 3  # the vector


def test_probability_of_improvement_by_hand():
    # Task 0: x = 1, 2, 1, 2 against y = 1, 2, 3: each x = 1 wins 0 and ties 1 (0.5), each x = 2
    # beats 1, ties 2 (1.5): (0.5 + 1.5 + 0.5 + 1.5) / 12 = 1/3; task 1 the same.
    assert stats.probability_of_improvement(X[:, 0], Y[:, 0]) == pytest.approx(1 / 3)
    assert stats.probability_of_improvement(Y, X) == pytest.approx(2 / 3)  # P(X>Y)+P(Y>X)=1
    a, b = np.array([3.0, 4.0]), np.array([1.0, 2.0])
    assert stats.probability_of_improvement(a, b) == 1.0
    assert stats.probability_of_improvement(b, a) == 0.0
    assert stats.probability_of_improvement(a, a) == 0.5
    # equals scipy's Mann-Whitney U / (n m) on one task
    rng = np.random.default_rng(1)
    u, v = rng.integers(0, 5, 9).astype(float), rng.integers(0, 5, 7).astype(float)
    expected = sps.mannwhitneyu(u, v).statistic / (len(u) * len(v))
    assert stats.probability_of_improvement(u, v) == pytest.approx(expected)
    with pytest.raises(ValueError, match="tasks"):
        stats.probability_of_improvement(X, Y[:, :1])


# rliable's library_test.py: 5 runs x 16 tasks, y the runs flipped
LX = np.arange(5 * 16, dtype=float).reshape(5, 16)
LY = np.flip(LX, axis=0)


@pytest.mark.parametrize(
    "metric", [stats.aggregate_iqm, stats.aggregate_mean, stats.aggregate_median]
)
def test_interval_estimates_bracket_the_point_estimate(metric):
    for scores in (LX, LY):
        point, low, high = stats.interval_estimate(scores, metric, stats.Resampling(reps=100))
        assert point == metric(scores)
        assert low < point < high


def test_interval_estimate_is_a_stratified_percentile_bootstrap():
    """One task: the same numbers as a percentile bootstrap of the mean written out in numpy,
    and the same every time (seeded)."""
    x = np.array([0.0, 1.0, 3.0, 10.0, 4.0])
    rng = np.random.default_rng(stats.BOOTSTRAP_SEED)
    means = x[rng.integers(0, 5, size=(2000, 5, 1))][..., 0].mean(axis=1)
    expected = np.quantile(means, [0.025, 0.975])
    got = stats.interval_estimate(x, stats.aggregate_mean, stats.Resampling(reps=2000))
    assert got[0] == x.mean()
    np.testing.assert_allclose(got[1:], expected)
    assert stats.interval_estimate(x, stats.aggregate_mean, stats.Resampling(reps=2000)) == got
    # runs are resampled within each task: a task's column never borrows another's values
    two = np.stack([x, x + 100], axis=1)
    _, low, high = stats.interval_estimate(
        two, lambda s: float(s[:, 1].min()), stats.Resampling(reps=500)
    )
    assert 100 <= low <= high <= 110


def test_poi_interval_brackets_the_point_estimate():
    point, low, high = stats.poi_interval(LX, LY, stats.Resampling(reps=100))
    assert point == stats.probability_of_improvement(LX, LY)
    assert low < point < high


def test_poi_interval_equals_the_bootstrap_written_out():
    rng = np.random.default_rng(3)
    x, y = rng.normal(1, 1, 8), rng.normal(0, 1, 6)
    reps = 300
    point, low, high = stats.poi_interval(x, y, stats.Resampling(reps=reps, seed=7))
    draw = np.random.default_rng(7)
    ix = draw.integers(0, 8, size=(reps, 8, 1))
    iy = draw.integers(0, 6, size=(reps, 6, 1))
    values = [stats.probability_of_improvement(x[ix[r, :, 0]], y[iy[r, :, 0]]) for r in range(reps)]
    np.testing.assert_allclose((low, high), np.quantile(values, [0.025, 0.975]))
    assert point == stats.probability_of_improvement(x, y)


def test_performance_profile_by_hand_and_rliables_shape():
    scores = np.array([0.0, 100.0, 250.0, 500.0])
    taus = np.array([-1.0, 0.0, 100.0, 499.0, 500.0])
    np.testing.assert_array_equal(
        stats.performance_profile(scores, taus), [1.0, 0.75, 0.5, 0.25, 0.0]
    )
    taus = [0.0, 0.25, 0.5, 1.0]
    profile, low, high = stats.profile_band(LX / LX.max(), taus, stats.Resampling(reps=100))
    assert profile.shape == low.shape == high.shape == (4,)
    assert np.all(np.diff(profile) <= 0)  # non-increasing in tau (rliable's check)
    assert np.all(low <= profile + 1e-12) and np.all(profile <= high + 1e-12)
    single = stats.profile_band(np.array([3.0]), taus)
    assert single[1] is None and single[2] is None


def test_difference_of_means_with_ci_and_mann_whitney_p():
    x = np.array([10.0, 12.0, 11.0, 13.0])
    y = np.array([1.0, 2.0, 3.0])
    d = stats.difference(x, y)
    assert d.diff == pytest.approx(11.5 - 2.0)
    assert d.ci_low > 0 and d.ci_low < d.diff < d.ci_high
    # every x above every y: the exact two-sided MWU p-value is 2 / C(7, 3) = 2/35
    assert d.p_value == pytest.approx(2 / 35)
    same = stats.difference(np.full(5, 500.0), np.full(5, 500.0))
    assert (same.diff, same.ci_low, same.ci_high, same.p_value) == (0.0, 0.0, 0.0, 1.0)
    assert np.isnan(stats.difference(x[:1], y).p_value)


def test_difference_ci_covers_the_exact_bootstrap_distribution():
    x, y = np.array([0.0, 2.0, 4.0]), np.array([1.0, 5.0])
    diffs = [
        np.mean(x[list(i)]) - np.mean(y[list(j)])
        for i in itertools.product(range(3), repeat=3)
        for j in itertools.product(range(2), repeat=2)
    ]
    low, high = np.percentile(diffs, [2.5, 97.5])
    d = stats.difference(x, y)
    assert (d.ci_low, d.ci_high) == pytest.approx((low, high), abs=0.35)


def test_percentile_of_a_single_number_among_seeds():
    seeds = np.array([100.0, 200.0, 300.0, 400.0])
    assert stats.percentile_of(250.0, seeds) == 50.0
    assert stats.percentile_of(500.0, seeds) == 100.0
    assert stats.percentile_of(100.0, seeds) == 12.5  # a tie counts one half
    assert np.isnan(stats.percentile_of(1.0, np.array([])))


def test_paired_difference_by_hand():
    lab = np.array([100.0, 200.0, 300.0, 400.0, 500.0])
    alt = lab + np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    d = stats.paired_difference(alt, lab)
    assert d.diff == pytest.approx(30.0)
    assert 10.0 <= d.ci_low < 30.0 < d.ci_high <= 50.0  # a mean of the five differences
    # all five differences positive: the exact two-sided signed-rank p is 2 / 2^5
    assert d.p_value == pytest.approx(2 / 32)
    same = stats.paired_difference(lab, lab)  # a factor that changed nothing
    assert (same.diff, same.ci_low, same.ci_high, same.p_value) == (0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="equal lengths"):
        stats.paired_difference(lab, lab[:3])
