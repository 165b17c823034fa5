"""Discharge rate from a cumulative count of grains through a counting plane.

Q(t) is the slope of the cumulative count N(t). The steady window is found automatically by the
MSER rule (White 1997) on batch rates: discard the first d batches where d minimises
MSER(d) = Σ_{k≥d} (r_k - r̄_d)² / (K - d)², the variance of the mean of what is kept; d is
searched over the first half. Q and its 95 % confidence interval inside the window come from
batch means sized by the correlation time of the sampled rates (:mod:`.precision`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

#: Batches for the MSER steady-state detection.
MSER_BATCHES = 20


def batch_rates(t: ArrayLike, count: ArrayLike, edges: ArrayLike) -> NDArray[np.float64]:
    """Mean rate [1/s] in each interval between successive ``edges`` [s] (count interpolated)."""
    t = np.asarray(t, dtype=float)
    count = np.asarray(count, dtype=float)
    edges = np.asarray(edges, dtype=float)
    at = np.interp(edges, t, count)
    return np.diff(at) / np.diff(edges)


def flow_rate_series(t: ArrayLike, count: ArrayLike, window: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Q(t) [grains/s] over consecutive windows of ``window`` seconds: (centres, rates)."""
    t = np.asarray(t, dtype=float)
    edges = np.arange(t[0], t[-1] + 1e-12 * abs(t[-1]), window)
    if edges.size < 2:
        edges = np.array([t[0], t[-1]])
    return 0.5 * (edges[1:] + edges[:-1]), batch_rates(t, count, edges)


@dataclass(frozen=True)
class SteadyWindow:
    """[start, end] [s] of the steady discharge and how it was chosen."""

    start: float
    end: float
    discarded_batches: int
    batches: int
    criterion: str


def steady_window(t: ArrayLike, count: ArrayLike, batches: int = MSER_BATCHES) -> SteadyWindow:
    """Automatic start of the steady state (MSER on ``batches`` batch rates); it ends at the end
    of the record (recycling keeps the flow steady to the end)."""
    t = np.asarray(t, dtype=float)
    edges = np.linspace(t[0], t[-1], batches + 1)
    rates = batch_rates(t, count, edges)
    scores = []
    for d in range(batches // 2 + 1):
        kept = rates[d:]
        scores.append(np.sum((kept - kept.mean()) ** 2) / kept.size**2)
    d_best = int(np.argmin(scores))
    criterion = (
        f"MSER (White 1997) on {batches} batch rates of {edges[1] - edges[0]:.4g} s: "
        f"the first {d_best} batches are the transient"
    )
    return SteadyWindow(float(edges[d_best]), float(t[-1]), d_best, batches, criterion)
