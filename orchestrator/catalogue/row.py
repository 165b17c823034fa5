"""A run folder as one flat catalogue row: run facts, scene fields, metrics and versions.

The folder is the truth, so a row is read from its three files alone (``scene.toml``,
``manifest.json``, ``metrics.json``), as written, without validating the scene against today's
model: a folder written by an older grainflow is still catalogued as it is.

Names are dotted paths. Scene fields keep their TOML path (``engine``, ``material.friction``,
``geometry.orifice_x``); metrics are ``metrics.<name>``, solver and library versions
``versions.<name>``, and manifest entries that are not one of :data:`RUN_FIELDS`
``manifest.<name>``. Lists become JSON text; nested tables become more dotted names.
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Optional

SCENE_FILE = "scene.toml"
MANIFEST_FILE = "manifest.json"
METRICS_FILE = "metrics.json"

#: manifest entries that become run columns of their own (manifest name → column)
MANIFEST_COLUMNS = {
    "scene_hash": "hash",
    "status": "recorded_status",
    "host": "host",
    "pid": "pid",
    "platform": "platform",
    "np": "np",
    "start_time": "start_time",
    "end_time": "end_time",
    "wall_seconds": "wall_seconds",
    "cpu_seconds": "cpu_seconds",
    "error": "error",
}
#: the columns every row has (``run`` is the folder name, the key of the catalogue)
RUN_FIELDS = ("run", "name", "engine", *MANIFEST_COLUMNS.values())
#: manifest entries already held by the scene
_SCENE_ECHOES = {"scene_name": "name", "engine": "engine"}

Scalar = Optional[int | float | str]


def is_run_folder(folder: Path) -> bool:
    """A folder ``execute`` wrote: it holds a manifest or a scene."""
    return (folder / MANIFEST_FILE).is_file() or (folder / SCENE_FILE).is_file()


def source_mtime_ns(folder: Path) -> int:
    """Newest modification time of the three files a row is read from [ns] (0 if none exists).

    Files are replaced atomically, so any rewrite gives a new time: equal times, same row.
    """
    newest = 0
    for name in (SCENE_FILE, MANIFEST_FILE, METRICS_FILE):
        try:
            newest = max(newest, os.stat(folder / name).st_mtime_ns)
        except FileNotFoundError:
            pass
    return newest


def read_row(folder: Path) -> dict[str, Scalar]:
    """The catalogue row of the run folder ``folder`` (files that are missing or unreadable give no
    columns: a run whose manifest cannot be read has no recorded status and is listed ``failed``)."""
    scene = _read(folder / SCENE_FILE, tomllib.loads)
    manifest = _read(folder / MANIFEST_FILE, json.loads)
    metrics = _read(folder / METRICS_FILE, json.loads)
    row: dict[str, Scalar] = {"run": folder.name}
    row.update(_manifest_columns(manifest))
    row.update(flatten(scene))
    row.update(flatten(metrics, "metrics."))
    return row


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Scalar]:
    """``{"a": {"b": 1}, "c": [1, 2]}`` → ``{"a.b": 1, "c": "[1, 2]"}`` (keys prefixed)."""
    return dict(_flat_items(data, prefix))


def _flat_items(data: Mapping[str, Any], prefix: str) -> Iterator[tuple[str, Scalar]]:
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flat_items(value, f"{name}.")
        elif isinstance(value, (list, tuple)):
            yield name, json.dumps(value, default=str)
        elif value is None or isinstance(value, (bool, int, float, str)):
            yield name, value
        else:
            yield name, str(value)


def _manifest_columns(manifest: Mapping[str, Any]) -> dict[str, Scalar]:
    columns: dict[str, Scalar] = {}
    extra: dict[str, Any] = {}
    for key, value in manifest.items():
        if key in MANIFEST_COLUMNS:
            columns[MANIFEST_COLUMNS[key]] = value if not isinstance(value, (dict, list)) else json.dumps(value)
        elif key in _SCENE_ECHOES:
            columns[_SCENE_ECHOES[key]] = value  # the scene's own value, read next, wins
        elif key == "versions" and isinstance(value, Mapping):
            columns.update(flatten(value, "versions."))
        else:
            extra[key] = value
    columns.update(flatten(extra, "manifest."))
    return columns


def _read(path: Path, parse: Callable[[str], Any]) -> dict[str, Any]:
    try:
        data = parse(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, ValueError, UnicodeDecodeError):  # TOML and JSON errors are ValueErrors
        return {}
    return data if isinstance(data, dict) else {}
