"""Restitution and contact time measured from a binary-collision trajectory.

:func:`measure_collision` is the pure measurement; :func:`collision_metrics` turns any DEM
engine's trajectory table (columns t, z1, vz1 and, for two grains, z2, vz2) into the metrics and
the ``tables/collision_trajectory.csv`` of a run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from orchestrator.errors import SolverError
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import CollisionGeometry, Scene
from orchestrator.scene.derived import dem_contact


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


def collision_metrics(scene: Scene, run: RunDirectory, trajectory: pd.DataFrame) -> dict[str, Any]:
    """e_n and t_c of a binary collision along z, measured against the requested values.

    Parameters
    ----------
    scene : Scene
        A collision scene (``geometry.target`` 'grain' or 'wall').
    run : RunDirectory
        Receives ``tables/collision_trajectory.csv``.
    trajectory : pandas.DataFrame
        Samples through the contact: columns t [s], z1 [m], vz1 [m/s] (grain on the plane z = 0)
        and, for two grains, z2, vz2 of the upper one.

    Returns
    -------
    dict
        ``restitution_requested``, ``restitution_measured``, ``restitution_relative_error``,
        ``contact_time_requested``, ``contact_time_measured`` [s], ``contact_time_relative_error``,
        ``impact_velocity`` [m/s], ``time_step`` [s], ``dt_over_tc`` and ``target``.

    Raises
    ------
    SolverError
        If the trajectory does not hold one whole contact (e.g. a time step so large that the
        grains jump through each other).
    """
    geo = scene.geometry
    if not isinstance(geo, CollisionGeometry):
        raise TypeError(f"a collision analysis needs a collision scene, not geometry.kind = '{geo.kind}'")
    contact = dem_contact(scene)
    d = scene.material.diameter
    t = trajectory["t"].to_numpy()
    if geo.target == "wall":
        separation, velocity = trajectory["z1"].to_numpy(), trajectory["vz1"].to_numpy()
        distance, pair = d / 2, contact.grain_wall
    else:
        separation = (trajectory["z2"] - trajectory["z1"]).to_numpy()
        velocity = (trajectory["vz2"] - trajectory["vz1"]).to_numpy()
        distance, pair = d, contact.grain_grain
    run.write_table("collision_trajectory", trajectory)
    try:
        m = measure_collision(t, separation, distance, velocity)
    except ValueError as exc:
        raise SolverError(f"collision not resolved by the trajectory ({exc}); dt/t_c = "
                          f"{contact.time_step / pair.contact_time:.3g}") from None
    return {
        "target": geo.target,
        "restitution_requested": pair.restitution,
        "restitution_measured": m.restitution,
        "restitution_relative_error": m.restitution / pair.restitution - 1.0,
        "contact_time_requested": pair.contact_time,
        "contact_time_measured": m.contact_time,
        "contact_time_relative_error": m.contact_time / pair.contact_time - 1.0,
        "impact_velocity": -m.velocity_in,
        "time_step": contact.time_step,
        "dt_over_tc": contact.time_step / pair.contact_time,
    }
