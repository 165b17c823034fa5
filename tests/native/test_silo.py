"""The box silo on the native engine, end to end on a small case (300 grains, a few seconds):
the same metric keys and files as the LIGGGHTS engine, recycling, determinism, periodic sides,
the wall-time limit and the friction extremes µ = 0 and µ = 1."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from orchestrator.engines.base import RunOptions
from orchestrator.engines.native import kernels
from orchestrator.engines.native.silo import silo_system, silo_walls
from orchestrator.errors import SolverError
from orchestrator.execute import execute
from orchestrator.paths import SCENES
from orchestrator.scene import scene_from_dict
from orchestrator.scene.loading import apply_overrides, read_toml

from .conftest import scene

#: A 8d × 8d × 20d box, 4d orifice, 300 grains: small enough for seconds, large enough to flow.
TINY = ("geometry.width_x=4e-3", "geometry.width_y=4e-3", "geometry.height=1e-2", "geometry.orifice_x=2e-3",
        "geometry.orifice_y=2e-3", "geometry.n_grains=300", "numerics.settle_time=0.01",
        "numerics.duration=0.04", "numerics.output_interval=2e-3")
#: The metric keys the LIGGGHTS engine gives silo_small (tests/liggghts) that the native one must give.
SILO_KEYS = {"flow_rate_grains_per_s", "flow_rate_ci95", "orifice_packing_fraction", "n_grains_min",
             "n_grains_max", "steady_window_s", "mean_overlap_over_d", "max_overlap_over_d",
             "profile_peak_vz_m_per_s", "kinematic_b_mean_m", "flow_rate_beverloo_literature",
             "grains_poured", "open_time_s", "particle_steps_per_second"}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    messages = []
    result = execute(scene("silo_small_native", *TINY), tmp_path_factory.mktemp("tiny"),
                     RunOptions(progress=lambda fraction, text: messages.append((fraction, text))))
    return result, messages


def test_small_silo_gives_the_liggghts_metric_keys_and_files(tiny_run):
    result, _ = tiny_run
    m = result.metrics
    assert result.status == "ok" and SILO_KEYS <= set(m)
    assert m["flow_rate_grains_per_s"] > 0 and 0 < m["flow_rate_ci95"] < m["flow_rate_grains_per_s"]
    assert 0.2 < m["orifice_packing_fraction"] < 0.65
    assert 0 < m["mean_overlap_over_d"] < m["max_overlap_over_d"] < 0.2
    for name in ("tables/flow.csv", "tables/orifice_packing.csv", "tables/velocity_profiles.csv",
                 "figures/discharge.png", "work/flow.txt", "logs/native.log"):
        assert (result.run_dir / name).exists(), name
    assert json.loads((result.run_dir / "metrics.json").read_text())["engine"] == "native"


def test_recycling_keeps_the_grain_count(tiny_run):
    m = tiny_run[0].metrics
    assert m["n_grains_min"] == m["n_grains_max"] == 300
    assert m["grains_discharged"] > 20  # they did leave, and came back


def test_progress_reports_time_rate_and_eta(tiny_run):
    messages = tiny_run[1]
    assert messages and all(0 <= f <= 1 for f, _ in messages)
    assert all("steps/s" in text and "ETA" in text for _, text in messages)


def test_same_seed_same_grains_and_trajectories():
    runs = []
    for _ in range(2):
        system, _, _ = silo_system(scene("silo_small_native", *TINY))
        system.run(500)
        runs.append(system.x.copy())
    assert np.array_equal(runs[0], runs[1])
    other, _, _ = silo_system(scene("silo_small_native", *TINY, "seed=7"))
    assert not np.array_equal(other.x, silo_system(scene("silo_small_native", *TINY))[0].x)


def test_wall_time_limit_stops_with_a_solver_error_and_keeps_the_record(tmp_path):
    with pytest.raises(SolverError, match="wall_time_limit"):
        execute(scene("silo_small_native", *TINY), tmp_path, RunOptions(wall_time_limit=0.3))
    run_dir = next(tmp_path.iterdir())
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "failed"
    assert (run_dir / "work" / "flow.txt").exists() and (run_dir / "logs" / "native.log").exists()


def test_periodic_sides_have_no_side_walls_and_run():
    silo = scene("silo_small_native", *TINY, "geometry.periodic_x=true", "geometry.periodic_y=true")
    system, levels, _ = silo_system(silo)
    kinds = [w.kind for w in silo_walls(silo.geometry, levels)]
    assert kinds.count(kernels.PLANE) == 1  # the catch plane only
    assert kinds.count(kernels.RIM) == 4
    report = system.run(3000)
    assert report.status == kernels.OK and np.all(np.isfinite(system.x))
    assert np.all((system.x[:, :2] >= 0) & (system.x[:, :2] <= 4e-3 + 1e-3))  # wrapped at rebuilds


@pytest.mark.parametrize("mu", [0.0, 1.0])
def test_friction_extremes_discharge_stably(tmp_path, mu):
    """µ = 0 (no tangential force at all) and µ = 1: the short discharge completes with finite,
    bounded overlaps."""
    m = execute(scene("silo_small_native", *TINY, f"material.friction={mu}", f"material.wall_friction={mu}",
                      "numerics.duration=0.02"), tmp_path).metrics
    # 20 ms is still the start-up: the stationarity test may withhold a steady Q, the count is there
    assert m["grains_discharged"] > 0 and m["max_overlap_over_d"] < 0.2


def test_without_recycling_the_grains_leave(tmp_path):
    silo = scene("silo_small_native", *TINY, 'effects=["gravity","friction","wall_friction","rotation"]',
                 "numerics.duration=0.02")
    result = execute(silo, tmp_path)
    flow = pd.read_csv(result.run_dir / "tables" / "flow.csv")
    assert flow["atoms"].iloc[-1] < 300 and flow["atoms"].is_monotonic_decreasing


def test_particles_vtk_writes_every_grain_of_each_snapshot(tmp_path):
    pyvista = pytest.importorskip("pyvista")
    silo = scene("silo_small_native", *TINY, 'outputs=["particles_vtk"]', "numerics.duration=0.01")
    result = execute(silo, tmp_path)
    files = sorted((result.run_dir / "work" / "vtk").glob("grains_*.vtp"))
    assert len(files) == result.metrics["snapshots"] == 5
    cloud = pyvista.read(files[-1])
    assert cloud.n_points == 300 and {"radius", "velocity", "omegay"} <= set(cloud.point_data.keys())


def test_hertz_and_rolling_friction_discharge_stably(tmp_path):
    """The silo with LIGGGHTS's hertz law (E = 5e6 Pa, the softest LIGGGHTS accepts) and rolling
    friction µ_r = 0.05: the short discharge completes, flows and keeps overlaps bounded."""
    raw = apply_overrides(read_toml(SCENES / "silo_small_native.toml"),
                          [*TINY, 'material.contact_model="hertz"', "material.youngs_modulus=5e6",
                           "material.rolling_friction=0.05", "numerics.duration=0.015", "geometry.height=7e-3",
                           "numerics.settle_time=0.005",
                           'effects=["gravity","friction","wall_friction","rotation","rolling_friction","recycling"]'])
    del raw["material"]["contact_time"]
    m = execute(scene_from_dict(raw), tmp_path).metrics
    # 15 ms is still the start-up: the stationarity test may withhold a steady Q, the count is there
    assert m["grains_discharged"] > 0 and m["max_overlap_over_d"] < 0.2


def test_target_precision_stops_the_discharge_once_q_is_known(tmp_path):
    """numerics.target_precision: between two chunks the shared stop rule looks at the flow record;
    the discharge ends as soon as Q's relative 95 % half-width meets the target, with the same
    early-stop metrics as the LIGGGHTS engine."""
    m = execute(scene("silo_small_native", *TINY, "numerics.duration=0.5", "numerics.target_precision=0.25"),
                tmp_path).metrics
    assert m["stopped_early"] is True
    assert m["discharge_simulated_s"] < 0.5 and m["discharge_time_saved_s"] > 0
    assert m["stop_decision_relative_ci95"] <= 0.25
    assert m["flow_rate_relative_ci95"] <= 0.25 * 1.1  # the final estimate, a few samples later


def test_quasi_2d_slot_silo_periodic_in_y_discharges(tmp_path):
    """periodic_y with an orifice across the whole depth (a slot): only the two x edges are rims,
    and the discharge runs end to end with N kept."""
    silo = scene("silo_small_native", *TINY, "geometry.periodic_y=true", "geometry.orifice_y=4e-3",
                 "numerics.duration=0.03")
    _, levels, _ = silo_system(silo)
    assert [w.kind for w in silo_walls(silo.geometry, levels)].count(kernels.RIM) == 2
    m = execute(silo, tmp_path).metrics
    assert m["flow_rate_grains_per_s"] > 0 and m["n_grains_min"] == m["n_grains_max"] == 300
