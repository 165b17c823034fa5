"""Scene validation: good scenes pass, each kind of bad input gets one message naming the field,
the value and the allowed range; the CLI turns it into exit code 2 before any solver runs."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from orchestrator.errors import InputError
from orchestrator.scene import Effect, Output, apply_overrides, load_scene, scene_from_dict
from orchestrator.scene.model import VERLET_STABILITY_FRACTION

SCENES = Path(__file__).resolve().parents[2] / "workflows" / "scenes"


def _error(raw: dict) -> str:
    with pytest.raises(InputError) as info:
        scene_from_dict(raw)
    return str(info.value)


def test_good_scenes_validate(silo, couette):
    scene = scene_from_dict(silo)
    assert scene.has(Effect.FRICTION) and scene.wants(Output.FLOW_RATE)
    assert scene.geometry.center == pytest.approx((0.006, 0.006))
    assert scene.material.stiffness_ratio == pytest.approx(2 / 7)
    assert scene_from_dict(couette).geometry.flow == "couette"


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.name)
def test_reference_scenes_validate(path):
    assert load_scene(path).name


@pytest.mark.parametrize(
    ("dotted", "value", "expected"),
    [
        ("material.restitution", 1.5, "material.restitution = 1.5: must be in (0, 1]"),
        ("material.restitution", 0.0, "material.restitution = 0.0: must be in (0, 1]"),
        ("material.density", -2500.0, "material.density = -2500.0: must be in (0, inf) kg/m³"),
        ("material.friction", "high", "material.friction = 'high'"),
        ("geometry.orifice_x", 5e-4, "geometry.orifice_x = 0.0005 m: must be in (0.001, 0.012] m"),
        ("geometry.orifice_y", 0.02, "geometry.orifice_y = 0.02 m: must be in (0.001, 0.012] m"),
        ("geometry.fill_height", 0.05, "geometry.fill_height = 0.05 m: must be in [0.002, 0.03] m"),
        ("numerics.time_step_fraction", 0.9, "numerics.time_step_fraction = 0.9: must be in (0, 0.63662)"),
        ("numerics.cells", 0, "numerics.cells = 0: Input should be greater than or equal to 2"),
        ("geometry.orifice_z", 1.0, "geometry.orifice_z: unknown key (allowed keys here: kind, width_x"),
        ("materials", {}, "materials: unknown key (allowed keys here: name, engine"),
        ("engine", "lammps", "engine = 'lammps': Input should be 'liggghts', 'native', 'fenicsx' or 'analytic'"),
        ("effects", ["gravity", "magnetism"], "effects.1 = 'magnetism'"),
        ("geometry.kind", "blob", "geometry.kind: must be one of silo, collision, channel"),
    ],
)
def test_each_bad_value_is_named(silo, dotted, value, expected):
    raw = apply_overrides(silo, [])
    node = raw
    *parents, leaf = dotted.split(".")
    for key in parents:
        node = node.setdefault(key, {})
    node[leaf] = value
    assert expected in _error(raw)


def test_stability_limit_is_verlet_bound():
    assert VERLET_STABILITY_FRACTION == pytest.approx(2 / math.pi)


def test_missing_required_field(silo):
    del silo["material"]["diameter"]
    assert "material.diameter: required field is missing" in _error(silo)


def test_contact_law_needs_exactly_one_of_tc_or_kn(silo):
    silo["material"]["stiffness"] = 1e3
    assert "give exactly one of contact_time (t_c, s) or stiffness (k_n, N/m)" in _error(silo)
    del silo["material"]["stiffness"], silo["material"]["contact_time"]
    assert "give exactly one of contact_time" in _error(silo)


def test_orifice_must_lie_in_floor(silo):
    silo["geometry"]["orifice_center"] = [0.001, 0.006]
    assert "geometry.orifice_center[0] = 0.001 m: the orifice must lie in the floor" in _error(silo)


def test_fill_height_xor_n_grains(silo):
    silo["geometry"]["n_grains"] = 1000
    assert "give exactly one of fill_height (m) or n_grains" in _error(silo)


def test_engine_geometry_mismatch(couette):
    couette["engine"] = "liggghts"
    assert "geometry.kind = 'channel': engine 'liggghts' runs collision, silo geometries" in _error(couette)


def test_channel_requires_its_driving_field(couette):
    del couette["geometry"]["plate_velocity"]
    assert "geometry.plate_velocity: required for flow = 'couette'" in _error(couette)
    couette["geometry"]["plate_velocity"] = 0.1
    couette["geometry"]["pressure_gradient"] = -100.0
    assert "geometry.pressure_gradient: not used by flow = 'couette'" in _error(couette)


def test_all_problems_reported_together(silo):
    silo["geometry"]["orifice_x"] = 1e-4
    silo["geometry"]["fill_height"] = 1.0
    message = _error(silo)
    assert "geometry.orifice_x" in message and "geometry.fill_height" in message


def test_overrides_parse_toml_literals(silo):
    raw = apply_overrides(silo, ["material.friction=0.3", "effects=['gravity']", "name=other", "numerics.cells=8"])
    assert raw["material"]["friction"] == 0.3
    assert raw["effects"] == ["gravity"] and raw["name"] == "other" and raw["numerics"]["cells"] == 8
    assert "friction" not in silo["material"]  # the input dict is not modified


def test_override_needs_equals_sign(silo):
    with pytest.raises(InputError, match="expected dotted.key=value"):
        apply_overrides(silo, ["material.friction"])


def test_override_is_validated_like_the_file(tmp_path, silo):
    import tomli_w

    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(silo))
    with pytest.raises(InputError, match=r"material.restitution = 2: must be in \(0, 1\]"):
        load_scene(path, ["material.restitution=2"])


def test_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scene(bad)


def test_scenes_are_immutable(silo):
    scene = scene_from_dict(silo)
    with pytest.raises(Exception):
        scene.material.friction = 0.1  # type: ignore[misc]
    assert copy.deepcopy(scene) == scene


def test_hertz_refuses_hooke_parameters(silo):
    silo["material"].update(contact_model="hertz", youngs_modulus=1e7)
    assert "material.contact_time: not used by contact_model = 'hertz'" in _error(silo)
    del silo["material"]["contact_time"]
    assert scene_from_dict(silo).material.contact_model == "hertz"
