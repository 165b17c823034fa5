"""The only module that touches version-specific DOLFINx API (Debian 12: 0.5.2, Debian 13: 0.9).

Everything else in the engine calls these helpers. What changed between the two versions and is
wrapped here:

======================================  ======================================  ==================
what                                    0.5                                     0.9
======================================  ======================================  ==================
function space constructor              ``fem.FunctionSpace(mesh, ("CG", k))``  ``fem.functionspace``
vector / mixed elements                 ``ufl.VectorElement``/``MixedElement``  ``basix.ufl.element(shape=)``/``mixed_element``
PETSc vector of a Function              ``u.vector``                            ``u.x.petsc_vec``
interpolation points                    ``V.element.interpolation_points()``    property
bounding-box tree, point collisions     ``BoundingBoxTree``, ``compute_collisions``  ``bb_tree``, ``compute_collisions_points``
``apply_lifting``/``set_bc`` keyword    ``scale``                               ``alpha`` (called positionally here)
======================================  ======================================  ==================

Tested for real on both: Debian 12 (dolfinx 0.5.2) and a Debian 13 chroot (python3-dolfinx
1:0.9.0-7, dolfinx 0.9.0, basix 0.9.0, ufl 2024.2.0, petsc4py 3.22.4, numpy 2.2.4); the calls that
are the same in both (``mesh.create_interval``/``create_rectangle``, ``meshtags``,
``locate_dofs_topological``, ``dirichletbc``, ``Function.eval``, ``XDMFFile``) are deliberately
not wrapped. Results agree between the two to ~1e-14 (docs/fenicsx.md, "Tested on Debian 13").

The petsc4py SNES is driven directly (not ``dolfinx.nls``), so the solver does not depend on the
``NewtonSolver`` API that changes again after 0.9.
"""

from __future__ import annotations

from typing import Any, Sequence

import dolfinx
import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from petsc4py import PETSc

VERSION: tuple[int, int] = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])  # type: ignore[assignment]
#: 0.6 introduced ``functionspace``-era changes gradually; 0.8 removed ``VectorFunctionSpace``.
MODERN = VERSION >= (0, 8)

#: One element: (family, degree, shape) with shape () for scalars, (gdim,) for vectors.
ElementSpec = tuple[str, int, tuple[int, ...]]


def _ufl_element(cell_name: str, spec: ElementSpec) -> Any:
    family, degree, shape = spec
    if MODERN:
        import basix.ufl

        return basix.ufl.element(family, cell_name, degree, shape=shape or None)
    legacy_family = {"Lagrange": "CG", "DG": "DG"}[family]
    if shape:
        return ufl.VectorElement(legacy_family, cell_name, degree, dim=shape[0])
    return ufl.FiniteElement(legacy_family, cell_name, degree)


def function_space(mesh: Any, spec: ElementSpec) -> Any:
    """A (scalar or vector) Lagrange/DG space on ``mesh``; ``spec`` = (family, degree, shape)."""
    element = _ufl_element(mesh.ufl_cell().cellname(), spec)
    if MODERN:
        return dolfinx.fem.functionspace(mesh, element)
    return dolfinx.fem.FunctionSpace(mesh, element)


def mixed_space(mesh: Any, specs: Sequence[ElementSpec]) -> Any:
    """A mixed space, e.g. Taylor–Hood [("Lagrange", 2, (2,)), ("Lagrange", 1, ())]."""
    cell_name = mesh.ufl_cell().cellname()
    elements = [_ufl_element(cell_name, s) for s in specs]
    if MODERN:
        import basix.ufl

        return dolfinx.fem.functionspace(mesh, basix.ufl.mixed_element(elements))
    return dolfinx.fem.FunctionSpace(mesh, ufl.MixedElement(elements))


def petsc_vector(function: Any) -> PETSc.Vec:
    """The PETSc vector that shares memory with ``function``'s dof array."""
    return function.x.petsc_vec if MODERN else function.vector


def interpolation_points(space: Any) -> np.ndarray:
    """Reference-cell points at which ``space`` interpolates (for ``fem.Expression``)."""
    points = space.element.interpolation_points
    return points() if callable(points) else points


def expression(expr: Any, space: Any) -> Any:
    """A compiled UFL expression that ``Function.interpolate`` accepts."""
    return dolfinx.fem.Expression(expr, interpolation_points(space))


def create_interval(comm: Any, cells: int, bounds: tuple[float, float]) -> Any:
    """Interval mesh of ``cells`` equal cells on [a, b] (same call in 0.5 and 0.9)."""
    return dolfinx.mesh.create_interval(comm, cells, [bounds[0], bounds[1]])


def create_rectangle(comm: Any, corners: tuple[tuple[float, float], tuple[float, float]],
                     cells: tuple[int, int]) -> Any:
    """Triangle mesh of a rectangle, right/left diagonals alternating ('crossed' is not needed)."""
    return dolfinx.mesh.create_rectangle(
        comm, [np.array(corners[0], dtype=float), np.array(corners[1], dtype=float)],
        [cells[0], cells[1]], cell_type=dolfinx.mesh.CellType.triangle)


def assemble_residual(b: PETSc.Vec, residual: Any, jacobian: Any, bcs: list[Any],
                      x: PETSc.Vec) -> None:
    """b = F(x) with Dirichlet rows set to x - g (the Newton convention), ghosts summed."""
    with b.localForm() as local:
        local.set(0.0)
    fem_petsc.assemble_vector(b, residual)
    # positional: the keyword is 'scale' in 0.5 and 'alpha' in 0.9
    fem_petsc.apply_lifting(b, [jacobian], [bcs], [x], -1.0)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, bcs, x, -1.0)


def set_dirichlet_values(x: PETSc.Vec, bcs: list[Any]) -> None:
    """x[dofs] = g on every Dirichlet condition (owned dofs; caller scatters ghosts)."""
    fem_petsc.set_bc(x, bcs)


def assemble_jacobian(A: PETSc.Mat, jacobian: Any, bcs: list[Any]) -> None:
    """A = J(x), identity on Dirichlet rows."""
    A.zeroEntries()
    fem_petsc.assemble_matrix(A, jacobian, bcs)
    A.assemble()


def create_vector(form: Any) -> PETSc.Vec:
    return fem_petsc.create_vector(form)


def create_matrix(form: Any) -> PETSc.Mat:
    return fem_petsc.create_matrix(form)


def evaluate(function: Any, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values of ``function`` at those of ``points`` (N×3) owned by this process.

    Returns (indices of the points found here, values); gather over ranks to get all of them.
    """
    mesh = function.function_space.mesh
    tdim = mesh.topology.dim
    if MODERN:
        tree = dolfinx.geometry.bb_tree(mesh, tdim)
        candidates = dolfinx.geometry.compute_collisions_points(tree, points)
    else:
        tree = dolfinx.geometry.BoundingBoxTree(mesh, tdim)
        candidates = dolfinx.geometry.compute_collisions(tree, points)
    colliding = dolfinx.geometry.compute_colliding_cells(mesh, candidates, points)
    owned_cells = mesh.topology.index_map(tdim).size_local
    found, cells = [], []
    for i in range(points.shape[0]):
        links = [c for c in colliding.links(i) if c < owned_cells]  # owned cells only: no duplicates
        if links:
            found.append(i)
            cells.append(links[0])
    if not found:
        return np.zeros(0, dtype=int), np.zeros((0, int(np.prod(function.ufl_shape) or 1)))
    values = function.eval(points[found], np.asarray(cells, dtype=np.int32))
    return np.asarray(found, dtype=int), values


def xdmf_file(comm: Any, path: str) -> Any:
    """An XDMF file opened for writing (same signature in 0.5 and 0.9)."""
    return dolfinx.io.XDMFFile(comm, path, "w")
