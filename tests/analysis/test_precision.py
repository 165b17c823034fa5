"""Batch means sized by the correlation time: their intervals cover the true rate at 95 %."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.analysis.precision import (MIN_BATCHES, batch_means, discharge_precision, sampled_rates,
                                            statistical_inefficiency)


def correlated_counts(rng: np.random.Generator, n: int, rho: float, q: float = 4000.0,
                      dt: float = 1e-3, modulation: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A counting process whose rate q(1 + modulation·a_i) follows a stationary AR(1) a_i.

    The mean rate is exactly q (E[a] = 0), so q is the truth an interval must cover.
    """
    a = np.empty(n)
    a[0] = rng.normal()
    for i in range(1, n):
        a[i] = rho * a[i - 1] + math.sqrt(1 - rho**2) * rng.normal()
    counts = rng.poisson(q * dt * np.clip(1 + modulation * a, 0, None))
    t = dt * np.arange(n + 1)
    return t, np.concatenate(([0], np.cumsum(counts)))


def test_statistical_inefficiency_of_an_ar1_series():
    # AR(1) with lag-1 correlation ρ: g = (1 + ρ)/(1 - ρ) = 9 for ρ = 0.8
    rng = np.random.default_rng(7)
    x = np.empty(20000)
    x[0] = 0.0
    for i in range(1, x.size):
        x[i] = 0.8 * x[i - 1] + rng.normal()
    assert statistical_inefficiency(x) == pytest.approx(9.0, rel=0.15)


@pytest.mark.parametrize("rho", [0.0, 0.9])
def test_intervals_cover_the_true_rate_at_95_percent(rho):
    rng = np.random.default_rng(2024)
    replicas, covered, naive_covered = 300, 0, 0
    for _ in range(replicas):
        t, count = correlated_counts(rng, 3000, rho)
        rates = sampled_rates(t, count)
        est = batch_means(rates)
        assert est.decorrelated
        covered += abs(est.mean - 4000.0) <= est.ci95
        naive = 1.96 * rates.std(ddof=1) / math.sqrt(rates.size)
        naive_covered += abs(rates.mean() - 4000.0) <= naive
    # binomial sd of a 95 % coverage over 300 replicas is 1.3 %: [0.91, 0.99] is a 3-sd band
    # (batch means are known to under-cover slightly for strongly correlated series)
    assert 0.91 <= covered / replicas <= 0.99
    if rho > 0:  # the naive interval ignores the correlation: it covers far less often
        assert naive_covered / replicas < 0.8


def test_short_series_is_flagged_and_never_reaches_a_target():
    rng = np.random.default_rng(3)
    t, count = correlated_counts(rng, 200, 0.95)
    est = batch_means(sampled_rates(t, count))
    # g = 39 for ρ = 0.95 (a short record underestimates it): ten decorrelated batches need
    # thousands of samples, not 200
    assert not est.decorrelated and est.batches == MIN_BATCHES and est.inefficiency > 2
    precision = discharge_precision(t, count, target=10.0)  # a target any interval meets...
    assert precision.rate.relative_ci95 < 10.0 and not precision.reached  # ...but not trusted
    with pytest.raises(ValueError, match="at least 20 samples"):
        batch_means(np.arange(19.0))


def test_a_long_steady_record_reaches_its_target_and_a_tight_one_does_not():
    rng = np.random.default_rng(5)
    t, count = correlated_counts(rng, 3000, 0.5)
    assert discharge_precision(t, count, target=0.05).reached
    assert not discharge_precision(t, count, target=1e-4).reached


def test_sampled_rates_window_and_spacing():
    t = np.linspace(0.0, 1.0, 11)
    count = 100.0 * t
    assert sampled_rates(t, count, 0.25, 0.75) == pytest.approx([100.0] * 4)
    with pytest.raises(ValueError, match="uniform interval"):
        sampled_rates(np.array([0.0, 0.1, 0.3]), np.array([0.0, 1.0, 2.0]))
