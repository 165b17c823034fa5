"""Helpers for the DOLFINx tests: scenes built from dimensionless groups, runs into tmp dirs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("dolfinx")

from orchestrator.engines.base import RunOptions  # noqa: E402
from orchestrator.execute import RunResult, execute  # noqa: E402
from orchestrator.scene import Scene, load_scene, scene_from_dict, scene_to_dict  # noqa: E402

SCENES = Path(__file__).resolve().parents[2] / "workflows" / "scenes"
D, RHO_S, PHI, G = 5e-4, 2500.0, 0.6, 9.81


def couette_scene(lam: float, eps: float, alpha: float, **numerics: Any) -> Scene:
    """A Couette scene with exactly these (Λ, ε, α): P0 from ε, U0 from α, H from Λ."""
    p0 = PHI * RHO_S * G * D / eps
    raw = scene_to_dict(load_scene(SCENES / "couette_fenicsx.toml"))
    raw["geometry"].update(height=lam * D, pressure=p0, plate_velocity=alpha * math.sqrt(p0 / RHO_S))
    return _with_numerics(raw, numerics)


def poiseuille_scene(beta: float, lam: float = 20.0, **numerics: Any) -> Scene:
    """A Poiseuille scene with these (β, Λ): K = -β² P0/H."""
    raw = scene_to_dict(load_scene(SCENES / "poiseuille_fenicsx.toml"))
    height = lam * D
    raw["geometry"].update(height=height, pressure_gradient=-(beta**2) * 1000.0 / height)
    return _with_numerics(raw, numerics)


def _with_numerics(raw: dict, numerics: dict[str, Any]) -> Scene:
    reg = {k.removeprefix("reg_"): numerics.pop(k) for k in list(numerics) if k.startswith("reg_")}
    raw["numerics"].update(numerics)
    raw["numerics"]["regularisation"].update(reg)
    return scene_from_dict(raw)


@pytest.fixture
def run_scene(tmp_path: Path):
    def _run(scene: Scene, np: int = 1) -> RunResult:
        return execute(scene, tmp_path / "results", RunOptions(np=np), force=True)

    return _run
