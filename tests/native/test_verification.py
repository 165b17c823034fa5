"""Verification of the native kernels against closed forms (the standard DEM cases in the spirit
of Chung & Ooi 2011): normal impacts, energy conservation, oblique impacts, a sliding sphere."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from orchestrator.analysis.collision import measure_collision
from orchestrator.engines.native.system import DemSystem, PairLaw, Wall

from .conftest import D, MASS, R, T_C, law, pair_impact, steps_through, wall_impact

#: Impact phases: where the contact starts and ends inside a time step changes the error (the
#: last step in contact may hold up to v dt of overlap), so each error is averaged over these
#: offsets of the initial gap, in steps (half-offsets: a contact starting exactly on a step is
#: a rounding-error coin flip).
PHASES = (np.arange(16) + 0.5) / 16


def _normal_impact_errors(make, e_n: float, dt_fraction: float) -> tuple[float, float, float]:
    """Mean and largest |e/e_n - 1| (e from the free-flight velocities before and after) and the
    largest |t_c,measured/t_c - 1| over PHASES."""
    errors_e, errors_t = [], []
    for phase in PHASES:
        system = make(e_n, dt_fraction * T_C, phase=phase)
        single = system.x.shape[0] == 1
        report = system.run(steps_through(system, 0.2), trace_grains=system.x.shape[0])
        trace = report.trace
        t = (np.arange(trace.shape[0]) + 1) * system.dt
        if single:
            separation, velocity, distance = trace[:, 0, 2], trace[:, 0, 5], R
        else:
            separation, velocity, distance = trace[:, 1, 2] - trace[:, 0, 2], trace[:, 1, 5] - trace[:, 0, 5], D
        measured = measure_collision(t, separation, distance, velocity)
        errors_e.append(abs(-velocity[-1] / velocity[0] / e_n - 1.0))
        errors_t.append(abs(measured.contact_time / T_C - 1.0))
    return float(np.mean(errors_e)), float(np.max(errors_e)), float(np.max(errors_t))


#: Measured at dt = t_c/100 (mean |error| in e, largest in t_c), identical for grain-wall and
#: grain-grain (same e_n, t_c on their own m_ij): e 8.5e-2, 7.1e-3, 3.5e-4, 2.7e-6 and t_c 1.2e-3,
#: 3.4e-3, 6.5e-4, 9.1e-5 for e_n = 0.05, 0.5, 0.885, 0.99. The bounds leave 30 % headroom.
E_BOUND = {0.05: 0.11, 0.5: 0.0092, 0.885: 4.6e-4, 0.99: 3.5e-6}
TC_BOUND = {0.05: 1.5e-3, 0.5: 4.4e-3, 0.885: 8.5e-4, 0.99: 1.2e-4}


@pytest.mark.parametrize("make", [wall_impact, pair_impact], ids=["grain-wall", "grain-grain"])
@pytest.mark.parametrize("e_n", [0.05, 0.5, 0.885, 0.99])
def test_normal_impact_restitution_and_contact_time_first_order_in_dt(make, e_n):
    """The error is first order in dt: the dashpot acts on the half-step velocity and the last
    step in contact carries up to v dt of overlap. Halving dt halves it (measured ratios 1.99-2.02;
    2.6-3.1 for e_n = 0.99, where the second-order part of the error still shows)."""
    e_100, _, t_100 = _normal_impact_errors(make, e_n, 0.01)
    e_200, _, t_200 = _normal_impact_errors(make, e_n, 0.005)
    assert e_100 < E_BOUND[e_n] and t_100 < TC_BOUND[e_n]
    high = 3.5 if e_n > 0.9 else 2.3
    assert 1.8 < e_100 / e_200 < high
    assert 1.7 < t_100 / t_200 < high


def test_elastic_impact_returns_the_energy_third_order_in_dt():
    """e_n = 1, µ = 0: the velocity-Verlet error on e is O(dt³) (mean 1.0e-6 at t_c/100, 1.3e-7 at
    t_c/200; largest 1.9e-6, 2.4e-7), so the kinetic energy, (1 + error)² - 1, comes back to 1e-6 at
    dt = t_c/200 for every phase; t_c is second order without damping (4.1e-5, 1.0e-5)."""
    e_100, _, t_100 = _normal_impact_errors(wall_impact, 1.0, 0.01)
    e_200, largest_200, t_200 = _normal_impact_errors(wall_impact, 1.0, 0.005)
    assert (1.0 + largest_200) ** 2 - 1.0 < 1e-6
    assert 6.0 < e_100 / e_200 < 10.0  # 2³ = 8
    assert 3.5 < t_100 / t_200 < 4.5  # 2² = 4


MU_OBLIQUE = 0.1
E_OBLIQUE = 0.885


def _oblique(theta_deg: float) -> tuple[float, float, float]:
    """(v_t'/v_t, ω' R / v_t, v_n) after a wall impact at incidence ``theta_deg`` from the normal."""
    theta = math.radians(theta_deg)
    speed = 0.2
    vn, vt = speed * math.cos(theta), speed * math.sin(theta)
    system = wall_impact(E_OBLIQUE, T_C / 100, v_normal=vn, v_tangential=vt, mu=MU_OBLIQUE, rotation=True)
    system.run(steps_through(system, vn))
    return system.v[0, 0] / vt, system.w[0, 1] * R / vt, vn


@pytest.mark.parametrize("theta", [25, 30, 40, 50, 60, 70, 80])
def test_oblique_impact_slides_as_a_rigid_body_at_large_angles(theta):
    """Sliding throughout: Δv_t = -µ(1+e)v_n, ω' R = (5/2) µ(1+e) v_n (solid sphere). Measured errors
    ≤ 6.5e-4 in v_t' and ≤ 2.5e-3 in ω' (the lever arm is R - δ/2, as in LIGGGHTS)."""
    ratio_v, ratio_w, vn = _oblique(theta)
    vt = 0.2 * math.sin(math.radians(theta))
    impulse = MU_OBLIQUE * (1 + E_OBLIQUE) * vn / vt
    assert ratio_v == pytest.approx(1.0 - impulse, rel=1.5e-3)
    assert ratio_w == pytest.approx(2.5 * impulse, rel=4e-3)


@pytest.mark.parametrize("theta", [5, 10, 15])
def test_oblique_impact_sticks_at_small_angles(theta):
    """Sticking: with k_t = 2/7 k_n and γ_t = 0 the tangential spring on the reduced mass (2/7) m has
    the normal contact's period, so the slip u = v_t - ωR is reversed by the end of the contact:
    v_t' = v_t - (2/7)(2u)  = (3/7) v_t and ω' R = (10/7) v_t (measured within 0.5 %)."""
    ratio_v, ratio_w, _ = _oblique(theta)
    assert ratio_v == pytest.approx(3 / 7, rel=0.01)
    assert ratio_w == pytest.approx(10 / 7, rel=0.01)


def test_oblique_impact_transition_angle():
    """Between the regimes the rebound follows whichever predicts less tangential loss; they meet
    at tan θ_t = (7/4) µ (1+e) (the sticking line 3/7 meets the sliding line 1 - µ(1+e)/tan θ), not at
    the rigid-body rolling limit tan θ = (7/2) µ (1+e). Grid of 0.5°: the last angle still sticking
    (v_t'/v_t within 2 % of 3/7) and the first sliding (within 2 %) bracket θ_t to 2.5°."""
    theta_t = math.degrees(math.atan(1.75 * MU_OBLIQUE * (1 + E_OBLIQUE)))
    angles = np.arange(12.0, 26.0, 0.5)
    ratios = np.array([_oblique(a)[0] for a in angles])
    sliding = 1.0 - MU_OBLIQUE * (1 + E_OBLIQUE) / np.tan(np.radians(angles))
    sticks = angles[np.abs(ratios / (3 / 7) - 1) < 0.02]
    slides = angles[np.abs(ratios / sliding - 1) < 0.02]
    assert sticks.max() < theta_t + 2.5 and slides.min() > theta_t - 2.5
    assert sticks.max() < slides.min() + 1.0


def test_sphere_sliding_on_a_plane_starts_rolling_at_two_sevenths():
    """A sphere launched at v0 without spin on a plane: friction decelerates it at µg and spins it
    up until v = ωR at t* = 2 v0/(7 µ g), then it rolls at 5/7 v0. Measured: deceleration to 1e-10,
    t* to 1e-3, final v and ωR to 6e-4."""
    mu, g, v0 = 0.5, 9.81, 0.1
    pair = law(0.885, MASS, mu)
    z0 = R - MASS * g / pair.kn  # resting overlap: no bounce at the start
    system = DemSystem(x=np.array([[0.0, 0.0, z0]]), v=np.array([[v0, 0.0, 0.0]]), radius=R, mass=MASS,
                       grain_grain=pair, grain_wall=pair, dt=T_C / 50, skin=D / 4,
                       walls=[Wall.plane(2, 0.0)], rotation=True, gravity=(0.0, 0.0, -g))
    t_star = 2 * v0 / (7 * mu * g)
    steps = int(1.5 * t_star / system.dt)
    trace = system.run(steps, trace_grains=1).trace
    t = (np.arange(steps) + 1) * system.dt
    vx, spin = trace[:, 0, 3], trace[:, 0, 7] * R
    rolling = t[np.argmax(np.abs(vx - spin) < 1e-3 * v0)]
    sliding = t < 0.8 * t_star
    deceleration = -np.polyfit(t[sliding], vx[sliding], 1)[0]
    assert deceleration == pytest.approx(mu * g, rel=1e-6)
    assert rolling == pytest.approx(t_star, rel=5e-3)
    assert vx[-1] == pytest.approx(5 / 7 * v0, rel=3e-3)
    assert spin[-1] == pytest.approx(5 / 7 * v0, rel=3e-3)


def test_rolling_friction_decelerates_a_rolling_sphere_at_five_sevenths_mu_r_g():
    """LIGGGHTS's rolling_friction cdt: a torque µ_r k_n δ R against the spin. A sphere rolling
    without slip (v = ωR) on a plane then decelerates at (5/7) µ_r g (the torque µ_r m g R shared
    between translation and rotation, I = (2/5) m R²). Measured: to 1e-7."""
    mu, mu_roll, g, v0 = 0.5, 0.05, 9.81, 0.1
    pair = replace(law(0.885, MASS, mu), rolling=mu_roll)
    system = DemSystem(x=np.array([[0.0, 0.0, R - MASS * g / pair.kn]]), v=np.array([[v0, 0.0, 0.0]]),
                       w=np.array([[0.0, v0 / R, 0.0]]), radius=R, mass=MASS, grain_grain=pair, grain_wall=pair,
                       dt=T_C / 50, skin=D / 4, walls=[Wall.plane(2, 0.0)], rotation=True, gravity=(0.0, 0.0, -g))
    steps = int(0.03 / system.dt)
    trace = system.run(steps, trace_grains=1).trace
    t = (np.arange(steps) + 1) * system.dt
    rolling = t > 0.002  # after the start's small transient
    deceleration = -np.polyfit(t[rolling], trace[rolling, 0, 3], 1)[0]
    assert deceleration == pytest.approx(5 / 7 * mu_roll * g, rel=1e-5)
    assert np.allclose(trace[rolling, 0, 3], trace[rolling, 0, 7] * R, rtol=1e-3)  # still rolling


def test_dilute_elastic_gas_in_a_periodic_box_keeps_its_energy():
    """64 elastic frictionless grains in a periodic box (walls only at z), no gravity, 1e5 steps at
    t_c/50: the kinetic energy drifts by < 1e-5 (measured 5.4e-7: each collision errs by ~1e-5
    at this dt, with random signs, and most steps are free flight) and nothing is lost."""
    rng = np.random.default_rng(3)
    side = 8 * D
    grid = (np.arange(4) + 0.5) * side / 4
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    v = rng.normal(0.0, 0.05, x.shape)
    elastic = law(1.0, MASS / 2)
    wall = PairLaw(law(1.0, MASS).kn, 0.0, 0.0, 0.0, 0.0, False)
    system = DemSystem(x=x, v=v, radius=R, mass=MASS, grain_grain=elastic, grain_wall=wall, dt=T_C / 50,
                       skin=D / 4, walls=[Wall.plane(2, 0.0), Wall.plane(2, side)],
                       periodic=(True, True), box=(side, side))
    before = system.kinetic_energy()
    report = system.run(100_000)
    assert report.status == 0 and report.builds > 10
    assert abs(system.kinetic_energy() / before - 1) < 1e-5
    assert np.all(np.isfinite(system.x)) and np.all((system.x[:, 2] > 0) & (system.x[:, 2] < side))

