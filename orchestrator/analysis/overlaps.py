"""Grain–grain overlaps of a snapshot: the check that a contact stiffness is stiff enough.

A soft-sphere DEM is physical while overlaps stay a small fraction of d (the usual rule: mean
overlap below 0.5 % d); a stiffness chosen for speed must be checked against this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Overlaps:
    """Overlaps δ = R_i + R_j - |r_i - r_j| > 0 over all touching pairs of a snapshot [m]."""

    mean: float
    max: float
    contacts: int


def grain_overlaps(x: ArrayLike, y: ArrayLike, z: ArrayLike, radius: ArrayLike) -> Overlaps:
    """Grain–grain overlaps (walls are not grains and are left out); zeros if nothing touches."""
    points = np.column_stack([np.asarray(a, dtype=float) for a in (x, y, z)])
    r = np.broadcast_to(np.asarray(radius, dtype=float), points.shape[:1])
    if len(points) < 2:
        return Overlaps(0.0, 0.0, 0)
    pairs = cKDTree(points).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return Overlaps(0.0, 0.0, 0)
    i, j = pairs[:, 0], pairs[:, 1]
    delta = r[i] + r[j] - np.linalg.norm(points[i] - points[j], axis=1)
    delta = delta[delta > 0.0]
    if delta.size == 0:
        return Overlaps(0.0, 0.0, 0)
    return Overlaps(float(delta.mean()), float(delta.max()), int(delta.size))
