"""Restitution and contact time measured from a binary-collision trajectory."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class CollisionMeasurement:
    """Contact start/end [s] (linear interpolation of the overlap's zero crossings), the normal
    approach speeds at those instants [m/s], and e_n = -v_out/v_in, t_c = t_end - t_start."""

    start: float
    end: float
    velocity_in: float
    velocity_out: float

    @property
    def contact_time(self) -> float:
        return self.end - self.start

    @property
    def restitution(self) -> float:
        return -self.velocity_out / self.velocity_in


def _crossing(t: np.ndarray, f: np.ndarray, i: int) -> float:
    """Time where f crosses 0 between samples i-1 and i (linear interpolation)."""
    return float(t[i - 1] + (0.0 - f[i - 1]) * (t[i] - t[i - 1]) / (f[i] - f[i - 1]))


def measure_collision(t: ArrayLike, separation: ArrayLike, contact_distance: float,
                      relative_velocity: ArrayLike) -> CollisionMeasurement:
    """Measure one collision from samples of the centre separation [m] (or centre-to-wall
    distance) and the relative normal velocity d(separation)/dt [m/s].

    Contact is separation < contact_distance (R_i + R_j, or R for a wall). Outside contact the
    velocity is constant (or linear under gravity), so interpolating it at the crossings is exact
    to the sampling's order. Raises ValueError if the record does not hold one whole contact.
    """
    t = np.asarray(t, dtype=float)
    gap = np.asarray(separation, dtype=float) - contact_distance
    v = np.asarray(relative_velocity, dtype=float)
    inside = np.flatnonzero(gap < 0)
    if inside.size == 0:
        raise ValueError("the trajectory has no contact")
    first, last = int(inside[0]), int(inside[-1])
    if first == 0 or last == t.size - 1:
        raise ValueError("the trajectory must start and end out of contact")
    if inside.size != last - first + 1:
        raise ValueError("the trajectory has more than one contact")
    start = _crossing(t, gap, first)
    end = _crossing(t, gap, last + 1)
    return CollisionMeasurement(start, end, float(np.interp(start, t, v)), float(np.interp(end, t, v)))
