"""ibsr.stats against independent expectations (closed forms, naive loops)."""

import math

import numpy as np
import pytest

import ibsr
from ibsr import stats


def test_ci_of_many_normal_samples_matches_the_normal_approximation():
    rng = np.random.default_rng(12345)
    x = rng.normal(loc=3.0, scale=2.0, size=2000)
    lo, hi = stats.bootstrap_mean_ci(x, seed=7, n_resamples=2000)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    # The percentile bootstrap of a mean converges to the normal interval; with 2000 samples
    # and 4000 resamples the endpoints agree to a few percent of the half-width.
    assert lo == pytest.approx(x.mean() - half, abs=0.08 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.08 * half)


def test_ci_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(99)
    hits = 0
    trials = 300
    for t in range(trials):
        x = rng.exponential(scale=1.0, size=60)  # skewed on purpose; true mean 1
        lo, hi = stats.bootstrap_mean_ci(x, seed=t, n_resamples=500)
        hits += lo <= 1.0 <= hi
    # Binomial(300, ~0.94): the percentile bootstrap undercovers slightly on skewed data.
    assert 0.88 <= hits / trials <= 0.985


def test_constant_data_gives_a_zero_width_interval():
    for value in (0.0, -10.0, 0.1, 1e-300, 7.3):
        lo, hi = stats.bootstrap_mean_ci(np.full(17, value), seed=3)
        assert lo == value and hi == value
    lo, hi = stats.bootstrap_curve_ci(np.full((5, 40), 0.1), seed=3)
    assert np.all(lo == 0.1) and np.all(hi == 0.1)


def test_single_sample_interval_is_degenerate():
    assert stats.bootstrap_mean_ci([4.5]) == (4.5, 4.5)


def test_same_seed_same_interval_other_seed_other_interval():
    x = np.random.default_rng(1).normal(size=30)
    a = stats.bootstrap_mean_ci(x, seed=42)
    b = stats.bootstrap_mean_ci(x, seed=42)
    c = stats.bootstrap_mean_ci(x, seed=43)
    assert a == b
    assert a != c


def test_interval_lies_inside_the_data_and_around_the_mean():
    x = np.random.default_rng(2).uniform(-1, 5, size=25)
    lo, hi = stats.bootstrap_mean_ci(x, seed=0)
    assert x.min() <= lo < x.mean() < hi <= x.max()


def test_curve_ci_equals_scalar_ci_at_every_point():
    # The curve version resamples whole runs; a single column must equal the scalar version,
    # and each column of a curve must equal the scalar CI computed with the same resamples.
    rng = np.random.default_rng(5)
    curves = rng.normal(size=(12, 7))
    lo, hi = stats.bootstrap_curve_ci(curves, seed=11, n_resamples=500)
    for j in range(curves.shape[1]):
        slo, shi = stats.bootstrap_mean_ci(curves[:, j], seed=11, n_resamples=500)
        assert lo[j] == pytest.approx(slo, rel=1e-12, abs=1e-12)
        assert hi[j] == pytest.approx(shi, rel=1e-12, abs=1e-12)


def test_curve_ci_against_an_index_resampling_reference():
    # Independent reference: draw resamples of run indices with a plain loop, same quantiles.
    rng = np.random.default_rng(8)
    curves = rng.normal(size=(9, 4, 3))
    lo, hi = stats.bootstrap_curve_ci(curves, seed=0, n_resamples=3000)
    ref_rng = np.random.default_rng(1234)
    means = np.array([curves[ref_rng.integers(0, 9, size=9)].mean(axis=0) for _ in range(3000)])
    ref_lo, ref_hi = np.quantile(means, [0.025, 0.975], axis=0)
    sd = curves.std(axis=0, ddof=1) / 3.0  # standard error of the mean of 9 runs
    assert lo.shape == (4, 3) and hi.shape == (4, 3)
    assert np.all(np.abs(lo - ref_lo) < 0.25 * sd)
    assert np.all(np.abs(hi - ref_hi) < 0.25 * sd)


def test_running_mean_equals_a_naive_loop():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 257))
    got = stats.running_mean(x, axis=1)
    for r in range(x.shape[0]):
        total = 0.0
        for t in range(x.shape[1]):
            total += x[r, t]
            assert got[r, t] == pytest.approx(total / (t + 1), rel=1e-12, abs=1e-12)
    assert np.allclose(stats.running_mean(x.T, axis=0), got.T)


def test_summarize_drops_non_finite_values_and_counts_the_rest():
    s = stats.summarize([1.0, np.nan, 3.0, np.inf])
    assert s["mean"] == 2.0 and s["n"] == 2
    assert 1.0 <= s["ci95"][0] <= 2.0 <= s["ci95"][1] <= 3.0
    assert stats.summarize([np.nan]) == {"mean": None, "ci95": [None, None], "n": 0}


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: stats.bootstrap_mean_ci([]), "empty"),
        (lambda: stats.bootstrap_mean_ci([1.0, np.nan]), "NaN"),
        (lambda: stats.bootstrap_mean_ci([1.0], confidence=1.0), "confidence"),
        (lambda: stats.bootstrap_mean_ci([1.0], n_resamples=0), "n_resamples"),
        (lambda: stats.bootstrap_curve_ci(np.zeros((0, 3))), "at least one run"),
        (lambda: stats.running_mean(3.0), "dimension"),
    ],
)
def test_bad_input_is_a_clear_value_error(call, message):
    # An ibsr error (issue 11 §7: every error of ibsr), still a ValueError for any caller.
    with pytest.raises(ibsr.IbsrError, match=message) as info:
        call()
    assert isinstance(info.value, ValueError)


def test_row_quantiles_equal_numpy_quantile():
    rng = np.random.default_rng(4)
    for m in (1, 2, 7, 1000, 4001):
        rows = rng.normal(size=(5, m))
        for qs in ((0.025, 0.975), (0.1, 0.9), (0.0, 1.0), (0.5, 0.5)):
            lo, hi = stats._row_quantiles(rows, qs)
            ref = np.quantile(rows, qs, axis=1)
            assert np.allclose(lo, ref[0], rtol=0, atol=1e-12)
            assert np.allclose(hi, ref[1], rtol=0, atol=1e-12)
