"""Plane Poiseuille flow of a µ(I) material without gravity, semi-analytic (thesis §5.4, Annex D).

Fixed plates at y = 0 and y = H, pressure gradient K = dP/dx < 0, mean pressure P0, g = 0.
Scales H, sqrt(-K H/ρs), P0 give y* = y/H, u* = u/sqrt(-K H/ρs), P* = 1 and the groups

    Λ = H/d,  β = sqrt(-K H / P0),  I = β γ̇*/Λ.

The x-momentum balance (5.1) is dτ*/dy* = K H/P0 = -β² (τ* = τ/P0). Two variants are offered:

``thesis`` (5.16-5.21): on the lower half the friction is µ(I) = k1 - β² y* and the thesis imposes
    γ̇*(1/2) = 0, i.e. µ(1/2) = µs, so k1 = µs + β²/2. The mirror image is taken above the centre
    line. This makes the shear stress jump from +µs P0 to -µs P0 across y* = 1/2: it is **not** a
    solution of the momentum balance (the jump is a line force). It is kept because the thesis's
    Figs 5.7, 5.8, its asymptote β → sqrt(2(µ2 - µs)) and its small-β analysis rest on it.

``consistent``: symmetry forces τ* = β²(1/2 - y*), antisymmetric, zero on the centre line. Grains
    shear only where |τ*| > µs: a rigid central plug |y* - 1/2| < µs/β², and flow at all only for
    sqrt(2µs) < β (wall stress above the yield value); a steady state needs β < sqrt(2µ2)
    (µ < µ2 at the walls). A regularised solver converges to this variant.

Both share one closed form: on the lower shearing layer 0 <= y* <= y_c the friction is
µ = µs + β²(y_c - y*) with y_c = 1/2 (thesis) or 1/2 - µs/β² (consistent), so with
c = µ2 - µs - β² y_c > 0 (the distance to µ2 at the wall)

    γ̇* = (Λ I0/β) β² (y_c - y*)/(c + β² y*),                                          (5.17)
    u*(y*) = (Λ I0/β³) [(µ2 - µs) ln(1 + β² y*/c) - β² y*]                           (5.19 re-derived)

(the extracted 5.19 has sign errors). With x = β² y*/c and X = β² y_c/c it reads
u* = (Λ I0 c/β³) [(1 + X) ln(1 + x) - x], evaluated for x < 1 through (ln(1+x) - x)/x²
(:func:`log1pmx_x2`), so that it has no cancellation as β → 0 nor as β → the thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._special import log1pmx_x2
from .errors import require, require_all
from .rheology import GLASS_BEADS, MuIRheology

Variant = Literal["thesis", "consistent"]
VARIANTS: tuple[Variant, ...] = ("thesis", "consistent")


@dataclass(frozen=True)
class PoiseuilleGroups:
    """Dimensionless groups of §5.4.1: Λ = H/d, β = sqrt(-K H/P0), φ = ρ/ρs."""

    lam: float
    beta: float
    phi: float


def poiseuille_groups(H: float, d: float, K: float, P0: float, phi: float = 0.6) -> PoiseuilleGroups:
    """Dimensionless groups of plane Poiseuille (§5.4.1): Λ = H/d and β = sqrt(−K H/P0).

    The thesis's example (H = 0.1 m, d = 0.5 mm, P0 = 100 Pa, K = −100 Pa/m) gives Λ = 200 and
    β = 0.316 (the thesis prints Λ = 20).

    Parameters
    ----------
    H, d : float
        Channel height and grain diameter [m].
    K : float
        Pressure gradient dp/dx < 0 [Pa/m].
    P0 : float
        Pressure [Pa].
    phi : float
        Packing fraction φ.

    Returns
    -------
    PoiseuilleGroups
        Λ, β and φ.

    Raises
    ------
    DomainError
        For non-positive H, d, P0 or φ, or a non-negative K.
    """
    for name, value in (("H", H), ("d", d), ("P0", P0), ("phi", phi)):
        require(value > 0, name, value, "(0, inf)")
    require(K < 0, "K", K, "(-inf, 0)", "the flow is driven by a pressure drop along x")
    return PoiseuilleGroups(lam=H / d, beta=math.sqrt(-K * H / P0), phi=phi)


def beta_asymptote_thesis(rheology: MuIRheology = GLASS_BEADS) -> float:
    """β at which the thesis variant's Umax diverges: sqrt(2(µ2 − µs)) ≈ 0.7233 (Fig. 5.8).

    Parameters
    ----------
    rheology : MuIRheology
        µs and µ2 of the grains (I0 plays no part).

    Returns
    -------
    float
        The asymptote.
    """
    return math.sqrt(2.0 * rheology.delta_mu)


def beta_range_consistent(rheology: MuIRheology = GLASS_BEADS) -> tuple[float, float]:
    """The β interval in which the consistent variant flows: (sqrt(2µs), sqrt(2µ2)) ≈ (0.874, 1.134).

    Parameters
    ----------
    rheology : MuIRheology
        The µs and µ2 that bound the interval.

    Returns
    -------
    (float, float)
        Below the first the whole gap is rigid; at the second the wall stress reaches µ2 P0.
    """
    return math.sqrt(2.0 * rheology.mu_s), math.sqrt(2.0 * rheology.mu_2)


def _check(beta: float, lam: float, variant: str, rheology: MuIRheology) -> None:
    require(variant in VARIANTS, "variant", variant, "{'thesis', 'consistent'}")
    require(math.isfinite(lam) and lam > 0, "lambda", lam, "(0, inf)", "Λ = H/d is a height")
    if variant == "thesis":
        top = beta_asymptote_thesis(rheology)
        require(0 < beta < top, "beta", beta, f"(0, {top:.6g})",
                "the thesis variant's Umax diverges at sqrt(2 (mu_2 - mu_s))")
    else:
        top = beta_range_consistent(rheology)[1]
        require(0 < beta < top, "beta", beta, f"(0, {top:.6g})",
                "no steady flow once the wall stress reaches mu_2 P0 (beta >= sqrt(2 mu_2))")


def _yield_position(beta: float, variant: str, rheology: MuIRheology) -> float:
    """y_c: where the shearing layer meets µ = µs (1/2 for the thesis, 1/2 - µs/β² consistent)."""
    return 0.5 if variant == "thesis" else max(0.0, 0.5 - rheology.mu_s / beta**2)


def _wall_gap(beta: float, variant: str, rheology: MuIRheology) -> float:
    """c = µ2 - µ(wall) > 0, formed without cancelling large terms."""
    if variant == "thesis":
        return rheology.delta_mu - beta**2 / 2.0
    return rheology.mu_2 - beta**2 / 2.0


@dataclass(frozen=True)
class PoiseuilleSolution:
    """Steady plane Poiseuille solution for (β, Λ) in one variant; build it with :func:`solve_poiseuille`."""

    beta: float
    lam: float
    variant: Variant
    rheology: MuIRheology = GLASS_BEADS

    @property
    def yield_position(self) -> float:
        """y*_c: lower edge of the plug (consistent) or centre line (thesis), units of H."""
        return _yield_position(self.beta, self.variant, self.rheology)

    @property
    def plug_half_width(self) -> float:
        """Half-width of the rigid central plug, min(µs/β², 1/2) (units of H; 0 in the thesis variant)."""
        return 0.5 - self.yield_position

    @property
    def flows(self) -> bool:
        """False when the whole gap is rigid (consistent variant with β <= sqrt(2µs))."""
        return self.yield_position > 0.0

    @property
    def u_max(self) -> float:
        """u*(1/2) = Umax / sqrt(-K H/ρs)."""
        return float(self.velocity(0.5))

    def _lower(self, y: ArrayLike) -> NDArray[np.float64]:
        """Distance to the nearer wall, y* folded onto [0, 1/2] (both variants are symmetric)."""
        y = np.asarray(y, dtype=float)
        require_all((y >= 0) & (y <= 1), "y", y, "[0, 1]")
        return np.minimum(y, 1.0 - y)

    def velocity(self, y: ArrayLike) -> NDArray[np.float64]:
        """u*(y*) = u/sqrt(−K H/ρs) (5.19 re-derived; constant across the plug).

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Poiseuille velocity is evaluated.

        Returns
        -------
        ndarray
            u*, zero at both walls, shaped like ``y``.
        """
        yc = self.yield_position
        if yc == 0.0:
            return np.zeros_like(np.asarray(y, dtype=float))
        eta = np.minimum(self._lower(y), yc)
        b2, c = self.beta**2, _wall_gap(self.beta, self.variant, self.rheology)
        x = b2 * eta / c
        X = b2 * yc / c                                        # (µ2 - µs)/c = 1 + X
        # g = (1+X) ln(1+x) - x: the log1pmx form for x < 1 (where ln(1+x) ≈ x would cancel),
        # the direct form above (where (1+X) x² h(x) and X x would cancel when x ≈ X ≫ 1)
        xs = np.minimum(x, 1.0)
        g = np.where(x < 1.0, (1.0 + X) * xs * xs * log1pmx_x2(xs) + X * xs,
                     (1.0 + X) * np.log1p(x) - x)
        return (self.lam * self.rheology.I0 * c / self.beta**3) * g

    def shear_rate(self, y: ArrayLike) -> NDArray[np.float64]:
        """du*/dy* (5.17): positive on the lower half, negative on the upper, zero in the plug.

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Poiseuille shear rate is evaluated.

        Returns
        -------
        ndarray
            du*/dy*, shaped like ``y``.
        """
        y = np.asarray(y, dtype=float)
        eta = self._lower(y)
        yc = self.yield_position
        b2, c = self.beta**2, _wall_gap(self.beta, self.variant, self.rheology)
        excess = b2 * np.maximum(yc - eta, 0.0)                 # µ - µs, zero in the plug
        magnitude = (self.lam * self.rheology.I0 / self.beta) * excess / (c + b2 * eta)
        return np.where(y <= 0.5, magnitude, -magnitude)

    def shear_stress(self, y: ArrayLike) -> NDArray[np.float64]:
        """τ*(y*) = τ/P0 implied by the variant: β²(1/2 − y*) (consistent) or ±(µs + β²|1/2 − y*|)
        (thesis, with its jump of 2µs at the centre line).

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Poiseuille shear stress is evaluated.

        Returns
        -------
        ndarray
            τ*, shaped like ``y``.
        """
        y = np.asarray(y, dtype=float)
        linear = self.beta**2 * (0.5 - y)
        if self.variant == "consistent":
            return linear
        return np.sign(linear) * (self.rheology.mu_s + np.abs(linear))


def solve_poiseuille(beta: float, lam: float, variant: Variant = "consistent",
                     rheology: MuIRheology = GLASS_BEADS) -> PoiseuilleSolution:
    """Plane Poiseuille without gravity (§5.4), in the ``thesis`` (5.16–5.21) or ``consistent`` variant.

    Parameters
    ----------
    beta : float
        β = sqrt(−K H/P0): in (0, sqrt(2(µ2−µs))) for ``thesis``, (0, sqrt(2µ2)) for ``consistent``
        (no flow below sqrt(2µs)).
    lam : float
        Λ = H/d > 0.
    variant : {"consistent", "thesis"}
        The consistent solution of the momentum balance, or the thesis's (which has a stress jump at
        the centre line; docs/physics.md §4.2).
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    PoiseuilleSolution
        Umax, plug half-width, and u*(y*), γ̇*(y*), τ*(y*) as methods.

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    _check(beta, lam, variant, rheology)
    return PoiseuilleSolution(beta=beta, lam=lam, variant=variant, rheology=rheology)


def umax_small_beta(beta: ArrayLike, lam: float, rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Small-β limit of the thesis variant, Umax* ≈ β Λ I0/(8(µ2 − µs)) (5.21).

    It is also the Newtonian Umax* for the viscosity η_newton of (5.28) (Fig. 5.8's straight line).

    Parameters
    ----------
    beta : array_like
        β > 0.
    lam : float
        Λ > 0.
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    ndarray
        Umax* = Umax/sqrt(−K H/ρs), shaped like ``beta``.
    """
    return np.asarray(beta, dtype=float) * lam * rheology.I0 / (8.0 * rheology.delta_mu)


def velocity_small_beta(y: ArrayLike, beta: float, lam: float,
                        rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Small-β parabola of the thesis variant, u* ≈ β Λ I0 (y* − y*²)/(2(µ2 − µs)) (5.20).

    Parameters
    ----------
    y : array_like
        Heights y* = y/H in [0, 1].
    beta, lam, rheology
        As for :func:`umax_small_beta`.

    Returns
    -------
    ndarray
        u*, shaped like ``y``.
    """
    y = np.asarray(y, dtype=float)
    return beta * lam * rheology.I0 * (y - y * y) / (2.0 * rheology.delta_mu)


def newtonian_viscosity(d: float, P0: float, rho_s: float, rheology: MuIRheology = GLASS_BEADS) -> float:
    """η_newton = d sqrt(P0 ρs)(µ2 − µs)/I0 (5.28): the Newtonian fluid the thesis variant tends to as β → 0.

    Parameters
    ----------
    d : float
        Grain diameter [m].
    P0 : float
        Pressure [Pa].
    rho_s : float
        Grain density [kg/m³].
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    float
        η_newton [Pa s].
    """
    for name, value in (("d", d), ("P0", P0), ("rho_s", rho_s)):
        require(value > 0, name, value, "(0, inf)")
    return d * math.sqrt(P0 * rho_s) * rheology.delta_mu / rheology.I0
