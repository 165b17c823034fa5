"""LIGGGHTS's output files turned into the inputs of the engine-agnostic analysis.

``work/collision.txt`` becomes the trajectory table of
:func:`~orchestrator.analysis.collision.collision_metrics`; ``work/flow.txt`` the flow table and
``work/dump.grains`` the snapshot series of :mod:`orchestrator.analysis.silo`, which computes the
silo metrics, tables and figures as it does for any DEM engine. What only LIGGGHTS measures here
(the screen's markers, the Janssen wall forces of ``work/janssen.dump``) is analysed here too.

Kept apart from :mod:`.engine` so that this heavier stack (pandas, matplotlib, the analysis
functions) is imported in the background while LIGGGHTS runs, not after it.
"""

from __future__ import annotations

import math
import re
import threading
from typing import Any, Optional

import numpy as np
import pandas as pd

from orchestrator.analysis import figures
from orchestrator.analysis.collision import collision_metrics
from orchestrator.analysis.janssen import load_balance, solid_volume, wall_stress_profile
from orchestrator.analysis.silo import discharge_metrics, silo_probe
from orchestrator.analysis.silo_snapshots import SiloProbe, SiloSnapshotSeries
from orchestrator.engines.liggghts.deck import (DUMP_FILE, FILL_PACKING, FLOW_FILE, FLOOR_FORCE_COLUMN, JANSSEN_FILE, Deck,
                                              SiloPlan, wall_force_columns)
from orchestrator.engines.liggghts.early_stop import PrecisionWatch
from orchestrator.engines.liggghts.runner import RunOutcome
from orchestrator.errors import SolverError
from orchestrator.io.dump import iter_dump, snapshot_to_vtk, write_step_series
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import SILO_GEOMETRIES, CollisionGeometry, Output, Scene, SiloGeometry
from orchestrator.theory.silo import equivalent_radius, fit_janssen_wall_stress, janssen_coefficients

_FILLED = re.compile(r"grainflow: filled (\d+) grains")
_OPENED = re.compile(r"grainflow: opened at t = (\S+) s")


def analyse_collision(scene: Scene, run: RunDirectory) -> dict[str, Any]:
    """e_n and t_c measured from ``work/collision.txt`` (see :func:`~orchestrator.analysis.collision.collision_metrics`)."""
    geo = scene.geometry
    assert isinstance(geo, CollisionGeometry)
    data = np.loadtxt(run.work / "collision.txt", comments="#", ndmin=2)
    names = ["t", "z1", "vz1"] if geo.target == "wall" else ["t", "z1", "z2", "vz1", "vz2"]
    return collision_metrics(scene, run, pd.DataFrame(data[:, :len(names)], columns=names))


def _marker(pattern: re.Pattern[str], screen: str, what: str) -> str:
    found = pattern.search(screen)
    if found is None:
        raise SolverError(f"LIGGGHTS output has no '{what}' line: the deck did not run to that point",
                          screen[-4000:])
    return found.group(1)


def analyse_silo(scene: Scene, run: RunDirectory, deck: Deck, outcome: RunOutcome,
                 series: Optional[SiloSnapshotSeries] = None,
                 watch: Optional[PrecisionWatch] = None) -> dict[str, Any]:
    """Discharge rate, steady window, N range, orifice packing, v_z profiles and b(z).

    ``series`` is the dump already reduced while LIGGGHTS ran (see :func:`reduce_dump`); without
    it the dump is read now. ``watch`` followed a discharge with a target precision: how it
    ended is added (:class:`~orchestrator.analysis.precision.EarlyStop`).
    """
    geo = scene.geometry
    assert isinstance(geo, SILO_GEOMETRIES)
    d = scene.material.diameter
    plan = deck.plan
    assert isinstance(plan, SiloPlan)
    n_target = plan.n_grains
    poured = int(_marker(_FILLED, outcome.screen, "grainflow: filled"))
    if poured < n_target:
        raise SolverError(f"only {poured} of {n_target} grains could be poured into the box "
                          f"(in {plan.levels.fill_top:g} m of height)", outcome.screen[-4000:])
    t_open = float(_marker(_OPENED, outcome.screen, "grainflow: opened"))
    dt = plan.time_step
    metrics: dict[str, Any] = {
        "grains_poured": poured,
        "open_time_s": t_open,
        "time_step": dt,
        "particle_steps_per_second": poured * outcome_steps(outcome) / outcome.wall_seconds,
    }
    if plan.janssen:
        metrics.update(analyse_janssen(scene, run, plan))
    flow = read_flow(run, t_open) if scene.wants(Output.FLOW_RATE) else None
    if plan.dump_columns:
        series = series if series is not None else reduce_dump(scene, run, plan)
    else:
        series = None
    early_stop = None
    if watch is not None and flow is not None:
        early_stop = watch.outcome(float(flow["t"].iloc[-1]))
        if watch.decided_rows is not None:  # analyse the record the decision was taken on
            flow = flow.iloc[:watch.decided_rows]
    metrics.update(discharge_metrics(scene, run, flow, series, t_open, FILL_PACKING))
    if early_stop is not None:
        metrics.update(early_stop.metrics())
    return metrics


def analyse_janssen(scene: Scene, run: RunDirectory, plan: SiloPlan) -> dict[str, Any]:
    """Load balance and σw(z) of the settled column (``work/janssen.dump``), Janssen's fit of σw(z)
    for (σ_sat, λ), and the K and mobilised µw it implies (thesis 3.1-3.4)."""
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    d, rho_s, g = scene.material.diameter, scene.material.density, scene.gravity
    walls = [wall_force_columns(wall) for wall in plan.side_walls]  # (normal, vertical) columns
    perimeter = sum(wall.width for wall in plan.side_walls)
    area = geo.width_x * geo.width_y
    snapshots = list(iter_dump(run.work / JANSSEN_FILE))
    if not snapshots:
        raise SolverError(f"no snapshot in work/{JANSSEN_FILE}: the Janssen measurement did not run")
    top = max(float(np.max(s.column("z") + s.column("radius"))) for s in snapshots)
    edges = np.arange(0.0, top + d, d)
    profiles, balances, mobilised = [], [], []
    for snap in snapshots:
        weight = solid_volume(snap.column("radius")) * rho_s * g
        normal = sum(np.abs(snap.column(n)) for n, _ in walls)
        friction = sum(snap.column(v) for _, v in walls)
        profiles.append(wall_stress_profile(snap.column("z"), normal, edges, perimeter))
        balances.append(load_balance(snap.column(FLOOR_FORCE_COLUMN), friction, weight))
        mobilised.append(float(np.sum(np.abs(friction)) / np.sum(normal)))
    sigma_w = np.mean(profiles, axis=0)
    sem = np.std(profiles, axis=0, ddof=1) / math.sqrt(len(profiles)) if len(profiles) > 1 else None
    centres = 0.5 * (edges[1:] + edges[:-1])
    rho_bulk = rho_s * solid_volume(snapshots[-1].column("radius")) / (area * top)
    radius = equivalent_radius(area, perimeter)
    run.write_table("janssen_wall_stress", pd.DataFrame({"z": centres, "sigma_w": sigma_w,
                                                         "sigma_w_sem": sem if sem is not None else np.nan}))
    metrics: dict[str, Any] = {
        "janssen_snapshots": len(snapshots),
        "janssen_floor_load_fraction": float(np.mean([b.floor for b in balances])),
        "janssen_wall_load_fraction": float(np.mean([b.walls for b in balances])),
        "janssen_load_balance": float(np.mean([b.total for b in balances])),
        # Σ|F_t| / Σ F_n over the wall contacts: Coulomb bounds it by µw
        "janssen_wall_friction_mobilised": float(np.mean(mobilised)),
        "janssen_fill_height_m": top,
        "janssen_bulk_density": rho_bulk,
        "janssen_equivalent_radius_m": radius,
    }
    # the bottom bin feels the floor's corner and the top one is partly empty: fit in between
    fitted = (centres > d) & (centres < top - d)
    try:
        # unweighted: the scatter between bins is spatial (force chains), which the snapshot-to-
        # snapshot SEM of a settled column does not see; the fit's errors come from the residuals
        fit = fit_janssen_wall_stress(centres[fitted], sigma_w[fitted], top)
    except (RuntimeError, ValueError) as exc:
        metrics["janssen_fit_error"] = str(exc)
        fit = None
    if fit is not None:
        K, mu_implied = janssen_coefficients(fit.params["sigma_sat"], fit.params["lam"], rho_bulk, radius, g)
        metrics.update(
            janssen_sigma_sat_pa=fit.params["sigma_sat"], janssen_sigma_sat_stderr_pa=fit.stderr["sigma_sat"],
            janssen_length_m=fit.params["lam"], janssen_length_stderr_m=fit.stderr["lam"],
            janssen_length_over_d=fit.params["lam"] / d, janssen_fit_chi2_reduced=fit.chi2_reduced,
            janssen_K=K, janssen_mu_wall_implied=mu_implied,
        )
    run.save_figure("janssen_wall_stress", figures.janssen_figure(centres, sigma_w, sem, top, fit, d))
    return metrics


def outcome_steps(outcome: RunOutcome) -> int:
    """Timesteps run, from the last 'Loop time ... for N steps' lines of the screen."""
    return sum(int(n) for n in re.findall(r"Loop time of \S+ on \d+ procs for (\d+) steps", outcome.screen))


def read_flow(run: RunDirectory, t_open: float) -> pd.DataFrame:
    """The flow table of :mod:`orchestrator.analysis.silo` from ``work/flow.txt``: one time column,
    ``t``, the time since the opening at ``t_open`` [s] (kept in the metrics as ``open_time_s``)."""
    data = np.loadtxt(run.work / FLOW_FILE, comments="#", ndmin=2)
    flow = pd.DataFrame(data, columns=["time", "count", "mass", "atoms", "inside"])
    flow.insert(0, "t", flow.pop("time") - t_open)
    return flow


def liggghts_probe(scene: Scene, plan: SiloPlan) -> SiloProbe:
    """The :func:`~orchestrator.analysis.silo.silo_probe` of ``scene``'s deck."""
    return silo_probe(scene, plan.levels.expected_fill, plan.planned_snapshots, "radius" in plan.dump_columns)


def reduce_dump(scene: Scene, run: RunDirectory, plan: SiloPlan, writer_done: Optional[threading.Event] = None,
                cancelled: Optional[threading.Event] = None) -> SiloSnapshotSeries:
    """Reduce every snapshot of ``work/dump.grains`` (and write its VTK file if asked for).

    With ``writer_done`` the dump is followed while LIGGGHTS writes it, so this runs alongside
    the simulation; ``cancelled`` stops it early (the run failed: nothing will use the result).
    """
    series = SiloSnapshotSeries(liggghts_probe(scene, plan))
    vtk_dir = run.work / "vtk" if scene.wants(Output.PARTICLES_VTK) else None
    if vtk_dir:
        vtk_dir.mkdir(exist_ok=True)
    dt = plan.time_step
    for snap in iter_dump(run.work / DUMP_FILE, writer_done=writer_done):
        if cancelled is not None and cancelled.is_set():
            break
        if vtk_dir:
            snapshot_to_vtk(snap, vtk_dir / f"grains_{snap.timestep:010d}.vtp")
        column = lambda name: snap.column(name) if name in snap.columns else None  # noqa: E731
        series.add(snap.timestep * dt, snap.column("x"), snap.column("y"), snap.column("z"),
                   column("vz"), column("radius"))
    if vtk_dir:  # ParaView's time series, times since the start of the run [s] (opening: open_time_s)
        write_step_series(vtk_dir, dt)
    return series
