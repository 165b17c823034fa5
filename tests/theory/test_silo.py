"""Silo laws (§3.2, §3.4): Janssen against its ODE, Beverloo, kinematic model, fits."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from orchestrator.theory import DomainError
from orchestrator.theory.silo import (
    beverloo_flow_rate, equivalent_radius, fit_beverloo, fit_janssen_flow_rate, fit_janssen_wall_stress,
    janssen_coefficients, janssen_wall_stress,
    fit_kinematic_b, fit_kinematic_b_by_height, fit_linear, hydraulic_diameter, janssen_apparent_mass,
    janssen_flow_rate, janssen_length, janssen_stress, kinematic_velocity, number_density, volume_flux)

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")

d = 0.5e-3


def test_janssen_stress_solves_the_slice_balance() -> None:
    rho, R, K, mu_w, h, g = 1500.0, 0.05, 0.5, 0.4, 0.5, 9.81
    lam = janssen_length(R, K, mu_w)
    # slice balance in depth ζ = h - z: dσ/dζ = ρ g - (2 K µw / R) σ, σ(0) = 0 (3.1-3.2)
    sol = solve_ivp(lambda t, s: rho * g - 2 * K * mu_w / R * s, (0, h), [0.0], rtol=1e-12, atol=1e-10,
                    dense_output=True)
    z = np.linspace(0, h, 9)
    assert np.allclose(janssen_stress(z, h, rho, R, K, mu_w), sol.sol(h - z)[0], rtol=1e-9, atol=1e-9)
    assert float(janssen_stress(h + 1.0, h, rho, R, K, mu_w)) == 0.0
    assert float(janssen_stress(-100.0, h, rho, R, K, mu_w)) == pytest.approx(rho * g * lam, rel=1e-12)
    shallow = 1e-6
    near_top = float(janssen_stress(h - shallow, h, rho, R, K, mu_w))
    assert near_top == pytest.approx(rho * g * shallow, rel=1e-5)      # hydrostatic near the surface


def test_apparent_mass_and_equivalent_radius() -> None:
    assert equivalent_radius(math.pi * 0.1**2, 2 * math.pi * 0.1) == pytest.approx(0.1)
    L = 25 * d
    assert equivalent_radius(L * L, 4 * L) == pytest.approx(12.5 * d)
    rho, A, R, K, mu_w = 1500.0, L * L, 12.5 * d, 0.5, 0.5
    m_sat = rho * A * janssen_length(R, K, mu_w)
    M = np.array([1e-6 * m_sat, m_sat, 50 * m_sat])
    app = janssen_apparent_mass(M, rho, A, R, K, mu_w)
    assert app[0] == pytest.approx(M[0], rel=1e-6)
    assert app[1] == pytest.approx(m_sat * (1 - math.exp(-1)))
    assert app[2] == pytest.approx(m_sat, rel=1e-15)


def test_beverloo_values_and_hydraulic_diameter() -> None:
    assert float(hydraulic_diameter(6 * d, 6 * d)) == pytest.approx(6 * d)
    assert float(hydraulic_diameter(4 * d, 12 * d)) == pytest.approx(6 * d)
    n = number_density(0.6, d)
    q = beverloo_flow_rate(10 * d, d, 0.58, 1.4, 0.6)
    assert float(q) == pytest.approx(0.58 * n * math.sqrt(9.81) * (8.6 * d) ** 2.5)
    assert float(beverloo_flow_rate(d, d, 0.58, 1.4, 0.6)) == 0.0      # below k d: no flow
    q2 = beverloo_flow_rate(10 * d, d, 0.58, 1.4, 0.6, dim=2)
    assert float(q2) == pytest.approx(0.58 * 0.6 / (math.pi * d**2 / 4) * math.sqrt(9.81) * (8.6 * d) ** 1.5)
    # The thesis's fit (C = 1.7, k = 1.47, φ = 0.5) gives 2.5e5 grains/s at D = 18 d, whereas its
    # Fig. 3.8 reads about 1.5e5: the quoted C and the figure disagree by a factor ~1.7.
    assert float(beverloo_flow_rate(18 * d, d, 1.7, 1.47, 0.5)) == pytest.approx(2.526e5, rel=1e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_fit_beverloo_recovers_parameters(dim: int) -> None:
    rng = np.random.default_rng(1)
    D = np.linspace(4, 18, 12) * d
    exact = beverloo_flow_rate(D, d, 0.6, 1.5, 0.6, dim)
    fit = fit_beverloo(D, exact, d, 0.6, dim)
    assert fit.params["C"] == pytest.approx(0.6, rel=1e-8)
    assert fit.params["k"] == pytest.approx(1.5, rel=1e-8)
    noisy = exact * (1 + 0.01 * rng.standard_normal(D.size))
    fit = fit_beverloo(D, noisy, d, 0.6, dim, sigma=0.01 * exact)
    assert fit.absolute_sigma and fit.n_points == 12
    assert abs(fit.params["k"] - 1.5) < 4 * fit.stderr["k"]
    assert abs(fit.params["C"] - 0.6) < 4 * fit.stderr["C"]
    out = fit.to_dict()
    assert set(out) >= {"params", "stderr", "covariance", "chi2_reduced"}
    assert np.array(out["covariance"]).shape == (2, 2)


def test_fit_janssen_and_linear() -> None:
    H = np.array([5, 8, 12.7, 20, 25.4, 31.7]) * d
    Q = janssen_flow_rate(H, 3.0e4, 5.7 * d)
    fit = fit_janssen_flow_rate(H, Q)
    assert fit.params["H0"] == pytest.approx(5.7 * d, rel=1e-8)
    assert fit.params["Q0"] == pytest.approx(3.0e4, rel=1e-8)
    phi = np.array([0.52, 0.55, 0.58, 0.6])
    line = fit_linear(phi, 2e5 * phi - 7e4)
    assert line.params == pytest.approx({"slope": 2e5, "intercept": -7e4})
    with pytest.raises(DomainError, match="n_points"):
        fit_linear([1.0, 2.0], [1.0, 2.0])


@pytest.mark.parametrize("dim", [2, 3])
def test_kinematic_model_normalisation_and_pde(dim: int) -> None:
    b, q0, z = 2.3 * d, 1e-6, 10 * d
    if dim == 3:   # ∫ v_z 2πr dr = q0
        flux = quad(lambda r: kinematic_velocity(r, z, b, q0, 3) * 2 * math.pi * r, 0, np.inf)[0]
    else:          # ∫ v_z dx = q0
        flux = quad(lambda x: kinematic_velocity(x, z, b, q0, 2), -np.inf, np.inf)[0]
    assert flux == pytest.approx(q0, rel=1e-10)
    # ∂v/∂z = b ∇²_h v, checked by central differences (h = 1e-3 of the scale: error ~1e-6)
    r, h = 1.3 * math.sqrt(b * z), 1e-3 * math.sqrt(b * z)
    v = lambda rr, zz: float(kinematic_velocity(rr, zz, b, q0, dim))  # noqa: E731
    dvdz = (v(r, z + h) - v(r, z - h)) / (2 * h)
    d2 = (v(r + h, z) - 2 * v(r, z) + v(r - h, z)) / h**2
    lap = d2 + ((v(r + h, z) - v(r - h, z)) / (2 * h) / r if dim == 3 else 0.0)
    assert dvdz == pytest.approx(b * lap, rel=1e-5)


def test_fit_b_per_height() -> None:
    q0 = volume_flux(3e4, d, 0.6)
    assert q0 == pytest.approx(3e4 * math.pi * d**3 / 6 / 0.6)
    z = np.array([2, 5, 10, 20]) * d
    b_true = np.array([4.0, 3.0, 2.2, 1.8]) * d       # b decreasing with z, as in Figs 3.13-3.14
    r = np.linspace(-10, 10, 41) * d
    vz = np.array([kinematic_velocity(r, zi, bi, q0) for zi, bi in zip(z, b_true)])
    b, err = fit_kinematic_b_by_height(z, r, vz, q0)
    assert np.allclose(b, b_true, rtol=1e-8)
    both = fit_kinematic_b(r, 1.1 * vz[1], z[1])            # flux free: absorbs a 10 % mismatch
    assert both.params["b"] == pytest.approx(b_true[1], rel=1e-8)
    assert both.params["q0"] == pytest.approx(1.1 * q0, rel=1e-8)


def test_domain_errors() -> None:
    with pytest.raises(DomainError, match="z = 0"):
        kinematic_velocity(0.0, 0.0, 1e-3, 1e-6)
    with pytest.raises(DomainError, match="phi = 1.5"):
        number_density(1.5, d)
    with pytest.raises(DomainError, match="dim = 4"):
        beverloo_flow_rate(1e-2, d, 0.58, 1.4, 0.6, dim=4)
    with pytest.raises(DomainError, match="mu_w = 0"):
        janssen_length(0.1, 0.5, 0.0)


def test_wall_stress_fit_recovers_janssen_and_its_coefficients():
    """σw = K σzz: a profile built from (ρ, R, K, µw) gives back λ, σ_sat, then K and µw exactly."""
    rho, R, K, mu_w, h = 1500.0, 3e-3, 0.6, 0.4, 0.02
    z = np.linspace(0.5e-3, h - 0.5e-3, 30)
    exact = K * janssen_stress(z, h, rho, R, K, mu_w)
    sigma_sat, lam = rho * 9.81 * R / (2 * mu_w), janssen_length(R, K, mu_w)
    np.testing.assert_allclose(janssen_wall_stress(z, h, sigma_sat, lam), exact, rtol=1e-12)
    noisy = exact * (1 + 0.02 * np.random.default_rng(5).standard_normal(z.size))
    fit = fit_janssen_wall_stress(z, noisy, h)
    assert fit.params["lam"] == pytest.approx(lam, rel=4 * fit.stderr["lam"] / lam)
    assert fit.stderr["lam"] < 0.2 * lam
    assert janssen_coefficients(sigma_sat, lam, rho, R) == pytest.approx((K, mu_w), rel=1e-12)
    with pytest.raises(DomainError, match="sigma_sat"):
        janssen_coefficients(-1.0, lam, rho, R)
