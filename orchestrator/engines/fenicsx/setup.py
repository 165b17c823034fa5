"""From a validated scene to the dimensionless problem the FEM solves (no DOLFINx import here).

Every refusal is an :class:`~orchestrator.errors.InputError` raised before any solve.
"""

from __future__ import annotations

import math

from orchestrator.engines.fenicsx.channel1d import Channel1D
from orchestrator.engines.fenicsx.forms import MuI
from orchestrator.errors import InputError
from orchestrator.scene import Effect, Scene
from orchestrator.scene.derived import channel_groups


def regularisation_target(scene: Scene) -> tuple[str, float, float]:
    """(kind, target value, first continuation value) of the scene's regularisation.

    The continuation starts at max(start, target), so lowering the start never makes a scene invalid.
    """
    reg = scene.numerics.regularisation
    if reg.kind == "partial":
        raise InputError(
            "numerics.regularisation.kind = 'partial': Barker & Gray's partial regularisation is "
            "not implemented by the fenicsx engine (use 'sqrt', 'floor' or 'clip')")
    if reg.kind == "clip":
        if reg.eta_max is None:
            raise InputError("numerics.regularisation.eta_max: required by kind = 'clip' "
                             "(dimensionless, in units of P0 H/U)")
        target = 1.0 / reg.eta_max
    else:
        target = reg.delta if reg.kind == "sqrt" else reg.gamma_min
    return reg.kind, target, max(reg.start, target)


def use_mixed(scene: Scene) -> bool:
    """The mixed (u, s) form for 1-D full-divergence solves unless the scene says otherwise."""
    num = scene.numerics
    if num.formulation == "mixed" and num.stress_divergence == "thesis":
        raise InputError("numerics.formulation = 'mixed' with stress_divergence = 'thesis': the "
                         "thesis's η∇²u has no stress unknown; use formulation = 'primal' or 'auto'")
    if num.formulation == "auto":
        return num.stress_divergence == "full"
    return num.formulation == "mixed"


def channel_1d(scene: Scene) -> Channel1D:
    """The 1-D fully developed problem of a Couette or Poiseuille scene (§5.3, §5.4)."""
    geo = scene.geometry
    num = scene.numerics
    for effect in (Effect.TRANSIENT, Effect.INERTIA):
        if scene.has(effect):
            raise InputError(f"effects: '{effect.value}' does not apply to the steady fully "
                             f"developed {geo.flow} case (the 1-D reduction has no time loop)")
    if num.reduction != "1d":
        raise InputError(
            f"numerics.reduction = '{num.reduction}': fully developed {geo.flow} is solved as a 1-D "
            "cross-section (a 2-D periodic domain needs dolfinx_mpc, which Debian does not ship)")
    if scene.rheology.model != "mu_i":
        raise InputError("rheology.model = 'newtonian': the fully developed cases are µ(I); "
                         "the Newtonian check is the inlet channel (flow = 'inlet')")
    groups = channel_groups(scene)
    rheo = scene.rheology
    kind, target, start = regularisation_target(scene)
    if geo.flow == "couette":
        drive, eps = groups["alpha"], groups["eps"]
        if drive <= 0.0:
            raise InputError("geometry.plate_velocity = 0: nothing drives the Couette flow; "
                             "give U0 > 0 m/s")
    else:
        drive, eps = groups["beta"], 0.0
        beta_stop = math.sqrt(2.0 * rheo.mu_2)
        if drive >= beta_stop:
            raise InputError(
                f"geometry.pressure_gradient gives beta = {drive:.4g} >= sqrt(2 mu_2) = {beta_stop:.4g}: "
                "the wall stress would exceed mu_2 P0, no steady flow exists (PHYSICS.md §4)")
    if num.element_degree < 2 and num.stress_divergence == "thesis":
        raise InputError("numerics.element_degree = 1 with stress_divergence = 'thesis': η∇²u "
                         "vanishes inside P1 cells; use element_degree >= 2")
    lam = groups["lambda"]
    return Channel1D(
        flow=geo.flow, lam=lam, eps=eps, drive=drive,
        mu=MuI(rheo.mu_s, rheo.mu_2, rheo.I0, drive / lam),
        cells=num.cells, degree=num.element_degree, mixed=use_mixed(scene),
        thesis=num.stress_divergence == "thesis", regularisation=kind, target=target, start=start,
        factor=num.regularisation.continuation_factor, rtol=num.newton_rtol,
        max_iterations=num.newton_max_iterations, pressure_floor=num.pressure_floor)


def channel_2d(scene: Scene) -> None:
    """The inlet channel is not available yet in this engine."""
    raise InputError("geometry.flow = 'inlet': the 2-D inlet channel of the fenicsx engine is not ready yet")
