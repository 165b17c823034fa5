"""Batch discharge (no recycling) with real LIGGGHTS: the silo empties and Q is not steady.

Two small versions of the small silo without recycling (10–20 s of LIGGGHTS each).
"""

from __future__ import annotations

import pandas as pd
import pytest

from orchestrator.analysis.batch_discharge import STEADY_RATE_KEYS, NonStationaryFlowWarning
from orchestrator.execute import execute

from .conftest import requires_liggghts, scene

GRAIN_MASS = 2500.0 * 3.141592653589793 / 6 * 5e-4**3  # kg, ρ_s π d³/6 of silo_small


BATCH = ('effects=["gravity", "friction", "wall_friction", "rotation"]', "outputs=['flow_rate']")


@requires_liggghts
def test_draining_silo_is_not_stationary_and_reports_no_steady_q(tmp_path):
    """600 grains through a 5 d orifice for 0.4 s: Q falls from ~2000 to ~450 grains/s as the fill
    drops below the box width (no Janssen screening left to hold it); in MSER's window it still
    halves. The run says so and reports the m(t) slope over that window instead of a steady Q."""
    with pytest.warns(NonStationaryFlowWarning):
        result = execute(scene("silo_small", *BATCH, "geometry.n_grains=600", "numerics.duration=0.4"), tmp_path)
    m = result.metrics
    assert m["flow_rate_stationary"] is False and m["flow_rate_drift_grains_per_s"] < 0
    assert abs(m["flow_rate_drift_grains_per_s"]) > max(m["flow_rate_drift_ci95"], 0.0)
    assert "not stationary" in m["flow_rate_warning"]
    assert not set(STEADY_RATE_KEYS) & set(m)  # no single steady Q for this flow
    assert m["discharged_slope_window_s"] == m["steady_window_s"] and m["discharged_count_slope_grains_per_s"] > 0
    # the mass slope is the count slope in grains of one size (LIGGGHTS's own mass column)
    assert m["discharged_mass_slope_kg_per_s"] == pytest.approx(GRAIN_MASS * m["discharged_count_slope_grains_per_s"],
                                                              rel=1e-6)
    assert m["emptied"] is False and m["grains_left_in_silo"] > 0


@requires_liggghts
def test_emptied_silo_reports_its_time_to_empty(tmp_path):
    """300 grains through an 8 d orifice for 0.8 s: the flow stops after ~0.7 s with a few grains
    in the corners; the steady-window search ignores the quiet end."""
    result = execute(scene("silo_small", *BATCH, "geometry.n_grains=300", "geometry.orifice_x=4e-3",
                           "geometry.orifice_y=4e-3", "numerics.duration=0.8"), tmp_path)
    m = result.metrics
    flow = pd.read_csv(result.run_dir / "tables" / "flow.csv")
    assert m["emptied"] is True and 0.1 < m["time_to_empty_s"] < 0.8
    assert m["steady_window_s"][1] <= m["time_to_empty_s"] == m["discharged_slope_window_s"][1]
    assert m["grains_left_in_silo"] == flow["inside"].iloc[-1] < 0.1 * 300
    assert m["grains_discharged"] + m["grains_left_in_silo"] == 300


@requires_liggghts
def test_recycled_small_silo_is_stationary(silo_small_run):
    result, _ = silo_small_run
    m = result.metrics
    assert m["flow_rate_stationary"] is True and "flow_rate_warning" not in m
    assert m["emptied"] is False and m["time_to_empty_s"] is None
    assert abs(m["flow_rate_drift_grains_per_s"]) <= max(m["flow_rate_drift_ci95"], m["flow_rate_ci95"])
