"""Nonlinear solves: PETSc SNES (newtonls + line search) on DOLFINx assemblers, a Picard
fallback, and continuation in the regularisation parameter (docs/fenicsx.md).

"Converged" means ‖F(u)‖₂ ≤ rtol · F_ref, where F_ref = ‖F(lift)‖₂ is the residual of the
Dirichlet lift (boundary data, zero inside) at the first regularisation level: the imbalance
the driving force (plate, pressure gradient, inflow) creates, so the test is independent of
the mesh-dependent size of F and of how large η gets as δ → 0.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import dolfinx
import numpy as np
from petsc4py import PETSc

from orchestrator.engines.fenicsx import compat
from orchestrator.errors import SolverError

_COUNTER = itertools.count()
#: PETSc SNES_DIVERGED_LINE_SEARCH
LINE_SEARCH_FAILED = -6


@dataclass
class SolveRecord:
    """One nonlinear solve: method, regularisation parameter δ, iterations and ‖F‖ history."""

    method: str
    delta: float
    iterations: int
    residuals: list[float]
    converged: bool
    reason: int

    @property
    def stalled(self) -> bool:
        """Accepted at the round-off floor (line search failed below the stall tolerance)."""
        return self.converged and self.reason == LINE_SEARCH_FAILED

    def as_dict(self) -> dict[str, Any]:
        return {"method": self.method, "delta": self.delta, "iterations": self.iterations,
                "residuals": self.residuals, "converged": self.converged, "reason": self.reason,
                "stalled": self.stalled}


@dataclass
class NonlinearProblem:
    """F(w) = 0 with its Newton Jacobian, an optional Picard Jacobian and Dirichlet conditions."""

    w: Any
    residual: Any
    jacobian: Any
    bcs: list[Any]
    picard: Optional[Any] = None
    _compiled: dict[str, Any] = field(default_factory=dict)

    def compiled(self, name: str) -> Any:
        if name not in self._compiled:
            self._compiled[name] = dolfinx.fem.form(getattr(self, name))
        return self._compiled[name]

    def residual_norm(self) -> float:
        """‖F(w)‖₂ at the current state (Dirichlet rows as w - g)."""
        F, J = self.compiled("residual"), self.compiled("jacobian")
        b = compat.create_vector(F)
        compat.assemble_residual(b, F, J, self.bcs, compat.petsc_vector(self.w))
        norm = b.norm()
        b.destroy()
        return norm

    def reference_residual(self) -> float:
        """F_ref = ‖F(lift)‖₂: the residual of the boundary data alone (zero inside)."""
        saved = self.w.x.array.copy()
        vec = compat.petsc_vector(self.w)
        vec.set(0.0)
        compat.set_dirichlet_values(vec, self.bcs)
        self.w.x.scatter_forward()
        norm = self.residual_norm()
        self.w.x.array[:] = saved
        self.w.x.scatter_forward()
        if not (math.isfinite(norm) and norm > 0.0):
            raise SolverError(f"reference residual of the boundary data is {norm}: nothing drives the flow")
        return norm


def snes_solve(problem: NonlinearProblem, atol: float, max_it: int, *, method: str = "newton",
               delta: float = float("nan"), stall_tol: Optional[float] = None) -> SolveRecord:
    """Run PETSc SNES newtonls on ``problem`` from its current state; the state is updated.

    ``method='newton'`` uses the exact Jacobian and a backtracking ('bt') line search;
    ``method='picard'`` uses the frozen-viscosity Jacobian with full steps ('basic'), i.e. the
    Kačanov fixed point iteration, globally convergent for η decreasing in |γ̇|.
    Convergence is the absolute test ‖F‖ ≤ atol only (rtol = stol = 0: no false convergence
    from a stalled step). With ``stall_tol``, a line-search failure at ‖F‖ ≤ stall_tol is also
    accepted (marked ``stalled``): the residual has reached its round-off floor, which grows with
    the Jacobian's condition number (cells, 1/δ). A non-finite residual counts as divergence.
    """
    F = problem.compiled("residual")
    J = problem.compiled("jacobian" if method == "newton" else "picard")
    Jexact = problem.compiled("jacobian")
    x_state = compat.petsc_vector(problem.w)
    b, A = compat.create_vector(F), compat.create_matrix(J)
    history: list[float] = []

    def form_residual(snes: PETSc.SNES, x: PETSc.Vec, out: PETSc.Vec) -> None:
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(x_state)
        problem.w.x.scatter_forward()
        compat.assemble_residual(out, F, Jexact, problem.bcs, x)

    def form_jacobian(snes: PETSc.SNES, x: PETSc.Vec, mat: PETSc.Mat, pmat: PETSc.Mat) -> None:
        compat.assemble_jacobian(mat, J, problem.bcs)

    def monitor(snes: PETSc.SNES, it: int, fnorm: float) -> None:
        history.append(float(fnorm))
        if not math.isfinite(fnorm):
            snes.setConvergedReason(PETSc.SNES.ConvergedReason.DIVERGED_FNORM_NAN)

    comm = problem.w.function_space.mesh.comm
    snes = PETSc.SNES().create(comm)
    prefix = f"grainflow_{next(_COUNTER)}_"
    snes.setOptionsPrefix(prefix)
    opts = PETSc.Options()
    opts[f"{prefix}snes_type"] = "newtonls"
    opts[f"{prefix}snes_linesearch_type"] = "bt" if method == "newton" else "basic"
    # a direct solver: the problems are small, and MUMPS pivots, which the saddle-point
    # (mixed and Taylor–Hood) Jacobians need
    opts[f"{prefix}ksp_type"] = "preonly"
    opts[f"{prefix}pc_type"] = "lu"
    opts[f"{prefix}pc_factor_mat_solver_type"] = "mumps"
    snes.setFromOptions()
    for key in ("snes_type", "snes_linesearch_type", "ksp_type", "pc_type", "pc_factor_mat_solver_type"):
        del opts[f"{prefix}{key}"]
    snes.setFunction(form_residual, b)
    snes.setJacobian(form_jacobian, A)
    snes.setTolerances(atol=atol, rtol=0.0, stol=0.0, max_it=max_it)
    snes.setMonitor(monitor)
    x = x_state.copy()
    snes.solve(None, x)
    reason = int(snes.getConvergedReason())
    iterations = int(snes.getIterationNumber())
    final_norm = history[-1] if history else math.inf
    converged = (reason > 0 and final_norm <= atol) or (
        # Newton stopped at the round-off floor, already below stall_tol
        stall_tol is not None and reason == LINE_SEARCH_FAILED and final_norm <= stall_tol)
    if converged:
        x.copy(x_state)
        problem.w.x.scatter_forward()
    for obj in (snes, x, b, A):
        obj.destroy()
    return SolveRecord(method, delta, iterations, history, converged, reason)


@dataclass
class ContinuationResult:
    """Outcome of :func:`continuation`: every solve, the values reached, the reference residual."""

    records: list[SolveRecord]
    reached: float
    f_ref: float

    @property
    def newton_iterations(self) -> int:
        return sum(r.iterations for r in self.records if r.method == "newton")

    @property
    def picard_iterations(self) -> int:
        return sum(r.iterations for r in self.records if r.method == "picard")

    @property
    def stalled(self) -> bool:
        """True when the target level was accepted at its round-off floor."""
        return self.records[-1].stalled

    @property
    def final_residual(self) -> float:
        return next(r.residuals[-1] for r in reversed(self.records) if r.converged and r.residuals)


def _copy_state(w: Any) -> np.ndarray:
    return w.x.array.copy()


def _restore_state(w: Any, saved: np.ndarray) -> None:
    w.x.array[:] = saved
    w.x.scatter_forward()


def continuation(problem: NonlinearProblem, set_delta: Callable[[float], None], start: float,
                 target: float, *, factor: float, rtol: float, max_it: int,
                 intermediate_rtol: float = 1e-8, min_factor: float = 1.05,
                 picard_iterations: int = 50) -> ContinuationResult:
    """Solve for δ = start, start/f, …, target (``set_delta`` sets δ in the forms); f shrinks (f → sqrt f) after a failure.

    Each level starts from the previous converged state. A level Newton cannot solve gets one
    Picard rescue (Kačanov steps, then Newton again) before the step is shortened. Intermediate
    levels are solved to ``intermediate_rtol`` (they only provide starting points), the target
    to ``rtol`` (or accepted stalled below ``intermediate_rtol``, see :func:`snes_solve`).
    Raises :class:`SolverError` with the residual history when f < ``min_factor``.
    """
    set_delta(start)
    f_ref = problem.reference_residual()
    records: list[SolveRecord] = []
    current, reached, saved = start, None, _copy_state(problem.w)
    while True:
        set_delta(current)
        final = current <= target
        tol = (rtol if final else max(rtol, intermediate_rtol)) * f_ref
        stall = intermediate_rtol * f_ref if final else None
        record = snes_solve(problem, tol, max_it, method="newton", delta=current, stall_tol=stall)
        records.append(record)
        if not record.converged and problem.picard is not None:
            _restore_state(problem.w, saved)
            rescue = snes_solve(problem, tol, picard_iterations, method="picard", delta=current)
            records.append(rescue)
            record = snes_solve(problem, tol, max_it, method="newton", delta=current,
                                stall_tol=stall)
            records.append(record)
        if record.converged:
            reached, saved = current, _copy_state(problem.w)
            if current <= target:
                return ContinuationResult(records, reached, f_ref)
            current = _next_level(current, factor, target)
            continue
        _restore_state(problem.w, saved)
        factor = math.sqrt(factor)
        if reached is None or factor < min_factor:
            raise SolverError(
                f"nonlinear solve failed at regularisation {current:.3g} "
                f"(last converged: {reached if reached is not None else 'none'}, "
                f"target {target:.3g}, F_ref = {f_ref:.3e})",
                log_tail=format_history(records[-12:]))
        current = _next_level(reached, factor, target)


def _next_level(current: float, factor: float, target: float) -> float:
    """current/factor, snapped to the target when within rounding of it (no 1.0000000002 δ)."""
    value = current / factor
    return target if value <= target * (1.0 + 1e-9) else value


def format_history(records: list[SolveRecord]) -> str:
    """Readable residual history, one line per solve."""
    lines = []
    for r in records:
        res = " ".join(f"{x:.2e}" for x in r.residuals[-8:])
        lines.append(f"{r.method:6s} delta={r.delta:.3e} it={r.iterations:3d} reason={r.reason:+d} "
                     f"converged={r.converged} |F|: {res}")
    return "\n".join(lines)
