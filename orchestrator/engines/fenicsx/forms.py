"""Weak forms of the dimensionless, regularised µ(I) equations (thesis §4.2, ch. 5), in UFL.

Conventions (thesis §4.2): γ̇_ij = ∂_i u_j + ∂_j u_i = 2 D_ij, |γ̇| = sqrt(γ̇_ij γ̇_ij / 2),
τ = µ(I) P γ̇/|γ̇| = 2 η D with η = µ(I) P/|γ̇|, I = |γ̇| d / sqrt(P/ρs) (4.2), and
µ(I) = µs + (µ2 - µs) I/(I0 + I) (4.4, written I-first so that I = 0 is harmless).

Everything is dimensionless: lengths by H, velocities by the scene's velocity scale U, stresses
and pressure by P0, so that I = c |γ̇*| / sqrt(P*) with c = U d/(H sqrt(P0/ρs)) (c = α/Λ for
Couette, β/Λ for Poiseuille). The regularised magnitude |γ̇|_r replaces |γ̇| everywhere (in η and
in I); :class:`MuIClosure` carries the law, the regularisation kind and its parameter δ (δ, γ_min
or 1/η_max, see :meth:`MuIClosure.regularised_rate`), so each form below reads like its equation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import ufl

#: keeps the derivative of sqrt finite at γ̇ = 0 for the 'floor' and 'clip' regularisations
#: (which are not smooth anyway); far below any shear rate the solver resolves.
SQRT_GUARD = 1e-30

RegularisationKind = Literal["sqrt", "floor", "clip"]


@dataclass(frozen=True)
class MuIClosure:
    """The regularised µ(I) closure: τ = µ(I) P γ̇/|γ̇|_r, I = c |γ̇|_r / sqrt(P) (4.2, 4.4).

    Parameters
    ----------
    mu_s, mu_2, I0 : float
        µ(I) parameters (4.4), dimensionless.
    c : float
        Inertial-number coefficient U d/(H sqrt(P0/ρs)), dimensionless.
    kind : {'sqrt', 'floor', 'clip'}
        How |γ̇| is kept away from 0 (:meth:`regularised_rate`).
    delta : float or UFL Constant
        The regularisation parameter, in units of U/H: δ ('sqrt'), γ_min ('floor') or 1/η_max
        ('clip', η in units of P0 H/U). A DOLFINx Constant while the continuation lowers it;
        bind one with :meth:`with_delta`.
    """

    mu_s: float
    mu_2: float
    I0: float
    c: float
    kind: RegularisationKind = "sqrt"
    delta: Any = 0.0

    def with_delta(self, delta: Any) -> "MuIClosure":
        """The same closure with the regularisation parameter ``delta`` (e.g. a DOLFINx Constant)."""
        return replace(self, delta=delta)

    def friction(self, rate: Any, pressure: Any) -> Any:
        """µ(I) with I = c·rate/sqrt(P): µs + (µ2-µs) c·rate/(I0 sqrt(P) + c·rate) (4.4, no 1/P)."""
        cr = self.c * rate
        return self.mu_s + (self.mu_2 - self.mu_s) * cr / (self.I0 * ufl.sqrt(pressure) + cr)

    def inertial_number(self, rate: Any, pressure: Any) -> Any:
        """I = c |γ̇*| / sqrt(P*) (4.2, dimensionless)."""
        return self.c * rate / ufl.sqrt(pressure)

    def regularised_rate(self, rate_sq: Any, pressure: Any) -> Any:
        """|γ̇|_r, the magnitude that replaces |γ̇| in η = µ(I) P/|γ̇|_r (docs/fenicsx.md).

        * ``sqrt``  : sqrt(|γ̇|² + δ²) (sedFoam; smooth);
        * ``floor`` : max(|γ̇|, γ_min) (the thesis's gammaMin, Annex A);
        * ``clip``  : max(|γ̇|, µ(I)P/η_max), i.e. η ≈ min(µ(I)P/|γ̇|, η_max) (Basilisk). As I is
          then taken at |γ̇|_r, a plug gets η = η_max µ(I_r)/µ(I), a little above η_max (< µ2/µs).
        """
        if self.kind == "sqrt":
            return ufl.sqrt(rate_sq + self.delta**2)
        bare = ufl.sqrt(rate_sq + SQRT_GUARD**2)
        if self.kind == "floor":
            return ufl.max_value(bare, self.delta)
        if self.kind == "clip":
            return ufl.max_value(bare, self.friction(bare, pressure) * pressure * self.delta)
        raise ValueError(f"unknown regularisation kind {self.kind!r}")

    def stress_magnitude(self, rate_sq: Any, pressure: Any) -> Any:
        """µ(I) P at the regularised rate: |τ*| where the material shears (4.2)."""
        return self.friction(self.regularised_rate(rate_sq, pressure), pressure) * pressure

    def viscosity(self, rate_sq: Any, pressure: Any) -> Any:
        """η* = µ(I) P*/|γ̇*|_r (4.2)."""
        rate = self.regularised_rate(rate_sq, pressure)
        return self.friction(rate, pressure) * pressure / rate


def rate_squared_1d(u: Any) -> Any:
    """|γ̇|² for u = u(y) e_x: γ̇_xy = γ̇_yx = u', so |γ̇|² = u'²."""
    return u.dx(0) ** 2


def rate_squared(u: Any) -> Any:
    """|γ̇|² = γ̇:γ̇/2 = 2 D(u):D(u)."""
    D = ufl.sym(ufl.grad(u))
    return 2.0 * ufl.inner(D, D)


# ----------------------------------------------------------------------------- 1-D, fully developed
def mixed_1d(u: Any, s: Any, v: Any, t: Any, *, closure: MuIClosure, pressure: Any, load: Any,
             dx: Any) -> Any:
    """Fully developed shear flow (5.1), mixed form: unknowns u*(y) and s = γ̇/|γ̇|_r ∈ [-1, 1].

        ∫ µ(I) P s v' dy = ∫ f v dy             (momentum, d τ/dy + f = 0, τ = µ(I) P s)
        ∫ (s |γ̇|_r - γ̇) t dy = 0                (constitutive law, multiplied out)

    Writing the law as s |γ̇|_r = γ̇ (Aposporidis et al., CMAME 2011, for Bingham) keeps every
    Jacobian entry bounded as δ → 0, whereas η = µP/|γ̇|_r grows like 1/δ in a plug: this is
    what lets Newton reach δ = 1e-8 (docs/fenicsx.md).
    """
    rate = closure.regularised_rate(rate_squared_1d(u), pressure)
    momentum = closure.friction(rate, pressure) * pressure * s * v.dx(0) * dx - load * v * dx
    constitutive = (s * rate - u.dx(0)) * t * dx
    return momentum + constitutive


def primal_1d(u: Any, v: Any, *, closure: MuIClosure, pressure: Any, load: Any, dx: Any,
              drop_grad_eta: bool = False) -> Any:
    """Fully developed shear flow (5.1), velocity-only form with η = µ(I) P/|γ̇|_r.

    full           : ∫ η u' v' dy = ∫ f v dy                (d/dy(η u') + f = 0)
    drop_grad_eta  : ∫ η u' v' + η' u' v dy = ∫ f v dy       (η u'' + f = 0, the thesis's eq. 4.8)
    """
    eta = closure.viscosity(rate_squared_1d(u), pressure)
    form = eta * u.dx(0) * v.dx(0) * dx - load * v * dx
    if drop_grad_eta:
        form += eta.dx(0) * u.dx(0) * v * dx
    return form


def picard_mixed_1d(u: Any, s: Any, du: Any, ds: Any, v: Any, t: Any, *, closure: MuIClosure,
                    pressure: Any, dx: Any) -> Any:
    """Picard (frozen µ and |γ̇|_r) Jacobian of :func:`mixed_1d`; used as SNES Jacobian it makes
    each step the linear solve of the Kačanov iteration."""
    rate = closure.regularised_rate(rate_squared_1d(u), pressure)
    return (closure.friction(rate, pressure) * pressure * ds * v.dx(0) + (ds * rate - du.dx(0)) * t) * dx


def picard_primal_1d(u: Any, du: Any, v: Any, *, closure: MuIClosure, pressure: Any, dx: Any) -> Any:
    """Picard (frozen η) Jacobian of :func:`primal_1d` (full divergence)."""
    eta = closure.viscosity(rate_squared_1d(u), pressure)
    return eta * du.dx(0) * v.dx(0) * dx


# ----------------------------------------------------------------------------- 2-D, Taylor–Hood
def confining_pressure(p: Any, pressure_floor: float) -> Any:
    """P* = max(p* + 1, floor): the solved pressure plus P0 (§4.4), floored where it tends to 0
    (near a free surface), so that I = c|γ̇*|/sqrt(P*) stays finite."""
    return ufl.max_value(p + 1.0, pressure_floor)


def stokes_like_2d(u: Any, p: Any, v: Any, q: Any, *, eta: Any, drop_grad_eta: bool, n: Any,
                   ds_out: Any, dx: Any) -> Any:
    """Incompressible flow without inertia, -∇·(-pI + τ) = 0, ∇·u = 0, with τ = 2ηD(u).

    full          : ∫ 2η D(u):D(v) - p ∇·v - q ∇·u dx - ∫_out η (∇u)ᵀn·v ds
    drop_grad_eta : ∫ η ∇u:∇v + (∇u ∇η)·v - p ∇·v - q ∇·u dx   (η ∇²u of the thesis's eq. 4.8, by parts)

    Both have the thesis's outflow condition -p n + η ∂u/∂n = 0 as natural condition (§4.4).
    Without the boundary term the full form's would be σn = 0, which differs by η(∇u)ᵀn =
    η(∂_x u_x, ∂_y u_x): for a developed profile u = u(y) e_x that forces u'(y) = 0 on the
    outlet, a spurious plug. With it a Poiseuille profile leaves undisturbed (docs/fenicsx.md).
    """
    if drop_grad_eta:
        viscous = eta * ufl.inner(ufl.grad(u), ufl.grad(v)) + ufl.inner(ufl.grad(u) * ufl.grad(eta), v)
        outflow = 0
    else:
        viscous = 2.0 * eta * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v)))
        outflow = -eta * ufl.inner(ufl.grad(u).T * n, v) * ds_out
    return (viscous - p * ufl.div(v) - q * ufl.div(u)) * dx + outflow


def inertia_2d(u: Any, u_old: Any, v: Any, *, density: Any, dt: Any, dx: Any) -> Any:
    """ρ*(∂u/∂t + u·∇u)·v with backward Euler in time; ρ* = φρs U²/P0 (dimensionless, time in H/U)."""
    return density * ufl.inner((u - u_old) / dt + ufl.grad(u) * u, v) * dx
