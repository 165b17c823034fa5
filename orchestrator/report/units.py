"""The unit of every metric an engine writes into ``metrics.json``, and of every scene field.

Metric names carry their unit when it is not obvious (``flow_rate_grains_per_s``,
``open_time_s``, ``profile_heights_m``): :data:`SUFFIX_UNITS` reads those. The rest are listed
in :data:`METRIC_UNITS`, by name. ``"1"`` marks a dimensionless number (the channel groups Λ, ε,
α, β, the reduced profiles u*, the packing fraction), ``"count"`` an integer count, ``"text"``
a label (engine, flow kind, contact law) and ``"bool"`` a flag. A metric with no known unit has
none here (:func:`metric_unit` returns None), and the test suite fails on any such key that a
real run produces.
"""

from __future__ import annotations

import re
from typing import Any, Optional

from pydantic import BaseModel

#: name endings that state the unit (longest first: ``_m_per_s`` before ``_s``)
SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_grains_per_s", "grains/s"),
    ("_kg_per_s_ci95", "kg/s"),
    ("_kg_per_s", "kg/s"),
    ("_m_per_s", "m/s"),
    ("_stderr_pa", "Pa"),
    ("_pa", "Pa"),
    ("_stderr_m", "m"),
    ("_m", "m"),
    ("_seconds", "s"),
    ("_s", "s"),
    ("_over_d", "1"),
    ("_relative_error", "1"),
    ("_rel_diff_consistent", "1"),
    ("_rel_diff_thesis", "1"),
)

_DIMENSIONLESS = (
    # channel groups (§5.3.1, §5.4.1) and reduced results of the channel solvers
    "lambda eps alpha beta phi k1 k1_semi_analytic lambda_c lambda_c_semi_analytic static_height "
    "static_height_semi_analytic static_height_error_cells u_max u_max_consistent u_max_thesis "
    "plug_half_width plug_half_width_consistent plug_half_width_thesis l2_error l2_error_consistent "
    "l2_error_thesis outlet_l2_error probe_l2_error probe_x cell_size delta inertia_number "
    "inertial_number_coefficient max_inertial_number reynolds flux_in flux_out mass_balance_error "
    "outlet_peak_to_mean outlet_plug_fraction min_pressure pressure_floor pressure_floor_area_fraction "
    "time_step_dimensionless final_residual reference_residual relative_residual residuals continuation "
    # DEM measurements
    "restitution_measured restitution_requested dt_over_tc orifice_packing_fraction orifice_packing_sem "
    "flow_rate_relative_ci95 flow_rate_statistical_inefficiency steady_window_criterion "
    "janssen_floor_load_fraction janssen_wall_load_fraction janssen_load_balance "
    "janssen_wall_friction_mobilised janssen_K janssen_mu_wall_implied "
    # run-length control: the relative 95 % interval aimed at and the one the stop was decided on
    "precision_target stop_decision_relative_ci95 "
    # stationarity of the discharge: the drift of Q over the window, relative to Q
    "flow_rate_drift_relative"
)
_COUNTS = (
    "cells cells_x cells_y dofs element_degree newton_iterations picard_iterations mpi_processes np "
    "time_steps grains_poured grains_discharged grains_owed_at_end n_grains_max n_grains_min "
    "n_grains_in_silo_max n_grains_in_silo_min snapshots profile_snapshots overlap_snapshots "
    "orifice_packing_samples janssen_snapshots steps_planned dangerous_builds liggghts_warnings "
    "flow_rate_batches grains_left_in_silo"
)
_TEXT = "engine flow formulation regularisation contact target rheology stress_divergence " \
        "initial_placement janssen_fit_error thesis_undefined stop_reason flow_rate_warning " \
        "discharged_slope_window_rule non_finite_metrics resumed_from"
_FLAGS = "converged delta_reached stalled_at_roundoff inertia flows_consistent flows_thesis " \
         "stopped_early precision_target_met flows flow_rate_ci_decorrelated flow_rate_stationary emptied"

#: metrics whose names do not end in their unit
METRIC_UNITS: dict[str, str] = {
    **{name: "1" for name in _DIMENSIONLESS.split()},
    **{name: "count" for name in _COUNTS.split()},
    **{name: "text" for name in _TEXT.split()},
    **{name: "bool" for name in _FLAGS.split()},
    "wall_time": "s",
    "wall_seconds_saved_estimate": "s",
    "time_step": "s",
    "final_time": "s",
    "inflow_ramp_time": "s",
    "impact_velocity": "m/s",
    "flow_rate_ci95": "grains/s",
    "flow_rate_beverloo_literature": "grains/s",
    "flow_rate_drift_ci95": "grains/s",
    "flow_rate_slope_grains_per_s2": "grains/s²",
    "contact_time_measured": "s",
    "contact_time_requested": "s",
    "particle_steps_per_second": "1/s",
    "janssen_bulk_density": "kg/m³",
    # an unweighted fit (see engines/liggghts/results.py): Σ residual² / (n − 2) in the data's unit²
    "janssen_fit_chi2_reduced": "Pa²",
}


def metric_unit(name: str) -> Optional[str]:
    """The unit of the metric ``name`` (``"1"`` when dimensionless), None when unknown.

    Parameters
    ----------
    name : str
        A key of a run's ``metrics.json``.

    Returns
    -------
    str or None
        SI unit text, ``"1"``, ``"count"``, ``"text"`` or ``"bool"``.
    """
    if name in METRIC_UNITS:
        return METRIC_UNITS[name]
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return None


_UNIT_IN_DESCRIPTION = re.compile(r"\[([^\]]+)\]")


def scene_field_unit(model: BaseModel, dotted: str) -> Optional[str]:
    """The unit of the scene field ``dotted`` (``material.diameter`` → ``m``), read from the
    ``[unit]`` of its description in the scene model; None when it states none.

    Parameters
    ----------
    model : pydantic.BaseModel
        The scene (its geometry's own class decides the geometry fields).
    dotted : str
        The field's TOML path.

    Returns
    -------
    str or None
        The unit text.
    """
    node: Any = model
    parts = dotted.split(".")
    for part in parts[:-1]:
        node = getattr(node, part, None)
        if not isinstance(node, BaseModel):
            return None
    field = type(node).model_fields.get(parts[-1])
    found = _UNIT_IN_DESCRIPTION.search(field.description or "") if field else None
    return found.group(1) if found else None


def with_unit(name: str, unit: Optional[str]) -> str:
    """``name [unit]`` for a table header (bare ``name`` for counts, text, flags, no unit)."""
    return f"{name} [{unit}]" if unit and unit not in ("count", "text", "bool") else name
