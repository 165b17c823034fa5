"""Analysis functions on inputs whose answer is known exactly (no solver)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from orchestrator.analysis.collision import measure_collision
from orchestrator.analysis.discharge import steady_window
from orchestrator.analysis.precision import batch_means, sampled_rates
from orchestrator.analysis.packing import slab_packing_fraction, sphere_slab_volume
from orchestrator.analysis.profiles import average_profile, fit_b_of_z, profile_sums
from orchestrator.theory.silo import kinematic_velocity


@pytest.mark.parametrize("c", [-0.7, -0.2, 0.0, 0.3, 0.55, 0.95, 1.4])
def test_sphere_slab_volume_matches_quadrature(c):
    r, a, b = 0.5, 0.1, 0.9
    exact, _ = quad(lambda z: math.pi * max(r * r - (z - c) ** 2, 0.0), a, b, points=[c - r, c + r])
    assert sphere_slab_volume(np.array([c]), r, a, b)[0] == pytest.approx(exact, rel=1e-12, abs=1e-15)


def test_sphere_slab_volume_limits():
    r = 0.3
    assert sphere_slab_volume(np.array([0.0]), r, -1, 1)[0] == pytest.approx(4 / 3 * math.pi * r**3)
    assert sphere_slab_volume(np.array([0.0]), r, 0, 1)[0] == pytest.approx(2 / 3 * math.pi * r**3)
    assert sphere_slab_volume(np.array([5.0]), r, 0, 1)[0] == 0.0


def test_slab_packing_of_a_simple_cubic_lattice():
    """Simple cubic lattice of spacing d: φ = π/6 in any slab of whole layers."""
    d = 1.0
    g = np.arange(0.5, 10, d)
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    phi = slab_packing_fraction(x, y, z, d / 2, (2.0, 8.0, 2.0, 8.0), 3.0, 5.0)
    assert phi == pytest.approx(math.pi / 6, rel=1e-12)


def test_steady_window_finds_the_end_of_a_transient():
    t = np.linspace(0, 1, 2001)
    rng = np.random.default_rng(1)
    count = np.where(t < 0.2, 0.0, 1000 * (t - 0.2)) + rng.normal(0, 0.3, t.size)
    window = steady_window(t, count)
    assert 0.2 <= window.start <= 0.3 and window.end == 1.0 and "MSER" in window.criterion
    rate = batch_means(sampled_rates(t, count, window.start, window.end))
    assert abs(rate.mean - 1000) < rate.ci95 < 20


def test_batch_ci_covers_the_true_rate():
    """A Poisson discharge at 500/s: the 95 % CI covers 500 in about 95 % of realisations."""
    rng = np.random.default_rng(7)
    covered = 0
    for _ in range(200):
        arrivals = np.cumsum(rng.exponential(1 / 500, 400))
        t = np.linspace(0, arrivals[-1] * 0.99, 1000)
        count = np.searchsorted(arrivals, t)
        est = batch_means(sampled_rates(t, count))
        covered += abs(est.mean - 500) <= est.ci95
    assert 0.88 <= covered / 200 <= 0.99


def test_collision_measurement_of_an_analytic_damped_contact():
    """Linear spring-dashpot, solved exactly: the measurement returns its e_n and t_c."""
    e, tc, v0, gap = 0.8, 1e-3, 1.0, 1e-4
    gamma = -2 * math.log(e) / tc
    omega = math.pi / tc
    t = np.linspace(0, gap / v0 + 1.5 * tc, 4001)
    tau = t - gap / v0
    delta = np.where(tau > 0, v0 / omega * np.exp(-gamma * tau / 2) * np.sin(omega * tau), v0 * tau)
    ddelta = np.where(tau > 0, v0 * np.exp(-gamma * tau / 2) * (np.cos(omega * tau) - gamma / (2 * omega) * np.sin(omega * tau)), v0)
    after = tau > tc
    v_out = v0 * e
    delta = np.where(after, -v_out * (tau - tc), delta)
    ddelta = np.where(after, -v_out, ddelta)
    m = measure_collision(t, 1.0 - delta, 1.0, -ddelta)
    assert m.restitution == pytest.approx(e, rel=1e-3) and m.contact_time == pytest.approx(tc, rel=1e-3)


def test_kinematic_fit_recovers_b():
    b_true, q = 1.5e-3, 2e-5
    heights = np.array([2e-3, 5e-3, 1e-2])
    x_grid = np.linspace(-0.02, 0.02, 161)
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.02, 0.02, 60000)
    sums = [profile_sums(heights, x_grid, 1e-3, 1e-4, x, np.full_like(x, zk), -kinematic_velocity(x, zk, b_true, q, dim=2))
            for zk in heights]  # one "snapshot" per height
    profiles = average_profile(sum(s[0] for s in sums), sum(s[1] for s in sums))
    fit = fit_b_of_z(heights, x_grid, profiles, 0.0)
    np.testing.assert_allclose(fit.b, b_true, rtol=0.03)


def test_grain_overlaps_exact_on_a_constructed_pair_set():
    from orchestrator.analysis.overlaps import grain_overlaps

    d = 1e-3
    # three grains on a line: gaps of d - 1e-5 (overlap 1e-5) and d - 3e-5 (overlap 3e-5); a far one
    x = np.array([0.0, d - 1e-5, 2 * d - 4e-5, 10 * d])
    o = grain_overlaps(x, np.zeros(4), np.zeros(4), d / 2)
    assert o.contacts == 2
    assert o.mean == pytest.approx(2e-5, rel=1e-9) and o.max == pytest.approx(3e-5, rel=1e-9)
    assert grain_overlaps(np.array([0.0, 2 * d]), np.zeros(2), np.zeros(2), d / 2).contacts == 0


def test_snapshot_series_window_equals_a_pass_over_only_those_snapshots():
    from orchestrator.analysis.silo_snapshots import SiloProbe, SiloSnapshotSeries

    d = 1e-3
    probe = SiloProbe(orifice=(0.004, 0.006, 0.0, 0.01), slab_height=d, heights=np.array([2 * d, 4 * d]),
                      x_grid=np.linspace(0, 0.01, 41), band=d, kernel=d / 2, overlap_every=2)
    rng = np.random.default_rng(7)
    snaps = [(0.01 * k, *rng.uniform(0, 0.01, (3, 400)), rng.normal(-0.1, 0.02, 400), np.full(400, d / 2))
             for k in range(10)]
    whole = SiloSnapshotSeries(probe)
    for snap in snaps:
        whole.add(*snap)
    part = SiloSnapshotSeries(probe)
    for snap in snaps[3:8]:
        part.add(*snap)
    steady = whole.window(0.03, 0.07)
    assert steady.snapshots == 5 and whole.snapshots == 10
    np.testing.assert_allclose(steady.packing, [slab_packing_fraction(*s[1:4], s[5], probe.orifice, 0, d) for s in snaps[3:8]])
    np.testing.assert_allclose(steady.profiles, part.window().profiles, rtol=1e-12)
    # overlaps were sampled on snapshots 0, 2, 4, 6, 8 of the whole run: 4 and 6 are in the window
    assert steady.overlap_mean.size == 2
    assert whole.window(1.0, 2.0).snapshots == 0 and np.isnan(whole.window(1.0, 2.0).profiles).all()


def _flow_table(rate: float, opening: float, t_end: float = 0.5) -> "pd.DataFrame":
    """A discharge that starts ``opening`` s after the orifice opens, then runs at ``rate``/s."""
    import pandas as pd

    t = np.linspace(0.0, t_end, 501)
    count = np.floor(np.maximum(t - opening, 0.0) * rate)
    return pd.DataFrame({"t": t, "count": count, "mass": count * 1e-7, "atoms": np.full(t.size, 1500),
                         "inside": 1500 - np.minimum(count, 80)})


def test_flow_metrics_of_a_known_discharge(tmp_path):
    """An engine-agnostic flow table at 2000 grains/s after a 0.05 s start: Q to the quantisation
    of the count (one grain over the ≥ 0.25 s window is < 0.2 % of it, and the batches' errors
    alternate), the window after the start,
    the N range, and the tables every engine writes."""
    import pandas as pd

    from orchestrator.analysis.silo import flow_metrics
    from orchestrator.io.rundir import RunDirectory

    from .conftest import scene

    run = RunDirectory(tmp_path, scene("silo_small"))
    metrics, window = flow_metrics(run, _flow_table(2000.0, 0.05))
    assert metrics["flow_rate_grains_per_s"] == pytest.approx(2000.0, rel=5e-4)
    assert metrics["flow_rate_kg_per_s"] == pytest.approx(2000.0 * 1e-7, rel=5e-4)
    # MSER discards at most the first half of the record
    assert 0.05 <= window[0] <= 0.25 and window[1] == 0.5 and metrics["steady_window_s"] == list(window)
    assert metrics["n_grains_min"] == metrics["n_grains_max"] == 1500 and metrics["n_grains_in_silo_min"] == 1420
    assert metrics["grains_discharged"] == 900
    blocks = pd.read_csv(run.tables / "flow_rate_blocks.csv")
    # each batch rate is 2000/s to one grain of quantisation in its batch
    assert len(blocks) == metrics["flow_rate_batches"] >= 10
    assert np.allclose(blocks["rate_grains_per_s"], 2000.0, atol=1.0 / metrics["flow_rate_block_length_s"])
    assert list(pd.read_csv(run.tables / "flow.csv").columns) == ["t", "count", "mass", "atoms", "inside"]
    assert (run.figures / "discharge.png").exists() and (run.figures / "n_grains.png").exists()
    with pytest.raises(ValueError, match="no column inside"):
        flow_metrics(run, _flow_table(2000.0, 0.05).drop(columns="inside"))


def test_particle_metrics_of_a_simple_cubic_lattice(tmp_path):
    """Grains of a simple cubic lattice of spacing d fill the box: φ above the orifice is π/6
    exactly (the orifice's edges fall between lattice columns, the slab holds one whole layer),
    grains touch without overlapping, and Beverloo's yardstick uses that measured φ."""
    from orchestrator.analysis.silo import discharge_metrics, literature_flow_rate, silo_probe
    from orchestrator.analysis.silo_snapshots import SiloSnapshotSeries
    from orchestrator.io.rundir import RunDirectory

    from .conftest import scene

    silo = scene("silo_small", "outputs=['flow_rate', 'orifice_packing']")
    d, geo = silo.material.diameter, silo.geometry
    run = RunDirectory(tmp_path, silo)
    xs = np.arange(0.5, 12) * d  # the box is 12 d wide, the orifice [3.5 d, 8.5 d]
    x, y, z = (a.ravel() for a in np.meshgrid(xs, xs, np.arange(0.5, 10) * d, indexing="ij"))
    series = SiloSnapshotSeries(silo_probe(silo, expected_fill=10 * d, planned_snapshots=20, radii=True))
    t_open = 0.1
    for k in range(20):
        series.add(t_open + 0.025 * k, x, y, z, None, np.full(x.size, d / 2))
    metrics = discharge_metrics(silo, run, _flow_table(2000.0, 0.05), series, t_open, assumed_packing=0.6)
    assert metrics["orifice_packing_fraction"] == pytest.approx(math.pi / 6, rel=1e-12)
    assert 0 < metrics["orifice_packing_samples"] < 20  # only the snapshots in the steady window
    # touching grains: overlaps are rounding errors of the lattice positions (≈ 1e-16 d)
    assert metrics["max_overlap_over_d"] < 1e-12 and metrics["snapshots"] == 20
    assert metrics["flow_rate_beverloo_literature"] == pytest.approx(literature_flow_rate(silo, math.pi / 6), rel=1e-12)
    assert geo.orifice_x == 5 * d and (run.tables / "orifice_packing.csv").exists()
