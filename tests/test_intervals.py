"""wmr_gym.metrics.mean_ci: BCa bootstrap intervals, checked against scipy.stats.bootstrap called here, against
the t interval, on its degenerate cases, and for flat memory in the number of episodes."""

from __future__ import annotations

import math
import subprocess
import sys
import tracemalloc
import warnings

import numpy as np
import pytest
from scipy import stats

from wmr_gym import metrics
from wmr_gym.metrics import RESAMPLES, mean_ci


def scipy_interval(values, method: str, seed: int = 0, resamples: int = RESAMPLES) -> tuple[float, float]:
    result = stats.bootstrap((np.asarray(values),), np.mean, n_resamples=resamples, method=method, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def test_bca_of_a_skewed_sample_equals_scipys_and_lies_toward_the_long_tail_of_the_percentile_interval():
    sample = np.random.default_rng(3).lognormal(0.0, 1.5, size=60)
    mean, low, high = mean_ci(sample)
    bca_low, bca_high = scipy_interval(sample, "BCa")
    assert mean == sample.mean()
    assert low == pytest.approx(bca_low, rel=1e-12, abs=0) and high == pytest.approx(bca_high, rel=1e-12, abs=0)
    percentile_low, percentile_high = scipy_interval(sample, "percentile")
    # a right-skewed mean: BCa moves both ends up (bias correction z0 > 0, acceleration a > 0)
    assert low > percentile_low and high > percentile_high
    assert (high - mean) / (mean - low) > (percentile_high - mean) / (mean - percentile_low)


def test_bca_agrees_with_the_t_interval_on_a_large_normal_sample():
    sample = np.random.default_rng(7).normal(5.0, 2.0, size=400)
    _, low, high = mean_ci(sample)
    t_low, t_high = stats.t.interval(0.95, len(sample) - 1, loc=sample.mean(), scale=stats.sem(sample))
    assert high - low == pytest.approx(t_high - t_low, rel=0.1)
    assert low == pytest.approx(t_low, abs=0.05) and high == pytest.approx(t_high, abs=0.05)


def test_degenerate_samples_give_the_point_interval_without_a_warning():
    """BCa is undefined without spread (the jackknife's acceleration is 0 / 0): n = 1 or equal values give (mean, mean)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert mean_ci([4.0]) == (4.0, 4.0, 4.0)
        assert mean_ci([2.5] * 10) == (2.5, 2.5, 2.5)
        assert mean_ci([1.0] * 7 + [1.0 + 2**-52] * 3) == pytest.approx((1.0, 1.0, 1.0), rel=1e-15)  # round-off spread
    mean, low, high = mean_ci([[1.0, 3.0], [1.0, 5.0], [1.0, 4.0]])  # a constant column beside a varied one
    assert (mean[0], low[0], high[0]) == (1.0, 1.0, 1.0)
    assert low[1] < mean[1] < high[1]


def test_two_values_give_a_finite_interval_inside_their_range():
    mean, low, high = mean_ci([1.0, 3.0])
    assert mean == 2.0 and 1.0 <= low < mean < high <= 3.0


def test_the_interval_is_reproducible_and_moves_with_the_seed():
    sample = np.random.default_rng(1).exponential(size=40)
    assert mean_ci(sample) == mean_ci(sample)
    assert mean_ci(sample, seed=1) != mean_ci(sample)
    assert mean_ci(sample, seed=1)[1:] == pytest.approx(scipy_interval(sample, "BCa", seed=1), rel=1e-12)


def test_columns_are_bootstrapped_on_the_same_resamples_each_equal_to_its_own_interval():
    sample = np.random.default_rng(11).exponential(size=(30, 3))
    mean, low, high = mean_ci(sample)
    for column in range(3):
        assert (mean[column], low[column], high[column]) == pytest.approx(mean_ci(sample[:, column]), rel=1e-12)


def test_the_batch_size_changes_nothing(monkeypatch):
    """scipy draws each batch's (batch, n) indices from the one generator: batches of 7 resamples (the last one short)
    and of 50 jackknife rows give the interval of one batch."""
    sample = np.random.default_rng(5).normal(size=(301, 3))
    whole = mean_ci(sample, resamples=1000)
    monkeypatch.setattr(metrics, "RESAMPLED_VALUES_PER_BATCH", 301 * 3 * 7)
    for a, b in zip(mean_ci(sample, resamples=1000), whole, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)


def test_memory_stays_flat_in_the_number_of_episodes():
    """2000 episodes x 9 metrics: unbatched, the resamples alone would take 4000 x 2000 x 9 x 8 B = 576 MB."""
    sample = np.random.default_rng(2).lognormal(size=(2000, 9))
    tracemalloc.start()
    try:
        mean_ci(sample)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 80e6, f"peak {peak / 1e6:.0f} MB"


def test_import_wmr_gym_stays_light():
    code = ("import sys, wmr_gym, wmr_gym.metrics; heavy = [m for m in ('scipy', 'torch', 'matplotlib', 'stable_baselines3') "
            "if m in sys.modules]; assert not heavy, heavy")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_interval_holds_the_mean_and_shrinks_as_one_over_root_n():
    """Properties of any valid CI of the mean: low < mean < high, and a width proportional to sigma / sqrt(n)."""
    generator = np.random.default_rng(3)
    small, large = generator.exponential(size=100), generator.exponential(size=1600)
    mean, low, high = mean_ci(small, seed=4)
    assert mean == pytest.approx(small.mean(), rel=1e-12) and low < mean < high
    _, large_low, large_high = mean_ci(large, seed=4)
    ratio = (high - low) / (large_high - large_low)
    expected = math.sqrt(1600 / 100) * small.std(ddof=1) / large.std(ddof=1)  # 4 sigma_small / sigma_large
    assert ratio == pytest.approx(expected, rel=0.15)


@pytest.mark.parametrize("confidence", [0.9, 0.95])
def test_the_interval_covers_the_true_mean_at_its_confidence(confidence):
    """Over 300 samples of 40 draws from N(1, 2^2), the fraction of intervals holding the true mean 1 is
    the confidence, within what 300 Bernoulli trials allow (3 standard errors) and a bootstrap's
    small-sample undercoverage (at most 2 points)."""
    generator = np.random.default_rng(21)
    hits = 0
    for _ in range(300):
        _, low, high = mean_ci(generator.normal(1.0, 2.0, size=40), confidence, resamples=1000)
        hits += low <= 1.0 <= high
    spread = 3.0 * math.sqrt(confidence * (1.0 - confidence) / 300)
    assert confidence - 0.02 - spread <= hits / 300 <= confidence + spread


@pytest.mark.parametrize(
    ("options", "word"),
    [({"confidence": 0.0}, "confidence"), ({"confidence": 1.0}, "confidence"), ({"confidence": 1.5}, "confidence"),
     ({"resamples": 0}, "resamples"), ({"resamples": 2.0}, "resamples")],
)  # fmt: skip
def test_ci_refuses_a_confidence_outside_0_1_and_a_resample_count_below_one(options, word):
    with pytest.raises(ValueError, match=word):
        mean_ci([1.0, 2.0, 4.0], **options)


def test_ci_accepts_a_confidence_near_one():
    _, low, high = mean_ci([1.0, 2.0, 4.0], confidence=0.999)
    assert 1.0 <= low < high <= 4.0
