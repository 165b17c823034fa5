"""Point sampling across MPI ranks and XDMF field output, shared by the 1-D and 2-D channels."""

from __future__ import annotations

from typing import Any

import dolfinx
import numpy as np
import ufl
from mpi4py import MPI

from orchestrator.engines.fenicsx import compat


def gather_values(function: Any, points: np.ndarray, comm: MPI.Comm) -> np.ndarray:
    """Values of ``function`` at ``points`` (N×3), shape (N, components), on every rank.

    Each point is taken from the first rank that owns a cell containing it; NaN where none does.
    """
    components = int(np.prod(function.ufl_shape) or 1)
    out = np.full((points.shape[0], components), np.nan)
    found, values = compat.evaluate(function, points)
    for idx, vals in comm.allgather((found, values.reshape(-1, components))):
        fresh = np.isnan(out[idx, 0])
        out[idx[fresh]] = vals[fresh]
    return out


class FieldWriter:
    """XDMF time series of UFL expressions, each interpolated into P1 (ParaView-readable).

    The expressions are compiled once; :meth:`write` interpolates and appends them at time t.
    Use as a context manager: the file is closed (and what was written stays) on any exception.
    """

    def __init__(self, path: str, mesh: Any, fields: dict[str, Any]) -> None:
        self._file = compat.xdmf_file(mesh.comm, path)
        self._file.write_mesh(mesh)
        self._outputs: list[tuple[Any, Any]] = []
        for name, expr in fields.items():
            space = compat.function_space(mesh, ("Lagrange", 1, tuple(ufl.shape(expr))))
            out = dolfinx.fem.Function(space)
            out.name = name
            self._outputs.append((out, compat.expression(expr, space)))

    def write(self, t: float = 0.0) -> None:
        for out, expr in self._outputs:
            out.interpolate(expr)
            self._file.write_function(out, t)

    def __enter__(self) -> "FieldWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self._file.close()
