"""Plane Couette with gravity against the semi-analytic profile (thesis §5.3, issue targets)."""

from __future__ import annotations

import pandas as pd
import pytest

from orchestrator.theory.couette import critical_lambda

from .conftest import couette_scene

#: ε, α of the thesis's Fig. 5.2 example
EPS, ALPHA = 0.05, 0.07
LAMBDA_C = critical_lambda(EPS, ALPHA)


@pytest.mark.parametrize("ratio", [0.5, 1.0, 3.0])
def test_couette_profile_matches_semi_analytic(run_scene, ratio: float) -> None:
    result = run_scene(couette_scene(ratio * LAMBDA_C, EPS, ALPHA))
    m = result.metrics
    assert m["converged"] and m["newton_iterations"] > 0
    assert m["lambda"] == pytest.approx(ratio * LAMBDA_C) and m["eps"] == pytest.approx(EPS)
    assert m["alpha"] == pytest.approx(ALPHA)
    assert m["l2_error"] < 1e-3
    assert m["static_height_error_cells"] <= 1.0
    profile = pd.read_csv(result.run_dir / "profile.csv")
    assert {"y", "u"} <= set(profile.columns)
    assert profile["u"].iloc[0] == pytest.approx(0.0, abs=1e-12)
    assert profile["u"].iloc[-1] == pytest.approx(1.0, abs=1e-12)


def test_lambda_c_found_within_one_percent(run_scene) -> None:
    """Above Λ_c the solver's uniform shear stress is the critical one: k1 = µs(1 + εΛ_c)."""
    m = run_scene(couette_scene(3.0 * LAMBDA_C, EPS, ALPHA)).metrics
    assert m["lambda_c"] == pytest.approx(LAMBDA_C, rel=1e-2)
    assert m["static_height"] == pytest.approx(2.0 / 3.0, abs=1.0 / 64)


def test_large_static_zone_is_stable(run_scene) -> None:
    """Λ = 10 Λ_c: 90 % of the gap static; needs more cells for the thin sheared layer."""
    m = run_scene(couette_scene(10.0 * LAMBDA_C, EPS, ALPHA, cells=128)).metrics
    assert m["converged"]
    assert m["static_height_error_cells"] <= 1.0
    assert m["l2_error"] < 1e-3


def test_delta_down_to_1e_minus_8(run_scene) -> None:
    m = run_scene(couette_scene(3.0 * LAMBDA_C, EPS, ALPHA, reg_delta=1e-8)).metrics
    assert m["converged"] and m["delta_reached"] == pytest.approx(1e-8)
    assert m["l2_error"] < 1e-3
