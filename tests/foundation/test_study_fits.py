"""Study-level fits recover the law's parameters from rows built with known values."""

from __future__ import annotations

import pytest

from orchestrator.scene import scene_from_dict
from orchestrator.study.fits import fit_study
from orchestrator.theory.silo import beverloo_flow_rate, hydraulic_diameter, janssen_flow_rate


def _silo(silo, **geometry):
    raw = {**silo, "geometry": {**silo["geometry"], **geometry}}
    return scene_from_dict(raw)


def test_beverloo_fit_recovers_c_and_k(tmp_path, silo):
    d, phi, C, k = 1e-3, 0.58, 0.58, 1.4
    sides = [0.004, 0.005, 0.006, 0.008, 0.01]
    scenes = [_silo(silo, orifice_x=s, orifice_y=s) for s in sides]
    q = beverloo_flow_rate(hydraulic_diameter(sides, sides), d, C, k, phi)
    rows = [{"status": "ok", "flow_rate_grains_per_s": float(v), "flow_rate_ci95": 0.02 * float(v),
             "orifice_packing_fraction": phi} for v in q]
    rows.append({"status": "failed", "error": "x"})  # failed runs stay out of the fit
    scenes.append(scenes[0])
    fit = fit_study("beverloo", scenes, rows, tmp_path)
    assert fit["n_points"] == 5
    assert fit["params"]["C"] == pytest.approx(C, rel=1e-6) and fit["params"]["k"] == pytest.approx(k, rel=1e-6)
    assert (tmp_path / "fit_beverloo.png").stat().st_size > 1000


def test_janssen_fit_recovers_h0(tmp_path, silo):
    d, Q0, H0 = 1e-3, 5000.0, 5.7e-3
    heights = [0.003, 0.006, 0.009, 0.012, 0.015, 0.02]
    scenes = [_silo(silo, fill_height=h, height=0.03) for h in heights]
    rows = [{"status": "ok", "flow_rate_grains_per_s": float(janssen_flow_rate(h, Q0, H0))} for h in heights]
    fit = fit_study("janssen", scenes, rows, tmp_path)
    assert fit["H0_over_d"] == pytest.approx(H0 / d, rel=1e-6)
    assert fit["params"]["Q0"] == pytest.approx(Q0, rel=1e-6)


def test_too_few_runs_is_reported_not_raised(tmp_path, silo):
    fit = fit_study("linear_q_phi", [_silo(silo)], [{"status": "ok", "flow_rate_grains_per_s": 1.0}], tmp_path)
    assert "needs at least 3" in fit["error"]
