"""Small valid scenes, as plain dicts, that the foundation tests perturb one field at a time."""

from __future__ import annotations

import copy

import pytest

SILO = {
    "name": "silo_test",
    "engine": "liggghts",
    "effects": ["gravity", "friction", "wall_friction", "rotation", "recycling"],
    "outputs": ["flow_rate", "orifice_packing", "velocity_profiles"],
    "material": {"diameter": 1e-3, "density": 2500.0, "restitution": 0.885, "contact_time": 1e-4},
    "geometry": {
        "kind": "silo",
        "width_x": 0.012,
        "width_y": 0.012,
        "height": 0.03,
        "orifice_x": 0.005,
        "orifice_y": 0.005,
        "fill_height": 0.015,
    },
}

COUETTE = {
    "name": "couette_test",
    "engine": "analytic",
    "effects": ["gravity", "hydrostatic_pressure"],
    "outputs": ["profile"],
    "material": {"diameter": 5e-4, "density": 2500.0},
    "geometry": {
        "kind": "channel",
        "flow": "couette",
        "height": 0.005,
        "pressure": 1000.0,
        "plate_velocity": 0.1,
    },
}


@pytest.fixture
def silo() -> dict:
    return copy.deepcopy(SILO)


@pytest.fixture
def couette() -> dict:
    return copy.deepcopy(COUETTE)
