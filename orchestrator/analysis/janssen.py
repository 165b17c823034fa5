"""Janssen's screening measured in a settled DEM column: wall stress σw(z) and the load balance.

The walls' per-grain forces of a few snapshots of the settled column (orifice closed) give:

* the load balance: the floor's vertical force and the walls' vertical (friction) force, both as
  fractions of the column's weight. Static equilibrium makes them add up to 1; Janssen's
  screening is the walls' share;
* σw(z) = Σ |F_n| / (Π Δz): the normal force of the grains whose centre lies in a height bin,
  over the bin's wall area (Π the perimeter of the real walls) [Pa], averaged over snapshots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class LoadBalance:
    """Vertical forces on the column as fractions of its weight (time-averaged over snapshots)."""

    floor: float
    walls: float

    @property
    def total(self) -> float:
        return self.floor + self.walls


def wall_stress_profile(z: ArrayLike, normal_force: ArrayLike, bin_edges: ArrayLike,
                        perimeter: float) -> NDArray[np.float64]:
    """σw per height bin [Pa]: Σ |F_n| [N] of the grains whose centre z [m] is in the bin, over the
    bin's wall area perimeter [m] × bin height [m]."""
    edges = np.asarray(bin_edges, dtype=float)
    force, _ = np.histogram(np.asarray(z, dtype=float), edges, weights=np.abs(np.asarray(normal_force, dtype=float)))
    return force / (perimeter * np.diff(edges))


def load_balance(floor_fz: ArrayLike, wall_fz: ArrayLike, weight: float) -> LoadBalance:
    """Fractions of ``weight`` [N] carried by the floor and by the walls' friction (per-grain
    vertical forces [N]; positive up)."""
    return LoadBalance(float(np.sum(floor_fz)) / weight, float(np.sum(wall_fz)) / weight)


def solid_volume(radius: ArrayLike) -> float:
    """Total volume [m³] of spheres of ``radius`` [m] (times ρs g: the column's weight)."""
    return float(np.sum(4.0 / 3.0 * math.pi * np.asarray(radius, dtype=float) ** 3))
