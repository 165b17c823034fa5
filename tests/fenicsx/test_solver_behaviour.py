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


def test_clip_regularisation_solves_and_converges_as_eta_max_grows(run_scene) -> None:
    """η = min(µ(I)P/|γ̇|, η_max) (kind = 'clip'): with η_max = 10 P0H/U the plug creeps, so it
    shears almost everywhere (measured half-width 0.05 against µs/β² = 0.38, error 2.6 %); with
    η_max = 1e3 the profile is the consistent one to the 32-cell mesh error (measured 0.34 %,
    the floor and sqrt forms give the same) and the plug edge is within a cell."""
    cells = 32
    loose, tight = (run_scene(poiseuille_scene(1.0, reg_kind="clip", reg_eta_max=eta_max, cells=cells)).metrics
                    for eta_max in (10.0, 1e3))
    for m, eta_max in ((loose, 10.0), (tight, 1e3)):
        assert m["converged"] and m["regularisation"] == "clip" and m["delta"] == 1.0 / eta_max
    assert loose["l2_error"] > 1e-2 and loose["plug_half_width"] < 0.2
    assert tight["l2_error"] < 1e-2 and abs(tight["u_max_rel_diff_consistent"]) < 1e-2
    assert abs(tight["plug_half_width"] - tight["plug_half_width_consistent"]) <= 1.0 / cells


def test_failure_is_a_solver_error_with_history_and_no_profile(run_scene, tmp_path) -> None:
    """The velocity-only form (η ~ 1/δ) cannot reach δ = 1e-8: SolverError, residuals in the log."""
    scene = poiseuille_scene(1.0, formulation="primal", reg_delta=1e-8, newton_max_iterations=30)
    with pytest.raises(SolverError) as info:
        run_scene(scene)
    assert "|F|" in info.value.log_tail
    run_dir = next(p for p in (tmp_path / "results").iterdir() if p.is_dir())  # not catalogue.sqlite
    assert not (run_dir / "profile.csv").exists()
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("override, message", [
    # the scene offers only what an engine solves: no 2-D reduction, no partial regularisation
    ({"reduction": "2d"}, "numerics.reduction: unknown key"),
    ({"reg_kind": "partial"}, "kind = 'partial': Input should be 'sqrt', 'floor' or 'clip'"),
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
