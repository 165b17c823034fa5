"""From a validated scene to the dimensionless case the FEM solves (no DOLFINx import here).

Every refusal is an :class:`~orchestrator.errors.InputError` raised before any solve.
"""

from __future__ import annotations

import math

from orchestrator.engines.fenicsx.channel1d import Channel1D
from orchestrator.engines.fenicsx.channel2d import Channel2D
from orchestrator.engines.fenicsx.forms import MuIClosure
from orchestrator.errors import InputError
from orchestrator.scene import Effect, Scene
from orchestrator.scene.derived import channel_groups


def regularisation_target(scene: Scene) -> tuple[str, float, float]:
    """(kind, δ to reach, first continuation value) of the scene's regularisation.

    The continuation starts at max(start, target), so lowering the start never makes a scene invalid.
    """
    reg = scene.numerics.regularisation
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
    if scene.rheology.model != "mu_i":
        raise InputError("rheology.model = 'newtonian': the fully developed cases are µ(I); "
                         "the Newtonian check is the inlet channel (flow = 'inlet')")
    groups = channel_groups(scene)
    rheo = scene.rheology
    kind, target, start = regularisation_target(scene)
    if geo.flow == "couette":
        drive, eps = groups.alpha, groups.eps
        if drive <= 0.0:
            raise InputError("geometry.plate_velocity = 0: nothing drives the Couette flow; "
                             "give U0 > 0 m/s")
    else:
        drive, eps = groups.beta, 0.0
        beta_stop = math.sqrt(2.0 * rheo.mu_2)
        if drive >= beta_stop:
            raise InputError(
                f"geometry.pressure_gradient gives beta = {drive:.4g} >= sqrt(2 mu_2) = {beta_stop:.4g}: "
                "the wall stress would exceed mu_2 P0, no steady flow exists (docs/theory.md)")
    if num.element_degree < 2 and num.stress_divergence == "thesis":
        raise InputError("numerics.element_degree = 1 with stress_divergence = 'thesis': η∇²u "
                         "vanishes inside P1 cells; use element_degree >= 2")
    lam = groups.lam
    return Channel1D(
        flow=geo.flow, lam=lam, eps=eps, drive=drive,
        closure=MuIClosure(rheo.mu_s, rheo.mu_2, rheo.I0, drive / lam, kind, target),
        cells=num.cells, degree=num.element_degree, mixed=use_mixed(scene),
        drop_grad_eta=num.stress_divergence == "thesis", start=start,
        factor=num.regularisation.continuation_factor, rtol=num.newton_rtol,
        max_iterations=num.newton_max_iterations, pressure_floor=num.pressure_floor)


def channel_2d(scene: Scene) -> Channel2D:
    """The thesis's inlet channel (§4.4): L_x × H, parabolic inflow of maximum U_max, in time.

    Scales: lengths H, velocities U_max, time H/U_max, stresses and pressure P0. Then
    ρ* = φρs U²/P0 (only with 'inertia'), η* = µ U/(H P0) (Newtonian, so Re = ρ*/η*) and
    I = c|γ̇*|/sqrt(P*) with c = U d/(H sqrt(P0/ρs)) (4.2).
    """
    geo, num, rheo, mat = scene.geometry, scene.numerics, scene.rheology, scene.material
    if scene.has(Effect.GRAVITY):
        raise InputError("effects: 'gravity' is not part of the inlet channel (thesis §4.4: g = 0)")
    if not geo.inflow_velocity:
        raise InputError("geometry.inflow_velocity = 0: nothing drives the inlet channel; give U_max > 0 m/s")
    if num.time_step is None:
        raise InputError("numerics.time_step: required by the transient inlet channel (s, backward Euler)")
    if num.time_step > num.duration:
        raise InputError(f"numerics.time_step = {num.time_step:g} s: must not exceed "
                         f"numerics.duration = {num.duration:g} s")
    if num.inflow_ramp_time > num.duration:
        raise InputError(f"numerics.inflow_ramp_time = {num.inflow_ramp_time:g} s: must not exceed "
                         f"numerics.duration = {num.duration:g} s (the full inflow would never be reached)")
    if num.element_degree < 2:
        raise InputError("numerics.element_degree = 1: Taylor–Hood needs velocity degree >= 2 (P1-P0 "
                         "and P1-P1 are not inf-sup stable)")
    height, u_max = geo.height, geo.inflow_velocity
    length = (geo.length if geo.length is not None else 3.0 * height) / height
    time_scale = height / u_max
    steps = max(1, round(num.duration / num.time_step))
    interval = num.output_interval if num.output_interval is not None else num.duration / 4.0
    rho = rheo.packing_fraction * mat.density
    density = rho * u_max**2 / geo.pressure if scene.has(Effect.INERTIA) else 0.0
    newtonian = rheo.model == "newtonian"
    kind, target, start = ("sqrt", 0.0, 0.0) if newtonian else regularisation_target(scene)
    c = u_max * mat.diameter / (height * math.sqrt(geo.pressure / mat.density))
    return Channel2D(
        length=length, cells_x=num.cells_x or max(1, round(num.cells * length)), cells_y=num.cells,
        degree=num.element_degree, drop_grad_eta=num.stress_divergence == "thesis",
        viscosity=rheo.viscosity * u_max / (height * geo.pressure) if newtonian else None,
        closure=None if newtonian else MuIClosure(rheo.mu_s, rheo.mu_2, rheo.I0, c, kind, target),
        density=density, dt=num.duration / steps / time_scale, steps=steps,
        ramp_time=num.inflow_ramp_time / time_scale,
        output_every=max(1, round(interval / (num.duration / steps))), start=start,
        factor=num.regularisation.continuation_factor, rtol=num.newton_rtol,
        max_iterations=num.newton_max_iterations, pressure_floor=num.pressure_floor,
        time_scale=time_scale, reynolds=rho * u_max * height / rheo.viscosity if newtonian else None)
