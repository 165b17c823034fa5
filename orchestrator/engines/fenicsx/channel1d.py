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
#: a point is 'sheared' where |γ̇*| exceeds this fraction of max |γ̇*| (static/plug detection)
SHEAR_THRESHOLD = 1e-3


@dataclass(frozen=True)
class Channel1D:
    """Everything the 1-D solve needs, dimensionless (see the module docstring)."""

    flow: str                    # 'couette' | 'poiseuille'
    lam: float                   # Λ = H/d
    eps: float                   # ε = ρ g d/P0 (Couette; 0 without gravity)
    drive: float                 # α (Couette) or β (Poiseuille)
    mu: forms.MuI
    cells: int
    degree: int
    mixed: bool                  # mixed (u, s) form, else velocity-only
    thesis: bool                 # drop ∇η (eq. 4.8); velocity-only form
    regularisation: str          # 'sqrt' | 'floor' | 'clip'
    target: float                # δ (or γ_min, 1/η_max) to reach
    start: float                 # first continuation level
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


def _pressure(setup: Channel1D, y: Any) -> Any:
    if setup.flow == "couette":
        return ufl.max_value(1.0 + setup.eps * setup.lam * (1.0 - y), setup.pressure_floor)
    return 1.0


def _boundary_dofs(space: Any, collapsed: Any, at: float) -> Any:
    mesh = space.mesh
    facets = dolfinx.mesh.locate_entities_boundary(mesh, 0, lambda x: np.isclose(x[0], at))
    if collapsed is None:
        return dolfinx.fem.locate_dofs_topological(space, 0, facets)
    return dolfinx.fem.locate_dofs_topological((space, collapsed), 0, facets)


def build_problem(setup: Channel1D, comm: MPI.Comm) -> tuple[NonlinearProblem, Any, Any, Any]:
    """(problem, velocity sub-function accessor, regularisation constant, stress form)."""
    mesh = compat.create_interval(comm, setup.cells, (0.0, 1.0))
    y = ufl.SpatialCoordinate(mesh)[0]
    eps_reg = dolfinx.fem.Constant(mesh, PETSc.ScalarType(setup.start))
    load = dolfinx.fem.Constant(mesh, PETSc.ScalarType(setup.drive**2 if setup.flow == "poiseuille" else 0.0))
    P = _pressure(setup, y)
    # quadrature fixed so that the cost does not explode with the nested sqrt/ratios
    dx = ufl.dx(domain=mesh, metadata={"quadrature_degree": 2 * setup.degree + 2})
    top_value = 1.0 if setup.flow == "couette" else 0.0
    if setup.mixed:
        W = compat.mixed_space(mesh, [("Lagrange", setup.degree, ()), ("DG", setup.degree - 1, ())])
        w = dolfinx.fem.Function(W)
        u, s = ufl.split(w)
        v, t = ufl.TestFunctions(W)
        du, ds = ufl.TrialFunctions(W)
        F = forms.mixed_1d(u, s, v, t, mu=setup.mu, pressure=P, load=load,
                           kind=setup.regularisation, eps_reg=eps_reg, dx=dx)
        Jp = forms.picard_mixed_1d(u, s, du, ds, v, t, mu=setup.mu, pressure=P,
                                   kind=setup.regularisation, eps_reg=eps_reg, dx=dx)
        V0, _ = W.sub(0).collapse()
        bcs = []
        for at, value in ((0.0, 0.0), (1.0, top_value)):
            g = dolfinx.fem.Function(V0)
            g.x.array[:] = value
            bcs.append(dolfinx.fem.dirichletbc(g, _boundary_dofs(W.sub(0), V0, at), W.sub(0)))
        stress = setup.mu.mu(forms.regularised_rate(forms.rate_squared_1d(u), setup.regularisation,
                                                    eps_reg, setup.mu, P), P) * P * s * dx
        _initial_guess_mixed(setup, w)
    else:
        V = compat.function_space(mesh, ("Lagrange", setup.degree, ()))
        w = dolfinx.fem.Function(V)
        u, v, du = w, ufl.TestFunction(V), ufl.TrialFunction(V)
        F = forms.primal_1d(u, v, mu=setup.mu, pressure=P, load=load, kind=setup.regularisation,
                            eps_reg=eps_reg, dx=dx, thesis=setup.thesis)
        Jp = None if setup.thesis else forms.picard_primal_1d(
            u, du, v, mu=setup.mu, pressure=P, kind=setup.regularisation, eps_reg=eps_reg, dx=dx)
        bcs = [dolfinx.fem.dirichletbc(PETSc.ScalarType(value), _boundary_dofs(V, None, at), V)
               for at, value in ((0.0, 0.0), (1.0, top_value))]
        eta = forms.viscosity_1d(u, mu=setup.mu, pressure=P, kind=setup.regularisation, eps_reg=eps_reg)
        stress = eta * u.dx(0) * dx
        w.interpolate(_velocity_guess(setup))
    J = ufl.derivative(F, w)
    problem = NonlinearProblem(w=w, residual=F, jacobian=J, bcs=bcs, picard=Jp)
    return problem, u, eps_reg, stress


def _velocity_guess(setup: Channel1D) -> Any:
    if setup.flow == "couette":
        return lambda x: x[0]
    return lambda x: x[0] * (1.0 - x[0])


def _initial_guess_mixed(setup: Channel1D, w: Any) -> None:
    """Couette: linear u, s = 1; Poiseuille: parabola, s = sign of the shear, smoothed."""
    w.sub(0).interpolate(_velocity_guess(setup))
    if setup.flow == "couette":
        w.sub(1).interpolate(lambda x: np.ones_like(x[0]))
    else:
        w.sub(1).interpolate(lambda x: 1.0 - 2.0 * x[0])
    w.x.scatter_forward()


def _gather_samples(function: Any, y: np.ndarray, comm: MPI.Comm) -> np.ndarray:
    """Values of a scalar ``function`` at y (every rank gets all of them)."""
    points = np.zeros((y.size, 3))
    points[:, 0] = y
    return gather_values(function, points, comm)[:, 0]


def solve(setup: Channel1D, comm: MPI.Comm = MPI.COMM_WORLD,
          fields_path: Optional[str] = None) -> Channel1DResult:
    """Continuation from ``setup.start`` to ``setup.target``; then sample u*, γ̇* and τ*.

    With ``fields_path``, u*, |γ̇*|, I and η* are written there as XDMF (P1, for ParaView).
    """
    problem, u, eps_reg, stress = build_problem(setup, comm)

    def set_eps(value: float) -> None:
        eps_reg.value = value

    history = continuation(problem, set_eps, setup.start, setup.target, factor=setup.factor,
                           rtol=setup.rtol, max_it=setup.max_iterations)
    w = problem.w
    uh = w.sub(0).collapse() if setup.mixed else w
    if isinstance(uh, tuple):  # 0.5 returns (function, map) for sub-spaces of spaces
        uh = uh[0]
    mesh = w.function_space.mesh
    G = compat.function_space(mesh, ("DG", max(setup.degree - 1, 0), ()))
    rate = dolfinx.fem.Function(G)
    rate.interpolate(compat.expression(uh.dx(0), G))
    y = np.linspace(0.0, 1.0, PROFILE_POINTS)
    u_samples, rate_samples = _gather_samples(uh, y, comm), _gather_samples(rate, y, comm)
    mean_stress = comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(stress)), op=MPI.SUM)
    dofs = w.function_space.dofmap.index_map.size_global * w.function_space.dofmap.index_map_bs
    if fields_path is not None:
        y_ufl = ufl.SpatialCoordinate(mesh)[0]
        P = _pressure(setup, y_ufl)
        magnitude = forms.regularised_rate(forms.rate_squared_1d(uh), setup.regularisation, eps_reg,
                                           setup.mu, P)
        write_fields(fields_path, mesh, {
            "u": uh, "shear_rate": abs(uh.dx(0)), "I": setup.mu.inertial_number(magnitude, P),
            "eta": forms.viscosity_1d(uh, mu=setup.mu, pressure=P, kind=setup.regularisation,
                                      eps_reg=eps_reg)})
    return Channel1DResult(y, u_samples, rate_samples, float(mean_stress), history, int(dofs))


def write_fields(path: str, mesh: Any, fields: dict[str, Any]) -> None:
    """Interpolate each scalar/vector UFL expression into P1 and write all to one XDMF file."""
    with FieldWriter(path, mesh, fields) as writer:
        writer.write()


# ----------------------------------------------------------------------------- diagnostics
def relative_l2(y: np.ndarray, u: np.ndarray, reference: np.ndarray) -> float:
    """‖u - u_ref‖₂/‖u_ref‖₂ over [0, 1] (trapezoid on the sample points)."""
    return float(np.sqrt(compat.trapezoid((u - reference) ** 2, y) / compat.trapezoid(reference**2, y)))


def sheared_mask(rate: np.ndarray) -> np.ndarray:
    """Where |γ̇*| exceeds :data:`SHEAR_THRESHOLD` of its maximum."""
    peak = np.max(np.abs(rate))
    return np.abs(rate) > SHEAR_THRESHOLD * peak if peak > 0 else np.zeros(rate.shape, dtype=bool)


def static_height(y: np.ndarray, rate: np.ndarray) -> float:
    """Couette: y* below which the bed does not shear (0 when it shears down to the plate)."""
    sheared = sheared_mask(rate)
    if not sheared.any():
        return 1.0
    return float(y[np.argmax(sheared)])


def plug_half_width(y: np.ndarray, rate: np.ndarray) -> float:
    """Poiseuille: half-width of the unsheared band around y* = 1/2 (1/2 if nothing shears)."""
    sheared = sheared_mask(rate)
    lower = (y < 0.5) & sheared
    upper = (y > 0.5) & sheared
    if not lower.any() or not upper.any():
        return 0.5
    return float((y[upper].min() - y[lower].max()) / 2.0)


def lambda_c_from_stress(k1: float, eps: float, mu_s: float) -> Optional[float]:
    """Λ_c implied by the solver's uniform shear stress: k1 = µs(1 + εΛ_c) (§5.3.3).

    Valid when the solution has a static layer (then k1 is the critical stress exactly)."""
    if eps <= 0.0:
        return None
    return (k1 / mu_s - 1.0) / eps
