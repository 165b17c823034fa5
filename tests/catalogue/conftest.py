"""Real runs of the semi-analytic engine for the catalogue tests (a few tenths of a second each)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.execute import execute
from orchestrator.scene import load_scene

REPO = Path(__file__).resolve().parents[2]
COUETTE = REPO / "workflows" / "scenes" / "couette_analytic.toml"
GRAINFLOW = [sys.executable, "-m", "orchestrator.cli.main"]
#: the swept plate velocities U0 [m/s]; α = U0 / sqrt(P0/ρs) is proportional to U0
PLATE_VELOCITIES = (0.05, 0.1, 0.2)


def couette(*overrides: str):
    return load_scene(COUETTE, list(overrides))


def grainflow(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1", "PYTHONPATH": str(REPO)}
    return subprocess.run([*GRAINFLOW, *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=timeout)


@pytest.fixture(scope="session")
def _sweep_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("sweep") / "results"
    for u0 in PLATE_VELOCITIES:
        execute(couette(f"geometry.plate_velocity={u0}"), root)
    execute(couette("name=poiseuille_like", "geometry.height=0.01"), root)
    return root


@pytest.fixture
def sweep(_sweep_root, tmp_path) -> Path:
    """A results root with four real analytic runs (three U0, one taller channel), its own copy."""
    root = tmp_path / "results"
    shutil.copytree(_sweep_root, root)
    return root
