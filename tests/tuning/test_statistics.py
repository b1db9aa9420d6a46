"""The statistics of the sweeps against scipy.stats and known values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from tuning.compare import paired_difference
from tuning.sweep import bootstrap_ci, max_recoverable, wilson


@pytest.mark.parametrize("k,n", [(0, 10), (1, 10), (8, 10), (10, 10), (37, 64), (5, 200)])
def test_wilson_matches_scipy(k, n):
    """The Wilson score interval (95 %) equals scipy's for the same counts."""
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    # wilson() uses z = 1.96, scipy the exact quantile 1.959964: agreement to 1e-4
    assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-4)
    assert wilson(k, n, z=stats.norm.ppf(0.975)) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_known_value():
    """8 of 10: [0.4902, 0.9433] (Wilson 1927, z = 1.96, the textbook example value)."""
    assert wilson(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_bootstrap_matches_scipy_percentile_bootstrap():
    """Percentile bootstrap of the mean: the same interval as scipy.stats.bootstrap (within the
    Monte Carlo error of 2000 resamples) and, for a large sample, the normal-theory interval."""
    rng = np.random.default_rng(3)
    values = rng.normal(150.0, 30.0, 40)
    lo, hi = bootstrap_ci(values, np.random.default_rng(0), n=20000)
    ref = stats.bootstrap((values,), np.mean, n_resamples=20000, method="percentile",
                          random_state=np.random.default_rng(1)).confidence_interval
    assert lo == pytest.approx(ref.low, abs=0.6) and hi == pytest.approx(ref.high, abs=0.6)
    se = values.std(ddof=1) / np.sqrt(values.size)
    z = stats.norm.ppf(0.975)
    assert lo == pytest.approx(values.mean() - z * se, abs=1.5) and hi == pytest.approx(values.mean() + z * se, abs=1.5)
    assert lo < values.mean() < hi


def test_bootstrap_degenerate_samples():
    assert bootstrap_ci(np.array([5.0]), np.random.default_rng(0)) == (5.0, 5.0)
    assert bootstrap_ci(np.full(10, 2.0), np.random.default_rng(0)) == (2.0, 2.0)


def test_paired_difference_is_over_the_same_conditions():
    """Mean of a - b over matching (direction, phase) cells; the CI is the bootstrap of those."""
    def summary(per_direction):
        return {"max_recoverable_force_N": {"per_direction": {d: {"per_phase": v} for d, v in per_direction.items()}}}

    a = summary({"0": [100.0, 120.0], "90": [80.0, 90.0]})
    b = summary({"0": [90.0, 120.0], "90": [60.0, 100.0]})
    mean, lo, hi = paired_difference(a, b)
    assert mean == pytest.approx(5.0)  # (10 + 0 + 20 - 10) / 4
    assert -10.0 <= lo <= mean <= hi <= 20.0


def test_max_recoverable_is_the_last_force_before_the_first_fall():
    forces = (0.0, 50.0, 100.0, 150.0)
    success = np.array([[[1, 1, 0]], [[1, 1, 1]], [[0, 1, 1]], [[1, 0, 1]]], bool)
    # column 0 fails at 100 N (a later success does not count), column 2 already at 0 N
    np.testing.assert_allclose(max_recoverable(success, forces), [[50.0, 100.0, 0.0]])
