"""Is the discharge rate steady inside its window? A trend test on the batch means of Q.

The steady window (MSER, :mod:`.discharge`) only chooses where the start-up transient ends; it
does not check that what follows is steady. A recycled silo is; an emptying one is not: its rate
changes as the fill height falls (a hopper's faster than a flat-bottomed box's, whose Janssen
screening holds Q nearly constant until the heap reaches the orifice). A single Q ± CI of a
drifting flow would be the average of different flows, with an interval that says nothing about
any of them.

The test: a least-squares line through the B batch means r_k of Q (the correlation-sized batches
of :mod:`.precision`, centred at times t_k) gives the drift ΔQ = slope × T over the window's length
T = t_B − t_1 + one batch. The flow is declared *non-stationary* when both

1. ΔQ is significant: |ΔQ| exceeds its own 95 % half-width t_{0.975, B−2} · SE(slope) · T
   (batch means are about independent, so ordinary least squares applies), and
2. ΔQ is larger than the interval of Q itself: |ΔQ| > CI95(Q).

(1) keeps the noise of a steady flow from being read as a drift (the noise of ΔQ is
σ_B √(12 B / (B² − 1)), 1.7 times the CI of Q for B = 20: alone, (2) would fail a steady flow more
than half the time); (2) keeps a drift too small to matter
at the reported precision from discarding a usable Q.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy import stats

#: Confidence level of the drift's significance test.
DRIFT_CONFIDENCE = 0.95


@dataclass(frozen=True)
class RateDrift:
    """The linear trend of Q over a window and whether Q may be called steady there.

    Attributes
    ----------
    slope : float
        dQ/dt [grains/s²].
    change : float
        ΔQ = slope × the window's length [grains/s]: Q at its end less Q at its start.
    change_ci95 : float
        95 % half-width of ``change`` [grains/s].
    rate_ci95 : float
        95 % half-width of the window's mean Q [grains/s], the yardstick of condition (2).
    mean : float
        Mean Q of the window [grains/s].
    """

    slope: float
    change: float
    change_ci95: float
    rate_ci95: float
    mean: float

    @property
    def relative_change(self) -> float:
        """ΔQ / Q (``nan`` for a zero mean)."""
        return self.change / self.mean if self.mean != 0 else math.nan

    @property
    def stationary(self) -> bool:
        """False when the drift is significant and larger than the CI of Q (module docstring)."""
        return not (abs(self.change) > self.change_ci95 and abs(self.change) > self.rate_ci95)

    def warning(self, window: tuple[float, float]) -> str:
        """The sentence a run reports for a non-stationary flow (empty if stationary)."""
        if self.stationary:
            return ""
        return (f"the discharge rate is not stationary in the window [{window[0]:.4g}, {window[1]:.4g}] s: "
                f"Q changed by {self.change:+.4g} grains/s ({100 * self.relative_change:+.3g} %, 95 % "
                f"half-width {self.change_ci95:.3g}) against its CI ±{self.rate_ci95:.3g}; no steady Q is "
                "reported, see discharged_count_slope_grains_per_s over discharged_slope_window_s")

    def metrics(self) -> dict[str, Any]:
        """``flow_rate_stationary``, ``flow_rate_drift_grains_per_s`` (ΔQ), its CI, ΔQ/Q and dQ/dt."""
        return {
            "flow_rate_stationary": self.stationary,
            "flow_rate_drift_grains_per_s": self.change,
            "flow_rate_drift_ci95": self.change_ci95,
            "flow_rate_drift_relative": self.relative_change,
            "flow_rate_slope_grains_per_s2": self.slope,
        }


def rate_drift(batch_means: Sequence[float], batch_duration: float, rate_ci95: float,
               confidence: float = DRIFT_CONFIDENCE) -> RateDrift:
    """The trend of consecutive batch means of Q and its significance.

    Parameters
    ----------
    batch_means : sequence of float
        B ≥ 3 consecutive batch means of the rate [grains/s], in time order, each over
        ``batch_duration``.
    batch_duration : float
        Duration of one batch [s], > 0.
    rate_ci95 : float
        95 % half-width of the mean rate [grains/s] (from the same batches).
    confidence : float
        Confidence level of the drift's interval, in (0, 1).

    Returns
    -------
    RateDrift

    Raises
    ------
    ValueError
        For fewer than 3 batches or a non-positive batch duration.
    """
    r = np.asarray(batch_means, dtype=float)
    if r.size < 3:
        raise ValueError(f"a trend needs at least 3 batch means, got {r.size}")
    if not batch_duration > 0:
        raise ValueError(f"batch_duration = {batch_duration}: must be > 0")
    times = batch_duration * (np.arange(r.size) + 0.5)
    if np.ptp(r) == 0:  # a perfectly regular flow: no trend, and linregress would divide by zero
        return RateDrift(0.0, 0.0, 0.0, rate_ci95, float(r.mean()))
    fit = stats.linregress(times, r)
    length = batch_duration * r.size
    half = float(stats.t.ppf(0.5 + confidence / 2, r.size - 2) * fit.stderr * length)
    return RateDrift(float(fit.slope), float(fit.slope * length), half, rate_ci95, float(r.mean()))
