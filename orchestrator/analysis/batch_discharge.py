"""A discharge as it happens without recycling: the discharged mass m(t), its slope, the time to empty.

Without recycling a silo empties: the flow slows as the fill falls (or stops with a heap left on a
flat floor) and there may be no steady Q to report. What is always well defined is the record
itself, m(t) through the counting plane, and, over a stated window, the slope of a straight line
through it. This module reports that slope *as a slope over its window*, the time the flow stopped
(the time to empty) and the grains left in the silo, and decides with
:func:`~orchestrator.analysis.stationarity.rate_drift` whether the window's Q may be called steady:
if not, the steady-Q metrics are withdrawn and the run carries a warning instead.

The slope's window is the steady window (MSER), ended where the flow stopped if it did. The slope
has no confidence interval here: a least-squares error from cumulative samples, which are strongly
correlated, would be far too small; the batch-means interval of Q (:mod:`.precision`) is the
interval of a steady flow.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from orchestrator.analysis.precision import BatchMeans
from orchestrator.analysis.stationarity import RateDrift, rate_drift

#: The flow has stopped when nothing crossed the counting plane for the last STOP_SAMPLES samples
#: and at least STOP_FRACTION of the record (a pause of a few samples is an arch that breaks again).
STOP_SAMPLES = 10
STOP_FRACTION = 0.05
#: The metrics of a steady Q, withdrawn when the flow is not stationary.
STEADY_RATE_KEYS = ("flow_rate_grains_per_s", "flow_rate_ci95", "flow_rate_relative_ci95",
                    "flow_rate_kg_per_s", "flow_rate_kg_per_s_ci95")


class NonStationaryFlowWarning(UserWarning):
    """A discharge whose rate drifts inside its analysis window: no steady Q is reported."""


def flow_stop_time(t: ArrayLike, count: ArrayLike) -> Optional[float]:
    """When the last grain crossed, if the record then shows the flow stopped [s]; else None.

    Parameters
    ----------
    t : array_like
        Sample times [s], increasing.
    count : array_like
        Cumulative count through the counting plane at ``t``.

    Returns
    -------
    float or None
        The first time the count reached its final value, provided no grain crossed over the last
        max(STOP_SAMPLES samples, STOP_FRACTION of the record); None while grains still cross.
    """
    t = np.asarray(t, dtype=float)
    count = np.asarray(count, dtype=float)
    if t.size < 2:
        return None
    reached = int(np.argmax(count >= count[-1]))
    quiet = t[-1] - t[reached]
    if t.size - 1 - reached < STOP_SAMPLES or quiet < STOP_FRACTION * (t[-1] - t[0]):
        return None
    return float(t[reached])


def linear_slope(t: ArrayLike, values: ArrayLike, start: float, end: float) -> float:
    """Least-squares slope of ``values`` against ``t`` over [start, end] (units of values per s).

    Raises
    ------
    ValueError
        If fewer than 2 samples lie in the window.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    inside = (t >= start) & (t <= end)
    if inside.sum() < 2:
        raise ValueError(f"the window [{start:g}, {end:g}] s holds fewer than 2 samples")
    return float(np.polyfit(t[inside], values[inside], 1)[0])


@dataclass(frozen=True)
class DischargeTrend:
    """The discharge record's m(t) slope over a stated window, its stop and its stationarity.

    Attributes
    ----------
    window : tuple of float
        (start, end) of the slope's window [s after the opening].
    count_slope, mass_slope : float
        Slopes of the cumulative count [grains/s] and mass [kg/s] over ``window``.
    stop_time : float or None
        When the flow stopped (the time to empty) [s after the opening]; None if it did not.
    grains_left : int
        Grains still in the silo (z > 0) at the end of the record.
    drift : RateDrift
        The trend of Q over the steady window.
    """

    window: tuple[float, float]
    count_slope: float
    mass_slope: float
    stop_time: Optional[float]
    grains_left: int
    drift: RateDrift

    def metrics(self) -> dict[str, Any]:
        """Every metric of the trend (names in the docstring of :func:`discharge_trend`)."""
        stopped = self.stop_time is not None
        return {
            **self.drift.metrics(),
            "discharged_count_slope_grains_per_s": self.count_slope,
            "discharged_mass_slope_kg_per_s": self.mass_slope,
            "discharged_slope_window_s": list(self.window),
            "discharged_slope_window_rule": "the steady window (MSER)" + (", ended when the flow stopped"
                                                                           if stopped else ""),
            "emptied": stopped,
            "time_to_empty_s": self.stop_time,
            "grains_left_in_silo": self.grains_left,
        }


def flowing_part(flow: pd.DataFrame) -> pd.DataFrame:
    """The rows of a flow table up to the time the flow stopped (all of them if it did not).

    An emptied silo's record ends with a stretch where nothing flows; its rate is steadily zero,
    and the steady-window search (MSER, which seeks the least scatter) would pick it.

    Parameters
    ----------
    flow : pandas.DataFrame
        The flow table of :mod:`.silo` (columns ``t`` [s], ``count``, ...).

    Returns
    -------
    pandas.DataFrame
    """
    stop = flow_stop_time(flow["t"].to_numpy(), flow["count"].to_numpy())
    return flow if stop is None else flow[flow["t"] <= stop]


def discharge_trend(flow: pd.DataFrame, window: tuple[float, float], rate: BatchMeans,
                    sample_interval: float) -> DischargeTrend:
    """The m(t) slope, flow stop and stationarity of one discharge record.

    Parameters
    ----------
    flow : pandas.DataFrame
        The whole flow table of :mod:`.silo`: ``t`` [s after the opening] at a uniform interval
        ``sample_interval`` [s], cumulative ``count`` and ``mass`` [kg] through the counting
        plane, grains ``inside`` the silo (z > 0).
    window : tuple of float
        The steady window (MSER) [s].
    rate : BatchMeans
        Q's batch means over that window (:func:`~orchestrator.analysis.precision.discharge_precision`).
    sample_interval : float
        Interval of the samples [s].

    Returns
    -------
    DischargeTrend
        Its :meth:`~DischargeTrend.metrics` are ``flow_rate_stationary``, ``flow_rate_drift_grains_per_s``
        (ΔQ over the window), ``flow_rate_drift_ci95``, ``flow_rate_drift_relative``,
        ``flow_rate_slope_grains_per_s2``, ``discharged_count_slope_grains_per_s``,
        ``discharged_mass_slope_kg_per_s``, ``discharged_slope_window_s``,
        ``discharged_slope_window_rule``, ``emptied``, ``time_to_empty_s``, ``grains_left_in_silo``.
    """
    t = flow["t"].to_numpy()
    stop = flow_stop_time(t, flow["count"].to_numpy())
    start, end = window
    if stop is not None:
        end = min(end, stop)
    drift = rate_drift(rate.batch_means, rate.batch_size * sample_interval, rate.ci95)
    return DischargeTrend((start, end), linear_slope(t, flow["count"], start, end),
                          linear_slope(t, flow["mass"], start, end), stop, int(flow["inside"].iloc[-1]), drift)


def steadiness_metrics(flow: pd.DataFrame, window: tuple[float, float], rate: BatchMeans,
                       sample_interval: float, metrics: dict[str, Any]) -> dict[str, Any]:
    """``metrics`` with the :func:`discharge_trend` metrics, and without a steady Q if Q drifts.

    For a non-stationary flow the :data:`STEADY_RATE_KEYS` are removed, ``flow_rate_warning``
    says why and a :class:`NonStationaryFlowWarning` is issued.

    Parameters
    ----------
    flow, window, rate, sample_interval
        As for :func:`discharge_trend`.
    metrics : dict
        The steady-Q metrics of :func:`~orchestrator.analysis.silo.flow_metrics`.

    Returns
    -------
    dict
        A new dict; ``metrics`` is not modified.
    """
    trend = discharge_trend(flow, window, rate, sample_interval)
    merged = {**metrics, **trend.metrics()}
    if not trend.drift.stationary:
        message = trend.drift.warning(window)
        for key in STEADY_RATE_KEYS:
            merged.pop(key, None)
        merged["flow_rate_warning"] = message
        warnings.warn(message, NonStationaryFlowWarning, stacklevel=2)
    return merged
