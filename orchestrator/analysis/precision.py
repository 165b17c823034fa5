"""How precisely is a discharge rate known? Batch means sized by the correlation time.

A discharge run samples the cumulative count N(t) of grains through the counting plane at a
uniform interval Δt. Its increments give a series of sampled rates r_i = ΔN_i / Δt whose mean over
the steady window is Q. The r_i are correlated (grains leave in bursts as arches form and break),
so the naive error σ/√n is too small; batch means fix that only if each batch is much longer than
the correlation time (Schmeiser 1982; Alexopoulos & Seila 1998).

The method, step by step (docs/precision.md):

1. the statistical inefficiency g = 1 + 2 Σ_k (1 - k/n) C(k) of the r_i (the number of samples
   per independent one; Chodera 2016's estimator, as implemented by ``kim-convergence``);
2. batches of m = ⌈BATCH_OVER_INEFFICIENCY · g⌉ samples: the lag-1 correlation of adjacent batch
   means is then about g / (2m) = 5 %, so the batch-means variance is within ~10 % of the truth;
3. at least MIN_BATCHES batches, at most MAX_BATCHES (more data: longer batches, fewer but more
   independent); a series too short for MIN_BATCHES decorrelated batches is cut into MIN_BATCHES
   shorter ones and flagged (its interval may be too narrow: a run never stops on it);
4. Q = mean of the batch means, 95 % half-width t_{0.975, B-1} s_B / √B (Student, B - 1 dof).

The same estimate serves the stopping rule of a run with a target precision and the interval that
the run reports, so the run stops exactly when the interval it reports reaches the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from orchestrator.analysis.discharge import SteadyWindow, steady_window

#: Batch length in units of the statistical inefficiency g (see the module docstring, step 2).
BATCH_OVER_INEFFICIENCY = 10.0
#: Fewest and most batches (Schmeiser 1982 recommends 10 to 30).
MIN_BATCHES = 10
MAX_BATCHES = 30
#: Confidence level of the reported interval.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class BatchMeans:
    """Mean of a correlated series with its confidence half-width, from correlation-sized batches.

    Attributes
    ----------
    mean : float
        Mean of the series (for sampled rates: Q, in grains/s or kg/s).
    ci95 : float
        Half-width of the 95 % confidence interval of ``mean``, same unit.
    batch_means : tuple of float
        The B batch means (B = ``len(batch_means)``), same unit.
    batch_size : int
        Samples per batch m.
    inefficiency : float
        Statistical inefficiency g of the series (samples per independent sample, ≥ 1).
    samples : int
        Samples n in the series.
    decorrelated : bool
        Whether every batch spans at least BATCH_OVER_INEFFICIENCY · g samples, so the interval
        can be trusted; False for a series too short for :data:`MIN_BATCHES` such batches.
    """

    mean: float
    ci95: float
    batch_means: tuple[float, ...]
    batch_size: int
    inefficiency: float
    samples: int
    decorrelated: bool

    @property
    def batches(self) -> int:
        """Number of batches B."""
        return len(self.batch_means)

    @property
    def relative_ci95(self) -> float:
        """Half-width over the mean (``inf`` for a zero mean)."""
        return abs(self.ci95 / self.mean) if self.mean != 0 else math.inf


def statistical_inefficiency(series: ArrayLike) -> float:
    """Statistical inefficiency g = 1 + 2τ of a series (≥ 1; kim-convergence's estimator).

    Parameters
    ----------
    series : array_like, 1-D
        Equally spaced samples (at least 4).

    Returns
    -------
    float
        g: the variance of the mean is g σ²/n. A constant series gives n (no information).
    """
    from kim_convergence import statistical_inefficiency as _g  # imported when used: ~0.3 s

    x = np.asarray(series, dtype=float)
    if x.size < 4:
        raise ValueError(f"statistical inefficiency needs at least 4 samples, got {x.size}")
    return max(1.0, float(_g(x)))


def batch_means(series: ArrayLike, confidence: float = CONFIDENCE) -> BatchMeans:
    """Mean and confidence half-width of a correlated series by correlation-sized batch means.

    Parameters
    ----------
    series : array_like, 1-D
        Equally spaced samples of a stationary quantity (e.g. sampled discharge rates), at
        least ``2 * MIN_BATCHES``.
    confidence : float
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    BatchMeans
        When fewer than :data:`MIN_BATCHES` batches of ⌈10 g⌉ samples fit in the series, the
        series is cut into :data:`MIN_BATCHES` shorter batches and ``decorrelated`` is False:
        the interval may then be too narrow, and a run must not stop on it. The first samples
        that do not fill a whole batch are left out (the most recent are kept).

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1) or the series has fewer than ``2 * MIN_BATCHES``
        samples.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence = {confidence}: must be in (0, 1)")
    x = np.asarray(series, dtype=float)
    n = x.size
    if n < 2 * MIN_BATCHES:
        raise ValueError(f"batch means need at least {2 * MIN_BATCHES} samples, got {n}")
    # a constant series (a perfectly regular flow) has no fluctuation to correlate
    g = statistical_inefficiency(x) if np.ptp(x) > 0 else 1.0
    size = max(1, math.ceil(BATCH_OVER_INEFFICIENCY * g))
    count = min(n // size, MAX_BATCHES)
    decorrelated = count >= MIN_BATCHES
    count = max(count, MIN_BATCHES)
    size = n // count
    means = x[n - count * size:].reshape(count, size).mean(axis=1)
    half = float(stats.t.ppf(0.5 + confidence / 2, count - 1) * means.std(ddof=1) / math.sqrt(count))
    return BatchMeans(float(means.mean()), half, tuple(float(m) for m in means), size, g, n, decorrelated)


def sampled_rates(t: ArrayLike, count: ArrayLike, start: float = -math.inf,
                  end: float = math.inf) -> NDArray[np.float64]:
    """Rates ΔN/Δt [1/s] between consecutive samples of a cumulative count inside [start, end].

    Parameters
    ----------
    t : array_like
        Sample times [s], increasing and equally spaced (to 1 %).
    count : array_like
        Cumulative count (or mass [kg]) at ``t``.
    start, end : float
        Window [s]; the rates of the intervals lying wholly inside it are returned.

    Raises
    ------
    ValueError
        If the samples are not increasing or not equally spaced (batch means would weight
        unequal intervals equally).
    """
    t = np.asarray(t, dtype=float)
    count = np.asarray(count, dtype=float)
    inside = (t >= start) & (t <= end)
    t, count = t[inside], count[inside]
    dt = np.diff(t)
    if dt.size and (np.any(dt <= 0) or np.ptp(dt) > 0.01 * np.mean(dt)):
        raise ValueError("the flow record's sample times must increase at a uniform interval")
    return np.diff(count) / dt


@dataclass(frozen=True)
class DischargePrecision:
    """Q over the steady window of a (possibly still growing) flow record, and whether it is
    known to a target precision.

    Attributes
    ----------
    window : SteadyWindow
        The steady window (MSER), in the record's time [s].
    rate : BatchMeans or None
        Q [1/s] with its interval; None while the window holds fewer than 2 · MIN_BATCHES samples.
    target : float
        The requested relative 95 % half-width (``inf``: no target).
    """

    window: SteadyWindow
    rate: Optional[BatchMeans]
    target: float = math.inf

    @property
    def reached(self) -> bool:
        """True once the interval is trustworthy (decorrelated batches) and within the target."""
        return self.rate is not None and self.rate.decorrelated and self.rate.relative_ci95 <= self.target


def discharge_precision(t: ArrayLike, count: ArrayLike, target: float = math.inf) -> DischargePrecision:
    """How precisely the flow record (t [s], cumulative count) knows Q, against ``target``.

    The one estimate behind both a run's reported Q ± CI and its decision to stop early: the
    steady window by MSER (:func:`~orchestrator.analysis.discharge.steady_window`), then
    :func:`batch_means` of the sampled rates inside it.

    Parameters
    ----------
    t, count : array_like
        Sample times [s] (uniform interval) and the cumulative count (or mass [kg]) at them;
        at least 3 samples.
    target : float
        Relative 95 % half-width to reach, > 0.
    """
    if not target > 0:
        raise ValueError(f"target = {target}: must be > 0")
    window = steady_window(t, count)
    rates = sampled_rates(t, count, window.start, window.end)
    rate = batch_means(rates) if rates.size >= 2 * MIN_BATCHES else None
    return DischargePrecision(window, rate, target)


def stop_discharge(t: ArrayLike, count: ArrayLike, target: float) -> Optional[DischargePrecision]:
    """The precision of a running discharge if it may stop now, else None.

    Every engine asks this of its flow record between two chunks of a discharge with a target
    precision, and analyses the record up to the first point where it said yes: the interval the
    run reports is then the one that met the target.

    Parameters
    ----------
    t, count : array_like
        The flow record so far: sample times [s] (uniform interval) and the cumulative count.
    target : float
        ``numerics.target_precision``, relative 95 % half-width of Q, > 0.
    """
    if np.size(t) < 2 * MIN_BATCHES:
        return None
    precision = discharge_precision(t, count, target)
    return precision if precision.reached else None


@dataclass(frozen=True)
class EarlyStop:
    """How a discharge with a target precision ended, in the metric names every engine writes.

    Attributes
    ----------
    target : float
        ``numerics.target_precision`` (relative 95 % half-width of Q).
    planned : float
        ``numerics.duration``, the upper bound of the discharge [s].
    simulated : float
        Discharge actually simulated [s after the opening].
    wall_seconds : float
        Wall-clock time of the simulated discharge [s].
    decided_at : float or None
        When the target was reached [s after the opening]; None if it never was.
    relative_ci95_at_decision : float or None
        The relative half-width that met the target then.
    """

    target: float
    planned: float
    simulated: float
    wall_seconds: float
    decided_at: Optional[float] = None
    relative_ci95_at_decision: Optional[float] = None

    def metrics(self) -> dict[str, object]:
        """``stopped_early``, ``stop_reason``, the decision, simulated and saved times [s]."""
        stopped = self.decided_at is not None
        saved = max(0.0, self.planned - self.simulated)
        # the discharge runs at a steady wall-clock cost per simulated second (recycling keeps N)
        wall_saved = self.wall_seconds / self.simulated * saved if self.simulated > 0 else 0.0
        return {
            "stopped_early": stopped,
            "stop_reason": (f"Q known to ±{self.relative_ci95_at_decision:.3g} (target "
                            f"{self.target:g}) at t = {self.decided_at:.4g} s" if stopped else
                            f"numerics.duration = {self.planned:g} s ran out before Q was known to "
                            f"±{self.target:g}"),
            "stop_decision_time_s": self.decided_at,
            "stop_decision_relative_ci95": self.relative_ci95_at_decision,
            "discharge_simulated_s": self.simulated,
            "discharge_planned_s": self.planned,
            "discharge_time_saved_s": saved,
            "discharge_wall_seconds": self.wall_seconds,
            "wall_seconds_saved_estimate": wall_saved,
        }
