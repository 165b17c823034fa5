"""Plane Couette (§5.3): closed forms (5.5, 5.6) and Λ_c against direct quadrature of the ODE.

The reference solution uses only the first integral of the momentum balance (5.1, 5.10),
µ(I) P* = k1, the inverse of µ(I) and scipy's quad / brentq; it never calls the closed forms.
Tolerance: the issue asks for 1e-8 relative; we assert 1e-9. quad runs at epsrel = 1e-12 (the
reference forms k1 - µs P* by plain subtraction, whose rounding noise makes quad complain at
tighter settings); the closed forms are cancellation-free, observed agreement is ~1e-13.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from orchestrator.theory import GLASS_BEADS as R
from orchestrator.theory import DomainError
from orchestrator.theory.couette import (
    _top_bracket, couette_groups, couette_velocity_closed_form, critical_lambda, critical_lambda_map,
    lambda_c_power_law, lambda_c_simplified, lambda_c_simplified_asymptote, lambda_c_small_eps_alpha,
    solve_couette)

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")

RTOL = 1e-9


def ref_rate(omy: float, lam: float, eps: float, alpha: float, delta: float) -> float:
    """γ̇* at 1 - y* = omy from µ(I) P* = k1 = µ2 - δ and I = I0 (µ - µs)/(µ2 - µ), I = α γ̇*/(Λ sqrt P*).

    (µ2 - µ) P* is written δ + µ2 εΛ(1 - y*) so that a tiny δ is not lost to rounding of k1.
    """
    P = 1.0 + eps * lam * omy
    excess = (R.mu_2 - delta) - R.mu_s * P
    deficit = delta + R.mu_2 * eps * lam * omy
    return lam * math.sqrt(P) / alpha * R.I0 * excess / deficit


def ref_u(y: float, lam: float, eps: float, alpha: float, delta: float) -> float:
    """u*(y) = ∫_0^y γ̇* by quad. When δ ≪ µ2 εΛ, γ̇* peaks in a layer of width δ/(µ2 εΛ) at the
    top plate; there we integrate in s = ln(δ + µ2 εΛ (1 - y*)), in which the integrand is smooth."""
    slope = R.mu_2 * eps * lam
    args = (lam, eps, alpha, delta)
    if slope < 10.0 * delta:
        return quad(lambda t: ref_rate(1.0 - t, *args), 0.0, y, epsabs=1e-15, epsrel=1e-12, limit=200)[0]

    def integrand(s_: float) -> float:
        w = math.exp(s_)
        return ref_rate((w - delta) / slope, *args) * w / slope

    lo, hi = math.log(delta + slope * (1.0 - y)), math.log(delta + slope)
    return quad(integrand, lo, hi, epsabs=1e-15, epsrel=1e-12, limit=200)[0]


def ref_delta(lam: float, eps: float, alpha: float) -> float:
    """µ2 - k1 by shooting on u*(1) = 1 with quadrature (Λ < Λ_c)."""
    top = R.delta_mu - R.mu_s * eps * lam
    f = lambda t: ref_u(1.0, lam, eps, alpha, math.exp(t)) - 1.0  # noqa: E731
    lo = math.log(top) - 2.0
    while f(lo) < 0:   # u*(1) grows without bound as δ → 0
        lo -= 4.0
    return math.exp(brentq(f, lo, math.log(top), xtol=1e-13))


def ref_lambda_c(eps: float, alpha: float) -> float:
    """Λ at which the profile with k1 = µs(1 + εΛ) (zero bottom shear) has u*(1) = 1."""
    lam_max = R.delta_mu / (R.mu_s * eps)
    f = lambda lam: ref_u(1.0, lam, eps, alpha, R.delta_mu - R.mu_s * eps * lam) - 1.0  # noqa: E731
    return brentq(f, 1e-6 * lam_max, lam_max * (1 - 1e-9), xtol=1e-14, rtol=1e-14)


CASES = [
    (1.0, 1e-2, 1e-2),        # thesis nominal point, single zone
    (2.19, 1e-2, 1e-2),       # just below Λ_c = 2.196: bottom shear nearly zero
    (1e-3, 0.5, 1.0),         # δ ≪ εΛ: logarithmic peak of γ̇* at the top plate
    (10.0, 1e-8, 1e-2),       # ε → 0: linear limit
    (0.05, 1e-2, 1e-4),       # smallest α of the range
    (0.5, 1.0, 1.0),          # largest α and ε
    (1e-9, 1.0, 1.0),         # k1 within 1e-13 of µ2
]


@pytest.mark.parametrize("lam, eps, alpha", CASES)
def test_profile_matches_quadrature(lam: float, eps: float, alpha: float) -> None:
    sol = solve_couette(lam, eps, alpha)
    assert not sol.two_zone
    assert sol.mu2_minus_k1 == pytest.approx(ref_delta(lam, eps, alpha), rel=1e-9)
    y = np.array([0.05, 0.3, 0.7, 0.95, 0.999, 1.0])
    u = sol.velocity(y)
    ref = np.array([ref_u(v, lam, eps, alpha, sol.mu2_minus_k1) for v in y])
    assert np.all(np.isfinite(u))
    assert np.allclose(u, ref, rtol=RTOL, atol=0)
    assert sol.velocity(0.0) == 0.0
    assert float(sol.velocity(1.0)) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("lam, eps, alpha", CASES)
def test_shear_rate_satisfies_forward_law(lam: float, eps: float, alpha: float) -> None:
    """µ(I(γ̇*)) P* = k1 everywhere, using only the forward law µ(I)."""
    sol = solve_couette(lam, eps, alpha)
    y = np.linspace(0.0, 1.0, 11)
    stress = R.mu_of_I(sol.inertial_number(y)) * sol.pressure(y)
    assert np.allclose(stress, sol.k1, rtol=1e-12, atol=0)


def test_k1_very_close_to_mu2_stays_exact() -> None:
    sol = solve_couette(1e-11, 1e-2, 1.0)
    assert 0 < sol.mu2_minus_k1 < 1e-12
    u = sol.velocity(np.linspace(0, 1, 1001))
    assert np.all(np.isfinite(u)) and np.all(np.diff(u) > 0)
    assert float(u[500]) == pytest.approx(ref_u(0.5, 1e-11, 1e-2, 1.0, sol.mu2_minus_k1), rel=RTOL)


def test_scalar_top_bracket_matches_vector_form() -> None:
    lam, eps, alpha = 1.7, 3e-2, 0.2
    c = lam * R.I0 / alpha
    for delta in (1e-14, 1e-6, 0.1, R.delta_mu - R.mu_s * eps * lam):
        vec = float(couette_velocity_closed_form(1.0, lam, eps, alpha, delta))
        assert c * _top_bracket(eps * lam, delta, R) == pytest.approx(vec, rel=1e-14)


# ----------------------------------------------------------------------------- Λ_c


def test_lambda_c_thesis_value() -> None:
    lc = critical_lambda(1e-2, 1e-2)
    assert round(lc, 1) == 2.2            # the thesis's 2.2 (5.9), to the digits it gives
    assert lc == pytest.approx(2.196158, rel=1e-6)


@pytest.mark.parametrize("eps, alpha", [(1e-2, 1e-2), (1e-8, 1e-2), (1.0, 1.0), (3e-3, 1e-4)])
def test_lambda_c_matches_quadrature(eps: float, alpha: float) -> None:
    assert critical_lambda(eps, alpha) == pytest.approx(ref_lambda_c(eps, alpha), rel=RTOL)


def test_lambda_c_depends_on_eps_alpha_product_and_small_limit() -> None:
    # εΛ_c is a function of εα alone (see critical_lambda's docstring)
    assert 1e-2 * critical_lambda(1e-2, 1e-2) == pytest.approx(1e-3 * critical_lambda(1e-3, 1e-1), rel=1e-12)
    # εα → 0: Λ_c sqrt(ε/α) → sqrt(2(µ2-µs)/(µs I0)); the first correction is O(εΛ_c) ~ 1e-5 here
    assert lambda_c_small_eps_alpha() == pytest.approx(2.21593, rel=1e-5)
    assert critical_lambda(1e-5, 1e-5) == pytest.approx(lambda_c_small_eps_alpha(), rel=1e-4)


@pytest.mark.parametrize("eps", [1e-4, 1e-2, 1.0])
def test_lambda_c_over_alpha_range(eps: float) -> None:
    alphas = np.logspace(-4, 0, 9)
    lc = np.array([critical_lambda(eps, a) for a in alphas])
    assert np.all(np.isfinite(lc)) and np.all(np.diff(lc) > 0)
    assert np.all(lc < R.delta_mu / (R.mu_s * eps))      # k1 = µs(1 + εΛ) < µ2
    for a, l in zip(alphas[::4], lc[::4]):
        sol = solve_couette(0.5 * l, eps, a)
        assert float(sol.velocity(1.0)) == pytest.approx(1.0, abs=1e-12)
        assert float(sol.shear_rate(0.0)) > 0


def test_no_gravity_is_linear() -> None:
    sol = solve_couette(10.0, 0.0, 1e-2)
    y = np.linspace(0, 1, 7)
    assert math.isinf(sol.lambda_c) and not sol.two_zone
    assert np.allclose(sol.velocity(y), y, rtol=1e-14, atol=1e-15)
    c = 10.0 * R.I0 / 1e-2
    assert sol.mu2_minus_k1 == pytest.approx(c * R.delta_mu / (1 + c), rel=1e-15)


def test_eps_to_zero_is_continuous() -> None:
    y = np.linspace(0, 1, 11)
    lin = solve_couette(10.0, 0.0, 1e-2)
    departures = []
    for eps in (1e-8, 1e-9, 1e-10):
        sol = solve_couette(10.0, eps, 1e-2)
        departures.append(np.max(np.abs(sol.velocity(y) - y)))
        assert sol.mu2_minus_k1 == pytest.approx(lin.mu2_minus_k1, rel=1e3 * eps)
    # u* - y* = O(ε): the departure scales linearly all the way down (no rounding floor)
    assert departures[0] < 1e-5
    assert departures[0] / departures[1] == pytest.approx(10.0, rel=1e-5)
    assert departures[1] / departures[2] == pytest.approx(10.0, rel=1e-5)


# ----------------------------------------------------------------------------- two zones


@pytest.mark.parametrize("factor", [1.5, 100.0])
def test_two_zone_profile(factor: float) -> None:
    eps, alpha = 1e-2, 1e-2
    lc = critical_lambda(eps, alpha)
    sol = solve_couette(factor * lc, eps, alpha)
    assert sol.two_zone
    assert sol.static_height == pytest.approx(1 - 1 / factor, rel=1e-14)
    assert sol.k1 == pytest.approx(R.mu_s * (1 + eps * lc), rel=1e-15)
    y = np.linspace(0.0, 1.0, 2001)
    u = sol.velocity(y)
    assert np.all(np.isfinite(u)) and np.all(np.diff(u) >= 0)
    static = y <= sol.static_height
    assert np.all(u[static] == 0.0)
    # static layer: the uniform stress k1 is below the yield stress µs P*
    assert np.all(sol.k1 <= R.mu_s * sol.pressure(y[static]) * (1 + 1e-15))
    delta_c = R.delta_mu - R.mu_s * eps * lc
    for v in (0.3, 0.7, 0.95):
        local = v
        y_global = sol.static_height + v * (1 - sol.static_height)
        assert float(sol.velocity(y_global)) == pytest.approx(ref_u(local, lc, eps, alpha, delta_c), rel=RTOL)
    # the flowing layer is the critical one squeezed by Λ/Λ_c, so its shear rate is larger by that
    crit = solve_couette(lc, eps, alpha)
    assert float(sol.shear_rate(1.0)) == pytest.approx(factor * float(crit.shear_rate(1.0)), rel=1e-12)


# ----------------------------------------------------------------------------- laws and map


def test_simplified_model() -> None:
    eps, alpha = 1e-2, 1e-2
    lam = float(lambda_c_simplified(eps, alpha))
    residual = lam**2 + alpha / R.I0 * lam - R.delta_mu / (R.I0 * R.mu_s) * alpha / eps   # (5.14)
    assert abs(residual) < 1e-13
    assert float(lambda_c_simplified_asymptote(1.0, 1.0)) == pytest.approx(1.5669, rel=1e-4)   # (5.15)
    assert float(lambda_c_simplified(1e-6, 1e-6)) == pytest.approx(
        float(lambda_c_simplified_asymptote(1e-6, 1e-6)), rel=1e-5)
    assert float(lambda_c_power_law(1e-2, 4e-2)) == pytest.approx(4.4)


def test_annex_c_map() -> None:
    m = critical_lambda_map()
    assert m.lambda_c.shape == (30, 30)
    assert np.all(np.isfinite(m.lambda_c)) and np.all(m.lambda_c > 0)
    assert m.eps[0, 0] == pytest.approx(10**-0.5) and m.alpha[-1, 0] == pytest.approx(10**-0.5)
    assert m.lambda_c[7, 11] == pytest.approx(critical_lambda(m.eps[7, 11], m.alpha[7, 11]), rel=1e-15)
    # Fig. 5.5: the law fails at large ε and α (corner log10 ε^-1/2 < 0.5, log10 α^1/2 > -0.5)
    corner = (m.log_sqrt_alpha[:, None] > -0.5) & (m.log_inv_sqrt_eps[None, :] < 0.5)
    assert np.all(m.relative_error[corner] > 0.08)
    assert np.abs(m.relative_error[~corner]).max() < 0.2
    assert m.valid().any() and not m.valid()[corner].any()


def test_groups_from_physical_inputs() -> None:
    g = couette_groups(H=0.01, d=0.5e-3, U0=0.1, P0=1000.0, rho_s=2500.0, phi=0.6)
    assert g.lam == pytest.approx(20.0)
    assert g.eps == pytest.approx(0.0073575)     # not the 0.15 printed in §5.3.3
    assert g.alpha == pytest.approx(0.158114, rel=1e-5)


@pytest.mark.parametrize("args, name", [((-1.0, 1e-2, 1e-2), "lambda"), ((0.0, 1e-2, 1e-2), "lambda"),
                                        ((1.0, -1e-2, 1e-2), "eps"), ((1.0, 1e-2, 0.0), "alpha"),
                                        ((math.nan, 1e-2, 1e-2), "lambda")])
def test_domain_errors(args: tuple, name: str) -> None:
    with pytest.raises(DomainError, match=rf"^{name} = .* is outside"):
        solve_couette(*args)


def test_y_outside_gap() -> None:
    with pytest.raises(DomainError, match="y = 1.5"):
        solve_couette(1.0, 1e-2, 1e-2).velocity([0.5, 1.5])


def test_a_plate_too_slow_to_resolve_is_a_domain_error_not_a_solver_crash():
    """α = 1e-300 made brentq fail to converge (a traceback through the analytic engine);
    α ≥ ALPHA_MIN is solved, below it the groups are refused by name."""
    from orchestrator.theory.couette import ALPHA_MIN

    assert solve_couette(10.0, 0.0074, ALPHA_MIN).lambda_c == pytest.approx(2.576e-5, rel=1e-3)
    with pytest.raises(DomainError, match=r"alpha = 1e-300 is outside \[1e-12, inf\)"):
        solve_couette(10.0, 0.0074, 1e-300)
