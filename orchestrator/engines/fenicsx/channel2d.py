"""The thesis's 2-D inlet channel (§4.4, Figs 4.5–4.6) on Taylor–Hood P_k–P_{k-1}, in time.

Dimensionless (see :func:`orchestrator.engines.fenicsx.cases.channel_2d`): x*, y* = x/H, y/H on
[0, L*] × [0, 1], u* = u/U_max, t* = t U_max/H, p* = p/P0. Boundaries:

* inlet x* = 0: u* = (4 y*(1 - y*), 0), the parabola of maximum 1;
* walls y* = 0, 1: no slip;
* outlet x* = L*: -p n + η ∂u/∂n = 0 (the thesis's traction-free condition, natural in both
  stress forms of :func:`forms.stokes_like_2d`).

The flow starts from rest; the inflow is switched on at t = 0 or, with a ramp time T, rises as
(1 - cos(πt/T))/2 (:func:`ramp`). Each time step is one backward-Euler step
ρ*(u - u_old)/dt + ρ* u·∇u = ∇·(-pI + τ) (inertia only if ρ* > 0), solved by Newton.
"""

from __future__ import annotations

import contextlib
import math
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
from orchestrator.errors import SolverError

#: sample points across the channel (profile.csv, errors, flatness)
PROFILE_POINTS = 201
#: facet tags of the inlet and outlet (ds measures)
INLET, OUTLET = 1, 2
#: x*/H of the interior probe of the Newtonian check (the thesis's outlet region)
PROBE_X = 2.5


@dataclass(frozen=True)
class Channel2D:
    """Everything the inlet-channel solve needs, dimensionless (module docstring)."""

    length: float                # L*/H
    cells_x: int
    cells_y: int
    degree: int                  # velocity degree k (pressure k - 1)
    drop_grad_eta: bool          # η∇²u instead of ∇·(2ηD) (the thesis's eq. 4.8)
    viscosity: Optional[float]   # Newtonian η* = µU/(HP0), None for µ(I)
    closure: Optional[forms.MuIClosure]  # µ(I), c = U d/(H sqrt(P0/ρs)), regularisation and the
                                          # δ of the time steps; None for Newtonian
    density: float               # ρ* = φρs U²/P0; 0 without 'inertia'
    dt: float                    # time step in units of H/U
    steps: int
    ramp_time: float             # inflow ramp T in units of H/U (0: switched on at t = 0)
    output_every: int            # fields every this many steps (and at the last)
    start: float                 # first continuation level of δ in the first step
    factor: float
    rtol: float
    max_iterations: int
    pressure_floor: float        # P* ≥ floor (fraction of P0)
    time_scale: float            # H/U [s]
    reynolds: Optional[float]    # ρ U H/µ (Newtonian)


@dataclass
class Channel2DResult:
    """Profiles (x-velocity across the channel), balances and solver history (same on all ranks)."""

    y: np.ndarray                # y/H
    u_outlet: np.ndarray         # u_x/U_max at x = L
    u_probe: np.ndarray          # u_x/U_max at x = min(2.5 H, L)
    probe_x: float
    flux_in: float               # ∫ u·(-n) ds over the inlet (2/3 for the parabola)
    flux_out: float
    history: ContinuationResult  # every solve of every time step
    steps: int
    dofs: int
    min_pressure: float          # min of p* + 1 over the pressure dofs (before the floor)
    floor_fraction: float        # area fraction where p* + 1 < floor
    max_inertial_number: Optional[float]  # max of I over the P1 nodes (µ(I) only)


@dataclass
class _Discretised:
    """The nonlinear problem of one time step and the pieces the time loop and the outputs need."""

    problem: NonlinearProblem
    w_old: Any
    delta: Any                   # the Constant the continuation lowers
    outputs: dict[str, Any]      # UFL expressions written as fields
    flux: tuple[Any, Any]        # (inlet, outlet) flux forms
    floor_area: Any              # form: area where the floor is active
    inflow: Any                  # the inlet Dirichlet data, rescaled by the ramp every step
    inflow_full: np.ndarray      # its values at the full inflow


def parabola(y: np.ndarray) -> np.ndarray:
    """4 y*(1 - y*): the inflow profile of maximum 1 (§4.4), and the developed Newtonian one."""
    return 4.0 * y * (1.0 - y)


def inflow_profile(x: np.ndarray) -> np.ndarray:
    """u* = (4 y*(1 - y*), 0) at interpolation points x (3×N)."""
    return np.vstack((parabola(x[1]), np.zeros_like(x[1])))


def ramp(t: float, ramp_time: float) -> float:
    """Inflow factor (1 - cos(πt/T))/2 for t < T, then 1 (t and T in the same unit).

    Zero slope at both ends: the impulsive start (T = 0) puts a pressure of order ρ*L*/Δt* on the
    first step, which is what makes fast, inertial cases fail from rest (docs/fenicsx.md)."""
    if t >= ramp_time:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * t / ramp_time))


def _facet_tags(mesh: Any, length: float) -> Any:
    fdim = mesh.topology.dim - 1
    inlet = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[0], 0.0))
    outlet = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[0], length))
    facets = np.concatenate((inlet, outlet))
    values = np.concatenate((np.full(inlet.size, INLET), np.full(outlet.size, OUTLET))).astype(np.int32)
    order = np.argsort(facets)
    return dolfinx.mesh.meshtags(mesh, fdim, facets[order].astype(np.int32), values[order])


def _velocity_bcs(W: Any, tags: Any) -> tuple[list[Any], Any]:
    """Parabolic inflow on x = 0, no slip on y = 0 and y = 1 (the corners are 0 in both).
    Returns the conditions and the inflow function (the ramp rescales it)."""
    mesh = W.mesh
    fdim = mesh.topology.dim - 1
    V, _ = W.sub(0).collapse()
    inflow = dolfinx.fem.Function(V)
    inflow.interpolate(inflow_profile)
    wall = dolfinx.fem.Function(V)  # zero
    walls = dolfinx.mesh.locate_entities_boundary(
        mesh, fdim, lambda x: np.isclose(x[1], 0.0) | np.isclose(x[1], 1.0))
    bcs = [dolfinx.fem.dirichletbc(g, dolfinx.fem.locate_dofs_topological((W.sub(0), V), fdim, facets), W.sub(0))
           for g, facets in ((inflow, tags.find(INLET)), (wall, walls))]
    return bcs, inflow


def discretise(case: Channel2D, comm: MPI.Comm) -> _Discretised:
    """Taylor–Hood mesh and spaces, boundary conditions and the backward-Euler weak form of ``case``."""
    mesh = compat.create_rectangle(comm, ((0.0, 0.0), (case.length, 1.0)), (case.cells_x, case.cells_y))
    W = compat.mixed_space(mesh, [("Lagrange", case.degree, (2,)), ("Lagrange", case.degree - 1, ())])
    w, w_old = dolfinx.fem.Function(W), dolfinx.fem.Function(W)  # at rest
    u, p = ufl.split(w)
    u_old, _ = ufl.split(w_old)
    v, q = ufl.TestFunctions(W)
    tags = _facet_tags(mesh, case.length)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
    # fixed quadrature: the nested sqrt/ratios of µ(I) would otherwise get an absurd degree
    dx = ufl.dx(domain=mesh, metadata={"quadrature_degree": 2 * case.degree + 2})
    n = ufl.FacetNormal(mesh)
    delta = dolfinx.fem.Constant(mesh, PETSc.ScalarType(case.start))
    rate_sq = forms.rate_squared(u)
    outputs: dict[str, Any] = {"u": u, "p": p, "shear_rate": ufl.sqrt(rate_sq)}
    pressure = forms.confining_pressure(p, case.pressure_floor)
    if case.closure is None:
        eta = dolfinx.fem.Constant(mesh, PETSc.ScalarType(case.viscosity))
    else:
        closure = case.closure.with_delta(delta)
        eta = closure.viscosity(rate_sq, pressure)
        outputs["I"] = closure.inertial_number(closure.regularised_rate(rate_sq, pressure), pressure)
    outputs["eta"] = eta * ufl.as_ufl(1.0)  # a Constant is not an interpolable expression
    F = forms.stokes_like_2d(u, p, v, q, eta=eta, drop_grad_eta=case.drop_grad_eta, n=n,
                             ds_out=ds(OUTLET), dx=dx)
    if case.density > 0.0:
        F += forms.inertia_2d(u, u_old, v, density=case.density,
                              dt=dolfinx.fem.Constant(mesh, PETSc.ScalarType(case.dt)), dx=dx)
    bcs, inflow = _velocity_bcs(W, tags)
    problem = NonlinearProblem(w=w, residual=F, jacobian=ufl.derivative(F, w), bcs=bcs)
    flux = tuple(dolfinx.fem.form(ufl.inner(u, n) * ds(tag)) for tag in (INLET, OUTLET))
    floor_area = dolfinx.fem.form(ufl.conditional(ufl.lt(p + 1.0, case.pressure_floor), 1.0, 0.0) * dx)
    return _Discretised(problem, w_old, delta, outputs, flux, floor_area, inflow, inflow.x.array.copy())


def _sum(form: Any, comm: MPI.Comm) -> float:
    return float(comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM))


def _max_over_nodes(expr: Any, mesh: Any, comm: MPI.Comm) -> float:
    """max of a scalar UFL expression over the P1 nodes (as written to the fields)."""
    nodal = dolfinx.fem.Function(compat.function_space(mesh, ("Lagrange", 1, ())))
    nodal.interpolate(compat.expression(expr, nodal.function_space))
    owned = nodal.function_space.dofmap.index_map.size_local
    return float(comm.allreduce(np.max(nodal.x.array[:owned]), op=MPI.MAX))


def _profile(velocity: Any, x: float, y: np.ndarray, comm: MPI.Comm) -> np.ndarray:
    points = np.zeros((y.size, 3))
    points[:, 0], points[:, 1] = x, y
    return gather_values(velocity, points, comm)[:, 0]


def _step(system: _Discretised, case: Channel2D, first: bool) -> ContinuationResult:
    """One backward-Euler step. The first starts from rest, so it goes down the regularisation
    from ``case.start``. Later steps try the target directly from the previous state, and go
    down from ``case.start`` only if that fails (a yield surface moved across a cell)."""
    target = _target(case)

    def set_delta(value: float) -> None:
        system.delta.value = value

    def down_from(start: float) -> ContinuationResult:
        return continuation(system.problem, set_delta, start, target, factor=case.factor,
                            rtol=case.rtol, max_it=case.max_iterations)

    if first or case.start <= target:
        return down_from(case.start)
    try:
        return down_from(target)
    except SolverError:
        return down_from(case.start)


def _target(case: Channel2D) -> float:
    """δ of the time steps (0 for a Newtonian case, which has nothing to regularise)."""
    return 0.0 if case.closure is None else case.closure.delta


def solve(case: Channel2D, comm: MPI.Comm = MPI.COMM_WORLD,
          fields_path: Optional[str] = None) -> Channel2DResult:
    """March ``case.steps`` backward-Euler steps from rest; sample the profiles at the end.

    With ``fields_path``, u*, p*, |γ̇*|, I (µ(I)) and η* go to an XDMF time series every
    ``output_every`` steps (time in s). A failed step raises :class:`SolverError` naming the step;
    the fields of earlier output times stay in the file, the failed state is never written.
    """
    system = discretise(case, comm)
    w = system.problem.w
    records = []
    writer = FieldWriter(fields_path, w.function_space.mesh, system.outputs) if fields_path else None
    with writer or contextlib.nullcontext():
        for step in range(1, case.steps + 1):
            system.inflow.x.array[:] = ramp(step * case.dt, case.ramp_time) * system.inflow_full
            if case.ramp_time > 0.0:
                # While the inflow ramps, start Newton from a state that meets this step's inflow:
                # otherwise the lifted residual F(w) - J(w)(g - w) the solver assembles is not F(w),
                # its Newton direction is no descent direction for ‖F‖ and the line search fails at
                # once (measured at ρ* = 96). After an impulsive start the lifted state (inflow on
                # the inlet nodes, rest inside) is the worse guess: Newton crawls (docs/fenicsx.md).
                compat.set_dirichlet_values(compat.petsc_vector(w), system.problem.bcs)
                w.x.scatter_forward()
            try:
                history = _step(system, case, first=step == 1)
            except SolverError as exc:
                raise SolverError(f"time step {step}/{case.steps} (t = {step * case.dt * case.time_scale:.4g} s): "
                                  f"{str(exc).split(chr(10))[0]}", log_tail=exc.log_tail) from None
            if not np.all(np.isfinite(w.x.array)):
                raise SolverError(f"time step {step}: non-finite solution; not written")
            records += history.records
            system.w_old.x.array[:] = w.x.array
            if writer is not None and (step % case.output_every == 0 or step == case.steps):
                writer.write(step * case.dt * case.time_scale)
    velocity = w.sub(0).collapse()
    velocity = velocity[0] if isinstance(velocity, tuple) else velocity  # 0.5 returns (function, map)
    pressure = w.sub(1).collapse()
    pressure = pressure[0] if isinstance(pressure, tuple) else pressure
    y = np.linspace(0.0, 1.0, PROFILE_POINTS)
    probe_x = min(PROBE_X, case.length)
    owned = pressure.function_space.dofmap.index_map.size_local
    space = w.function_space
    return Channel2DResult(
        y=y, u_outlet=_profile(velocity, case.length, y, comm), u_probe=_profile(velocity, probe_x, y, comm),
        probe_x=probe_x, flux_in=-_sum(system.flux[0], comm), flux_out=_sum(system.flux[1], comm),
        history=ContinuationResult(records, history.reached, history.f_ref), steps=case.steps,
        dofs=int(space.dofmap.index_map.size_global * space.dofmap.index_map_bs),
        min_pressure=float(comm.allreduce(np.min(pressure.x.array[:owned]) + 1.0, op=MPI.MIN)),
        floor_fraction=_sum(system.floor_area, comm) / case.length,
        max_inertial_number=None if case.closure is None else _max_over_nodes(system.outputs["I"], space.mesh, comm))
