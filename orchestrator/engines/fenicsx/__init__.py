"""The ``fenicsx`` engine: regularised µ(I) channel flows on DOLFINx (0.5.2 and 0.9).

* fully developed plane Couette / Poiseuille (thesis ch. 5): 1-D cross-section, checked against
  :mod:`orchestrator.theory.couette` and :mod:`orchestrator.theory.poiseuille`;
* the thesis's inlet channel L_x = 3H (§4.4, Figs 4.5–4.6): 2-D Taylor–Hood, in time.

With ``RunOptions.np > 1`` the solve runs under ``mpirun -np N`` (:mod:`.worker`); rank 0 writes.
DOLFINx is imported only when a solve starts, so :meth:`FenicsxEngine.check` works without it.
"""

from __future__ import annotations

import json
import sys
from typing import Any, ClassVar

from orchestrator.engines import launch
from orchestrator.engines.base import RunOptions
from orchestrator.errors import InputError, MissingDependencyError, SolverError
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import Scene, scene_to_toml

#: file, under work/, in which an MPI worker leaves its metrics for the parent
MPI_METRICS = "metrics_mpi.json"


def _require_dolfinx() -> None:
    try:
        import dolfinx  # noqa: F401
        import petsc4py  # noqa: F401
    except ImportError as exc:
        raise MissingDependencyError(
            f"the fenicsx engine needs DOLFINx and petsc4py ({exc}); on Debian: "
            "apt-get install python3-dolfinx python3-petsc4py") from None


class FenicsxEngine:
    """Regularised µ(I) flows by finite elements (docs/fenicsx.md)."""

    name: ClassVar[str] = "fenicsx"

    def check(self, scene: Scene) -> None:
        """InputError for anything the engine would refuse; MissingDependencyError without DOLFINx."""
        from orchestrator.engines.fenicsx import cases

        geo = scene.geometry
        if geo.kind != "channel":
            raise InputError(f"geometry.kind = '{geo.kind}': the fenicsx engine solves channels")
        if geo.flow == "inlet":
            cases.channel_2d(scene)
        else:
            cases.channel_1d(scene)
        _require_dolfinx()

    def run(self, scene: Scene, run: RunDirectory, options: RunOptions) -> dict[str, Any]:
        self.check(scene)
        if options.np > 1:
            return _run_under_mpi(scene, run, options)
        from orchestrator.engines.fenicsx.driver import run_scene

        options.progress(0.0, "solving")
        metrics = run_scene(scene, run)
        options.progress(1.0, "done")
        return metrics


def _run_under_mpi(scene: Scene, run: RunDirectory, options: RunOptions) -> dict[str, Any]:
    """``mpirun -np N python -m orchestrator.engines.fenicsx.worker``; its metrics come back in JSON."""
    scene_file = run.work / "scene_mpi.toml"
    scene_file.write_text(scene_to_toml(scene), encoding="utf-8")
    (run.work / MPI_METRICS).unlink(missing_ok=True)
    command = launch.mpi_command(options.np, [sys.executable, "-m", "orchestrator.engines.fenicsx.worker",
                                              str(scene_file), str(run.path.parent)])
    log = run.logs / "mpirun.log"
    returncode = launch.run_logged(command, log, timeout=options.wall_time_limit or scene.numerics.wall_time_limit)
    result = run.work / MPI_METRICS
    if returncode != 0 or not result.exists():
        raise SolverError(f"mpirun -np {options.np} fenicsx worker failed (exit {returncode})",
                          log_tail=launch.log_tail(log))
    payload = json.loads(result.read_text())
    if payload.get("error"):
        raise SolverError(payload["error"], log_tail=payload.get("log_tail", ""))
    return payload["metrics"]


__all__ = ["FenicsxEngine"]
