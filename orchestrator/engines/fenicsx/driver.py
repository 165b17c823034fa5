"""One fenicsx run: set up, solve, compare with the semi-analytic profiles, write the outputs.

All ranks solve; rank 0 writes profile.csv, figures and returns the same metrics as every rank.
A result is written only after the solver converged, so no NaN field is ever left as a result.
"""

from __future__ import annotations

import time
from typing import Any, Optional

import numpy as np
import pandas as pd
from mpi4py import MPI

from orchestrator.analysis import channel
from orchestrator.engines.fenicsx import cases, channel1d, channel2d
from orchestrator.figures import profile_figure
from orchestrator.io.atomic import atomic_write_json
from orchestrator.io.rundir import RunDirectory
from orchestrator.errors import SolverError
from orchestrator.scene import Output, Scene
from orchestrator.scene.derived import channel_groups, semi_analytic_reference
from orchestrator.theory.channel import ChannelReference


def run_scene(scene: Scene, run: RunDirectory, comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Solve ``scene`` and write its outputs into ``run``; return the metrics."""
    if scene.geometry.flow == "inlet":
        return _run_inlet(scene, run, comm)
    return _run_1d(scene, run, comm)


def _fields_path(scene: Scene, run: RunDirectory, comm: MPI.Comm) -> Optional[str]:
    """work/fields.xdmf if the scene asks for fields (folder created by rank 0 before the
    collective write), else None."""
    if not scene.wants(Output.FIELDS):
        return None
    if comm.rank == 0:
        run.work  # noqa: B018  (the property creates the folder)
        atomic_write_json(run.work / FIELDS_SCALE_FILE, field_scales(scene))
    comm.barrier()
    return str(run.work / "fields.xdmf")


#: beside work/fields.xdmf: the scales that turn its dimensionless coordinates and fields into SI
FIELDS_SCALE_FILE = "fields_scale.json"


def field_scales(scene: Scene) -> dict[str, Any]:
    """The scales of the dimensionless XDMF fields: x = x* H, u = u* U, p = p* P0 (its times are
    already in s).

    U is U0 (Couette, §5.3.1), sqrt(-K H/ρs) (Poiseuille, §5.4.1) or U_max (inlet, §4.4).

    Returns
    -------
    dict
        ``length_m``, ``velocity_m_per_s``, ``stress_pa``, and a ``note`` saying how to use them.
    """
    geo = scene.geometry
    if geo.flow == "couette":
        velocity = geo.plate_velocity
    elif geo.flow == "poiseuille":
        velocity = float(np.sqrt(-geo.pressure_gradient * geo.height / scene.material.density))
    else:
        velocity = geo.inflow_velocity
    return {"length_m": geo.height, "velocity_m_per_s": velocity, "stress_pa": geo.pressure,
            "note": "fields.xdmf is dimensionless: multiply its coordinates by length_m, u by "
                    "velocity_m_per_s, p and stresses by stress_pa; its times are in s"}


def _timed_solve(solve: Any, case: Any, scene: Scene, run: RunDirectory, comm: MPI.Comm) -> tuple[Any, float]:
    """``solve(case, comm, fields_path=...)`` and its wall time [s]."""
    t0 = time.perf_counter()
    result = solve(case, comm, fields_path=_fields_path(scene, run, comm))
    return result, time.perf_counter() - t0


def _require_finite(what: str, *arrays: np.ndarray) -> None:
    """A SolverError before anything is written if ``what`` holds NaN or inf."""
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise SolverError(f"{what} has non-finite values; nothing written")


def solver_metrics(history: Any, wall: float, comm: MPI.Comm) -> dict[str, Any]:
    """Iteration counts, residuals and timing common to every solve."""
    final = [r for r in history.records if r.converged][-1]
    return {
        "converged": True,
        "newton_iterations": history.newton_iterations,
        "picard_iterations": history.picard_iterations,
        "residuals": final.residuals,
        "final_residual": history.final_residual,
        "reference_residual": history.f_ref,
        "relative_residual": history.final_residual / history.f_ref,
        "stalled_at_roundoff": history.stalled,
        "continuation": [{k: v for k, v in r.as_dict().items() if k != "residuals"}
                         for r in history.records],
        "wall_time": round(wall, 4),
        "mpi_processes": comm.size,
    }


def _run_1d(scene: Scene, run: RunDirectory, comm: MPI.Comm) -> dict[str, Any]:
    case = cases.channel_1d(scene)
    result, wall = _timed_solve(channel1d.solve, case, scene, run, comm)
    _require_finite("the converged solution", result.u, result.shear_rate)

    groups = channel_groups(scene)
    num = scene.numerics
    metrics: dict[str, Any] = {
        **groups.to_dict(), "flow": case.flow, "engine": "fenicsx",
        "formulation": "mixed" if case.mixed else "primal",
        "stress_divergence": num.stress_divergence,
        "regularisation": case.closure.kind, "delta": case.closure.delta,
        "delta_reached": result.history.reached,
        "cells": case.cells, "element_degree": case.degree, "dofs": result.dofs,
        "cell_size": 1.0 / case.cells,
        **solver_metrics(result.history, wall, comm),
    }
    curves = {"fenicsx": (result.y, result.u)}
    reference = semi_analytic_reference(scene)
    metrics.update(reference.metrics())
    if case.flow == "couette":
        metrics.update(_couette_metrics(case, result, reference, curves))
    else:
        metrics.update(_poiseuille_metrics(result, reference, curves))
    if comm.rank == 0:
        profile = pd.DataFrame({"y": result.y, "u": result.u, "shear_rate": result.shear_rate})
        if scene.wants(Output.PROFILE):
            run.write_table("profile", profile, folder=None)
            run.save_figure("profile", profile_figure(
                f"{scene.name}: fenicsx vs semi-analytic", curves,
                xlabel=r"$u^*$", ylabel=r"$y^* = y/H$"))
    return metrics


def _couette_metrics(case: channel1d.Channel1D, result: channel1d.Channel1DResult,
                     reference: ChannelReference, curves: dict) -> dict[str, Any]:
    """The solver's k1, static height and Λ_c, and their distance to the reference."""
    exact = reference.couette
    profile = exact.velocity(result.y)
    curves["semi-analytic"] = (result.y, profile)
    height = channel.static_height(result.y, result.shear_rate)
    lam_c = channel.lambda_c_from_stress(result.shear_stress, case.eps, exact.rheology.mu_s)
    return {
        "l2_error": channel.relative_l2(result.y, result.u, profile),
        "k1": result.shear_stress, "static_height": height,
        "static_height_error_cells": abs(height - exact.static_height) * case.cells,
        # k1 = µs(1 + εΛ_c) holds only when a static layer exists (Λ >= Λ_c)
        "lambda_c": lam_c if height > 0.0 else None,
    }


def _poiseuille_metrics(result: channel1d.Channel1DResult, reference: ChannelReference,
                        curves: dict) -> dict[str, Any]:
    """The solver's u_max and plug, and their distance to each defined variant that flows."""
    u_max = float(np.max(result.u))
    metrics: dict[str, Any] = {"u_max": u_max,
                               "plug_half_width": channel.plug_half_width(result.y, result.shear_rate)}
    for variant, exact in reference.poiseuille.items():
        profile = exact.velocity(result.y)
        curves[f"semi-analytic ({variant})"] = (result.y, profile)
        if exact.flows:
            metrics[f"l2_error_{variant}"] = channel.relative_l2(result.y, result.u, profile)
            metrics[f"u_max_rel_diff_{variant}"] = (u_max - exact.u_max) / exact.u_max
    metrics["l2_error"] = metrics.get("l2_error_consistent")
    return metrics


def _run_inlet(scene: Scene, run: RunDirectory, comm: MPI.Comm) -> dict[str, Any]:
    """The 2-D inlet channel: time loop, outlet profile (profile.csv, figure), balances."""
    case = cases.channel_2d(scene)
    result, wall = _timed_solve(channel2d.solve, case, scene, run, comm)
    _require_finite("the outlet profile", result.u_outlet, result.u_probe)
    num = scene.numerics
    metrics: dict[str, Any] = {
        **channel_groups(scene).to_dict(), "flow": "inlet", "engine": "fenicsx",
        "rheology": scene.rheology.model, "stress_divergence": num.stress_divergence,
        "inertia": case.density > 0.0, "inertia_number": case.density,
        "cells_x": case.cells_x, "cells_y": case.cells_y, "element_degree": case.degree,
        "dofs": result.dofs, "time_steps": result.steps, "time_step": case.dt * case.time_scale,
        "time_step_dimensionless": case.dt, "final_time": result.steps * case.dt * case.time_scale,
        "flux_in": result.flux_in, "flux_out": result.flux_out,
        "mass_balance_error": abs(result.flux_out - result.flux_in) / result.flux_in,
        "outlet_peak_to_mean": channel.peak_to_mean(result.y, result.u_outlet),
        "outlet_plug_fraction": channel.plug_fraction(result.y, result.u_outlet),
        "min_pressure": result.min_pressure, "pressure_floor": case.pressure_floor,
        "pressure_floor_area_fraction": result.floor_fraction,
        "inflow_ramp_time": case.ramp_time * case.time_scale,
        **solver_metrics(result.history, wall, comm),
    }
    poiseuille = channel2d.parabola(result.y)
    curves = {f"outlet x = {case.length:g}H": (result.y, result.u_outlet),
              f"x = {result.probe_x:g}H": (result.y, result.u_probe),
              "inflow (Poiseuille)": (result.y, poiseuille)}
    if case.closure is None:
        metrics.update(reynolds=case.reynolds,
                       outlet_l2_error=channel.relative_l2(result.y, result.u_outlet, poiseuille),
                       probe_l2_error=channel.relative_l2(result.y, result.u_probe, poiseuille),
                       probe_x=result.probe_x)
    else:
        metrics.update(regularisation=case.closure.kind, delta=case.closure.delta,
                       inertial_number_coefficient=case.closure.c, max_inertial_number=result.max_inertial_number)
    if comm.rank == 0 and scene.wants(Output.PROFILE):
        run.write_table("profile", pd.DataFrame({"y": result.y, "u": result.u_outlet}), folder=None)
        run.save_figure("profile", profile_figure(
            f"{scene.name}: t = {metrics['final_time']:.3g} s", curves,
            xlabel=r"$u/U_{max}$", ylabel=r"$y/H$"))
    return metrics
