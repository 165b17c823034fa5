"""Silo shapes beyond the box: a cylinder with a conical hopper (or a flat floor) and a wedge hopper.

Validation and meshes are checked without LIGGGHTS; the runs are small versions of
workflows/scenes/silo_cylinder.toml and hopper_wedge.toml (400–600 grains, 0.05 s of discharge,
about 10 s each), through the whole pipeline.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from scipy import integrate

from orchestrator.engines.liggghts.deck import build_deck
from orchestrator.engines.liggghts.geometry import circle_segments, inscribed_radius
from orchestrator.engines.liggghts.shapes import shape_meshes
from orchestrator.execute import execute
from orchestrator.scene import scene_from_dict
from orchestrator.scene.model import ENGINE_GEOMETRIES
from orchestrator.theory.silo import BEVERLOO_C, BEVERLOO_K, beverloo_flow_rate

from .conftest import requires_liggghts, scene

D = 5e-4
SMALL_CYLINDER = ("geometry.diameter=6e-3", "geometry.height=1.5e-2", "geometry.n_grains=600", "numerics.duration=0.05",
                  "outputs=['flow_rate', 'orifice_packing', 'velocity_profiles']")
SMALL_WEDGE = ("geometry.width_x=6e-3", "geometry.height=1.5e-2", "geometry.n_grains=400", "numerics.duration=0.05")


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("overrides", "message"), [
    (("geometry.hopper_half_angle=90",), r"geometry\.hopper_half_angle = 90: must be in \(0, 90\) °"),
    (("geometry.hopper_half_angle=120",), r"geometry\.hopper_half_angle = 120: must be in \(0, 90\) °"),
    (("geometry.orifice_diameter=8e-3",), r"geometry\.orifice_diameter = 0\.008 m: must be in \(0\.0005, 0\.008\) m"),
    (("geometry.orifice_diameter=4e-4",), r"geometry\.orifice_diameter = 0\.0004 m: must be in \(0\.0005, 0\.008\) m"),
    # a 3° cone over 16 d is 76 d high, more than the 44 d silo
    (("geometry.hopper_half_angle=3",), r"geometry\.hopper_half_angle = 3°: .* must be in \[\d+\.\d+, 90\)°"),
])
def test_bad_cylinder_is_refused_with_field_value_and_range(overrides, message):
    with pytest.raises(ValueError, match=message):
        scene("silo_cylinder", *overrides)


@pytest.mark.parametrize(("overrides", "message"), [
    (("geometry.hopper_half_angle=90",), r"geometry\.hopper_half_angle = 90: must be in \(0, 90\) °"),
    (("geometry.orifice_x=1.2e-2",), r"geometry\.orifice_x = 0\.012 m: must be in \(0\.0005, 0\.012\) m"),
    # thinner than a grain (and than the thin-cell minimum 1.2 d)
    (("geometry.width_y=4e-4",), r"geometry\.width_y = 0\.0004 m: must be at least 1\.2 grain diameters"),
])
def test_bad_wedge_is_refused_with_field_value_and_range(overrides, message):
    with pytest.raises(ValueError, match=message):
        scene("hopper_wedge", *overrides)


def test_native_engine_runs_the_box_only():
    assert ENGINE_GEOMETRIES["native"] == {"silo", "collision"}
    with pytest.raises(ValueError, match=r"geometry\.kind = 'silo_cylinder': engine 'native' runs collision, silo"):
        scene("silo_cylinder", 'engine="native"')


# ----------------------------------------------------------------------------- volumes
@pytest.mark.parametrize("angle", [None, 30.0, 60.0])
def test_cylinder_volume_is_the_integral_of_its_section(angle):
    """volume_below(z) against quadrature of π r(z)² (the frustum's closed form vs numbers)."""
    geo = scene("silo_cylinder").geometry.model_copy(update={"hopper_half_angle": angle})
    r_o, r_s, top = geo.orifice_diameter / 2, geo.diameter / 2, geo.hopper_top
    radius = lambda z: r_o + (r_s - r_o) * z / top if z < top else r_s  # noqa: E731
    for z in (0.3 * geo.height, 0.9 * geo.height):
        exact, _ = integrate.quad(lambda s: math.pi * radius(s) ** 2, 0, z, points=[top] if top else None)
        assert geo.volume_below(z) == pytest.approx(exact, rel=1e-9)


def test_wedge_volume_is_the_integral_of_its_section():
    geo = scene("hopper_wedge").geometry
    top = geo.hopper_top
    width = lambda z: geo.orifice_x + (geo.width_x - geo.orifice_x) * min(z, top) / top  # noqa: E731
    exact, _ = integrate.quad(lambda s: width(s) * geo.width_y, 0, 0.8 * geo.height, points=[top])
    assert geo.volume_below(0.8 * geo.height) == pytest.approx(exact, rel=1e-9)
    assert top == pytest.approx((geo.width_x - geo.orifice_x) / 2 / math.tan(math.radians(30)), rel=1e-12)


# ----------------------------------------------------------------------------- meshes
@pytest.mark.parametrize("angle", [30.0, None])
def test_cylinder_mesh_lies_on_the_cone_and_cylinder_and_closes(angle):
    """Every vertex lies on the true surface (to VTK's single precision, 1e-6 of the diameter), and
    the container closed by the lid and a top cap is a watertight manifold."""
    geo = scene("silo_cylinder").geometry.model_copy(update={"hopper_half_angle": angle})
    meshes = shape_meshes(geo, D)
    p = meshes["floor"].points.astype(float)
    cx, cy = geo.center
    r = np.hypot(p[:, 0] - cx, p[:, 1] - cy)
    top, r_o, r_s = geo.hopper_top, geo.orifice_diameter / 2, geo.diameter / 2
    on_floor = np.abs(p[:, 2]) < 1e-6 * geo.diameter
    expected = np.where(p[:, 2] < top, r_o + (r_s - r_o) * p[:, 2] / top if top else r_s, r_s)
    if top == 0:  # a flat floor: an annulus at z = 0 from r_o to r_s, then the wall
        assert np.all((r[on_floor] >= r_o * (1 - 1e-6)) & (r[on_floor] <= r_s * (1 + 1e-6)))
        expected = np.where(on_floor, r, r_s)
    assert np.max(np.abs(r - expected)) < 1e-6 * geo.diameter
    edges = meshes["floor"].extract_feature_edges(boundary_edges=True, non_manifold_edges=True, feature_edges=False,
                                                  manifold_edges=False).points.astype(float)
    at_rims = (np.abs(edges[:, 2]) < 1e-6 * geo.diameter) | (np.abs(edges[:, 2] - geo.height) < 1e-6 * geo.diameter)
    assert at_rims.all()  # open only at the orifice and the top (shape_meshes checked it closes)
    # the lid covers the orifice: its vertices are the container's orifice rim
    lid = meshes["lid"].points.astype(float)
    assert np.allclose(np.hypot(lid[:, 0] - cx, lid[:, 1] - cy), r_o, rtol=1e-6)
    assert meshes["lid"].n_points == circle_segments(geo.diameter, D)


def test_wedge_mesh_has_free_edges_only_on_its_border():
    geo = scene("hopper_wedge").geometry
    meshes = shape_meshes(geo, D)
    p = meshes["floor"].points
    x0, x1 = geo.center[0] - geo.orifice_x / 2, geo.center[0] + geo.orifice_x / 2
    # each vertex on its wall: inclined (|x - x_edge| = z tan θ) below the hopper top, vertical above
    left = p[:, 0] < geo.width_x / 2
    edge = np.where(left, x0, x1)
    inclined = p[:, 2] <= geo.hopper_top * (1 + 1e-9)
    assert np.allclose(np.abs(p[inclined, 0] - edge[inclined]), p[inclined, 2] * math.tan(math.radians(30)),
                       atol=1e-9 * geo.height)
    assert np.allclose(np.where(left, 0.0, geo.width_x)[~inclined], p[~inclined, 0], atol=1e-12)
    assert meshes["floor"].extract_feature_edges(boundary_edges=False, non_manifold_edges=True, feature_edges=False,
                                                 manifold_edges=False).n_cells == 0


def test_cylinder_deck_regions_stay_inside_the_polygonal_wall():
    sc = scene("silo_cylinder")
    geo = sc.geometry
    deck = build_deck(sc)
    radius = inscribed_radius(geo.diameter / 2, circle_segments(geo.diameter, D))
    fill = re.search(r"^region\s+fill cylinder z (\S+) (\S+) (\S+) (\S+) (\S+) units box", deck.text, flags=re.M)
    assert fill and float(fill.group(3)) == pytest.approx(radius) and float(fill.group(4)) == pytest.approx(geo.hopper_top)
    assert re.search(r"^region\s+recycle cylinder z ", deck.text, flags=re.M)
    assert "fix             fill all insert/pack seed ${wave_seed}" in deck.text
    assert len(deck.files["fill_seeds.txt"].split()) == 20 and "wall_x0" not in deck.text


# ----------------------------------------------------------------------------- runs
@requires_liggghts
def test_small_cylinder_with_cone_recycles_counts_and_measures_packing(tmp_path):
    result = execute(scene("silo_cylinder", *SMALL_CYLINDER), tmp_path)
    m = result.metrics
    work = result.run_dir / "work"
    assert {"floor.stl", "lid.stl", "count.stl", "fill_seeds.txt"} <= {p.name for p in work.iterdir()}
    assert m["grains_poured"] == 600 and abs(m["n_grains_max"] / 600 - 1) <= 0.01 and m["n_grains_min"] >= 594
    assert m["grains_discharged"] > 0 and m["flow_rate_grains_per_s"] > 0
    assert 0.2 < m["orifice_packing_fraction"] < 0.65
    # Beverloo's yardstick with D = the orifice diameter and the measured φ
    geo = scene("silo_cylinder", *SMALL_CYLINDER).geometry
    expected = beverloo_flow_rate(geo.orifice_diameter, D, BEVERLOO_C, BEVERLOO_K, m["orifice_packing_fraction"])
    assert m["flow_rate_beverloo_literature"] == pytest.approx(float(expected), rel=1e-9)
    assert m["dangerous_builds"] == 0
    # v_z(r) from the axis: fastest within a grain of it, at every height; the table's abscissa is r
    assert all(abs(r) <= D for r in m["profile_peak_offset_m"]) and max(m["profile_peak_vz_m_per_s"]) < 0
    assert list(pd.read_csv(result.run_dir / "tables" / "velocity_profiles.csv").columns) == ["z", "r", "vz"]
    # the walls are whole: no mesh node outside the simulation box (LIGGGHTS would delete its elements)
    assert not any("Not all nodes of fix mesh" in w for w in m["liggghts_warnings"])


@requires_liggghts
def test_small_flat_floored_cylinder_discharges(tmp_path):
    """No hopper: poured like the box (one insertion fix topping the fill region up to N)."""
    raw = scene("silo_cylinder", *SMALL_CYLINDER, "numerics.duration=0.03").model_dump(mode="json", exclude_none=True)
    del raw["geometry"]["hopper_half_angle"]
    result = execute(scene_from_dict(raw), tmp_path)
    m = result.metrics
    assert m["grains_poured"] == 600 and m["grains_discharged"] > 0 and m["n_grains_min"] >= 594
    assert not (result.run_dir / "work" / "fill_seeds.txt").exists()


@requires_liggghts
def test_small_wedge_hopper_profiles_peak_over_the_slot(tmp_path):
    result = execute(scene("hopper_wedge", *SMALL_WEDGE), tmp_path)
    m = result.metrics
    assert m["grains_poured"] == 400 and m["n_grains_min"] >= 396 and m["grains_discharged"] > 0
    assert 0.2 < m["orifice_packing_fraction"] < 0.65
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(r"^fix\s+wall_y1 all wall/gran .* yplane 0\.0025", deck, flags=re.M)
    # the fastest downward flow lies over the slot (its half-width is 2.5 d) at the lowest height
    assert abs(m["profile_peak_offset_m"][0]) <= 2.5 * D and m["profile_peak_vz_m_per_s"][0] < 0
