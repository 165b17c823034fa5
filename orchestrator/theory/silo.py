"""Silo laws of chapter 3: Janssen (§3.2.1), Beverloo (§3.2.2), kinematic model (§3.4), and fits.

Units are SI throughout: lengths in m, densities in kg/m³, g in m/s², flow rates Q in grains/s
(unless a function says otherwise), velocities in m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import curve_fit

from .errors import require, require_all

G = 9.81
"""Standard gravity used by the thesis [m/s²]."""

BEVERLOO_C = 0.58
"""Beverloo's discharge coefficient C for spheres, the literature's value (Nedderman 1992) [-]."""
BEVERLOO_K = 1.4
"""Beverloo's empty-annulus coefficient k for spheres, the literature's value [-]."""


# ----------------------------------------------------------------------------- fit result


@dataclass(frozen=True)
class FitResult:
    """Least-squares fit: best parameters, 1-σ standard errors and covariance (order of ``names``).

    ``chi2_reduced`` is Σ(r/σ)²/(n - p) (σ = 1 without weights); with ``absolute_sigma`` False the
    covariance is scaled by it, as scipy's curve_fit does, so stderr reflects the scatter.
    """

    names: tuple[str, ...]
    values: NDArray[np.float64]
    covariance: NDArray[np.float64]
    n_points: int
    chi2_reduced: float
    absolute_sigma: bool = False

    @property
    def params(self) -> dict[str, float]:
        """Best-fit parameters by name."""
        return {n: float(v) for n, v in zip(self.names, self.values)}

    @property
    def stderr(self) -> dict[str, float]:
        """1-σ standard errors sqrt(diag(covariance)) by name."""
        return {n: float(math.sqrt(c)) if c >= 0 else math.nan
                for n, c in zip(self.names, np.diag(self.covariance))}

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary of the fit.

        Returns
        -------
        dict
            Plain floats and lists: ``params`` and ``stderr`` by name, ``covariance``, ``n_points``,
            ``chi2_reduced`` and ``absolute_sigma``.
        """
        return {"params": self.params, "stderr": self.stderr,
                "covariance": self.covariance.tolist(), "n_points": self.n_points,
                "chi2_reduced": self.chi2_reduced, "absolute_sigma": self.absolute_sigma}


def _fit(model: Callable[..., NDArray[np.float64]], x: ArrayLike, y: ArrayLike,
         names: Sequence[str], p0: Sequence[float], sigma: ArrayLike | None,
         bounds: tuple[Sequence[float], Sequence[float]] | None = None) -> FitResult:
    """curve_fit wrapper returning a :class:`FitResult`; sigma given ⇒ absolute_sigma=True."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    require(x.shape == y.shape, "len(y)", y.shape, f"the shape of x {x.shape}")
    require(x.size > len(names), "n_points", x.size, f"[{len(names) + 1}, inf)",
            f"fitting {len(names)} parameters needs more points")
    absolute = sigma is not None
    s = None if sigma is None else np.broadcast_to(np.asarray(sigma, dtype=float), y.shape)
    if s is not None:
        require_all(s > 0, "sigma", s, "(0, inf)")
    popt, pcov = curve_fit(model, x, y, p0=p0, sigma=s, absolute_sigma=absolute,
                           bounds=bounds if bounds is not None else (-np.inf, np.inf))
    resid = (y - model(x, *popt)) / (1.0 if s is None else s)
    chi2 = float(np.sum(resid**2) / (x.size - len(names)))
    return FitResult(tuple(names), np.asarray(popt), np.asarray(pcov), int(x.size), chi2, absolute)


# ----------------------------------------------------------------------------- Janssen


def janssen_length(radius: float, K: float, mu_w: float) -> float:
    """Janssen's saturation length λ = R/(2 K µw) (3.4).

    For a non-circular section use :func:`equivalent_radius` (R = 2A/Π), since the wall force per
    volume is K µw σ Π/A.

    Parameters
    ----------
    radius : float
        Silo (equivalent) radius R [m].
    K : float
        Janssen coefficient, horizontal/vertical stress ratio.
    mu_w : float
        Wall friction coefficient µw.

    Returns
    -------
    float
        λ [m].

    Raises
    ------
    DomainError
        For a non-positive argument.
    """
    for name, value in (("radius", radius), ("K", K), ("mu_w", mu_w)):
        require(value > 0, name, value, "(0, inf)")
    return radius / (2.0 * K * mu_w)


def equivalent_radius(area: float, perimeter: float) -> float:
    """R = 2A/Π: the radius for which a section of area A and perimeter Π obeys (3.1–3.4).

    A circle gives back its radius; a 25d × 25d box gives 12.5 d.

    Parameters
    ----------
    area : float
        Cross-section A [m²].
    perimeter : float
        Perimeter Π [m] (of the walls that carry friction).

    Returns
    -------
    float
        R [m].

    Raises
    ------
    DomainError
        For a non-positive area or perimeter.
    """
    require(area > 0, "area", area, "(0, inf)")
    require(perimeter > 0, "perimeter", perimeter, "(0, inf)")
    return 2.0 * area / perimeter


def janssen_stress(z: ArrayLike, h: float, rho: float, radius: float, K: float, mu_w: float,
                   g: float = G) -> NDArray[np.float64]:
    """Vertical stress σzz(z) = ρ g λ (1 − exp(−(h − z)/λ)) (3.3), λ = R/(2Kµw); zero above the surface.

    Parameters
    ----------
    z : array_like
        Height above the bottom [m].
    h : float
        Fill height [m].
    rho : float
        Bulk density [kg/m³].
    radius : float
        Equivalent radius R [m].
    K : float
        Janssen coefficient.
    mu_w : float
        Wall friction.
    g : float
        Gravity [m/s²].

    Returns
    -------
    ndarray
        σzz [Pa], shaped like ``z``.

    Raises
    ------
    DomainError
        For a non-positive R, K or µw.
    """
    lam = janssen_length(radius, K, mu_w)
    depth = np.maximum(h - np.asarray(z, dtype=float), 0.0)
    return rho * g * lam * -np.expm1(-depth / lam)


def janssen_apparent_mass(mass: ArrayLike, rho: float, area: float, radius: float, K: float,
                          mu_w: float) -> NDArray[np.float64]:
    """Apparent mass weighed by the bottom, M_app = M_sat (1 − exp(−M/M_sat)), M_sat = ρ A λ.

    Janssen's classical experiment: ``mass`` is the poured mass M = ρ A h.

    Parameters
    ----------
    mass : array_like
        Poured mass M [kg].
    rho : float
        Bulk density [kg/m³].
    area : float
        Cross-section A [m²].
    radius, K, mu_w : float
        As for :func:`janssen_length`.

    Returns
    -------
    ndarray
        M_app [kg], shaped like ``mass``.

    Raises
    ------
    DomainError
        For a non-positive R, K or µw.
    """
    m_sat = rho * area * janssen_length(radius, K, mu_w)
    return m_sat * -np.expm1(-np.asarray(mass, dtype=float) / m_sat)


def janssen_wall_stress(z: ArrayLike, h: float, sigma_sat: float, lam: float) -> NDArray[np.float64]:
    """Normal stress on the walls σw(z) = K σzz(z) = σ_sat (1 − exp(−(h − z)/λ)) (K × 3.3); zero above h.

    Janssen gives σ_sat = ρ g R/(2 µw).

    Parameters
    ----------
    z, h : array_like, float
        Heights above the bottom and the fill height [m], as for :func:`janssen_stress`.
    sigma_sat : float
        Saturation wall stress [Pa].
    lam : float
        Saturation length λ [m].

    Returns
    -------
    ndarray
        σw [Pa], shaped like ``z``.
    """
    depth = np.maximum(h - np.asarray(z, dtype=float), 0.0)
    return sigma_sat * -np.expm1(-depth / lam)


def fit_janssen_wall_stress(z: ArrayLike, sigma_w: ArrayLike, h: float,
                            sigma: ArrayLike | None = None) -> FitResult:
    """Fit (sigma_sat [Pa], lam [m]) of :func:`janssen_wall_stress` to wall stresses at heights z.

    Parameters
    ----------
    z : array_like
        Heights [m].
    sigma_w : array_like
        Measured wall stresses [Pa].
    h : float
        Fill height [m], > 0.
    sigma : array_like, optional
        1-σ errors of the data; given, the covariance is absolute, else scaled by χ²_red.

    Returns
    -------
    FitResult
        Parameters ``sigma_sat`` and ``lam`` with their covariance.

    Raises
    ------
    DomainError
        For mismatched shapes, too few points for the parameters, or a non-positive sigma.
    """
    z = np.asarray(z, dtype=float)
    sigma_w = np.asarray(sigma_w, dtype=float)
    require(h > 0, "h", h, "(0, inf)")
    p0 = (float(np.max(sigma_w)) * 1.5, h / 2.0)
    model = lambda x, sigma_sat, lam: janssen_wall_stress(x, h, sigma_sat, lam)  # noqa: E731
    return _fit(model, z, sigma_w, ("sigma_sat", "lam"), p0, sigma, bounds=((0, 1e-12), (np.inf, np.inf)))


def janssen_coefficients(sigma_sat: float, lam: float, rho: float, radius: float,
                         g: float = G) -> tuple[float, float]:
    """(K, µw) that a fitted wall-stress profile implies.

    σ_sat = K ρ g λ and λ = R/(2 K µw), so K = σ_sat/(ρ g λ) and µw = ρ g R/(2 σ_sat), the friction
    the walls actually mobilise (at most the contact law's µw: a settled column need not slide on
    its walls).

    Parameters
    ----------
    sigma_sat : float
        Saturation wall stress [Pa].
    lam : float
        Saturation length [m].
    rho : float
        Bulk density [kg/m³].
    radius : float
        Equivalent radius R [m].
    g : float
        Gravity [m/s²].

    Returns
    -------
    (float, float)
        K and µw.

    Raises
    ------
    DomainError
        For a non-positive argument.
    """
    for name, value in (("sigma_sat", sigma_sat), ("lam", lam), ("rho", rho), ("radius", radius)):
        require(value > 0, name, value, "(0, inf)")
    return sigma_sat / (rho * g * lam), rho * g * radius / (2.0 * sigma_sat)


def janssen_flow_rate(H: ArrayLike, Q0: float, H0: float) -> NDArray[np.float64]:
    """Saturating flow rate Q(H) = Q0 (1 − exp(−H/H0)) of the DEM silo vs fill height (Fig. 3.7).

    Parameters
    ----------
    H : array_like
        Fill height [m].
    Q0 : float
        Flow rate of a deep silo [grains/s].
    H0 : float
        Saturation height [m].

    Returns
    -------
    ndarray
        Q [grains/s], shaped like ``H``.
    """
    return Q0 * -np.expm1(-np.asarray(H, dtype=float) / H0)


def fit_janssen_flow_rate(H: ArrayLike, Q: ArrayLike, sigma: ArrayLike | None = None) -> FitResult:
    """Fit (Q0, H0) of :func:`janssen_flow_rate` to flow rates Q at fill heights H (thesis: H0 ≈ 5.7 d).

    Parameters
    ----------
    H : array_like
        Fill heights [m], > 0.
    Q : array_like
        Flow rates [grains/s].
    sigma : array_like, optional
        1-σ errors of the data; given, the covariance is absolute, else scaled by χ²_red.

    Returns
    -------
    FitResult
        Parameters ``Q0`` [grains/s] and ``H0`` [m].

    Raises
    ------
    DomainError
        For mismatched shapes, too few points for the parameters, or a non-positive sigma.
    """
    H = np.asarray(H, dtype=float)
    Q = np.asarray(Q, dtype=float)
    require_all(H > 0, "H", H, "(0, inf)")
    p0 = (float(np.max(Q)), float(np.median(H)) / 2.0)
    return _fit(janssen_flow_rate, H, Q, ("Q0", "H0"), p0, sigma, bounds=((0, 0), (np.inf, np.inf)))


# ----------------------------------------------------------------------------- Beverloo


def hydraulic_diameter(Lx: ArrayLike, Ly: ArrayLike) -> NDArray[np.float64]:
    """Hydraulic diameter D = 4A/Π = 2 Lx Ly/(Lx + Ly) of a rectangular orifice (a square: its side).

    Parameters
    ----------
    Lx, Ly : array_like
        Orifice sides [m], > 0.

    Returns
    -------
    ndarray
        D [m].

    Raises
    ------
    DomainError
        For a non-positive side.
    """
    Lx = np.asarray(Lx, dtype=float)
    Ly = np.asarray(Ly, dtype=float)
    require_all((Lx > 0) & (Ly > 0), "orifice side", np.minimum(Lx, Ly), "(0, inf)")
    return 2.0 * Lx * Ly / (Lx + Ly)


def number_density(phi: float, d: float, dim: int = 3) -> float:
    """Grains per unit volume φ/(π d³/6) (dim 3) or per unit area φ/(π d²/4) (dim 2).

    Parameters
    ----------
    phi : float
        Packing fraction, in (0, 1].
    d : float
        Grain diameter [m], > 0.
    dim : {2, 3}
        Dimension.

    Returns
    -------
    float
        n [1/m³] or [1/m²].

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(0 < phi <= 1, "phi", phi, "(0, 1]")
    require(d > 0, "d", d, "(0, inf)")
    require(dim in (2, 3), "dim", dim, "{2, 3}")
    return phi / (math.pi * d**3 / 6.0) if dim == 3 else phi / (math.pi * d**2 / 4.0)


def beverloo_flow_rate(D: ArrayLike, d: float, C: float, k: float, phi: float,
                       dim: int = 3, g: float = G) -> NDArray[np.float64]:
    """Beverloo law (3.16) in grains/s: Q = C n sqrt(g) (D - k d)^(5/2) in 3-D (n per m³), or
    Q = C n sqrt(g) (D - k d)^(3/2) in 2-D (n per m², a slot of width D in a monolayer).

    D is the orifice (hydraulic) diameter [m]; Q = 0 for D <= k d, where the law has no meaning
    (clogging). The thesis fits k = 1.47 ± 0.05, C = 1.7 with φ = 0.5; the literature's values are
    :data:`BEVERLOO_C` and :data:`BEVERLOO_K`.
    """
    D = np.asarray(D, dtype=float)
    n = number_density(phi, d, dim)
    exponent = 2.5 if dim == 3 else 1.5
    return C * n * math.sqrt(g) * np.maximum(D - k * d, 0.0) ** exponent


def fit_beverloo(D: ArrayLike, Q: ArrayLike, d: float, phi: float, dim: int = 3,
                 sigma: ArrayLike | None = None, g: float = G) -> FitResult:
    """Fit (C, k) of the Beverloo law (3.16) to flow rates Q at orifice diameters D.

    The starting point comes from the linearised law Q^(1/p) = (C n sqrt g)^(1/p) (D − k d),
    p = 5/2 or 3/2, fitted by a straight line, so no user guess is needed.

    Parameters
    ----------
    D : array_like
        Orifice (hydraulic) diameters [m].
    Q : array_like
        Flow rates [grains/s], > 0.
    d : float
        Grain diameter [m].
    phi : float
        Packing fraction used for n.
    dim : {2, 3}
        Dimension of the law.
    sigma : array_like, optional
        1-σ errors of the data; given, the covariance is absolute, else scaled by χ²_red.
    g : float
        Gravity [m/s²].

    Returns
    -------
    FitResult
        Parameters ``C`` and ``k`` (dimensionless).

    Raises
    ------
    DomainError
        For a non-positive Q, and as for every fit (shapes, too few points, sigma).
    """
    D = np.asarray(D, dtype=float)
    Q = np.asarray(Q, dtype=float)
    require_all(Q > 0, "Q", Q, "(0, inf)", "Beverloo fits need flowing orifices")
    p = 2.5 if dim == 3 else 1.5
    n = number_density(phi, d, dim)
    slope, intercept = np.polyfit(D, Q ** (1.0 / p), 1)
    p0 = (slope**p / (n * math.sqrt(g)), -intercept / (slope * d))
    model = lambda x, C, k: beverloo_flow_rate(x, d, C, k, phi, dim, g)  # noqa: E731
    return _fit(model, D, Q, ("C", "k"), p0, sigma)


def fit_linear(x: ArrayLike, y: ArrayLike, sigma: ArrayLike | None = None) -> FitResult:
    """Straight line y = slope x + intercept, e.g. Q vs orifice packing fraction φ (Figs 3.10, 3.12).

    Parameters
    ----------
    x, y : array_like
        Data (any units).
    sigma : array_like, optional
        1-σ errors of the data; given, the covariance is absolute, else scaled by χ²_red.

    Returns
    -------
    FitResult
        Parameters ``slope`` and ``intercept``.

    Raises
    ------
    DomainError
        For mismatched shapes, too few points for the parameters, or a non-positive sigma.
    """
    x = np.asarray(x, dtype=float)
    line = lambda t, slope, intercept: slope * t + intercept  # noqa: E731
    p0 = tuple(np.polyfit(x, np.asarray(y, dtype=float), 1))
    return _fit(line, x, y, ("slope", "intercept"), p0, sigma)


# ----------------------------------------------------------------------------- kinematic model


def volume_flux(Q: float, d: float, phi: float) -> float:
    """Bulk volume flux q0 = Q (π d³/6)/φ of Q grains/s at packing fraction φ (the source of 3.13).

    Parameters
    ----------
    Q : float
        Flow rate [grains/s], ≥ 0.
    d : float
        Grain diameter [m].
    phi : float
        Packing fraction, in (0, 1].

    Returns
    -------
    float
        q0 [m³/s].

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(Q >= 0, "Q", Q, "[0, inf)")
    require(0 < phi <= 1, "phi", phi, "(0, 1]")
    return Q * (math.pi * d**3 / 6.0) / phi


def kinematic_velocity(r: ArrayLike, z: ArrayLike, b: float, q0: float, dim: int = 3) -> NDArray[np.float64]:
    """Downward speed v_z of the kinematic model (3.6–3.13) for a point source at the orifice.

    v_x = −b ∂v_z/∂x and incompressibility give ∂v_z/∂z = b ∇²_h v_z, a diffusion in the height z
    above the orifice with diffusivity b. Normalised so that ∫ v_z dA = q0 at every z:
    3-D: v_z = q0/(4π b z) exp(−r²/(4 b z)); 2-D: v_z = q0/sqrt(4π b z) exp(−x²/(4 b z)).
    The extracted eq. 3.13 shows the 2-D prefactor for the 3-D silo, which is dimensionally wrong.

    Parameters
    ----------
    r : array_like
        Horizontal distance from the orifice axis [m] (2-D: x).
    z : array_like
        Height above the orifice [m], > 0.
    b : float
        Kinematic length [m], > 0.
    q0 : float
        Volume flux [m³/s] (2-D: per unit thickness, m²/s).
    dim : {2, 3}
        3-D box silo or quasi-2-D slot.

    Returns
    -------
    ndarray
        v_z [m/s], positive downwards.

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(b > 0, "b", b, "(0, inf)")
    require(dim in (2, 3), "dim", dim, "{2, 3}")
    r = np.asarray(r, dtype=float)
    z = np.asarray(z, dtype=float)
    require_all(z > 0, "z", z, "(0, inf)", "the point source sits at z = 0")
    spread = 4.0 * b * z
    prefactor = q0 / (math.pi * spread) if dim == 3 else q0 / np.sqrt(math.pi * spread)
    return prefactor * np.exp(-r * r / spread)


def fit_kinematic_b(r: ArrayLike, vz: ArrayLike, z: float, q0: float | None = None, dim: int = 3,
                    sigma: ArrayLike | None = None) -> FitResult:
    """Fit b of :func:`kinematic_velocity` to one horizontal profile vz(r) at height z.

    With ``q0`` given only b is fitted (the thesis's procedure); with q0 None the flux is fitted
    too, which absorbs a flux mismatch (e.g. from the finite orifice) instead of biasing b.
    The start value uses the variance of a Gaussian cut along a line, ⟨x²⟩ = 2 b z, weighting
    the sampled abscissae by vz.

    Parameters
    ----------
    r : array_like
        Horizontal positions [m].
    vz : array_like
        Downward speeds [m/s].
    z : float
        Height above the orifice [m], > 0.
    q0 : float, optional
        Volume flux [m³/s]; None fits it.
    dim : {2, 3}
        Dimension.
    sigma : array_like, optional
        1-σ errors of the data; given, the covariance is absolute, else scaled by χ²_red.

    Returns
    -------
    FitResult
        Parameter ``b`` [m] (and ``q0`` when fitted).

    Raises
    ------
    DomainError
        For z ≤ 0, and as for every fit.
    """
    r = np.asarray(r, dtype=float)
    vz = np.asarray(vz, dtype=float)
    require(z > 0, "z", z, "(0, inf)")
    weights = np.clip(vz, 0.0, None)
    spread = float(np.sum(weights * r * r) / max(np.sum(weights), np.finfo(float).tiny))
    b0 = max(spread / (2.0 * z), np.finfo(float).eps)
    if q0 is not None:
        model = lambda x, b: kinematic_velocity(x, z, b, q0, dim)  # noqa: E731
        return _fit(model, r, vz, ("b",), (b0,), sigma, bounds=((0,), (np.inf,)))
    peak = float(np.max(vz))
    q_start = peak * (math.pi * 4 * b0 * z if dim == 3 else math.sqrt(math.pi * 4 * b0 * z))
    model = lambda x, b, q: kinematic_velocity(x, z, b, q, dim)  # noqa: E731
    return _fit(model, r, vz, ("b", "q0"), (b0, q_start), sigma, bounds=((0, 0), (np.inf, np.inf)))


def fit_kinematic_b_by_height(z: ArrayLike, r: ArrayLike, vz: ArrayLike, q0: float | None = None,
                              dim: int = 3) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """b(z) and its standard error at each height (thesis Figs 3.13–3.14: b decreases with z).

    Parameters
    ----------
    z : array_like
        Heights above the orifice [m].
    r : array_like
        Common abscissa of the profiles [m].
    vz : array_like
        Profiles, ``vz[i]`` at ``z[i]`` [m/s], shape (len(z), len(r)).
    q0 : float, optional
        Volume flux [m³/s]; None fits it at each height.
    dim : {2, 3}
        Dimension.

    Returns
    -------
    (ndarray, ndarray)
        b [m] and its standard error [m] per height.

    Raises
    ------
    DomainError
        If ``vz`` does not have the shape (len(z), len(r)).
    """
    z = np.asarray(z, dtype=float)
    vz = np.asarray(vz, dtype=float)
    require(vz.shape == (z.size, np.size(r)), "vz.shape", vz.shape, f"({z.size}, {np.size(r)})")
    fits = [fit_kinematic_b(r, row, float(zi), q0, dim) for zi, row in zip(z, vz)]
    return (np.array([f.params["b"] for f in fits]), np.array([f.stderr["b"] for f in fits]))
