"""Diagnostics of channel velocity profiles, from sampled arrays (any engine: FEM, DEM, theory).

Every function takes the dimensionless profile sampled across the channel, y* = y/H in [0, 1],
increasing, with u* and, where needed, the shear rate γ̇* = du*/dy* at the same points.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import trapezoid

#: a point is 'sheared' where |γ̇*| exceeds this fraction of max |γ̇*| (static/plug detection)
SHEAR_THRESHOLD = 1e-3


def relative_l2(y: NDArray[np.float64], u: NDArray[np.float64], reference: NDArray[np.float64]) -> float:
    """‖u - u_ref‖₂/‖u_ref‖₂ over [0, 1] by the trapezoid rule on the sample points.

    Parameters
    ----------
    y : ndarray
        Sample positions y* (dimensionless, increasing).
    u, reference : ndarray
        The profile and the reference profile at ``y`` (same unit).

    Returns
    -------
    float
        The relative L² distance (dimensionless).
    """
    return float(np.sqrt(trapezoid((u - reference) ** 2, y) / trapezoid(reference**2, y)))


def sheared_mask(rate: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Where |γ̇*| exceeds :data:`SHEAR_THRESHOLD` of its maximum (nowhere if nothing shears)."""
    peak = np.max(np.abs(rate))
    return np.abs(rate) > SHEAR_THRESHOLD * peak if peak > 0 else np.zeros(rate.shape, dtype=bool)


def static_height(y: NDArray[np.float64], rate: NDArray[np.float64]) -> float:
    """Couette with gravity (§5.3.3): y* below which the bed does not shear.

    Returns
    -------
    float
        The static-layer thickness in units of H: 0 when the bed shears down to the bottom
        plate, 1 when nothing shears.
    """
    sheared = sheared_mask(rate)
    if not sheared.any():
        return 1.0
    return float(y[np.argmax(sheared)])


def plug_half_width(y: NDArray[np.float64], rate: NDArray[np.float64]) -> float:
    """Poiseuille (§5.4): half-width of the unsheared band around y* = 1/2, in units of H.

    1/2 when one half of the channel does not shear at all (no flow); the consistent
    semi-analytic value is µs/β² (:attr:`orchestrator.theory.poiseuille.PoiseuilleSolution.plug_half_width`).
    """
    sheared = sheared_mask(rate)
    lower = (y < 0.5) & sheared
    upper = (y > 0.5) & sheared
    if not lower.any() or not upper.any():
        return 0.5
    return float((y[upper].min() - y[lower].max()) / 2.0)


def lambda_c_from_stress(k1: float, eps: float, mu_s: float) -> Optional[float]:
    """Λ_c implied by a uniform Couette shear stress: k1 = µs(1 + εΛ_c) (§5.3.3).

    Valid when the solution has a static layer (then k1 is the critical stress exactly).

    Parameters
    ----------
    k1 : float
        Shear stress τ/P0 (dimensionless).
    eps : float
        ε = ρgd/P0 (dimensionless).
    mu_s : float
        Static friction µs.

    Returns
    -------
    float or None
        Λ_c = (k1/µs - 1)/ε; None without gravity (ε = 0), where Λ_c is infinite.
    """
    if eps <= 0.0:
        return None
    return (k1 / mu_s - 1.0) / eps


def peak_to_mean(y: NDArray[np.float64], u: NDArray[np.float64]) -> float:
    """max u / mean u across the channel: 1.5 for the parabola, → 1 for a plug (Fig. 4.6)."""
    return float(np.max(u) / trapezoid(u, y))


def plug_fraction(y: NDArray[np.float64], u: NDArray[np.float64], within: float = 0.05) -> float:
    """Fraction of the width where u is within ``within`` of its maximum (0.22 for the parabola)."""
    return float(trapezoid((u >= (1.0 - within) * np.max(u)).astype(float), y))
