"""Hard cases stay stable: extreme restitution, created overlaps, grains on the orifice's corner and
edge, a time step far too large, neighbour rebuilds in the middle of contacts."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.analysis.silo import orifice_bounds
from orchestrator.engines.native import NativeEngine, kernels
from orchestrator.engines.native.silo import lattice_positions
from orchestrator.engines.native.system import DemSystem, Wall
from orchestrator.errors import InputError
from orchestrator.execute import execute

from .conftest import D, MASS, R, T_C, floor_grain, law, pair_impact, scene, steps_through


def test_nearly_plastic_impact_is_finite_and_barely_rebounds(tmp_path):
    """e_n = 0.01: γ_n is large (ln e = -4.6) but below critical; the grains separate slowly.
    At t_c/100 the first-order error is ~20 % of e (see test_verification), so only the regime
    is asserted: a rebound, finite, far below 0.05 of the impact speed."""
    m = execute(scene("collision_native", "material.restitution=0.01"), tmp_path).metrics
    assert 0 < m["restitution_measured"] < 0.05


def test_created_overlap_is_relaxed_without_nan():
    """Two grains created 5 % of d into each other are pushed apart; the energy released is the
    spring's, k δ²/2 at most."""
    system = pair_impact(0.885, T_C / 50, closing_speed=1e-9)
    system.x[:, 2] = [-(R - 0.025 * D), R - 0.025 * D]
    system.v[:] = 0.0
    report = system.run(200)
    assert report.status == kernels.OK
    assert np.all(np.isfinite(system.x)) and np.ptp(system.x[:, 2]) > D
    assert system.kinetic_energy() <= 0.5 * system.grain_grain.kn * (0.05 * D) ** 2


def test_created_deep_overlap_is_refused():
    """30 % of d: the run stops at once with the overlap status instead of launching the grains."""
    system = pair_impact(0.885, T_C / 50, closing_speed=1e-9)
    system.x[:, 2] = [-(R - 0.15 * D), R - 0.15 * D]
    report = system.run(200)
    assert report.status == kernels.OVERLAP and report.steps == 1
    assert np.all(np.isfinite(system.x))


def test_time_step_beyond_verlet_stability_is_refused():
    """An explicit numerics.time_step above (2/π) t_c (ω dt > 2) would make velocity Verlet unstable:
    a pressed pair then separates in one step with energy from nowhere, without any NaN to catch."""
    with pytest.raises(InputError, match="numerics.time_step"):
        NativeEngine().check(scene("collision_native", "numerics.time_step=1e-5"))


def test_lattice_grains_never_overlap():
    geo = scene("silo_small_native").geometry
    x = lattice_positions(geo, D, 1500).positions
    gaps = np.linalg.norm(x[:, None] - x[None, :], axis=-1) + np.eye(len(x)) * D
    assert gaps.min() >= D and x[:, 2].min() >= R


@pytest.mark.parametrize("where", ["corner", "edge", "inside the corner"])
def test_grain_on_the_orifice_corner_or_edge_stays_finite(where):
    """A grain exactly on the orifice's corner (x0, y0), on its edge x = x0, or just inside the
    corner (touching both edges) stays finite, tips into the orifice or rests, and never gains
    energy (kinetic + potential + the spring energy of the overlap it starts with)."""
    x0, _, y0, y1 = orifice_bounds(scene("silo_small_native").geometry)
    position = {"corner": (x0, y0, R * 0.999), "edge": (x0, 0.5 * (y0 + y1), R * 0.999),
                "inside the corner": (x0 + 1e-7, y0 + 1e-7, R * 0.999)}[where]
    system = floor_grain(position)
    report = system.run(5000)
    assert report.status == kernels.OK
    assert np.all(np.isfinite(system.x)) and np.all(np.isfinite(system.w))
    overlap = max(R - position[2], 0.0)
    start_energy = MASS * 9.81 * position[2] + 0.5 * system.grain_wall.kn * overlap**2
    assert system.kinetic_energy() + MASS * 9.81 * system.x[0, 2] <= start_energy * (1 + 1e-12)


def test_grain_created_with_its_centre_on_the_rim_is_refused():
    """Centre a nanometre from the orifice's edge line at z = 0: an overlap of nearly R, which
    the overlap bound stops at the first step instead of launching the grain."""
    x0, _, y0, y1 = orifice_bounds(scene("silo_small_native").geometry)
    system = floor_grain((x0 + 1e-9, 0.5 * (y0 + y1), 0.0))
    report = system.run(100)
    assert report.status == kernels.OVERLAP and report.steps == 1
    assert np.all(np.isfinite(system.x))


def test_contact_history_survives_neighbour_rebuilds():
    """A frictional heap of 64 grains settling on a plane: with a skin of 1e-4 d (a rebuild nearly
    every step) the trajectories equal those with the usual 0.25 d skin, because the shear history
    of every listed pair is carried over (forgetting it would change them at order 1)."""
    rng = np.random.default_rng(1)
    grid = (np.arange(4) + 0.5) * 1.1 * D
    x = np.stack(np.meshgrid(grid, grid, grid + 0.6 * D, indexing="ij"), axis=-1).reshape(-1, 3)
    x += rng.uniform(-0.04 * D, 0.04 * D, x.shape)
    runs = []
    for skin in (0.25 * D, 1e-4 * D):
        pair = law(0.5, MASS / 2, 0.5, t_c=1e-4)
        wall = law(0.5, MASS, 0.5, t_c=1e-4)
        system = DemSystem(x=x.copy(), v=np.zeros_like(x), radius=R, mass=MASS, grain_grain=pair, grain_wall=wall,
                           dt=2e-6, skin=skin, walls=[Wall.plane(2, 0.0)], gravity=(0.0, 0.0, -9.81), rotation=True)
        report = system.run(3000)
        runs.append((system.x.copy(), report.builds))
    (a, builds_a), (b, builds_b) = runs
    assert builds_b > 10 * max(builds_a, 1)
    assert np.max(np.abs(a - b)) < 1e-9 * D


def test_lost_grain_is_reported():
    system = pair_impact(0.885, T_C / 50)
    system.bounds = (-D, D, -D, D, -D, D)
    system.v[1] = (0.0, 0.0, 50.0)
    report = system.run(10_000)
    assert report.status == kernels.LOST


def test_walls_only_apply_where_named():
    """No gravity vector, no friction, no rotation: a grain sliding on a plane keeps v_x and ω = 0."""
    pair = law(0.885, MASS, 0.0)
    system = DemSystem(x=np.array([[0.0, 0.0, R * 0.999]]), v=np.array([[0.1, 0.0, 0.0]]), radius=R, mass=MASS,
                       grain_grain=pair, grain_wall=pair, dt=T_C / 50, skin=D / 4, walls=[Wall.plane(2, 0.0)])
    system.run(steps_through(system, 0.1))
    assert system.v[0, 0] == 0.1 and np.all(system.w == 0.0)
