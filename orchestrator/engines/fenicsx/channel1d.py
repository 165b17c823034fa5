"""Fully developed plane Couette (with gravity) and plane Poiseuille on an interval mesh (ch. 5).

Dimensionless as in thesis §5.3.1 and §5.4.1: y* = y/H ∈ [0, 1]; Couette u* = u/U0, P* =
1 + εΛ(1 - y*), c = α/Λ, no body force, u*(0) = 0, u*(1) = 1; Poiseuille u* = u/sqrt(-KH/ρs),
P* = 1, c = β/Λ, body force β² (the pressure gradient), u*(0) = u*(1) = 0.
The regularisation parameter is in units of the shear-rate scale U/H.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import dolfinx
import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from orchestrator.engines.fenicsx import compat, forms
from orchestrator.engines.fenicsx.fields import FieldWriter, gather_values
from orchestrator.engines.fenicsx.solver import ContinuationResult, NonlinearProblem, continuation

#: points of the sampled profile (profile.csv, errors, yield detection)
PROFILE_POINTS = 2001


@dataclass(frozen=True)
class Channel1D:
    """Everything the 1-D solve needs, dimensionless (see the module docstring)."""

    flow: str                    # 'couette' | 'poiseuille'
    lam: float                   # Λ = H/d
    eps: float                   # ε = ρ g d/P0 (Couette; 0 without gravity)
    drive: float                 # α (Couette) or β (Poiseuille)
    closure: forms.MuIClosure    # µ(I), c, regularisation kind and the δ to reach
    cells: int
    degree: int
    mixed: bool                  # mixed (u, s) form, else velocity-only
    drop_grad_eta: bool          # η u'' instead of (η u')' (the thesis's eq. 4.8); velocity-only form
    start: float                 # first continuation level of δ
    factor: float                # continuation divisor
    rtol: float                  # ‖F‖ ≤ rtol F_ref at the target
    max_iterations: int
    pressure_floor: float


@dataclass
class Channel1DResult:
    """Sampled profile, diagnostics and solver history of a 1-D solve (same on every rank)."""

    y: np.ndarray
    u: np.ndarray
    shear_rate: np.ndarray
    shear_stress: float          # mean τ*/P0 (= k1 for Couette; 0 for Poiseuille by symmetry)
    history: ContinuationResult
    dofs: int


@dataclass
class _Discretised:
    """The nonlinear problem of one case and what the outputs read from it."""

    problem: NonlinearProblem
    u: Any                       # the velocity (a sub-function in the mixed form)
    delta: Any                   # the Constant the continuation lowers
    stress: Any                  # form: ∫ τ* dy


def _pressure(case: Channel1D, y: Any) -> Any:
    """P*(y*) = 1 + εΛ(1 - y*) (Couette, floored), 1 (Poiseuille)."""
    if case.flow == "couette":
        return ufl.max_value(1.0 + case.eps * case.lam * (1.0 - y), case.pressure_floor)
    return 1.0


def _boundary_dofs(space: Any, collapsed: Any, at: float) -> Any:
    mesh = space.mesh
    facets = dolfinx.mesh.locate_entities_boundary(mesh, 0, lambda x: np.isclose(x[0], at))
    if collapsed is None:
        return dolfinx.fem.locate_dofs_topological(space, 0, facets)
    return dolfinx.fem.locate_dofs_topological((space, collapsed), 0, facets)


def discretise(case: Channel1D, comm: MPI.Comm) -> _Discretised:
    """Mesh, spaces, boundary conditions and the weak form of ``case`` (forms.mixed_1d or primal_1d)."""
    mesh = compat.create_interval(comm, case.cells, (0.0, 1.0))
    y = ufl.SpatialCoordinate(mesh)[0]
    delta = dolfinx.fem.Constant(mesh, PETSc.ScalarType(case.start))
    closure = case.closure.with_delta(delta)
    load = dolfinx.fem.Constant(mesh, PETSc.ScalarType(case.drive**2 if case.flow == "poiseuille" else 0.0))
    P = _pressure(case, y)
    # quadrature fixed so that the cost does not explode with the nested sqrt/ratios
    dx = ufl.dx(domain=mesh, metadata={"quadrature_degree": 2 * case.degree + 2})
    top_value = 1.0 if case.flow == "couette" else 0.0
    if case.mixed:
        W = compat.mixed_space(mesh, [("Lagrange", case.degree, ()), ("DG", case.degree - 1, ())])
        w = dolfinx.fem.Function(W)
        u, s = ufl.split(w)
        v, t = ufl.TestFunctions(W)
        du, ds = ufl.TrialFunctions(W)
        F = forms.mixed_1d(u, s, v, t, closure=closure, pressure=P, load=load, dx=dx)
        Jp = forms.picard_mixed_1d(u, s, du, ds, v, t, closure=closure, pressure=P, dx=dx)
        V0, _ = W.sub(0).collapse()
        bcs = []
        for at, value in ((0.0, 0.0), (1.0, top_value)):
            g = dolfinx.fem.Function(V0)
            g.x.array[:] = value
            bcs.append(dolfinx.fem.dirichletbc(g, _boundary_dofs(W.sub(0), V0, at), W.sub(0)))
        stress = closure.stress_magnitude(forms.rate_squared_1d(u), P) * s * dx
        _initial_guess_mixed(case, w)
    else:
        V = compat.function_space(mesh, ("Lagrange", case.degree, ()))
        w = dolfinx.fem.Function(V)
        u, v, du = w, ufl.TestFunction(V), ufl.TrialFunction(V)
        F = forms.primal_1d(u, v, closure=closure, pressure=P, load=load, dx=dx,
                            drop_grad_eta=case.drop_grad_eta)
        Jp = None if case.drop_grad_eta else forms.picard_primal_1d(u, du, v, closure=closure,
                                                                   pressure=P, dx=dx)
        bcs = [dolfinx.fem.dirichletbc(PETSc.ScalarType(value), _boundary_dofs(V, None, at), V)
               for at, value in ((0.0, 0.0), (1.0, top_value))]
        stress = closure.viscosity(forms.rate_squared_1d(u), P) * u.dx(0) * dx
        w.interpolate(_velocity_guess(case))
    problem = NonlinearProblem(w=w, residual=F, jacobian=ufl.derivative(F, w), bcs=bcs, picard=Jp)
    return _Discretised(problem, u, delta, stress)


def _velocity_guess(case: Channel1D) -> Any:
    if case.flow == "couette":
        return lambda x: x[0]
    return lambda x: x[0] * (1.0 - x[0])


def _initial_guess_mixed(case: Channel1D, w: Any) -> None:
    """Couette: linear u, s = 1; Poiseuille: parabola, s = sign of the shear, smoothed."""
    w.sub(0).interpolate(_velocity_guess(case))
    if case.flow == "couette":
        w.sub(1).interpolate(lambda x: np.ones_like(x[0]))
    else:
        w.sub(1).interpolate(lambda x: 1.0 - 2.0 * x[0])
    w.x.scatter_forward()


def _gather_samples(function: Any, y: np.ndarray, comm: MPI.Comm) -> np.ndarray:
    """Values of a scalar ``function`` at y (every rank gets all of them)."""
    points = np.zeros((y.size, 3))
    points[:, 0] = y
    return gather_values(function, points, comm)[:, 0]


def solve(case: Channel1D, comm: MPI.Comm = MPI.COMM_WORLD,
          fields_path: Optional[str] = None) -> Channel1DResult:
    """Continuation from ``case.start`` down to ``case.closure.delta``; then sample u*, γ̇* and τ*.

    With ``fields_path``, u*, |γ̇*|, I and η* are written there as XDMF (P1, for ParaView).
    """
    system = discretise(case, comm)

    def set_delta(value: float) -> None:
        system.delta.value = value

    history = continuation(system.problem, set_delta, case.start, case.closure.delta,
                           factor=case.factor, rtol=case.rtol, max_it=case.max_iterations)
    w = system.problem.w
    uh = w.sub(0).collapse() if case.mixed else w
    if isinstance(uh, tuple):  # 0.5 returns (function, map) for sub-spaces of spaces
        uh = uh[0]
    mesh = w.function_space.mesh
    G = compat.function_space(mesh, ("DG", max(case.degree - 1, 0), ()))
    rate = dolfinx.fem.Function(G)
    rate.interpolate(compat.expression(uh.dx(0), G))
    y = np.linspace(0.0, 1.0, PROFILE_POINTS)
    u_samples, rate_samples = _gather_samples(uh, y, comm), _gather_samples(rate, y, comm)
    mean_stress = comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(system.stress)), op=MPI.SUM)
    dofs = w.function_space.dofmap.index_map.size_global * w.function_space.dofmap.index_map_bs
    if fields_path is not None:
        P = _pressure(case, ufl.SpatialCoordinate(mesh)[0])
        closure = case.closure.with_delta(system.delta)
        rate_sq = forms.rate_squared_1d(uh)
        write_fields(fields_path, mesh, {
            "u": uh, "shear_rate": abs(uh.dx(0)),
            "I": closure.inertial_number(closure.regularised_rate(rate_sq, P), P),
            "eta": closure.viscosity(rate_sq, P)})
    return Channel1DResult(y, u_samples, rate_samples, float(mean_stress), history, int(dofs))


def write_fields(path: str, mesh: Any, fields: dict[str, Any]) -> None:
    """Interpolate each scalar/vector UFL expression into P1 and write all to one XDMF file."""
    with FieldWriter(path, mesh, fields) as writer:
        writer.write()
