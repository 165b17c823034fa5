"""Plane Poiseuille without gravity: convergence to the consistent variant (docs/physics.md §4.2)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from orchestrator.errors import InputError

from .conftest import poiseuille_scene

MU_S, MU_2 = 0.3819, 0.6435
BETA_START, BETA_STOP = math.sqrt(2 * MU_S), math.sqrt(2 * MU_2)


@pytest.mark.parametrize("delta", [1e-6, 1e-8])
def test_converges_to_consistent_variant(run_scene, delta: float) -> None:
    result = run_scene(poiseuille_scene(1.0, reg_delta=delta))
    m = result.metrics
    assert m["converged"] and m["beta"] == pytest.approx(1.0)
    assert abs(m["u_max_rel_diff_consistent"]) < 1e-2
    assert abs(m["plug_half_width"] - m["plug_half_width_consistent"]) <= 1.0 / 64
    assert "thesis_undefined" in m  # β = 1 is beyond the thesis variant's asymptote 0.723
    assert {"y", "u"} <= set(pd.read_csv(result.run_dir / "profile.csv").columns)


@pytest.mark.parametrize("beta, cells", [(1.01 * BETA_START, 1024), (0.99 * BETA_STOP, 128)])
def test_within_one_percent_of_each_threshold(run_scene, beta: float, cells: int) -> None:
    """Near sqrt(2µs) the sheared wall layers are only 0.01 H thick: they need fine cells."""
    m = run_scene(poiseuille_scene(beta, cells=cells)).metrics
    assert m["converged"]
    assert abs(m["u_max_rel_diff_consistent"]) < 1e-2


def test_below_threshold_gives_no_flow(run_scene) -> None:
    """β < sqrt(2µs): the wall stress stays below µs P0, the regularised creep is O(δ)."""
    m = run_scene(poiseuille_scene(0.6, reg_delta=1e-8)).metrics
    assert m["converged"] and m["flows_consistent"] is False
    assert abs(m["u_max"]) < 1e-6
    assert m["u_max_thesis"] > 0.0  # the thesis variant predicts a flow here


def test_beyond_upper_threshold_is_refused_before_solving(run_scene) -> None:
    with pytest.raises(InputError, match="no steady flow"):
        run_scene(poiseuille_scene(1.01 * BETA_STOP))
