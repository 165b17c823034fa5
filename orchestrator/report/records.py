"""Reading run directories for a report (never runs a solver)."""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import pandas as pd

from orchestrator.errors import InputError
from orchestrator.scene import Scene, scene_from_dict


@dataclass
class RunRecord:
    """What a report knows of one run directory."""

    path: Path
    scene: Scene
    manifest: dict[str, Any]
    metrics: dict[str, Any]
    profile: Optional[pd.DataFrame] = None
    figures: list[Path] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.scene.name} ({self.scene.engine})"


def read_run(path: str | Path) -> RunRecord:
    """Load a run directory written by :func:`orchestrator.execute.execute`.

    Raises
    ------
    InputError
        If ``path`` has no ``scene.toml`` or ``manifest.json``.
    """
    path = Path(path)
    try:
        scene = scene_from_dict(tomllib.loads((path / "scene.toml").read_text()), source=str(path))
        manifest = json.loads((path / "manifest.json").read_text())
    except FileNotFoundError as exc:
        raise InputError(f"{path}: not a grainflow run directory ({exc.filename} missing)") from None
    metrics_file = path / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    profile_file = path / "profile.csv"
    profile = pd.read_csv(profile_file) if profile_file.exists() else None
    figures = sorted((path / "figures").glob("*.png")) if (path / "figures").is_dir() else []
    return RunRecord(path, scene, manifest, metrics, profile, figures)
