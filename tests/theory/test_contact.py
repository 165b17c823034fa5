"""Contact parameters (§2.4) against a direct integration of the spring-dashpot collision."""

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrator.theory import DomainError
from orchestrator.theory.contact import (
    THESIS_KT_RATIO, ContactWarning, check_tangential, contact_parameters, effective_mass,
    impact_overlap, kt_kn_max, normal_stiffness_damping, particle_mass, recommended_time_step,
    restitution_collision_time, static_overlap, tangential_collision_time)

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")


def simulate(kn: float, gamma: float, m: float, v: float) -> tuple[float, float, float]:
    """Integrate m δ'' = -k δ - γ δ' from δ = 0, δ' = v until δ = 0 again: (t_c, e_n, δ_max)."""
    end = lambda t, s: s[0]  # noqa: E731
    end.terminal, end.direction = True, -1
    t_guess = math.pi * math.sqrt(m / kn)
    sol = solve_ivp(lambda t, s: [s[1], -(kn * s[0] + gamma * s[1]) / m], (0, 3 * t_guess), [0.0, v],
                    events=end, rtol=1e-11, atol=1e-14 * v * t_guess, dense_output=True)
    t_c = float(sol.t_events[0][-1])
    t = np.linspace(0, t_c, 20001)
    return t_c, -float(sol.y_events[0][-1][1]) / v, float(np.max(sol.sol(t)[0]))


@pytest.mark.parametrize("pair", ["grain-grain", "grain-wall"])
def test_inversion_reproduces_a_simulated_collision(pair: str) -> None:
    m = particle_mass(0.5e-3, 2500.0)
    m_eff = effective_mass(m, pair)
    assert m_eff == (m / 2 if pair == "grain-grain" else m)
    kn, gamma = normal_stiffness_damping(m_eff, 0.885, 1e-5)
    t_c, e_n, delta_max = simulate(kn, gamma, m_eff, 0.1)
    assert t_c == pytest.approx(1e-5, rel=1e-8)
    assert e_n == pytest.approx(0.885, rel=1e-8)
    assert float(impact_overlap(0.1, kn, gamma, m_eff)) == pytest.approx(delta_max, rel=1e-7)
    assert restitution_collision_time(kn, gamma, m_eff) == pytest.approx((0.885, 1e-5), rel=1e-14)


def test_silbert_parameters() -> None:
    # reduced units m = d = g = 1: k_n = 2e5, γ_n = 50 per unit effective mass (docs/physics.md §5)
    e, t = restitution_collision_time(2e5, 50 * 0.5, 0.5)
    assert t == pytest.approx(4.97e-3, rel=1e-3) and e == pytest.approx(0.88, abs=5e-3)
    e_wall, _ = restitution_collision_time(2e5, 50 * 1.0, 1.0)
    assert e_wall == pytest.approx(0.84, abs=5e-3)


def test_contact_parameters_bundle() -> None:
    p = contact_parameters(0.5e-3, 2500.0, 0.885, 1e-5)
    assert p.kn == pytest.approx(p.m_eff * (math.pi**2 + math.log(0.885) ** 2) / 1e-10)
    assert p.gamma_n_per_mass == pytest.approx(-2 * math.log(0.885) / 1e-5)
    assert p.kt == p.kt_max
    assert p.dt_recommended == pytest.approx(2e-7)
    # same (kn, γ/m_ij) at a wall: m_ij doubles, so t_c grows and e_n drops
    assert p.wall_t_c > p.t_c and p.wall_e_n < p.e_n
    assert set(p.to_dict()) >= {"kn", "gamma_n", "kt_max", "dt_recommended"}


def test_kt_bound_gives_equal_collision_times() -> None:
    m_eff, e_n = 1e-7, 0.885
    kn, _ = normal_stiffness_damping(m_eff, e_n, 1e-5)
    kt = kt_kn_max(e_n) * kn
    assert tangential_collision_time(kt, m_eff) == pytest.approx(1e-5, rel=1e-14)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_tangential(kt * (1 - 1e-12), kn, e_n) >= 1.0
    with pytest.warns(ContactWarning, match="2.12"):
        ratio = check_tangential(THESIS_KT_RATIO * kn, kn, e_n)   # the thesis default
    assert ratio == pytest.approx(0.99924, abs=1e-5)


def test_time_step_and_static_overlap() -> None:
    assert recommended_time_step(1e-5) == pytest.approx(2e-7)
    assert recommended_time_step(1e-5, 1 / 20) == pytest.approx(5e-7)
    # f = π d² P/(Z φ): P = 1000 Pa, d = 1 mm, Z = 6, φ = 0.6 → 8.73e-4 N
    assert float(static_overlap(1000.0, 1e-3, 1e4)) == pytest.approx(math.pi * 1e-3 / 3.6 / 1e4)
    assert float(impact_overlap(1.0, 1e4, 0.0, 1e-6)) == pytest.approx(1e-5)


@pytest.mark.parametrize("call, name", [
    (lambda: normal_stiffness_damping(1e-7, 0.0, 1e-5), "e_n"),
    (lambda: normal_stiffness_damping(1e-7, 1.2, 1e-5), "e_n"),
    (lambda: normal_stiffness_damping(1e-7, 0.9, -1.0), "t_c"),
    (lambda: restitution_collision_time(1.0, 10.0, 1.0), "gamma_n"),
    (lambda: effective_mass(1.0, "wall-wall"), "pair"),
    (lambda: particle_mass(-1.0, 2500.0), "d"),
])
def test_domain_errors(call, name: str) -> None:
    with pytest.raises(DomainError, match=rf"^{name} = "):
        call()
