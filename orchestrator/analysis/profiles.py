"""Coarse-grained, time-averaged vertical velocity profiles v_z(x) and the kinematic model's b(z).

At each height z_k the grains with |z - z_k| < band/2 (all y) are spread onto an x grid with a
Gaussian kernel of width ``kernel`` (mass weighted), accumulated over snapshots, so
v̄_z(x) = Σ m v_z K(x - x_j) / Σ m K(x - x_j). Averaging over the whole depth y turns the 3-D
point-source solution v_z = q0/(4π b z) exp(-r²/(4 b z)) into q0/(L_y sqrt(4π b z)) exp(-x²/(4 b z)),
the 2-D form with the same b: b(z) is fitted with that form and a free flux.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrator.theory.silo import fit_kinematic_b


def profile_sums(heights: NDArray[np.float64], x_grid: NDArray[np.float64], band: float, kernel: float,
                 x: ArrayLike, z: ArrayLike, vz: ArrayLike,
                 mass: ArrayLike = 1.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One snapshot's Σ m v_z K(x - x_j) and Σ m K(x - x_j), each (heights, x_grid).

    Grains within ``band``/2 of each height z_k [m] count, spread on ``x_grid`` [m] by a Gaussian
    of standard deviation ``kernel`` [m]; positions [m], v_z [m/s], masses [kg] (or 1). Sums of
    several snapshots, divided by :func:`average_profile`, give the time-averaged v̄_z(x).
    """
    x, z, vz = (np.asarray(a, dtype=float) for a in (x, z, vz))
    m = np.broadcast_to(np.asarray(mass, dtype=float), x.shape)
    weighted_v = np.zeros((heights.size, x_grid.size))
    weight = np.zeros_like(weighted_v)
    for k, zk in enumerate(heights):
        sel = np.abs(z - zk) < band / 2
        if not np.any(sel):
            continue
        kern = np.exp(-0.5 * ((x_grid[None, :] - x[sel, None]) / kernel) ** 2) * m[sel, None]
        weighted_v[k] = kern.T @ vz[sel]
        weight[k] = kern.sum(axis=0)
    return weighted_v, weight


def average_profile(weighted_v: NDArray[np.float64], weight: NDArray[np.float64]) -> NDArray[np.float64]:
    """v̄_z(x) [m/s] from summed :func:`profile_sums`; NaN where no grain ever came."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weight > 0, weighted_v / weight, np.nan)


@dataclass(frozen=True)
class KinematicFit:
    """b(z) [m] and its standard error at each height, fitted on -v_z(x - x_c)."""

    heights: NDArray[np.float64]
    b: NDArray[np.float64]
    b_stderr: NDArray[np.float64]
    flux: NDArray[np.float64]  # fitted q0 / L_y [m²/s] at each height


def fit_b_of_z(heights: ArrayLike, x_grid: ArrayLike, profiles: ArrayLike, x_centre: float) -> KinematicFit:
    """Fit the kinematic model at each height z > 0 (heights above the orifice plane)."""
    heights = np.asarray(heights, dtype=float)
    r = np.asarray(x_grid, dtype=float) - x_centre
    b, err, flux = [], [], []
    for zk, row in zip(heights, np.asarray(profiles, dtype=float)):
        ok = np.isfinite(row)
        try:
            fit = fit_kinematic_b(r[ok], -row[ok], float(zk), q0=None, dim=2)
            b.append(fit.params["b"]), err.append(fit.stderr["b"]), flux.append(fit.params["q0"])
        except (RuntimeError, ValueError):  # no convergence or too few points at this height
            b.append(math.nan), err.append(math.nan), flux.append(math.nan)
    return KinematicFit(heights, np.array(b), np.array(err), np.array(flux))


def peak_position(x_grid: ArrayLike, profile: ArrayLike) -> float:
    """x [m] of the fastest downward flow (most negative v_z) of one profile."""
    profile = np.asarray(profile, dtype=float)
    return float(np.asarray(x_grid)[np.nanargmin(profile)])
