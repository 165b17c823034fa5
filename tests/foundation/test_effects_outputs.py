"""Effects/outputs rules: an output that needs an absent effect is refused with the reason."""

from __future__ import annotations

import pytest

from orchestrator.errors import InputError
from orchestrator.scene import scene_from_dict
from orchestrator.scene.effects import EFFECT_NEEDS, GEOMETRY_EFFECTS, OUTPUT_RULES, Effect, Output


def _error(raw: dict) -> str:
    with pytest.raises(InputError) as info:
        scene_from_dict(raw)
    return str(info.value)


def test_janssen_needs_wall_friction(silo):
    silo["effects"].remove("wall_friction")
    silo["outputs"].append("janssen_stress")
    message = _error(silo)
    assert "outputs: 'janssen_stress' needs the effect(s) wall_friction" in message
    assert "wall friction" in message  # the reason is given


def test_flow_rate_needs_gravity(silo):
    silo["effects"] = ["friction"]
    assert "outputs: 'flow_rate' needs the effect(s) gravity" in _error(silo)


def test_effect_not_applicable_to_geometry(couette):
    couette["effects"].append("friction")
    assert "effects: 'friction' does not apply to a channel geometry" in _error(couette)


def test_output_not_applicable_to_geometry(couette):
    couette["outputs"].append("flow_rate")
    assert "outputs: 'flow_rate' does not apply to a channel geometry" in _error(couette)


def test_effect_dependencies(silo):
    silo["effects"] = ["gravity", "rolling_friction"]
    silo["outputs"] = ["flow_rate"]
    assert "effects: 'rolling_friction' needs rotation in effects as well" in _error(silo)


def test_duplicate_effects_refused(silo):
    silo["effects"].append("gravity")
    assert "effects: each effect may be named once" in _error(silo)


def test_a_scene_without_friction_is_valid(silo):
    silo["effects"] = ["gravity", "recycling"]
    scene = scene_from_dict(silo)
    assert not scene.has("friction") and not scene.has(Effect.ROTATION)


def test_rule_tables_are_complete():
    assert set(OUTPUT_RULES) == set(Output)
    covered = set().union(*GEOMETRY_EFFECTS.values())
    assert covered == set(Effect)
    for effect, needed in EFFECT_NEEDS.items():
        for kind, allowed in GEOMETRY_EFFECTS.items():
            if effect in allowed:
                assert needed <= allowed, (effect, kind)
