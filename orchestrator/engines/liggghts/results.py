"""What a LIGGGHTS run's outputs say: collision e_n and t_c, silo discharge, packing, profiles.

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
from orchestrator.analysis.collision import measure_collision
from orchestrator.analysis.discharge import block_average_rate, steady_window
from orchestrator.analysis.janssen import load_balance, solid_volume, wall_stress_profile
from orchestrator.analysis.packing import time_average
from orchestrator.analysis.profiles import fit_b_of_z, peak_position
from orchestrator.analysis.silo_snapshots import SiloProbe, SiloSnapshotSeries
from orchestrator.engines.liggghts import geometry as geom
from orchestrator.engines.liggghts.deck import (DUMP_FILE, FILL_PACKING, FLOOR_FORCE_COLUMN, JANSSEN_FILE, PACKING_SLAB,
                                              Deck, wall_force_columns)
from orchestrator.engines.liggghts.runner import RunOutcome
from orchestrator.errors import SolverError
from orchestrator.io.dump import iter_dump, snapshot_to_vtk
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import CollisionGeometry, Output, Scene, SiloGeometry
from orchestrator.scene.derived import dem_contact
from orchestrator.theory.silo import (beverloo_flow_rate, equivalent_radius, fit_janssen_wall_stress,
                                      hydraulic_diameter, janssen_coefficients)

#: Default heights of the velocity profiles above the orifice [grain diameters].
PROFILE_HEIGHTS = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)
#: Q(t) in the figure is shown over windows of this many seconds.
RATE_FIGURE_WINDOW = 0.01
#: Overlap statistics are sampled on about this many snapshots of the planned discharge.
OVERLAP_SNAPSHOTS = 100

_FILLED = re.compile(r"grainflow: filled (\d+) grains")
_OPENED = re.compile(r"grainflow: opened at t = (\S+) s")


def analyse_collision(scene: Scene, run: RunDirectory) -> dict[str, Any]:
    """e_n and t_c measured from ``work/collision.txt`` against the requested values."""
    geo = scene.geometry
    assert isinstance(geo, CollisionGeometry)
    data = np.loadtxt(run.work / "collision.txt", comments="#", ndmin=2)
    contact = dem_contact(scene)
    d = scene.material.diameter
    if geo.target == "wall":
        t, separation, velocity = data[:, 0], data[:, 1], data[:, 2]
        distance, pair = d / 2, contact.grain_wall
        table = pd.DataFrame({"t": t, "z1": data[:, 1], "vz1": data[:, 2]})
    else:
        t, separation, velocity = data[:, 0], data[:, 2] - data[:, 1], data[:, 4] - data[:, 3]
        distance, pair = d, contact.grain_grain
        table = pd.DataFrame({"t": t, "z1": data[:, 1], "z2": data[:, 2], "vz1": data[:, 3], "vz2": data[:, 4]})
    run.write_table("collision_trajectory", table)
    try:
        m = measure_collision(t, separation, distance, velocity)
    except ValueError as exc:  # e.g. a time step so large that the grains jump through each other
        raise SolverError(f"collision not resolved by the trajectory ({exc}); dt/t_c = "
                          f"{contact.time_step / pair.contact_time:.3g}") from None
    return {
        "target": geo.target,
        "restitution_requested": pair.restitution,
        "restitution_measured": m.restitution,
        "restitution_relative_error": m.restitution / pair.restitution - 1.0,
        "contact_time_requested": pair.contact_time,
        "contact_time_measured": m.contact_time,
        "contact_time_relative_error": m.contact_time / pair.contact_time - 1.0,
        "impact_velocity": -m.velocity_in,
        "time_step": contact.time_step,
        "dt_over_tc": contact.time_step / pair.contact_time,
    }


def _marker(pattern: re.Pattern[str], screen: str, what: str) -> str:
    found = pattern.search(screen)
    if found is None:
        raise SolverError(f"LIGGGHTS output has no '{what}' line: the deck did not run to that point",
                          screen[-4000:])
    return found.group(1)


def analyse_silo(scene: Scene, run: RunDirectory, deck: Deck, outcome: RunOutcome,
                 series: Optional[SiloSnapshotSeries] = None) -> dict[str, Any]:
    """Discharge rate, steady window, N range, orifice packing, v_z profiles and b(z).

    ``series`` is the dump already reduced while LIGGGHTS ran (see :func:`reduce_dump`); without
    it the dump is read now.
    """
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    d = scene.material.diameter
    n_target = deck.meta["n_grains"]
    poured = int(_marker(_FILLED, outcome.screen, "grainflow: filled"))
    if poured < n_target:
        raise SolverError(f"only {poured} of {n_target} grains could be poured into the box "
                          f"(in {deck.meta['levels']['fill_top']:g} m of height)", outcome.screen[-4000:])
    t_open = float(_marker(_OPENED, outcome.screen, "grainflow: opened"))
    dt = deck.meta["time_step"]
    metrics: dict[str, Any] = {
        "grains_poured": poured,
        "open_time_s": t_open,
        "time_step": dt,
        "particle_steps_per_second": poured * outcome_steps(outcome) / outcome.wall_seconds,
    }
    window: Optional[tuple[float, float]] = None
    if scene.wants(Output.FLOW_RATE):
        window_metrics, window = _flow_metrics(run, t_open)
        metrics.update(window_metrics)
    if deck.meta["janssen"]:
        metrics.update(analyse_janssen(scene, run, deck))
    if deck.meta["dump_columns"]:
        series = series if series is not None else reduce_dump(scene, run, deck)
        metrics.update(_particle_metrics(scene, run, series, t_open, window))
    q_beverloo = float(beverloo_flow_rate(hydraulic_diameter(geo.orifice_x, geo.orifice_y), d, 0.58, 1.4,
                                          metrics.get("orifice_packing_fraction") or FILL_PACKING,
                                          g=scene.gravity))
    metrics["flow_rate_beverloo_literature"] = q_beverloo  # C = 0.58, k = 1.4: a yardstick, not a fit
    return metrics


def analyse_janssen(scene: Scene, run: RunDirectory, deck: Deck) -> dict[str, Any]:
    """Load balance and σw(z) of the settled column (``work/janssen.dump``), Janssen's fit of σw(z)
    for (σ_sat, λ), and the K and mobilised µw it implies (thesis 3.1-3.4)."""
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    d, rho_s, g = scene.material.diameter, scene.material.density, scene.gravity
    walls = [wall_force_columns(wall) for wall in deck.meta["side_walls"]]  # (normal, vertical) columns
    perimeter = sum(wall["width"] for wall in deck.meta["side_walls"])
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


def _flow_metrics(run: RunDirectory, t_open: float) -> tuple[dict[str, Any], tuple[float, float]]:
    """Q and its CI in the automatic steady window, N range, from ``work/flow.txt``."""
    data = np.loadtxt(run.work / "flow.txt", comments="#", ndmin=2)
    flow = pd.DataFrame(data, columns=["time", "count", "mass", "atoms", "inside"])
    flow["t"] = flow["time"] - t_open
    run.write_table("flow", flow)
    t, count = flow["t"].to_numpy(), flow["count"].to_numpy()
    window = steady_window(t, count)
    rate = block_average_rate(t, count, window.start, window.end)
    mass_rate = block_average_rate(t, flow["mass"].to_numpy(), window.start, window.end)
    run.write_table("flow_rate_blocks", pd.DataFrame({"block": range(len(rate.block_rates)),
                                                      "rate_grains_per_s": rate.block_rates}))
    steady = (t >= window.start) & (t <= window.end)
    fig = figures.discharge_figure(t, count, window, rate.mean, rate.ci95, RATE_FIGURE_WINDOW)
    run.save_figure("discharge", fig)
    fig = figures.series_figure(t, flow["atoms"].to_numpy(), "grains in the simulation", "recycling keeps N")
    run.save_figure("n_grains", fig)
    metrics = {
        "flow_rate_grains_per_s": rate.mean,
        "flow_rate_ci95": rate.ci95,
        "flow_rate_kg_per_s": mass_rate.mean,
        "flow_rate_kg_per_s_ci95": mass_rate.ci95,
        "flow_rate_block_length_s": rate.block_length,
        "steady_window_s": [window.start, window.end],
        "steady_window_criterion": window.criterion,
        "grains_discharged": int(count[-1]),
        "n_grains_min": int(flow["atoms"][steady].min()),
        "n_grains_max": int(flow["atoms"][steady].max()),
        "n_grains_in_silo_min": int(flow["inside"][steady].min()),
        "n_grains_in_silo_max": int(flow["inside"][steady].max()),
    }
    return metrics, (window.start, window.end)


def _profile_heights(geo: SiloGeometry, d: float, fill: float) -> np.ndarray:
    heights = np.array([h * d for h in PROFILE_HEIGHTS if h * d < fill - 2 * d])
    return heights if heights.size else np.array([d])


def silo_probe(scene: Scene, deck: Deck) -> SiloProbe:
    """What each dump snapshot of ``scene``'s run is reduced to."""
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    d = scene.material.diameter
    planned = deck.meta["discharge_time"] / (deck.meta["dump_every"] * deck.meta["time_step"])
    return SiloProbe(
        orifice=geom.orifice_bounds(geo),
        slab_height=PACKING_SLAB * d,
        heights=_profile_heights(geo, d, deck.meta["levels"]["expected_fill"]),
        x_grid=np.arange(0.0, geo.width_x + 1e-12, d / 4),
        band=d,
        kernel=d / 2,
        packing=scene.wants(Output.ORIFICE_PACKING),
        profiles=scene.wants(Output.VELOCITY_PROFILES),
        # is the stiffness stiff enough (mean overlap < 0.5 % d)? A sample of snapshots answers it
        overlap_every=max(1, math.ceil(planned / OVERLAP_SNAPSHOTS)) if "radius" in deck.meta["dump_columns"] else 0,
    )


def reduce_dump(scene: Scene, run: RunDirectory, deck: Deck, writer_done: Optional[threading.Event] = None,
                cancelled: Optional[threading.Event] = None) -> SiloSnapshotSeries:
    """Reduce every snapshot of ``work/dump.grains`` (and write its VTK file if asked for).

    With ``writer_done`` the dump is followed while LIGGGHTS writes it, so this runs alongside
    the simulation; ``cancelled`` stops it early (the run failed: nothing will use the result).
    """
    series = SiloSnapshotSeries(silo_probe(scene, deck))
    vtk_dir = run.work / "vtk" if scene.wants(Output.PARTICLES_VTK) else None
    if vtk_dir:
        vtk_dir.mkdir(exist_ok=True)
    dt = deck.meta["time_step"]
    for snap in iter_dump(run.work / DUMP_FILE, writer_done=writer_done):
        if cancelled is not None and cancelled.is_set():
            break
        if vtk_dir:
            snapshot_to_vtk(snap, vtk_dir / f"grains_{snap.timestep:010d}.vtp")
        column = lambda name: snap.column(name) if name in snap.columns else None  # noqa: E731
        series.add(snap.timestep * dt, snap.column("x"), snap.column("y"), snap.column("z"),
                   column("vz"), column("radius"))
    return series


def _particle_metrics(scene: Scene, run: RunDirectory, series: SiloSnapshotSeries, t_open: float,
                      window: Optional[tuple[float, float]]) -> dict[str, Any]:
    """φ above the orifice, v_z profiles, b(z) and overlaps over the steady window's snapshots."""
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    d = scene.material.diameter
    cx = geo.center[0]
    probe = series.probe
    start, end = (t_open + window[0], t_open + window[1]) if window else (-math.inf, math.inf)
    steady = series.window(start, end)
    metrics: dict[str, Any] = {"snapshots": series.snapshots}
    if steady.overlap_mean.size:
        metrics.update(mean_overlap_over_d=float(np.mean(steady.overlap_mean)) / d,
                       max_overlap_over_d=float(np.max(steady.overlap_max)) / d,
                       overlap_snapshots=int(steady.overlap_mean.size))
    t = steady.times - t_open
    if probe.packing:
        phi, sem, n = time_average(steady.packing)
        run.write_table("orifice_packing", pd.DataFrame({"t": t, "phi": steady.packing}))
        if n:
            fig = figures.series_figure(t, steady.packing, "φ above the orifice",
                                        f"slab 0 < z < {PACKING_SLAB:g} d over the orifice")
            run.save_figure("orifice_packing", fig)
        metrics.update(orifice_packing_fraction=phi, orifice_packing_sem=sem, orifice_packing_samples=n)
    if steady.profiles is not None and steady.snapshots:
        heights, x_grid, profiles = probe.heights, probe.x_grid, steady.profiles
        fit = fit_b_of_z(heights, x_grid, profiles, cx)
        rows = [{"z": z, "x": x, "vz": v} for z, row in zip(heights, profiles) for x, v in zip(x_grid, row)]
        run.write_table("velocity_profiles", pd.DataFrame(rows))
        run.write_table("kinematic_b", pd.DataFrame({"z": heights, "b": fit.b, "b_stderr": fit.b_stderr,
                                                     "flux_per_depth": fit.flux}))
        for name, fig in (("velocity_profiles", figures.profiles_figure(x_grid, profiles, fit, cx, d)),
                          ("kinematic_b", figures.b_figure(fit, d))):
            run.save_figure(name, fig)
        finite = np.isfinite(fit.b)
        metrics.update(
            profile_heights_m=heights.tolist(),
            profile_peak_offset_m=[peak_position(x_grid, row) - cx for row in profiles],
            profile_peak_vz_m_per_s=[float(np.nanmin(row)) for row in profiles],
            kinematic_b_m=[float(b) if np.isfinite(b) else None for b in fit.b],
            kinematic_b_mean_m=float(np.mean(fit.b[finite])) if finite.any() else None,
            profile_snapshots=steady.snapshots,
        )
    return metrics
