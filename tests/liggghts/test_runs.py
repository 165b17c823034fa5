"""Real LIGGGHTS runs through the pipeline: a binary collision and the small silo end to end."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from orchestrator.execute import execute

from .conftest import hertz_collision, requires_liggghts, scene


@requires_liggghts
@pytest.mark.parametrize("target", ["grain", "wall"])
def test_collision_gives_requested_restitution_and_contact_time(tmp_path, target):
    result = execute(scene("collision_liggghts", f'geometry.target="{target}"'), tmp_path)
    m = result.metrics
    assert abs(m["restitution_measured"] / m["restitution_requested"] - 1) < 0.005
    assert abs(m["contact_time_measured"] / m["contact_time_requested"] - 1) < 0.01
    assert m["contact_time_requested"] == pytest.approx(1e-5)


@requires_liggghts
def test_collision_with_gravity_onto_a_wall(tmp_path):
    """Gravity along the impact: the pre/post velocities are read at the contact instants."""
    m = execute(scene("collision_liggghts", 'geometry.target="wall"', 'effects=["gravity"]'), tmp_path).metrics
    assert abs(m["restitution_relative_error"]) < 0.005 and abs(m["contact_time_relative_error"]) < 0.01


@requires_liggghts
def test_small_silo_end_to_end(silo_small_run):
    result, seconds = silo_small_run
    m = result.metrics
    assert seconds < 180
    assert result.status == "ok"
    assert m["flow_rate_grains_per_s"] > 0 and np.isfinite(m["flow_rate_ci95"]) and m["flow_rate_ci95"] > 0
    assert m["flow_rate_ci95"] < 0.3 * m["flow_rate_grains_per_s"]
    assert 0.3 < m["orifice_packing_fraction"] < 0.65
    assert (m["n_grains_max"] - m["n_grains_min"]) <= 0.01 * m["n_grains_max"]
    assert abs(m["n_grains_max"] / 1500 - 1) < 0.01
    start, end = m["steady_window_s"]
    assert 0 <= start < end and end - start > 0.1
    assert json.loads((result.run_dir / "metrics.json").read_text())["flow_rate_grains_per_s"] == m["flow_rate_grains_per_s"]
    # overlaps are measured, not assumed: positive, and the mean far below the max
    assert 0 < m["mean_overlap_over_d"] < m["max_overlap_over_d"] < 0.2


@requires_liggghts
def test_small_silo_velocity_profiles_peak_above_the_orifice(silo_small_run):
    result, _ = silo_small_run
    m = result.metrics
    d = 5e-4
    # fastest downward flow within a grain of the orifice axis, at every height
    assert all(abs(off) <= d for off in m["profile_peak_offset_m"])
    # and it slows down with height (the kinematic model's spreading)
    vz = np.array(m["profile_peak_vz_m_per_s"])
    assert vz[0] < vz[-1] < 0
    assert all(b is None or b > 0 for b in m["kinematic_b_m"])


def _png_size(path) -> tuple[int, int]:
    """(width, height) [px] from a PNG's IHDR chunk; fails on anything that is not a PNG."""
    import struct

    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


@requires_liggghts
def test_small_silo_archives_deck_meshes_logs_tables_figures(silo_small_run):
    """What the run directory holds is what the run did: the scene's deck, the meshes of its
    floor, the whole screen, tables consistent with the metrics, and real figures."""
    import pandas as pd

    from orchestrator.engines.liggghts.deck import build_deck

    result, _ = silo_small_run
    run_dir, m = result.run_dir, result.metrics
    assert (run_dir / "work/in.liggghts").read_text() == build_deck(scene("silo_small")).text
    # 16 floor triangles around the orifice (a conforming 4 × 4 grid less the hole), 2 for the counting plane
    assert (run_dir / "work/floor.stl").read_text().count("facet normal") == 16
    assert (run_dir / "work/count.stl").read_text().count("facet normal") == 2
    screen = (run_dir / "logs/liggghts.screen").read_text()
    for marker in ("grainflow: filled 1500 grains", "grainflow: opened at t =", "grainflow: discharge done"):
        assert marker in screen, marker
    assert "Loop time of" in (run_dir / "logs/log.liggghts").read_text()
    flow = pd.read_csv(run_dir / "tables/flow.csv")
    assert {"t", "count", "mass", "atoms", "inside"} <= set(flow.columns)
    assert (flow["count"].diff().dropna() >= 0).all() and flow["count"].iloc[-1] == m["grains_discharged"]
    assert flow["t"].iloc[0] >= 0 and flow["t"].iloc[-1] == pytest.approx(0.2, rel=0.02)  # the duration
    profiles = pd.read_csv(run_dir / "tables/velocity_profiles.csv")
    assert list(profiles.columns) == ["z", "x", "vz"]
    assert sorted(profiles["z"].unique()) == pytest.approx(m["profile_heights_m"])
    assert profiles["vz"].min() == pytest.approx(min(m["profile_peak_vz_m_per_s"]))
    for name in ("discharge", "velocity_profiles", "kinematic_b", "orifice_packing", "n_grains"):
        width, height = _png_size(run_dir / f"figures/{name}.png")
        assert width >= 300 and height >= 200, name


@requires_liggghts
def test_small_silo_under_mpirun_two_ranks(tmp_path):
    """mpirun -np 2 with an x split (a z split would leave one rank idle above the fill)."""
    from orchestrator.engines import RunOptions

    result = execute(scene("silo_small", "numerics.duration=0.06", "outputs=['flow_rate']"), tmp_path,
                     RunOptions(np=2))
    m = result.metrics
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(r"^processors\s+2 1 1\s*$", deck, flags=re.M)
    assert "Loop time of" in (result.run_dir / "logs" / "liggghts.screen").read_text()
    assert m["np"] == 2 and m["flow_rate_grains_per_s"] > 0
    assert abs(m["n_grains_max"] / 1500 - 1) < 0.01 and m["n_grains_min"] >= 0.99 * 1500


@requires_liggghts
def test_hertz_collision_gives_requested_restitution_and_hertz_contact_time(tmp_path):
    """contact_model = 'hertz': LIGGGHTS derives k_n(δ), γ_n(δ) from E, ν and e_n; the run gives back
    e_n, and t_c matches the Hertz estimate at the impact speed (Johnson 1985) that sets dt."""
    result = execute(hertz_collision(youngs_modulus=1e7, poisson_ratio=0.3), tmp_path)
    m = result.metrics
    assert re.search(r"^pair_style\s+gran model hertz ", (result.run_dir / "work" / "in.liggghts").read_text(), flags=re.M)
    assert abs(m["restitution_measured"] / 0.885 - 1) < 0.01
    # the damped Hertz contact lasts a little longer than the elastic estimate
    assert 1.0 < m["contact_time_measured"] / m["contact_time_requested"] < 1.15


@requires_liggghts
def test_quasi_2d_periodic_silo_discharges(tmp_path):
    """periodic_y with a slot orifice across the whole depth: a quasi-2-D silo (thesis §3.4)."""
    result = execute(
        scene("silo_small", "geometry.periodic_y=true", "geometry.width_y=2e-3", "geometry.orifice_y=2e-3",
              "geometry.n_grains=600", "numerics.duration=0.06", "outputs=['flow_rate']"),
        tmp_path,
    )
    m = result.metrics
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(r"^boundary\s+f p f", deck, flags=re.M)
    assert m["flow_rate_grains_per_s"] > 0 and abs(m["n_grains_max"] / 600 - 1) < 0.01


@requires_liggghts
def test_rolling_friction_deck_runs(tmp_path):
    """LIGGGHTS accepts the rolling-friction model and its coefficient (the deck test only reads text)."""
    result = execute(
        scene("silo_small", 'effects=["gravity", "friction", "wall_friction", "rotation", "rolling_friction", "recycling"]',
              "material.rolling_friction=0.1", "geometry.n_grains=600", "numerics.duration=0.03",
              'outputs=["flow_rate"]'),
        tmp_path,
    )
    assert "rolling_friction cdt" in (result.run_dir / "work" / "in.liggghts").read_text()
    assert result.metrics["grains_poured"] == 600 and result.metrics["dangerous_builds"] == 0


@requires_liggghts
def test_small_silo_dump_reduced_while_written_equals_a_pass_over_the_finished_dump(silo_small_run, tmp_path):
    """The engine reduces each snapshot as LIGGGHTS writes it: re-analysing the finished dump
    afterwards must give the very same metrics (no snapshot missed, none read half-written)."""
    import shutil

    from orchestrator.engines.liggghts.deck import build_deck
    from orchestrator.engines.liggghts.results import analyse_silo
    from orchestrator.engines.liggghts.runner import RunOutcome
    from orchestrator.io.rundir import RunDirectory

    result, _ = silo_small_run
    silo = scene("silo_small")
    copy = RunDirectory(tmp_path, silo)
    shutil.copytree(result.run_dir, copy.path)
    screen = (copy.logs / "liggghts.screen").read_text()
    offline = analyse_silo(silo, copy, build_deck(silo), RunOutcome(0, 1.0, screen, 0, 0, []))
    assert offline["snapshots"] == result.metrics["snapshots"] > 50
    for key in ("orifice_packing_fraction", "orifice_packing_samples", "profile_peak_vz_m_per_s", "kinematic_b_m",
                "mean_overlap_over_d", "max_overlap_over_d", "overlap_snapshots", "flow_rate_grains_per_s"):
        assert offline[key] == result.metrics[key], key


@requires_liggghts
def test_orifice_sweep_small_gives_a_beverloo_fit(tmp_path):
    """workflows/studies/orifice_sweep_small.toml on real LIGGGHTS (4 orifices, 4d to 7d, two
    workers): Q grows with the orifice and Beverloo's fit gives k in the range reported for
    spheres (1 to 2; the literature's 1.4, the thesis's 1.47) with a finite error on C and k."""
    from orchestrator.paths import PROJECT_ROOT
    from orchestrator.study import load_study, run_study

    study, scenes = load_study(PROJECT_ROOT / "workflows" / "studies" / "orifice_sweep_small.toml")
    result = run_study(study, scenes, tmp_path)
    assert not result.failed
    q = [row["flow_rate_grains_per_s"] for row in result.rows]
    assert q == sorted(q) and q[0] > 0
    fit = result.fit
    assert 1.0 < fit["params"]["k"] < 2.0 and 0 < fit["stderr"]["k"] < 0.5
    assert 0 < fit["stderr"]["C"] < 0.2 * fit["params"]["C"]
    assert fit["chi2_reduced"] < 10
    assert len(list((tmp_path / "studies").glob("*/fit_beverloo.png"))) == 1


@requires_liggghts
def test_particles_vtk_files_for_paraview(tmp_path):
    """``particles_vtk``: one .vtp per snapshot, written while LIGGGHTS runs, with every grain."""
    import pyvista

    silo = scene("silo_small", "outputs=['flow_rate', 'particles_vtk']", "numerics.duration=0.02",
                 "numerics.output_interval=5e-3")
    result = execute(silo, tmp_path)
    files = sorted(result.run_dir.glob("work/vtk/grains_*.vtp"))
    assert len(files) == result.metrics["snapshots"] >= 4
    cloud = pyvista.read(files[-1])
    assert abs(cloud.n_points - 1500) <= 15  # every grain in the box (recycling keeps N)
    assert {"radius", "velocity"} <= set(cloud.point_data.keys())


@requires_liggghts
def test_settled_column_load_balance_and_wall_stress(tmp_path):
    """workflows/scenes/silo_janssen.toml, 4000 grains settled in a 12d box (fill ≈ 27 d):
    static equilibrium (floor + wall friction = weight), the walls carry part of the weight
    (Janssen's screening), the wall friction stays within Coulomb's µw, σw grows with depth."""
    import pandas as pd

    result = execute(scene("silo_janssen"), tmp_path)
    m = result.metrics
    assert m["janssen_load_balance"] == pytest.approx(1.0, abs=0.02)
    assert 0.05 < m["janssen_wall_load_fraction"] < 0.6 and m["janssen_floor_load_fraction"] < 0.95
    assert 0 < m["janssen_wall_friction_mobilised"] <= 0.5  # the scene's µw
    profile = pd.read_csv(result.run_dir / "tables" / "janssen_wall_stress.csv")
    third = len(profile) // 3
    assert profile["sigma_w"][1:third + 1].mean() > 2 * profile["sigma_w"][-third:].mean()
    # λ is finite, but loosely fixed by a column shorter than λ (see docs/liggghts.md)
    assert m["janssen_length_m"] > 0 and np.isfinite(m["janssen_length_stderr_m"])
    assert min(_png_size(result.run_dir / "figures" / "janssen_wall_stress.png")) >= 200


@requires_liggghts
def test_recycling_cycles_through_its_seeds_for_the_whole_duration(tmp_path, monkeypatch):
    """A discharge longer than seeds.txt (here 4 seeds for 24 chunks: 6 cycles) runs to its end
    in LIGGGHTS, re-inserting what leaves throughout: the nested loops of the deck hold."""
    import pandas as pd

    from orchestrator.engines.liggghts import deck

    monkeypatch.setattr(deck, "RECYCLE_SEEDS", 4)
    silo = scene("silo_small", "geometry.n_grains=600", "numerics.duration=0.03", "outputs=['flow_rate']")
    result = execute(silo, tmp_path)
    text = (result.run_dir / "work" / "in.liggghts").read_text()
    cycles = int(re.search(r"^variable\s+cycle loop (\d+)$", text, flags=re.M).group(1))
    assert cycles > 1 and len((result.run_dir / "work" / "seeds.txt").read_text().split()) == 4
    assert "grainflow: discharge done" in (result.run_dir / "logs" / "liggghts.screen").read_text()
    flow = pd.read_csv(result.run_dir / "tables" / "flow.csv")
    plan = deck.build_deck(silo).plan
    assert flow["t"].iloc[-1] == pytest.approx(plan.discharge_time, rel=0.01) and plan.discharge_time >= 0.03
    m = result.metrics
    assert m["grains_discharged"] > 0 and m["n_grains_min"] >= 0.99 * 600  # re-inserted in every cycle
