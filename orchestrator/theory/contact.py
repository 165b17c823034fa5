"""Linear spring-dashpot contact parameters (thesis §2.4, eqs 2.5-2.12), SI units.

Normal force F_n = -k_n δ - γ_n δ̇ (2.5) on the relative motion of effective mass m_ij gives a
damped oscillator of collision time and restitution (2.7, 2.8)

    t_c = π / sqrt(k_n/m_ij - γ_n²/(4 m_ij²)),   e_n = exp(-γ_n t_c/(2 m_ij)),

inverted as k_n = m_ij (π² + ln² e_n)/t_c², γ_n = -2 m_ij ln(e_n)/t_c. Equal spheres of mass m give
m_ij = m/2 grain-grain and m_ij = m grain-wall. Here γ_n is absolute [kg/s]; LIGGGHTS's
``hooke/stiffness`` without ``absolute_damping`` multiplies its input by m_ij, so its input is
γ_n/m_ij = -2 ln(e_n)/t_c [1/s] (``gamma_n_per_mass``), the same for walls and grains: with one
(k_n, γ_n/m_ij) a wall contact (m_ij = m) then has a longer t_c and a smaller e_n.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import require

Pair = Literal["grain-grain", "grain-wall"]

THESIS_KT_RATIO = 2.0 / 7.0
"""The thesis's default k_t/k_n (with γ_t = 0)."""
DEFAULT_DT_FRACTION = 1.0 / 50.0
"""Time step as a fraction of t_c, as in the LAMMPS granular chute benchmark (t_c/50)."""


class ContactWarning(UserWarning):
    """A contact setting that is allowed but probably unintended (e.g. t_c,t < t_c,n)."""


def particle_mass(d: float, rho: float) -> float:
    """Mass of a solid sphere, m = ρ π d³/6.

    Parameters
    ----------
    d : float
        Diameter [m], > 0.
    rho : float
        Density [kg/m³], > 0.

    Returns
    -------
    float
        The mass [kg].

    Raises
    ------
    DomainError
        If d or rho is not positive.
    """
    require(d > 0, "d", d, "(0, inf)")
    require(rho > 0, "density", rho, "(0, inf)")
    return rho * math.pi * d**3 / 6.0


def effective_mass(m: float, pair: Pair = "grain-grain") -> float:
    """Reduced mass m_ij of a contact between equal grains (thesis §2.4).

    Parameters
    ----------
    m : float
        Grain mass [kg].
    pair : {"grain-grain", "grain-wall"}
        Two grains (m_ij = m/2) or a grain on a wall of infinite mass (m_ij = m).

    Returns
    -------
    float
        m_ij [kg].

    Raises
    ------
    DomainError
        For another ``pair``.
    """
    require(pair in ("grain-grain", "grain-wall"), "pair", pair, "{'grain-grain', 'grain-wall'}")
    return m / 2.0 if pair == "grain-grain" else m


def normal_stiffness_damping(m_eff: float, e_n: float, t_c: float) -> tuple[float, float]:
    """Spring and dashpot giving a restitution e_n and a collision time t_c (eqs. 2.7–2.8 inverted).

    k_n = m_ij (π² + ln² e_n)/t_c² and γ_n = −2 m_ij ln(e_n)/t_c.

    Parameters
    ----------
    m_eff : float
        Reduced mass m_ij [kg], > 0.
    e_n : float
        Normal coefficient of restitution, in (0, 1].
    t_c : float
        Collision time [s], > 0.

    Returns
    -------
    (float, float)
        k_n [N/m] and the absolute damping γ_n [kg/s].

    Raises
    ------
    DomainError
        Outside these ranges (e_n = 0 would need infinite damping).
    """
    require(m_eff > 0, "m_eff", m_eff, "(0, inf)")
    require(0 < e_n <= 1, "e_n", e_n, "(0, 1]", "e_n = 0 needs infinite damping")
    require(t_c > 0, "t_c", t_c, "(0, inf)")
    log_e = math.log(e_n)
    return m_eff * (math.pi**2 + log_e**2) / t_c**2, -2.0 * m_eff * log_e / t_c


def restitution_collision_time(kn: float, gamma_n: float, m_eff: float) -> tuple[float, float]:
    """Restitution and collision time of a linear spring–dashpot (eqs. 2.7, 2.8).

    Parameters
    ----------
    kn : float
        Normal stiffness k_n [N/m], > 0.
    gamma_n : float
        Absolute normal damping γ_n [kg/s], in [0, 2 sqrt(k_n m_ij)).
    m_eff : float
        Reduced mass m_ij [kg], > 0.

    Returns
    -------
    (float, float)
        e_n and t_c [s].

    Raises
    ------
    DomainError
        Outside these ranges; an overdamped contact (γ_n² ≥ 4 k_n m_ij) does not rebound.
    """
    require(kn > 0, "kn", kn, "(0, inf)")
    require(gamma_n >= 0, "gamma_n", gamma_n, "[0, inf)")
    require(m_eff > 0, "m_eff", m_eff, "(0, inf)")
    limit = 2.0 * math.sqrt(kn * m_eff)
    require(gamma_n < limit, "gamma_n", gamma_n, f"[0, {limit:.6g}) (= 2 sqrt(kn m_eff))",
            "the contact is overdamped and never separates elastically")
    t_c = math.pi / math.sqrt(kn / m_eff - (gamma_n / (2.0 * m_eff)) ** 2)
    return math.exp(-gamma_n * t_c / (2.0 * m_eff)), t_c


def collision_time_from_stiffness(m_eff: float, e_n: float, kn: float) -> float:
    """Collision time of a contact of given stiffness, damped to give e_n (eq. 2.7 with γ from 2.8).

    t_c = sqrt(m_ij (π² + ln² e_n)/k_n).

    Parameters
    ----------
    m_eff, e_n : float
        Reduced mass m_ij [kg] > 0 and restitution in (0, 1], as for :func:`normal_stiffness_damping`.
    kn : float
        Normal stiffness k_n [N/m], > 0.

    Returns
    -------
    float
        t_c [s].

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(m_eff > 0, "m_eff", m_eff, "(0, inf)")
    require(0 < e_n <= 1, "e_n", e_n, "(0, 1]")
    require(kn > 0, "kn", kn, "(0, inf)")
    return math.sqrt(m_eff * (math.pi**2 + math.log(e_n) ** 2) / kn)


#: Hertz contact time t_c = HERTZ_TIME_FACTOR (m_ij² / (R_ij E*² v))^(1/5) (Johnson 1985, §11.4).
HERTZ_TIME_FACTOR = 2.868


def hertz_collision_time(m_eff: float, r_eff: float, youngs_modulus: float, poisson_ratio: float,
                         velocity: float) -> float:
    """Hertz contact time of two bodies of one material (Johnson 1985, §11.4).

    t_c = 2.868 (m_ij²/(R_ij E*² v))^(1/5) with E* = E/(2(1 − ν²)); a wall of the grains' material
    gives the same E*. t_c shrinks as v^(−1/5).

    Parameters
    ----------
    m_eff : float
        Reduced mass m_ij [kg].
    r_eff : float
        Reduced radius R_ij [m].
    youngs_modulus : float
        Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio ν.
    velocity : float
        Impact speed [m/s], > 0.

    Returns
    -------
    float
        The Hertz t_c [s] at that speed.

    Raises
    ------
    DomainError
        If the velocity is not positive.
    """
    require(velocity > 0, "velocity", velocity, "(0, inf)")
    e_star = youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))
    return HERTZ_TIME_FACTOR * (m_eff**2 / (r_eff * e_star**2 * velocity)) ** 0.2


def kt_kn_max(e_n: float, e_t: float = 1.0) -> float:
    """Upper bound (2.12) of k_t/k_n for a tangential contact no faster than the normal one.

    (2/7)(π² + ln² e_t)/(π² + ln² e_n); the 2/7 is the reduced tangential mass of solid spheres
    (rolling adds I/R² = (2/5) m per grain).

    Parameters
    ----------
    e_n : float
        Normal restitution, in (0, 1].
    e_t : float
        Tangential restitution, in (0, 1]; 1 stands for γ_t = 0 (the thesis's choice).

    Returns
    -------
    float
        The largest k_t/k_n.

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(0 < e_n <= 1, "e_n", e_n, "(0, 1]")
    require(0 < e_t <= 1, "e_t", e_t, "(0, 1]")
    return (2.0 / 7.0) * (math.pi**2 + math.log(e_t) ** 2) / (math.pi**2 + math.log(e_n) ** 2)


def tangential_collision_time(kt: float, m_eff: float, gamma_t: float = 0.0) -> float:
    """Half-period t_c,t of the tangential spring on the reduced mass (2/7) m_ij (eq. 2.9).

    Parameters
    ----------
    kt : float
        Tangential stiffness k_t [N/m], > 0.
    m_eff : float
        Reduced mass m_ij [kg].
    gamma_t : float
        Absolute tangential damping γ_t [kg/s].

    Returns
    -------
    float
        t_c,t [s].

    Raises
    ------
    DomainError
        If k_t is not positive or the tangential spring is overdamped.
    """
    require(kt > 0, "kt", kt, "(0, inf)")
    m_t = 2.0 * m_eff / 7.0
    omega2 = kt / m_t - (gamma_t / (2.0 * m_t)) ** 2
    require(omega2 > 0, "gamma_t", gamma_t, f"[0, {2.0 * math.sqrt(kt * m_t):.6g})",
            "the tangential spring is overdamped")
    return math.pi / math.sqrt(omega2)


def check_tangential(kt: float, kn: float, e_n: float, e_t: float = 1.0) -> float:
    """Ratio t_c,t/t_c,n = sqrt(bound/(k_t/k_n)) of the tangential bound (2.12).

    The thesis's own default k_t = 2k_n/7, γ_t = 0 with e_n = 0.885 gives 0.99924: a warning.

    Parameters
    ----------
    kt, kn : float
        Tangential and normal stiffness [N/m], > 0.
    e_n, e_t : float
        Normal and tangential restitution, in (0, 1].

    Returns
    -------
    float
        The ratio; below 1 the tangential contact is faster than the normal one.

    Raises
    ------
    DomainError
        For non-positive stiffnesses or restitutions outside (0, 1].

    Warns
    -----
    ContactWarning
        When the ratio is below 1.
    """
    require(kn > 0, "kn", kn, "(0, inf)")
    require(kt > 0, "kt", kt, "(0, inf)")
    ratio = math.sqrt(kt_kn_max(e_n, e_t) / (kt / kn))
    if ratio < 1.0:
        warnings.warn(f"kt/kn = {kt / kn:.6g} exceeds the bound {kt_kn_max(e_n, e_t):.6g} of eq. 2.12: "
                      f"t_c,t = {ratio:.6g} t_c,n < t_c,n", ContactWarning, stacklevel=2)
    return ratio


def recommended_time_step(t_c: float, fraction: float = DEFAULT_DT_FRACTION) -> float:
    """Time step as a fraction of the collision time (t_c/50 by default; t_c/20 … t_c/50 is common).

    Parameters
    ----------
    t_c : float
        Collision time [s], > 0.
    fraction : float
        dt/t_c, in (0, 0.5].

    Returns
    -------
    float
        dt [s].

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(t_c > 0, "t_c", t_c, "(0, inf)")
    require(0 < fraction <= 0.5, "fraction", fraction, "(0, 0.5]")
    return fraction * t_c


def impact_overlap(v: ArrayLike, kn: float, gamma_n: float, m_eff: float) -> NDArray[np.float64]:
    """Largest overlap of a head-on impact at normal speed v.

    δ(t) = (v/ω) e^(−ζt) sin ωt with ζ = γ_n/(2m_ij), ω0² = k_n/m_ij, ω² = ω0² − ζ²; δ̇ = 0 at
    ω t* = atan2(ω, ζ), where sin ωt* = ω/ω0, so δ_max = (v/ω0) exp(−ζ t*) ≤ v sqrt(m_ij/k_n).

    Parameters
    ----------
    v : array_like
        Impact speed(s) [m/s].
    kn : float
        Normal stiffness [N/m].
    gamma_n : float
        Absolute normal damping [kg/s].
    m_eff : float
        Reduced mass [kg].

    Returns
    -------
    ndarray
        δ_max [m], shaped like ``v``.

    Raises
    ------
    DomainError
        Outside the underdamped domain of :func:`restitution_collision_time`.
    """
    restitution_collision_time(kn, gamma_n, m_eff)   # validates the underdamped domain
    zeta = gamma_n / (2.0 * m_eff)
    omega0 = math.sqrt(kn / m_eff)
    omega = math.sqrt(omega0**2 - zeta**2)
    t_star = math.atan2(omega, zeta) / omega
    return np.abs(np.asarray(v, dtype=float)) / omega0 * math.exp(-zeta * t_star)


def static_overlap(pressure: ArrayLike, d: float, kn: float, phi: float = 0.6,
                   coordination: float = 6.0) -> NDArray[np.float64]:
    """Overlap δ = f/k_n under a confining pressure in a packing of grains of diameter d.

    The mean contact force follows from the virial stress P = (1/3)(Z n/2) f d, n = 6φ/(π d³):
    f = π d² P/(Z φ). Use P = ρ g h at the bottom of a column of height h.

    Parameters
    ----------
    pressure : array_like
        Confining pressure P [Pa].
    d : float
        Grain diameter [m], > 0.
    kn : float
        Normal stiffness [N/m], > 0.
    phi : float
        Packing fraction, in (0, 1].
    coordination : float
        Contacts per grain Z, > 0.

    Returns
    -------
    ndarray
        δ [m], shaped like ``pressure``.

    Raises
    ------
    DomainError
        Outside these ranges.
    """
    require(d > 0, "d", d, "(0, inf)")
    require(kn > 0, "kn", kn, "(0, inf)")
    require(0 < phi <= 1, "phi", phi, "(0, 1]")
    require(coordination > 0, "coordination", coordination, "(0, inf)")
    return math.pi * d**2 * np.asarray(pressure, dtype=float) / (coordination * phi * kn)


@dataclass(frozen=True)
class ContactParameters:
    """Derived contact parameters for grains of diameter d and density rho, from (e_n, t_c).

    ``kn`` [N/m], ``gamma_n`` [kg/s] (absolute), ``gamma_n_per_mass`` [1/s] (LIGGGHTS input with
    non-absolute damping), ``kt`` and its bound ``kt_max`` (2.12, γ_t = 0),
    ``dt_recommended`` [s]; ``wall_e_n``/``wall_t_c`` are what the same (kn, γ_n/m_ij) give at a wall.
    """

    d: float
    density: float
    pair: Pair
    e_n: float
    t_c: float
    m_eff: float
    kn: float
    gamma_n: float
    gamma_n_per_mass: float
    kt: float
    kt_max: float
    dt_recommended: float
    wall_e_n: float
    wall_t_c: float

    def to_dict(self) -> dict[str, object]:
        """Every field as a plain dict.

        Returns
        -------
        dict
            JSON-ready: the units are those of the fields (SI).
        """
        return asdict(self)


def contact_parameters(d: float, density: float, e_n: float, t_c: float,
                       pair: Pair = "grain-grain", kt_ratio: float | None = None,
                       dt_fraction: float = DEFAULT_DT_FRACTION) -> ContactParameters:
    """Every derived contact parameter of grains of diameter d and density ρ from (e_n, t_c) (§2.4).

    Parameters
    ----------
    d : float
        Diameter [m].
    density : float
        Density [kg/m³].
    e_n : float
        Normal restitution, in (0, 1].
    t_c : float
        Collision time [s].
    pair : {"grain-grain", "grain-wall"}
        The pair whose e_n and t_c are given.
    kt_ratio : float, optional
        k_t/k_n; None takes the bound (2.12), i.e. equal normal and tangential times. An explicit
        ratio (e.g. :data:`THESIS_KT_RATIO`) is checked against the bound.
    dt_fraction : float
        Time step as a fraction of t_c.

    Returns
    -------
    ContactParameters
        k_n [N/m], γ_n [kg/s] and per unit mass [1/s], k_t and its bound, dt [s], and the e_n, t_c the
        same (k_n, γ_n/m_ij) give at a wall.

    Raises
    ------
    DomainError
        For inputs outside the domains of the functions used.

    Warns
    -----
    ContactWarning
        When ``kt_ratio`` exceeds the bound (2.12).
    """
    m = particle_mass(d, density)
    m_eff = effective_mass(m, pair)
    kn, gamma_n = normal_stiffness_damping(m_eff, e_n, t_c)
    kt_max = kt_kn_max(e_n) * kn
    if kt_ratio is None:
        kt = kt_max
    else:
        require(kt_ratio > 0, "kt_ratio", kt_ratio, "(0, inf)")
        kt = kt_ratio * kn
        check_tangential(kt, kn, e_n)
    per_mass = gamma_n / m_eff
    wall_e_n, wall_t_c = restitution_collision_time(kn, per_mass * m, m)
    return ContactParameters(d=d, density=density, pair=pair, e_n=e_n, t_c=t_c, m_eff=m_eff,
                             kn=kn, gamma_n=gamma_n, gamma_n_per_mass=per_mass, kt=kt, kt_max=kt_max,
                             dt_recommended=recommended_time_step(t_c, dt_fraction),
                             wall_e_n=wall_e_n, wall_t_c=wall_t_c)
