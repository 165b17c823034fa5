"""Plane Poiseuille (§5.4), both variants, against quadrature of the momentum balance.

Reference: the stress balance dτ*/dy* = -β² fixes µ on the shearing layer (µ - µs = β²(y_c - y*),
µ2 - µ = c + β² y*), the inverse of µ(I) gives I and γ̇* = Λ I/β, and quad integrates it.
Tolerance 1e-9 relative (issue: 1e-8), quad at epsrel 1e-13.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from orchestrator.theory import GLASS_BEADS as R
from orchestrator.theory import DomainError
from orchestrator.theory.poiseuille import (
    beta_asymptote_thesis, beta_range_consistent, newtonian_viscosity, poiseuille_groups,
    solve_poiseuille, umax_small_beta, velocity_small_beta)

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")

RTOL = 1e-9
BETA_A = math.sqrt(2 * (R.mu_2 - R.mu_s))
BETA_S, BETA_2 = math.sqrt(2 * R.mu_s), math.sqrt(2 * R.mu_2)


def ref_u(y: float, beta: float, lam: float, variant: str) -> float:
    """u*(y*) on the lower half by quadrature of γ̇* = Λ I(µ)/β, µ from the stress balance."""
    if variant == "thesis":      # µ = µs at the centre line, by the thesis's assumption
        yc, gap = 0.5, (R.mu_2 - R.mu_s) - beta**2 / 2
    else:                        # µ = |τ*| = β²(1/2 - y*), yields at µs
        yc, gap = max(0.0, 0.5 - R.mu_s / beta**2), R.mu_2 - beta**2 / 2

    def rate(t: float) -> float:
        excess, deficit = beta**2 * (yc - t), gap + beta**2 * t     # µ - µs, µ2 - µ
        return lam / beta * R.I0 * excess / deficit

    return quad(rate, 0.0, min(y, yc), epsabs=0, epsrel=1e-13, limit=200)[0]


CASES = [
    ("thesis", 0.31), ("thesis", 0.02), ("thesis", 0.65), ("thesis", 0.72),
    ("thesis", BETA_A - 1e-6),                   # within 1e-6 of the asymptote
    ("consistent", 1.0), ("consistent", BETA_S + 1e-6), ("consistent", BETA_2 - 1e-6),
]


@pytest.mark.parametrize("variant, beta", CASES)
def test_profile_matches_quadrature(variant: str, beta: float) -> None:
    lam = 20.0
    sol = solve_poiseuille(beta, lam, variant)
    y = np.array([0.01, 0.1, 0.3, 0.45, 0.5])
    u = sol.velocity(y)
    ref = np.array([ref_u(v, beta, lam, variant) for v in y])
    assert np.all(np.isfinite(u)) and np.all(u > 0)
    assert np.allclose(u, ref, rtol=RTOL, atol=0)
    # symmetric; 1 - (1 - y) differs from y by an ulp, hence not exact equality
    assert np.allclose(sol.velocity(1 - y), u, rtol=1e-12, atol=0)
    assert sol.velocity(0.0) == 0.0 and sol.velocity(1.0) == 0.0


@pytest.mark.parametrize("variant, beta", CASES)
def test_shear_rate_obeys_the_variant_stress(variant: str, beta: float) -> None:
    sol = solve_poiseuille(beta, 20.0, variant)
    y = np.linspace(0.0, 0.5, 26)
    shearing = y < sol.yield_position
    mu = R.mu_of_I(beta * np.abs(sol.shear_rate(y)) / 20.0)        # I = β |γ̇*|/Λ
    assert np.allclose(mu[shearing], np.abs(sol.shear_stress(y[shearing])), rtol=1e-12, atol=0)
    assert np.all(sol.shear_rate(y[~shearing]) == 0.0)


def test_stress_of_each_variant() -> None:
    thesis, consistent = solve_poiseuille(0.5, 20.0, "thesis"), solve_poiseuille(1.0, 20.0, "consistent")
    eps = 1e-9
    # consistent: antisymmetric and continuous; thesis: jumps by 2 µs across the centre line
    assert consistent.shear_stress(0.5) == 0.0
    jump = float(thesis.shear_stress(0.5 - eps) - thesis.shear_stress(0.5 + eps))
    assert jump == pytest.approx(2 * R.mu_s, rel=1e-6)
    # both satisfy dτ*/dy* = -β² away from the centre
    for sol in (thesis, consistent):
        y = np.array([0.1, 0.2])
        slope = np.diff(sol.shear_stress(y)) / np.diff(y)
        assert slope[0] == pytest.approx(-sol.beta**2, rel=1e-12)


def test_thesis_small_beta_limit() -> None:
    lam = 20.0
    y = np.linspace(0, 1, 21)
    for beta in (1e-7, 1e-4, 0.02):
        sol = solve_poiseuille(beta, lam, "thesis")
        # the relative correction to the parabola (5.20) is O(β²/(µ2 - µs))
        tol = 5 * beta**2 / R.delta_mu + 1e-14
        assert np.allclose(sol.velocity(y), velocity_small_beta(y, beta, lam), rtol=tol, atol=0)
        assert sol.u_max == pytest.approx(float(umax_small_beta(beta, lam)), rel=tol)


def test_thesis_asymptote() -> None:
    assert beta_asymptote_thesis() == pytest.approx(0.72333, rel=1e-5)
    lam = 20.0
    gaps = np.array([1e-2, 1e-4, 1e-6, 1e-8])
    u = np.array([solve_poiseuille(BETA_A - g, lam, "thesis").u_max for g in gaps])
    assert np.all(np.isfinite(u)) and np.all(np.diff(u) > 0)
    # Umax ≈ (Λ I0/β³)(µ2 - µs) ln(1/a) with a = µ2 - µs - β²/2 ≈ β_a g: log divergence
    slope = np.diff(u) / np.diff(np.log(1 / gaps))
    assert slope[-1] == pytest.approx(lam * R.I0 * R.delta_mu / BETA_A**3, rel=1e-4)


def test_consistent_thresholds_and_plug() -> None:
    lo, hi = beta_range_consistent()
    assert (lo, hi) == pytest.approx((0.87396, 1.13446), rel=1e-4)
    below = solve_poiseuille(lo - 1e-6, 20.0, "consistent")
    assert not below.flows and below.plug_half_width == 0.5 and below.u_max == 0.0
    assert np.all(below.velocity(np.linspace(0, 1, 5)) == 0.0)
    just = solve_poiseuille(lo + 1e-6, 20.0, "consistent")
    assert just.flows and 0 < just.u_max < 1e-9
    sol = solve_poiseuille(1.0, 20.0, "consistent")
    assert sol.plug_half_width == pytest.approx(R.mu_s, rel=1e-15)
    plug = np.linspace(0.5 - sol.plug_half_width, 0.5 + sol.plug_half_width, 5)
    assert np.all(sol.velocity(plug) == sol.u_max)
    # the fenicsx engine (64 P2 cells) reaches Umax = 0.21778 here, 0.1 % above (docs/fenicsx.md)
    assert sol.u_max == pytest.approx(0.2177, rel=1e-3)
    near_top = solve_poiseuille(hi - 1e-6, 20.0, "consistent")
    assert np.isfinite(near_top.u_max) and near_top.u_max > 10


def test_linear_in_lambda() -> None:
    a, b = solve_poiseuille(0.5, 20.0, "thesis"), solve_poiseuille(0.5, 200.0, "thesis")
    assert b.u_max == pytest.approx(10 * a.u_max, rel=1e-14)


def test_newtonian_viscosity_matches_small_beta_umax() -> None:
    d, P0, rho_s, H, K = 0.5e-3, 100.0, 2500.0, 0.1, -100.0
    eta = newtonian_viscosity(d, P0, rho_s)
    assert eta == pytest.approx(d * math.sqrt(P0 * rho_s) * R.delta_mu / R.I0)
    g = poiseuille_groups(H, d, K, P0)
    assert (g.lam, g.beta) == pytest.approx((200.0, math.sqrt(0.1)))     # thesis prints Λ = 20
    umax_newton = -K * H**2 / (8 * eta) / math.sqrt(-K * H / rho_s)     # plane Poiseuille, u*
    assert float(umax_small_beta(g.beta, g.lam)) == pytest.approx(umax_newton, rel=1e-13)


@pytest.mark.parametrize("variant, beta, lam, name", [
    ("thesis", BETA_A, 20.0, "beta"), ("thesis", 0.8, 20.0, "beta"), ("consistent", BETA_2, 20.0, "beta"),
    ("consistent", -1.0, 20.0, "beta"), ("thesis", 0.3, -1.0, "lambda"), ("plug", 0.3, 20.0, "variant")])
def test_domain_errors(variant: str, beta: float, lam: float, name: str) -> None:
    with pytest.raises(DomainError, match=rf"^{name} = .* is outside"):
        solve_poiseuille(beta, lam, variant)
