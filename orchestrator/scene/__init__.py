"""Scene model: typed, validated description of one simulation (see docs/scenes.md)."""

from orchestrator.scene.effects import Effect, Output
from orchestrator.scene.loading import (
    apply_overrides,
    load_scene,
    run_directory_name,
    scene_from_dict,
    scene_hash,
    scene_to_dict,
    scene_to_toml,
)
from orchestrator.scene.model import (
    ChannelGeometry,
    CollisionGeometry,
    Material,
    Numerics,
    Regularisation,
    Rheology,
    Scene,
    SILO_GEOMETRIES,
    AnySiloGeometry,
    CylinderSiloGeometry,
    SiloGeometry,
    WedgeHopperGeometry,
)

__all__ = [
    "ChannelGeometry",
    "CollisionGeometry",
    "Effect",
    "Material",
    "Numerics",
    "Output",
    "Regularisation",
    "Rheology",
    "Scene",
    "SILO_GEOMETRIES",
    "AnySiloGeometry",
    "CylinderSiloGeometry",
    "SiloGeometry",
    "WedgeHopperGeometry",
    "apply_overrides",
    "load_scene",
    "run_directory_name",
    "scene_from_dict",
    "scene_hash",
    "scene_to_dict",
    "scene_to_toml",
]
