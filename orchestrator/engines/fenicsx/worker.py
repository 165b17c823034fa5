"""MPI entry point: ``mpirun -np N python -m orchestrator.engines.fenicsx.worker SCENE ROOT``.

Every rank solves; rank 0 writes ``work/metrics_mpi.json`` with the metrics or the error, which
the parent process (:func:`orchestrator.engines.fenicsx._run_under_mpi`) turns back into a
result or a :class:`~orchestrator.errors.SolverError`.
"""

from __future__ import annotations

import json
import sys

from mpi4py import MPI

from orchestrator.engines.fenicsx import MPI_METRICS
from orchestrator.errors import GrainflowError
from orchestrator.io.atomic import atomic_write_text
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import load_scene


def main(scene_path: str, root: str) -> int:
    scene = load_scene(scene_path)
    run = RunDirectory(root, scene)
    comm = MPI.COMM_WORLD
    from orchestrator.engines.fenicsx.driver import run_scene

    payload: dict
    try:
        payload = {"metrics": run_scene(scene, run, comm)}
    except GrainflowError as exc:
        payload = {"error": str(exc).split("\n--- log tail ---")[0],
                   "log_tail": getattr(exc, "log_tail", "")}
    if comm.rank == 0:
        atomic_write_text(run.work / MPI_METRICS, json.dumps(payload, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
