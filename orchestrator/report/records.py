"""Reading what a report compares: run folders, study folders, catalogue queries (never a solver).

A report is given run folders (``results/<name>-<hash>``), study folders
(``results/studies/<name>-<hash>``, whose ``study.json`` lists its runs) or a query of a results
root's catalogue; :func:`collect` turns any mix of them into run records (each run once) and study
records.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional

import pandas as pd

from orchestrator.catalogue.index import run_folders
from orchestrator.catalogue.row import flatten, is_run_folder
from orchestrator.errors import InputError
from orchestrator.scene import Scene, scene_from_dict

#: the file that makes a folder a study folder (written by orchestrator.study.runner)
STUDY_FILE = "study.json"
#: figure formats a run may hold and the report embeds (MIME type by suffix)
FIGURE_TYPES = {".png": "image/png", ".svg": "image/svg+xml"}


@dataclass
class RunRecord:
    """What a report knows of one run directory.

    ``fields`` is the scene as the catalogue flattens it (``material.friction``, ``geometry.kind``).
    """

    path: Path
    scene: Scene
    manifest: dict[str, Any]
    metrics: dict[str, Any]
    fields: dict[str, Any]
    profile: Optional[pd.DataFrame] = None
    figures: list[Path] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.scene.name} ({self.scene.engine})"

    @property
    def status(self) -> str:
        return str(self.manifest.get("status", "unknown"))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def wall_seconds(self) -> Optional[float]:
        """Wall time of the whole run [s] (solver, analysis and figures), from the manifest."""
        value = self.manifest.get("wall_seconds")
        return float(value) if isinstance(value, (int, float)) else None

    def number(self, metric: str) -> Optional[float]:
        """The metric as a float, None when absent or not a number (booleans are not numbers)."""
        value = self.metrics.get(metric)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        return float(value)


@dataclass
class StudyRecord:
    """A study folder: its name, swept fields, fit (as ``study.json`` holds it) and run folders."""

    path: Path
    name: str
    swept: list[str]
    fit: Optional[dict[str, Any]]
    run_dirs: list[Path]
    failed: list[dict[str, Any]]

    def members(self, records: list["RunRecord"]) -> list["RunRecord"]:
        """The records that are runs of this study."""
        mine = {p.resolve() for p in self.run_dirs}
        return [r for r in records if r.path.resolve() in mine]


def read_run(path: str | Path) -> RunRecord:
    """Load a run directory written by :func:`orchestrator.execute.execute`.

    Parameters
    ----------
    path : str or Path
        The run folder.

    Returns
    -------
    RunRecord
        Its scene, manifest, metrics, profile (``profile.csv``) and figures (PNG or SVG).

    Raises
    ------
    InputError
        If ``path`` has no ``scene.toml`` or ``manifest.json``.
    """
    path = Path(path)
    try:
        raw = tomllib.loads((path / "scene.toml").read_text())
        manifest = json.loads((path / "manifest.json").read_text())
    except (FileNotFoundError, NotADirectoryError) as exc:
        raise InputError(f"{path}: not a grainflow run directory ({exc.filename} missing)") from None
    scene = scene_from_dict(raw, source=str(path))
    metrics_file = path / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    profile_file = path / "profile.csv"
    profile = pd.read_csv(profile_file) if profile_file.exists() else None
    folder = path / "figures"
    figures = sorted(p for p in folder.iterdir() if p.suffix in FIGURE_TYPES) if folder.is_dir() else []
    return RunRecord(path, scene, manifest, metrics, flatten(raw), profile, figures)


def read_study(path: str | Path) -> StudyRecord:
    """Load a study folder written by :func:`orchestrator.study.run_study`.

    Its runs are looked up beside the study's own folder (``<root>/studies/<study>`` →
    ``<root>/<run>``), so a results root that was moved or copied still reports.

    Parameters
    ----------
    path : str or Path
        The folder holding ``study.json``.

    Returns
    -------
    StudyRecord
        The runs that have a folder; ``failed`` lists the rows of runs that never got one.

    Raises
    ------
    InputError
        If ``study.json`` is missing or not JSON.
    """
    path = Path(path)
    try:
        data = json.loads((path / STUDY_FILE).read_text())
    except (FileNotFoundError, NotADirectoryError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a grainflow study folder ({exc})") from None
    root = path.parent.parent
    run_dirs, failed = [], []
    for row in data.get("runs", []):
        folder = root / Path(row["run_dir"]).name if row.get("run_dir") else None
        if folder is not None and folder.is_dir():
            run_dirs.append(folder)
        else:
            failed.append(row)
    study = data.get("study", {})
    swept = [k for k in study.get("sweep", {}) if k != "mode"]
    return StudyRecord(path, study.get("name", path.name), swept, data.get("fit"), run_dirs, failed)


def collect(paths: Iterable[str | Path] = (), root: Optional[str | Path] = None,
            where: Optional[str] = None) -> tuple[list[RunRecord], list[StudyRecord]]:
    """The runs and studies a report compares, each run once, in the order given.

    Parameters
    ----------
    paths : iterable of str or Path
        Run folders and study folders. A folder that is neither stands for the run folders and
        study folders in it and in its ``studies/`` (a results root, or its ``studies/``).
    root : str or Path, optional
        A results root whose catalogue ``where`` queries (default ``results`` when ``where`` is given).
    where : str, optional
        A catalogue filter (``"engine = 'analytic' and geometry.plate_velocity > 0.05"``).

    Returns
    -------
    (list of RunRecord, list of StudyRecord)

    Raises
    ------
    InputError
        For a folder that is none of these, a bad filter, or nothing to report.
    """
    run_dirs: list[Path] = []
    studies: list[StudyRecord] = []
    for path in map(Path, paths):
        if (path / STUDY_FILE).is_file():
            studies.append(read_study(path))
            run_dirs += studies[-1].run_dirs
        elif path.is_dir() and not is_run_folder(path):
            # a results root (its run folders and studies/) or a studies/ folder
            run_dirs += run_folders(path)
            for folder in [path, path / "studies"]:
                for study in sorted(p for p in folder.glob("*") if (p / STUDY_FILE).is_file()):
                    studies.append(read_study(study))
                    run_dirs += studies[-1].run_dirs
            if not run_dirs:
                raise InputError(f"{path}: not a grainflow run directory, study folder or results root "
                                 "(no scene.toml, manifest.json, study.json or run folders in it)")
        else:
            run_dirs.append(path)
    if where is not None:
        from orchestrator.catalogue import runs

        root = Path(root if root is not None else "results")
        run_dirs += [root / name for name in runs(root, where, fields=["run"])["run"]]
    seen: set[Path] = set()
    records = []
    for folder in run_dirs:
        key = folder.resolve()
        if key not in seen:
            seen.add(key)
            records.append(read_run(folder))
    if not records:
        raise InputError("report: nothing to report (give run folders, study folders or a --where "
                         "that matches runs)")
    return records, studies

