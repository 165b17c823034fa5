"""The stationarity test of Q and the batch-discharge metrics, on counting processes whose truth is known."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from orchestrator.analysis.batch_discharge import (STEADY_RATE_KEYS, NonStationaryFlowWarning, flow_stop_time,
                                                   linear_slope)
from orchestrator.analysis.precision import discharge_precision
from orchestrator.analysis.silo import flow_metrics
from orchestrator.analysis.stationarity import rate_drift
from orchestrator.io.rundir import RunDirectory
from orchestrator.paths import SCENES
from orchestrator.scene import load_scene

from .test_precision import correlated_counts

DT = 1e-3


def _drifting_counts(rng: np.random.Generator, n: int, q0: float, drop: float) -> tuple[np.ndarray, np.ndarray]:
    """Poisson counts whose rate falls linearly from q0 to q0 (1 - drop) over the record."""
    q = q0 * (1.0 - drop * np.arange(n) / n)
    return DT * np.arange(n + 1), np.concatenate(([0], np.cumsum(rng.poisson(q * DT))))


def _drift(t, count):
    rate = discharge_precision(t, count).rate
    return rate_drift(rate.batch_means, rate.batch_size * DT, rate.ci95)


@pytest.mark.parametrize("rho", [0.0, 0.9])
def test_steady_flows_are_rarely_called_non_stationary(rho):
    """200 stationary AR(1)-modulated records: the test is a 95 % two-sided test that also needs the
    drift to exceed the CI, so it rejects at most 5 % of steady flows; 200 draws put the observed
    rate within ±3 % of its truth (binomial σ = 1.5 %), hence the 8 % bound."""
    rng = np.random.default_rng(2026)
    flagged = sum(not _drift(*correlated_counts(rng, 2000, rho)).stationary for _ in range(200))
    assert flagged / 200 < 0.08


def test_a_rate_falling_by_a_third_is_not_stationary():
    """Q falls from 4000 to 2520 grains/s (−37 %) over 2 s: flagged in (nearly) every record.

    The measured slope is the true −740 grains/s² to within a fifth on average, not exactly: MSER
    picks the window whose batch rates scatter least, which favours stretches that happen to look
    flatter (measured: −635 on these 50 records), so the test errs towards calling flows steady."""
    rng = np.random.default_rng(11)
    drifts = [_drift(*_drifting_counts(rng, 2000, 4000.0, 0.37)) for _ in range(50)]
    assert sum(not d.stationary for d in drifts) >= 48
    slopes = np.array([d.slope for d in drifts])
    assert -1.0 * 740 < np.mean(slopes) < -0.8 * 740


def test_a_perfectly_regular_flow_has_no_drift():
    drift = rate_drift([100.0] * 12, 0.01, 0.0)
    assert drift.stationary and drift.change == 0.0 and drift.warning((0, 1)) == ""


def test_flow_stop_needs_a_quiet_end_of_record():
    t = np.arange(0, 1.0001, 0.01)
    assert flow_stop_time(t, np.minimum(t * 1000, 950)) is None  # 5 quiet samples: an arch may break again
    long = np.arange(0, 10.0001, 0.01)
    assert flow_stop_time(long, np.minimum(long * 1000, 9800)) is None  # 20 quiet samples, 2 % of the record
    stopped = np.minimum(t * 1000, 500)  # the last grain crosses at t = 0.5 s
    assert flow_stop_time(t, stopped) == pytest.approx(0.5)
    assert linear_slope(t, stopped, 0.0, 0.5) == pytest.approx(1000.0)


def _flow_table(t, count, atoms0):
    count = np.asarray(count, dtype=float)
    return pd.DataFrame({"t": t, "count": count, "mass": 1e-7 * count, "atoms": atoms0 - count,
                         "inside": atoms0 - count})


def test_flow_metrics_withdraw_the_steady_q_of_a_drifting_flow(tmp_path):
    """No flow_rate_grains_per_s for an emptying record: the metric, the warning and the m(t) slope
    over the stated window instead; a steady record keeps its Q and says it is stationary."""
    run = RunDirectory(tmp_path, load_scene(SCENES / "silo_small.toml"))
    rng = np.random.default_rng(5)
    t, count = _drifting_counts(rng, 2000, 4000.0, 0.6)
    with pytest.warns(NonStationaryFlowWarning, match=r"not stationary in the window"):
        metrics, window = flow_metrics(run, _flow_table(t, count, 10_000))
    assert metrics["flow_rate_stationary"] is False
    assert not set(STEADY_RATE_KEYS) & set(metrics)
    assert metrics["flow_rate_drift_relative"] < 0 and "flow_rate_warning" in metrics
    start, end = metrics["discharged_slope_window_s"]
    assert (start, end) == window
    # m(t) is a parabola here, whose least-squares slope over a window is its derivative at the
    # window's middle; the Poisson noise of ~2300 grains in the window is 2 %: 5 % is 2.5 σ
    mid = 0.5 * (start + end)
    assert metrics["discharged_count_slope_grains_per_s"] == pytest.approx(4000 * (1 - 0.6 * mid / 2.0), rel=0.05)
    assert metrics["discharged_mass_slope_kg_per_s"] == pytest.approx(1e-7 * metrics["discharged_count_slope_grains_per_s"])
    assert metrics["emptied"] is False and metrics["time_to_empty_s"] is None

    t, count = correlated_counts(np.random.default_rng(6), 2000, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonStationaryFlowWarning)
        steady, _ = flow_metrics(run, _flow_table(t, count, 10_000))
    assert steady["flow_rate_stationary"] is True and "flow_rate_warning" not in steady
    assert steady["flow_rate_grains_per_s"] == pytest.approx(4000, rel=0.05)
    assert math.isfinite(steady["flow_rate_drift_grains_per_s"])


def test_time_to_empty_of_a_silo_that_empties(tmp_path):
    """3000 grains leave at 4000/s (Poisson), then nothing crosses: the time to empty is ≈ 0.75 s
    (to the Poisson noise of 3000 grains, ±1.8 % = 14 ms at 1 σ), the steady window is searched
    before it (not in the quiet end, which MSER would pick), the slope's window ends there and
    the grains left are read from the record."""
    run = RunDirectory(tmp_path, load_scene(SCENES / "silo_small.toml"))
    t = DT * np.arange(2001)
    arrivals = np.concatenate(([0], np.cumsum(np.random.default_rng(8).poisson(4000 * DT, 2000))))
    count = np.minimum(arrivals, 3000)
    metrics, _ = flow_metrics(run, _flow_table(t, count, 3020))
    assert metrics["emptied"] is True and metrics["time_to_empty_s"] == pytest.approx(0.75, abs=0.04)
    start, end = metrics["discharged_slope_window_s"]
    assert start < end == metrics["time_to_empty_s"] and metrics["flow_rate_stationary"] is True
    assert metrics["flow_rate_grains_per_s"] == pytest.approx(4000, rel=0.05)
    assert metrics["grains_left_in_silo"] == 20
