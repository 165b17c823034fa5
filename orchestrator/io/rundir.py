"""The run directory: one folder per validated scene, named by its content hash.

Layout::

    <name>-<hash>/
        scene.toml       normalised scene (defaults filled in)
        manifest.json    versions, host, times, status ok/failed/running and the error
        metrics.json     summary numbers of the run
        tables/          CSV tables
        figures/         PNG figures
        logs/            solver logs
        work/            engine inputs and raw outputs (decks, meshes, dumps, fields)

Every file is written atomically, so a file that exists is complete.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional

from orchestrator.io.atomic import atomic_write, atomic_write_json, atomic_write_text, csv_text
from orchestrator.scene import Scene, run_directory_name, scene_hash, scene_to_toml

if TYPE_CHECKING:  # pandas is imported by whoever builds a frame; a run's start-up need not pay it
    import pandas as pd

STATUS_RUNNING = "running"
STATUS_OK = "ok"
STATUS_FAILED = "failed"
#: not written by anyone: a manifest still ``running`` whose process is gone (see classify_status)
STATUS_INTERRUPTED = "interrupted"


def utc_now() -> str:
    """The current time in UTC, ISO 8601, to the second.

    Returns
    -------
    str
        E.g. ``2026-12-12T05:30:00+00:00``.
    """
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host (signal 0 probes without sending anything)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    return True


def classify_status(
    manifest: Mapping[str, Any], this_host: str, pid_alive: Callable[[int], bool] = process_alive
) -> str:
    """How a run stands: ``ok``, ``failed``, ``running`` or ``interrupted``.

    A manifest left at ``running`` by a process that died without writing its end (``kill -9``,
    power loss) is ``interrupted`` when it names this host and a PID that ``pid_alive`` says is
    gone. A run on another host, or from before PIDs were recorded, cannot be checked and stays
    ``running``. A PID reused by a later process makes a dead run look alive: never the reverse.
    A manifest with no known status is ``failed``: it is not a result to trust.

    Parameters
    ----------
    manifest
        The run's ``manifest.json`` (``status``, and ``host`` and ``pid`` from its start).
    this_host
        ``platform.node()`` of the caller.
    pid_alive
        Liveness probe for a PID on this host (:func:`process_alive`).

    Returns
    -------
    str
        One of ``STATUS_OK``, ``STATUS_FAILED``, ``STATUS_RUNNING``, ``STATUS_INTERRUPTED``.
    """
    status = manifest.get("status")
    if status in (STATUS_OK, STATUS_FAILED):
        return status
    pid = manifest.get("pid")
    if status == STATUS_RUNNING and manifest.get("host") == this_host and isinstance(pid, int):
        return STATUS_RUNNING if pid_alive(pid) else STATUS_INTERRUPTED
    return STATUS_RUNNING if status == STATUS_RUNNING else STATUS_FAILED


class RunDirectory:
    """Files of one run; engines write through it so that every write is atomic."""

    def __init__(self, root: str | Path, scene: Scene) -> None:
        self.scene = scene
        self.path = Path(root) / run_directory_name(scene)
        self.hash = scene_hash(scene)

    # paths ---------------------------------------------------------------------------------
    @property
    def manifest_path(self) -> Path:
        return self.path / "manifest.json"

    @property
    def metrics_path(self) -> Path:
        return self.path / "metrics.json"

    def subdir(self, name: str) -> Path:
        """A subfolder of the run, created on first use.

        Parameters
        ----------
        name : str
            ``tables``, ``figures``, ``logs`` or ``work``.

        Returns
        -------
        Path
            The folder.
        """
        folder = self.path / name
        folder.mkdir(parents=True, exist_ok=True)
        return folder

    @property
    def work(self) -> Path:
        return self.subdir("work")

    @property
    def logs(self) -> Path:
        return self.subdir("logs")

    @property
    def figures(self) -> Path:
        return self.subdir("figures")

    @property
    def tables(self) -> Path:
        return self.subdir("tables")

    # writes --------------------------------------------------------------------------------
    def write_scene(self) -> Path:
        """Write the normalised scene (defaults filled in) as ``scene.toml``.

        Returns
        -------
        Path
            The file.
        """
        return atomic_write_text(self.path / "scene.toml", scene_to_toml(self.scene))

    def write_manifest(self, manifest: dict[str, Any]) -> Path:
        """Write ``manifest.json`` (versions, host, times, status, error).

        Parameters
        ----------
        manifest : dict
            What :meth:`read_manifest` gives back; numpy values allowed, NaN refused
            (:func:`~orchestrator.io.atomic.to_json`).

        Returns
        -------
        Path
            ``manifest.json`` of the run.
        """
        return atomic_write_json(self.manifest_path, manifest)

    def write_metrics(self, metrics: dict[str, Any]) -> Path:
        """Write ``metrics.json``, the run's summary numbers (after which :meth:`is_complete` may hold).

        Parameters
        ----------
        metrics : dict
            Name → number, string or list, as the engine returned them.

        Returns
        -------
        Path
            ``metrics.json`` of the run.

        Raises
        ------
        ValueError
            For a NaN metric (refused by :func:`~orchestrator.io.atomic.to_json`, not written).
        """
        return atomic_write_json(self.metrics_path, metrics)

    def write_table(self, name: str, frame: "pd.DataFrame", folder: Optional[str] = "tables") -> Path:
        """Write ``frame`` as ``<folder>/<name>.csv``, floats at their shortest round-trip precision.

        Parameters
        ----------
        name : str
            File name without ``.csv``.
        frame : pandas.DataFrame
            The table (SI units; say them in the column names).
        folder : str, optional
            Subfolder (``tables`` by default); None writes into the run folder itself.

        Returns
        -------
        Path
            The file.
        """
        target = (self.subdir(folder) if folder else self.path) / f"{name}.csv"
        text = csv_text(frame)
        return atomic_write_text(target, text)

    def save_figure(self, name: str, figure: Any) -> Path:
        """Save a matplotlib figure as ``figures/<name>.png`` and close it.

        Parameters
        ----------
        name : str
            File name without ``.png``.
        figure : matplotlib.figure.Figure
            The figure.

        Returns
        -------
        Path
            The file.
        """
        import matplotlib.pyplot as plt

        target = self.figures / f"{name}.png"
        atomic_write(target, lambda handle: figure.savefig(handle, format="png", dpi=120))
        plt.close(figure)
        return target

    # reads ---------------------------------------------------------------------------------
    def read_manifest(self) -> Optional[dict[str, Any]]:
        """The run's manifest.

        Returns
        -------
        dict or None
            None when there is none (or it is not JSON).
        """
        try:
            return json.loads(self.manifest_path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def read_metrics(self) -> Optional[dict[str, Any]]:
        """The run's metrics.

        Returns
        -------
        dict or None
            None when there are none (or they are not JSON).
        """
        try:
            return json.loads(self.metrics_path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def is_complete(self) -> bool:
        """Whether the run finished successfully and its metrics are on disk.

        Returns
        -------
        bool
            True for a manifest with status ``ok`` and a readable ``metrics.json``.
        """
        manifest = self.read_manifest()
        return bool(manifest and manifest.get("status") == STATUS_OK and self.read_metrics() is not None)
