"""Plane Couette flow of a µ(I) material under gravity, semi-analytic (thesis §5.3, Annexes B, C).

Geometry: bottom plate fixed at y = 0, top plate at y = H moving at U0 under the normal stress P0,
gravity along -y. Scales H, U0, P0 give y* = y/H, u* = u/U0, P* = P/P0 and the groups (§5.3.1)

    Λ = H/d,  ε = ρ g d / P0,  α = U0 / sqrt(P0/ρs),  φ = ρ/ρs.

Hydrostatic pressure P*(y*) = 1 + εΛ(1 - y*) and I = α γ̇* / (Λ sqrt(P*)), γ̇* = du*/dy* >= 0 (5.4).
With no pressure gradient along x the shear stress is uniform (5.1, 5.10): µ(I) P* = k1, hence

    γ̇*(y*) = (Λ I0/α) sqrt(P*) (k1 - µs P*) / (µ2 P* - k1)                       (5.5)

which integrates in closed form (5.6) with the substitution s = sqrt(P*). We write u*(y*) as the
integral from 0 to y*, so the constant k2 of (5.6) is built in (u*(0) = 0) and only k1 is solved for,
from u*(1) = 1. Flow needs µs <= k1/P* < µ2 everywhere: k1 < µ2 (top, P* = 1) and
k1 >= µs (1 + εΛ) (bottom). The equality at the bottom defines the critical height Λ_c; above it
the flowing layer keeps the thickness Λ_c d and the rest is static (two-zone profile, §5.3.3).

Numerics (why the code looks the way it does):
* k1 is carried as δ = µ2 - k1 > 0 and solved in ln δ with a bracketed brentq, because u*(1)
  diverges as δ → 0 and δ may be 1e-12 or smaller; forming µ2 - k1 by subtraction would lose it.
* The closed form is rearranged into a sum of positive terms, each divided by εΛ y*
  analytically (see :func:`couette_velocity_closed_form`), so it keeps full precision at ε = 0
  (linear profile), as ε → 0, near the critical k1 and when γ̇* ≪ Λ I0/α.
* Within Λ <= Λ_c one has εΛ <= (µ2 - µs)/µs, so s stays in [1, 1.3]: no overflow anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ._special import log1p_ratio, log1p_ratio_scalar, log1pmx_x2, log1pmx_x2_scalar
from .errors import require, require_all
from .rheology import GLASS_BEADS, MuIRheology

THESIS_POWER_LAW_COEFF = 2.2
"""Coefficient of the thesis's fitted law Λ_c ≈ 2.2 sqrt(α/ε) (5.9), fitted at α = ε = 1e-2."""

ANNEX_C_LOG_INV_SQRT_EPS = (0.25, 1.75)
"""Annex C / Fig. 5.5 range of log10(ε^-1/2)."""
ANNEX_C_LOG_SQRT_ALPHA = (-1.75, -0.25)
"""Annex C / Fig. 5.5 range of log10(α^1/2)."""


# ----------------------------------------------------------------------------- groups


@dataclass(frozen=True)
class CouetteGroups:
    """Dimensionless groups of §5.3.1: Λ = H/d, ε = ρgd/P0, α = U0/sqrt(P0/ρs), φ = ρ/ρs."""

    lam: float
    eps: float
    alpha: float
    phi: float


def couette_groups(H: float, d: float, U0: float, P0: float, rho_s: float,
                   phi: float = 0.6, g: float = 9.81) -> CouetteGroups:
    """Dimensionless groups of plane Couette with gravity (§5.3.1): Λ = H/d, ε = ρ g d/P0, α = U0/sqrt(P0/ρs).

    The bulk density is ρ = φ ρs. Computed from the definitions: the thesis's quoted example
    (ρ = 1500, d = 0.5 mm, P0 = 1000 Pa, U0 = 0.1 m/s) gives ε ≈ 0.0074, α ≈ 0.158, not the
    "ε = 0.15, α = 0.007" printed in §5.3.3 (the two values are swapped).

    Parameters
    ----------
    H : float
        Gap [m].
    d : float
        Grain diameter [m].
    U0 : float
        Top plate speed [m/s].
    P0 : float
        Pressure on the top plate [Pa].
    rho_s : float
        Grain (solid) density [kg/m³].
    phi : float
        Packing fraction φ.
    g : float
        Gravity [m/s²]; 0 gives ε = 0.

    Returns
    -------
    CouetteGroups
        Λ, ε, α and φ.

    Raises
    ------
    DomainError
        For non-positive H, d, U0, P0, rho_s or φ, or a negative g.
    """
    for name, value in (("H", H), ("d", d), ("U0", U0), ("P0", P0), ("rho_s", rho_s), ("phi", phi)):
        require(value > 0, name, value, "(0, inf)")
    require(g >= 0, "g", g, "[0, inf)")
    return CouetteGroups(lam=H / d, eps=phi * rho_s * g * d / P0,
                         alpha=U0 / math.sqrt(P0 / rho_s), phi=phi)


#: Smallest α the Couette solution resolves: Λ_c ∝ α, and below ~1e-35 the root for µ2 − k1 is
#: lost in double precision (brentq stops converging); 1e-12 leaves a wide margin.
ALPHA_MIN = 1e-12


def _check_groups(eps: float, alpha: float, lam: float | None = None) -> None:
    require(math.isfinite(eps) and eps >= 0, "eps", eps, "[0, inf)")
    require(math.isfinite(alpha) and alpha >= ALPHA_MIN, "alpha", alpha, f"[{ALPHA_MIN:g}, inf)",
            "α = U0/sqrt(P0/ρs): slower plates are quasi-static, with no resolvable shear band")
    if lam is not None:
        require(math.isfinite(lam) and lam > 0, "lambda", lam, "(0, inf)", "Λ = H/d is a height")


# ----------------------------------------------------------------------------- closed forms


def couette_shear_rate(y: ArrayLike, lam: float, eps: float, alpha: float, mu2_minus_k1: float,
                       rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Single-zone shear rate γ̇*(y*) = du*/dy* (5.5) for a given δ = µ2 − k1 > 0.

    ``k1 − µs P*`` is formed as ``κ + µs εΛ y*`` with κ = k1 − µs(1 + εΛ) = µ2 − µs(1 + εΛ) − δ,
    so that it is exact near the bottom when k1 is close to its critical value µs(1 + εΛ).

    Parameters
    ----------
    y : array_like
        Height y* = y/H, in [0, 1].
    lam, eps, alpha : float
        Λ, ε, α (§5.3.1).
    mu2_minus_k1 : float
        δ = µ2 − k1 > 0.
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    ndarray
        γ̇* = (H/U0) du/dy, shaped like ``y``.
    """
    y = np.asarray(y, dtype=float)
    ms, m2, I0 = rheology.mu_s, rheology.mu_2, rheology.I0
    e = eps * lam
    pressure = 1.0 + e * (1.0 - y)
    excess = (rheology.delta_mu - ms * e - mu2_minus_k1) + ms * e * y   # k1 - µs P*
    deficit = mu2_minus_k1 + m2 * e * (1.0 - y)                          # µ2 P* - k1 > 0
    return (lam * I0 / alpha) * np.sqrt(pressure) * excess / deficit


def couette_velocity_closed_form(y: ArrayLike, lam: float, eps: float, alpha: float,
                                 mu2_minus_k1: float,
                                 rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Single-zone velocity u*(y*) = ∫_0^y* γ̇* (5.6, re-derived), for a given δ = µ2 − k1 > 0.

    With p = P*, s = sqrt(p), a = sqrt(k1/µ2), s_b = sqrt(1 + εΛ) and c = Λ I0/α,
    u*(y*) = (c/εΛ) ∫_{P*(y*)}^{1+εΛ} sqrt(p)(k1 − µs p)/(µ2 p − k1) dp. Splitting
    k1 − µs p = κ + µs (1 + εΛ − p), κ = k1 − µs(1 + εΛ) ≥ 0, gives two positive integrals,
    u*(y*) = c y* (κ J0 + µs J1), with B = 1/(s_b + s), r = 2aB/((s_b + a)(s − a)), x = εΛ y* r:

        J0 = (2/µ2) (B + (a/2) r log(1+x)/x)
        J1 = (2/µ2) εΛ y* [B²(2s_b + s)/3 + a² B²/(s − a) + (a/2) Q r² (log(1+x) − x)/x²],

    Q = s_b² − a². Every term is positive or bounded by a factor 2, so the result is accurate to
    a few ulps for any ε ≥ 0 (ε = 0 gives the linear profile), any δ > 0 and εΛ → 0. This is
    the thesis's (5.6) (its log term is ln((s−a)/(s+a)), its constant k2 makes u*(0) = 0)
    rearranged; the extracted (5.6) is only legible up to signs.

    Parameters
    ----------
    y, lam, eps, alpha, mu2_minus_k1, rheology
        As for :func:`couette_shear_rate`.

    Returns
    -------
    ndarray
        u* = u/U0 from 0 at the bottom, shaped like ``y``.
    """
    y = np.asarray(y, dtype=float)
    ms, m2, I0 = rheology.mu_s, rheology.mu_2, rheology.I0
    delta = mu2_minus_k1
    k1 = m2 - delta
    e = eps * lam
    kappa = (rheology.delta_mu - ms * e) - delta
    s_b = math.sqrt(1.0 + e)
    s = np.sqrt(1.0 + e * (1.0 - y))
    a = math.sqrt(k1 / m2)
    B = 1.0 / (s_b + s)
    s_minus_a = (delta + m2 * e * (1.0 - y)) / (m2 * (s + a))   # (µ2 P* - k1)/(µ2 (s + a))
    r = 2.0 * a * B / ((s_b + a) * s_minus_a)
    x = e * y * r
    q = (delta + m2 * e) / m2                                    # s_b² - a²
    j0 = (2.0 / m2) * (B + 0.5 * a * r * log1p_ratio(x))
    j1 = (2.0 / m2) * e * y * (B * B * (2.0 * s_b + s) / 3.0 + a * a * B * B / s_minus_a
                               + 0.5 * a * q * r * r * log1pmx_x2(x))
    return (lam * I0 / alpha) * y * (kappa * j0 + ms * j1)


def _top_bracket(e: float, delta: float, rheology: MuIRheology) -> float:
    """u*(1) / (Λ I0/α) = κ J0 + µs J1 of :func:`couette_velocity_closed_form` at y* = 1 (s = 1).

    Scalar ``math`` copy of that expression for the root finders, which call it ~10⁴ times for
    the 30 × 30 map; the tests check that both agree.
    """
    ms, m2 = rheology.mu_s, rheology.mu_2
    a = math.sqrt((m2 - delta) / m2)
    kappa = (rheology.delta_mu - ms * e) - delta
    s_b = math.sqrt(1.0 + e)
    B = 1.0 / (s_b + 1.0)
    s_minus_a = delta / (m2 * (1.0 + a))
    r = 2.0 * a * B / ((s_b + a) * s_minus_a)
    x = e * r
    q = (delta + m2 * e) / m2
    j0 = (2.0 / m2) * (B + 0.5 * a * r * log1p_ratio_scalar(x))
    j1 = (2.0 / m2) * e * (B * B * (2.0 * s_b + 1.0) / 3.0 + a * a * B * B / s_minus_a
                           + 0.5 * a * q * r * r * log1pmx_x2_scalar(x))
    return kappa * j0 + ms * j1


# ----------------------------------------------------------------------------- Λ_c


def critical_lambda(eps: float, alpha: float, rheology: MuIRheology = GLASS_BEADS) -> float:
    """Critical height Λ_c(ε, α): the Λ at which γ̇*(0) = 0, i.e. k1 = µs(1 + εΛ) (§5.3.3).

    Solved in e = εΛ: u*(1) = 1 with k1 = µs(1 + e) reads e · T(e) = εα/I0, where T is the
    bracket of (5.6) at y* = 1; so εΛ_c depends on the product εα only, and for εα → 0
    Λ_c → sqrt(2(µ2 − µs)/(µs I0)) sqrt(α/ε) ≈ 2.216 sqrt(α/ε) (see :func:`lambda_c_small_eps_alpha`).
    e lies in (0, (µ2 − µs)/µs); the upper end of the bracket is approached through
    δ = (µ2 − µs) 2^−k so that the divergence of u*(1) there is met without cancellation.

    Parameters
    ----------
    eps : float
        ε ≥ 0.
    alpha : float
        α > 0.
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    float
        Λ_c; ``inf`` at ε = 0 (no gravity: the whole gap always shears).

    Raises
    ------
    DomainError
        For a negative ε or a non-positive α.
    """
    _check_groups(eps, alpha)
    if eps == 0.0:
        return math.inf
    ms, I0, dmu = rheology.mu_s, rheology.I0, rheology.delta_mu
    e_max = dmu / ms
    target = eps * alpha / I0

    def residual(e: float) -> float:
        return e * _top_bracket(e, dmu - ms * e, rheology) - target

    for k in (2, 8, 20, 36, 52):
        e_hi = e_max * (1.0 - 2.0**-k)
        if residual(e_hi) > 0:
            break
    else:   # root within 2^-52 of e_max: Λ_c equals its upper bound to double precision
        return e_max / eps
    guess = min(math.sqrt(2.0 * dmu * target / ms), e_hi)
    e_c = brentq(residual, 0.0, e_hi, xtol=1e-16 * guess, rtol=4 * np.finfo(float).eps)
    return e_c / eps


def lambda_c_small_eps_alpha(rheology: MuIRheology = GLASS_BEADS) -> float:
    """Exact limit of Λ_c/sqrt(α/ε) as εα → 0: sqrt(2(µ2 − µs)/(µs I0)) (≈ 2.216 for glass beads).

    Expanding (5.6) at k1 = µs(1 + e) for e → 0 gives u*(1) = (Λ I0/α) µs e/(2(µ2 − µs)) + O(e²);
    this is the thesis's 2.2 (5.9). The simplified model (5.15) lacks the factor sqrt(2) because it
    assumes a linear profile, whereas at Λ_c the shear rate grows linearly from 0 at the bottom.

    Parameters
    ----------
    rheology : MuIRheology
        µs, µ2 and I0 of the grains (glass beads by default).

    Returns
    -------
    float
        The coefficient of sqrt(α/ε).
    """
    return math.sqrt(2.0 * rheology.delta_mu / (rheology.mu_s * rheology.I0))


def lambda_c_power_law(eps: ArrayLike, alpha: ArrayLike,
                       coeff: float = THESIS_POWER_LAW_COEFF) -> NDArray[np.float64]:
    """The thesis's approximate law Λ_c ≈ 2.2 sqrt(α/ε) (5.9).

    Parameters
    ----------
    eps, alpha : array_like
        ε > 0 and α > 0 (broadcast together).
    coeff : float
        The coefficient (the thesis's 2.2 by default).

    Returns
    -------
    ndarray
        Λ_c by the law.
    """
    return coeff * np.sqrt(np.asarray(alpha, dtype=float) / np.asarray(eps, dtype=float))


def lambda_c_simplified(eps: ArrayLike, alpha: ArrayLike,
                        rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Positive root of the simplified model (5.14): Λ² + (α/I0) Λ − (µ2−µs)/(I0 µs) · α/ε = 0.

    Written as 2q/(b + sqrt(b² + 4q)) (b = α/I0, q = the constant term) to avoid the
    cancellation of the textbook form when b² ≫ q.

    Parameters
    ----------
    eps, alpha : array_like
        ε > 0 and α > 0 (broadcast together).
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    ndarray
        Λ_c of the simplified model.
    """
    eps = np.asarray(eps, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    b = alpha / rheology.I0
    q = rheology.delta_mu / (rheology.I0 * rheology.mu_s) * alpha / eps
    return 2.0 * q / (b + np.sqrt(b * b + 4.0 * q))


def lambda_c_simplified_asymptote(eps: ArrayLike, alpha: ArrayLike,
                                  rheology: MuIRheology = GLASS_BEADS) -> NDArray[np.float64]:
    """Asymptote (5.15) of the simplified model: sqrt((µ2−µs)/(µs I0)) sqrt(α/ε) ≈ 1.57 sqrt(α/ε).

    Valid for αε ≪ 4 I0 (µ2−µs)/µs.

    Parameters
    ----------
    eps, alpha, rheology
        As for :func:`lambda_c_simplified`.

    Returns
    -------
    ndarray
        The asymptote's Λ_c.
    """
    coeff = math.sqrt(rheology.delta_mu / (rheology.mu_s * rheology.I0))
    return lambda_c_power_law(eps, alpha, coeff)


@dataclass(frozen=True)
class LambdaCMap:
    """Λ_c on the Annex C grid (Fig. 5.5) and the error of the approximate law (5.9).

    Arrays are indexed [i_alpha, i_eps]; ``log_inv_sqrt_eps`` = log10(ε^-1/2) (x axis) and
    ``log_sqrt_alpha`` = log10(α^1/2) (y axis) are the 1-D grid axes.
    """

    log_inv_sqrt_eps: NDArray[np.float64]
    log_sqrt_alpha: NDArray[np.float64]
    eps: NDArray[np.float64]
    alpha: NDArray[np.float64]
    lambda_c: NDArray[np.float64]
    power_law: NDArray[np.float64]

    @property
    def relative_error(self) -> NDArray[np.float64]:
        """(2.2 sqrt(α/ε) - Λ_c)/Λ_c on the grid."""
        return (self.power_law - self.lambda_c) / self.lambda_c

    @property
    def physical(self) -> NDArray[np.bool_]:
        """Λ_c > 1, i.e. a critical height above one grain (the thesis's validity constraint)."""
        return self.lambda_c > 1.0

    def valid(self, tolerance: float = 0.05) -> NDArray[np.bool_]:
        """Where the law (5.9) is within ``tolerance`` of Λ_c and Λ_c > 1 (Fig. 5.5).

        Parameters
        ----------
        tolerance : float
            Largest relative error of the law.

        Returns
        -------
        ndarray of bool
            On the grid.
        """
        return (np.abs(self.relative_error) <= tolerance) & self.physical


def critical_lambda_map(n: int = 30,
                        log_inv_sqrt_eps: tuple[float, float] = ANNEX_C_LOG_INV_SQRT_EPS,
                        log_sqrt_alpha: tuple[float, float] = ANNEX_C_LOG_SQRT_ALPHA,
                        rheology: MuIRheology = GLASS_BEADS) -> LambdaCMap:
    """Λ_c on an n × n grid in (log10 ε^−1/2, log10 α^1/2), as in Annex C (Fig. 5.5).

    Parameters
    ----------
    n : int
        Points per axis (30 in the thesis).
    log_inv_sqrt_eps, log_sqrt_alpha : (float, float)
        Ranges of log10 ε^−1/2 and log10 α^1/2 (Annex C's by default).
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    LambdaCMap
        The grid, Λ_c on it and the law (5.9)'s relative error.
    """
    require(n >= 2, "n", n, "[2, inf)")
    x = np.linspace(*log_inv_sqrt_eps, n)
    y = np.linspace(*log_sqrt_alpha, n)
    eps = np.broadcast_to(10.0 ** (-2.0 * x), (n, n))
    alpha = np.broadcast_to((10.0 ** (2.0 * y))[:, None], (n, n))
    lam_c = np.array([critical_lambda(float(e), float(a), rheology)
                      for e, a in zip(eps.ravel(), alpha.ravel())]).reshape(n, n)
    return LambdaCMap(x, y, np.array(eps), np.array(alpha), lam_c, lambda_c_power_law(eps, alpha))


# ----------------------------------------------------------------------------- full solution


@dataclass(frozen=True)
class CouetteSolution:
    """Steady plane Couette solution for given (Λ, ε, α); build it with :func:`solve_couette`.

    ``mu2_minus_k1`` = µ2 - k1 is the precise unknown; ``k1`` is the uniform shear stress τ/P0.
    For Λ > Λ_c the profile has two zones: static below ``static_height`` (in units of H) and,
    above, the Λ_c profile stretched over the flowing thickness Λ_c/Λ (§5.3.3, Annex B).
    """

    lam: float
    eps: float
    alpha: float
    mu2_minus_k1: float
    lambda_c: float
    rheology: MuIRheology = GLASS_BEADS

    @property
    def k1(self) -> float:
        """Uniform dimensionless shear stress k1 = µ(I) P* = τ/P0."""
        return self.rheology.mu_2 - self.mu2_minus_k1

    @property
    def two_zone(self) -> bool:
        """True when Λ > Λ_c: a static layer sits on the bottom plate."""
        return self.lam > self.lambda_c

    @property
    def static_height(self) -> float:
        """Thickness of the static layer, y*_s = 1 - Λ_c/Λ (units of H; 0 if Λ <= Λ_c)."""
        return max(0.0, 1.0 - self.lambda_c / self.lam)

    @property
    def _flowing_lam(self) -> float:
        return min(self.lam, self.lambda_c)

    def _local(self, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Coordinate in the flowing layer, 1 - (1 - y*) Λ/Λ_flow, and the mask of flowing points."""
        y = np.asarray(y, dtype=float)
        require_all((y >= 0) & (y <= 1), "y", y, "[0, 1]")
        local = 1.0 - (1.0 - y) * (self.lam / self._flowing_lam)
        flowing = local >= 0.0
        return np.where(flowing, local, 0.0), flowing

    def velocity(self, y: ArrayLike) -> NDArray[np.float64]:
        """u*(y*) = u/U0, zero in the static layer.

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Couette velocity is evaluated.

        Returns
        -------
        ndarray
            u*, shaped like ``y``.
        """
        local, flowing = self._local(y)
        u = couette_velocity_closed_form(local, self._flowing_lam, self.eps, self.alpha,
                                         self.mu2_minus_k1, self.rheology)
        return np.where(flowing, u, 0.0)

    def shear_rate(self, y: ArrayLike) -> NDArray[np.float64]:
        """γ̇*(y*) = du*/dy* (5.5), zero in the static layer.

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Couette shear rate is evaluated.

        Returns
        -------
        ndarray
            γ̇* = (H/U0) du/dy, shaped like ``y``.
        """
        local, flowing = self._local(y)
        rate = couette_shear_rate(local, self._flowing_lam, self.eps, self.alpha,
                                  self.mu2_minus_k1, self.rheology)
        return np.where(flowing, rate * (self.lam / self._flowing_lam), 0.0)

    def pressure(self, y: ArrayLike) -> NDArray[np.float64]:
        """P*(y*) = P/P0 = 1 + εΛ(1 − y*) (hydrostatic, §5.3.1).

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Couette pressure is evaluated.

        Returns
        -------
        ndarray
            P* ≥ 1, shaped like ``y``.
        """
        return 1.0 + self.eps * self.lam * (1.0 - np.asarray(y, dtype=float))

    def inertial_number(self, y: ArrayLike) -> NDArray[np.float64]:
        """I(y*) = α γ̇*/(Λ sqrt(P*)) (4.2); zero in the static layer.

        Parameters
        ----------
        y : array_like
            Heights y* = y/H in [0, 1] at which the Couette inertial number is evaluated.

        Returns
        -------
        ndarray
            I ≥ 0, shaped like ``y``.
        """
        return self.alpha * self.shear_rate(y) / (self.lam * np.sqrt(self.pressure(y)))


def _solve_mu2_minus_k1(lam: float, eps: float, alpha: float, rheology: MuIRheology) -> float:
    """δ = µ2 - k1 from u*(1) = 1 for Λ < Λ_c, by brentq in ln δ.

    u*(1) increases monotonically with k1 (∂γ̇*/∂k1 ∝ (µ2-µs)P* > 0) from its value at the
    critical k1 = µs(1 + εΛ) (<= 1 for Λ <= Λ_c) to +∞ as δ → 0, so the root is unique. The
    bracket's lower end starts at the ε = 0 solution δ0 = c(µ2-µs)/(1+c) and is pushed down
    by growing factors until u*(1) > 1 (the divergence is only logarithmic for ε > 0).
    """
    c = lam * rheology.I0 / alpha
    e = eps * lam
    delta_crit = rheology.delta_mu - rheology.mu_s * e
    if eps == 0.0:   # linear profile: γ̇* = c (k1 - µs)/δ = 1 in closed form
        return c * rheology.delta_mu / (1.0 + c)

    def residual(log_delta: float) -> float:
        return c * _top_bracket(e, math.exp(log_delta), rheology) - 1.0

    t_hi = math.log(delta_crit)
    if residual(t_hi) >= 0.0:   # Λ equals Λ_c to rounding
        return delta_crit
    t_lo = min(t_hi, math.log(c * rheology.delta_mu / (1.0 + c))) - 1.0
    step = 2.0
    while residual(t_lo) < 0.0:
        require(t_lo > math.log(1e-300), "lambda", lam, "a range where k1 is representable",
                "µ2 - k1 would underflow")
        t_lo, step = t_lo - step, 2.0 * step
    return math.exp(brentq(residual, t_lo, t_hi, xtol=1e-14, rtol=4 * np.finfo(float).eps))


def solve_couette(lam: float, eps: float, alpha: float,
                  rheology: MuIRheology = GLASS_BEADS) -> CouetteSolution:
    """Solve plane Couette with gravity (§5.3): k1 from the boundary conditions, Λ_c, and the single- or
    two-zone profile (Annex B).

    Parameters
    ----------
    lam : float
        Λ = H/d > 0.
    eps : float
        ε = ρ g d/P0 ≥ 0.
    alpha : float
        α = U0/sqrt(P0/ρs) > 0.
    rheology : MuIRheology
        µ(I) parameters (glass beads by default).

    Returns
    -------
    CouetteSolution
        k1, Λ_c, and u*(y*), γ̇*(y*), P*(y*), I(y*) as methods.

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    _check_groups(eps, alpha, lam)
    lam_c = critical_lambda(eps, alpha, rheology)
    if lam >= lam_c:   # the flowing layer is the critical one: k1 = µs(1 + εΛ_c) exactly
        delta = rheology.delta_mu - rheology.mu_s * eps * lam_c
    else:
        delta = _solve_mu2_minus_k1(lam, eps, alpha, rheology)
    return CouetteSolution(lam=lam, eps=eps, alpha=alpha, mu2_minus_k1=delta, lambda_c=lam_c,
                           rheology=rheology)
