"""Shared pieces of the LIGGGHTS tests: they run the real LIGGGHTS 3.8.0 (no mocks)."""

from __future__ import annotations

import shutil

import pytest

from orchestrator.paths import SCENES
from orchestrator.scene import Scene, load_scene

requires_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")


def scene(name: str, *overrides: str) -> Scene:
    """A scene of workflows/scenes with ``dotted.key=value`` overrides."""
    return load_scene(SCENES / f"{name}.toml", list(overrides))


def hertz_collision(**material) -> Scene:
    """The collision scene with the Hertz law (its t_c comes from E, ν and the impact speed)."""
    from orchestrator.scene import scene_from_dict
    from orchestrator.scene.loading import read_toml

    raw = read_toml(SCENES / "collision_liggghts.toml")
    del raw["material"]["contact_time"]
    raw["material"].update(contact_model="hertz", **material)
    return scene_from_dict(raw)


@pytest.fixture(scope="session")
def silo_small_run(tmp_path_factory):
    """The small silo of workflows/scenes, run once for all the end-to-end checks."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    import time

    from orchestrator.execute import execute

    root = tmp_path_factory.mktemp("silo_small")
    start = time.perf_counter()
    result = execute(scene("silo_small"), root)
    return result, time.perf_counter() - start
