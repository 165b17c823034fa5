"""Options, failures and refusals of the fenicsx engine."""

from __future__ import annotations

import json

import pytest

from orchestrator.errors import InputError, SolverError
from orchestrator.theory.couette import critical_lambda

from .conftest import couette_scene, poiseuille_scene

EPS, ALPHA = 0.05, 0.07


def test_thesis_divergence_option_runs_and_differs(run_scene) -> None:
    """η u'' (eq. 4.8) instead of (η u')': in 1-D Couette it forces a linear profile."""
    lam = critical_lambda(EPS, ALPHA)
    full = run_scene(couette_scene(lam, EPS, ALPHA)).metrics
    thesis = run_scene(couette_scene(lam, EPS, ALPHA, stress_divergence="thesis", reg_delta=1e-3)).metrics
    assert thesis["formulation"] == "primal" and thesis["converged"]
    assert thesis["l2_error"] > 10 * full["l2_error"]


def test_primal_formulation_and_picard_history(run_scene) -> None:
    """The velocity-only form's round-off floor grows like η ~ 1/δ: it needs a looser rtol."""
    m = run_scene(poiseuille_scene(1.0, formulation="primal", reg_delta=1e-3, newton_rtol=1e-8)).metrics
    assert m["formulation"] == "primal" and m["converged"]
    assert abs(m["u_max_rel_diff_consistent"]) < 1e-2
    assert all("iterations" in level for level in m["continuation"])


def test_floor_regularisation(run_scene) -> None:
    m = run_scene(poiseuille_scene(1.0, reg_kind="floor", reg_gamma_min=1e-3)).metrics
    assert m["converged"] and abs(m["u_max_rel_diff_consistent"]) < 1e-2


def test_failure_is_a_solver_error_with_history_and_no_profile(run_scene, tmp_path) -> None:
    """The velocity-only form (η ~ 1/δ) cannot reach δ = 1e-8: SolverError, residuals in the log."""
    scene = poiseuille_scene(1.0, formulation="primal", reg_delta=1e-8, newton_max_iterations=30)
    with pytest.raises(SolverError) as info:
        run_scene(scene)
    assert "|F|" in info.value.log_tail
    run_dir = next((tmp_path / "results").iterdir())
    assert not (run_dir / "profile.csv").exists()
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("override, message", [
    ({"reduction": "2d"}, "1-D cross-section"),
    ({"reg_kind": "partial"}, "partial"),
    ({"reg_kind": "clip"}, "eta_max"),
    ({"formulation": "mixed", "stress_divergence": "thesis"}, "primal"),
])
def test_bad_input_refused_before_solving(run_scene, tmp_path, override, message) -> None:
    with pytest.raises(InputError, match=message):
        run_scene(poiseuille_scene(1.0, **override))
    assert not (tmp_path / "results").exists()


def test_fields_written_when_requested(run_scene) -> None:
    from orchestrator.scene import scene_from_dict, scene_to_dict

    raw = scene_to_dict(poiseuille_scene(1.0))
    raw["outputs"] = ["profile", "fields"]
    result = run_scene(scene_from_dict(raw))
    text = (result.run_dir / "work" / "fields.xdmf").read_text()
    for name in ("u", "shear_rate", "I", "eta"):
        assert f'Name="{name}"' in text
