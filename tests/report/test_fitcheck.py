"""Fit quality: bad fits are flagged, good ones pass (numbers from the theory's own fits)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from orchestrator.catalogue.row import flatten
from orchestrator.paths import SCENES
from orchestrator.report.compare import beverloo_sections, packing_sections
from orchestrator.report.fitcheck import beverloo_annulus_flag, chi2_flag, janssen_wall_fit, stderr_flags, study_fit
from orchestrator.report.records import RunRecord, StudyRecord
from orchestrator.scene import load_scene
from orchestrator.theory.silo import beverloo_flow_rate

JANSSEN = load_scene(SCENES / "silo_janssen.toml")


def janssen_record(**metrics) -> RunRecord:
    """The silo_janssen scene with Janssen-fit metrics as the LIGGGHTS engine writes them."""
    return RunRecord(Path("silo_janssen-000000000000"), JANSSEN, {"status": "ok"}, metrics, {})


def test_the_issue_s_janssen_fit_is_flagged():
    """χ²_red = 88 Pa² and λ beyond the fill height (issue 13): both said, in the flags."""
    record = janssen_record(janssen_sigma_sat_pa=40.0, janssen_sigma_sat_stderr_pa=30.0,
                            janssen_length_m=0.02, janssen_length_stderr_m=0.03,
                            janssen_fit_chi2_reduced=88.0, janssen_fill_height_m=0.0135)
    quality = janssen_wall_fit(record)
    text = " ".join(quality.flags)
    assert quality.flagged
    assert "λ = 0.02 outside the data range [0, 0.0135]" in text
    assert "χ²_red = 88" in text  # RMS residual 9.4 Pa is 23 % of σ_sat = 40 Pa
    assert "lambda = 0.02 ± 0.03" in text  # an error above half the value


def test_a_janssen_fit_inside_its_column_with_small_residuals_passes():
    record = janssen_record(janssen_sigma_sat_pa=40.0, janssen_sigma_sat_stderr_pa=2.0,
                            janssen_length_m=0.004, janssen_length_stderr_m=0.0005,
                            janssen_fit_chi2_reduced=1.0, janssen_fill_height_m=0.0135)
    assert janssen_wall_fit(record).flags == []


def test_a_failed_janssen_fit_is_flagged_and_a_run_without_one_has_no_fit():
    assert janssen_wall_fit(janssen_record(janssen_fit_error="Optimal parameters not found")).flagged
    assert janssen_wall_fit(janssen_record(flow_rate_grains_per_s=100.0)) is None


@pytest.mark.parametrize("dof", [1, 5, 30])
def test_weighted_chi2_limit_is_the_99_percent_quantile(dof):
    limit = chi2.ppf(0.99, dof) / dof
    assert chi2_flag(0.999 * limit, dof + 2, 2, weighted=True) is None
    assert chi2_flag(1.001 * limit, dof + 2, 2, weighted=True) is not None


def test_unweighted_chi2_is_judged_by_the_rms_residual_against_the_fit_scale():
    assert chi2_flag(0.81, 10, 2, weighted=False, scale=10.0) is None   # RMS 0.9 = 9 %
    assert chi2_flag(1.21, 10, 2, weighted=False, scale=10.0) is not None  # RMS 1.1 = 11 %


def test_undetermined_parameters_are_flagged():
    assert stderr_flags({"a": 1.0, "b": 2.0}, {"a": 0.4, "b": 1.2}) == [
        "b = 2 ± 1.2: error above 50% of the value"]
    assert "no error estimate" in stderr_flags({"a": 1.0}, {"a": float("inf")})[0]


def silo_records(flow_rates, ci95, orifices) -> list[RunRecord]:
    """Silo runs of silo_small that differ only in their square orifice [m]."""
    records = []
    for q, ci, D in zip(flow_rates, ci95, orifices):
        scene = load_scene(SCENES / "silo_small.toml", [f"geometry.orifice_x={D}", f"geometry.orifice_y={D}"])
        fields = flatten(scene.model_dump(mode="json"))
        records.append(RunRecord(Path(f"silo_small-{D}"), scene, {"status": "ok", "wall_seconds": 1.0},
                                 {"flow_rate_grains_per_s": q, "flow_rate_ci95": ci,
                                  "orifice_packing_fraction": 0.58}, fields))
    return records


def test_beverloo_fit_of_exact_data_passes_and_recovers_c_and_k():
    """Flow rates from Beverloo's law itself (1 % errors): the fit passes and finds C, k."""
    scene = load_scene(SCENES / "silo_small.toml")
    d = scene.material.diameter
    D = np.array([4, 5, 6, 7]) * d
    q = beverloo_flow_rate(D, d, 0.6, 1.5, 0.58, g=scene.gravity)
    section, = beverloo_sections(silo_records(q, 0.0196 * q, D))
    fit, = section.fits
    assert fit.params["C"] == pytest.approx(0.6, rel=1e-6) and fit.params["k"] == pytest.approx(1.5, rel=1e-6)
    assert fit.flags == []
    assert len(section.figures) == 1


def test_beverloo_fit_of_a_clogging_orifice_is_flagged():
    """A nearly clogged smallest orifice (Q 50 times below the law) breaks the law: χ²_red says so."""
    scene = load_scene(SCENES / "silo_small.toml")
    d = scene.material.diameter
    D = np.array([4, 5, 6, 7]) * d
    q = beverloo_flow_rate(D, d, 0.6, 1.5, 0.58, g=scene.gravity)
    q[0] *= 0.02
    section, = beverloo_sections(silo_records(q, 0.0196 * q, D))
    assert any("χ²_red" in f for f in section.fits[0].flags)


@pytest.mark.parametrize("k, flagged", [(1.4, False), (3.9, False), (4.1, True), (-0.1, True)])
def test_beverloo_annulus_must_be_thinner_than_the_smallest_orifice(k, flagged):
    d = 1e-3
    assert (beverloo_annulus_flag(k, d, 4 * d) is not None) is flagged


def study_record(fit: dict, records: list[RunRecord]) -> StudyRecord:
    return StudyRecord(Path("studies/sweep-000000000000"), "sweep", ["geometry.fill_height"], fit,
                       [r.path for r in records], [])


def test_a_study_s_janssen_q_of_h_fit_beyond_its_fill_heights_is_flagged():
    """H0 larger than every fill height run: Q never saturated, H0 is not measured."""
    records = [RunRecord(Path(f"silo-{h}"), load_scene(SCENES / "silo_thesis.toml", [f"geometry.fill_height={h}"]),
                         {"status": "ok"}, {}, {}) for h in (0.004, 0.006, 0.008)]
    fit = {"law": "janssen", "params": {"Q0": 900.0, "H0": 0.02}, "stderr": {"Q0": 30.0, "H0": 0.004},
           "chi2_reduced": 0.8, "n_points": 3, "absolute_sigma": True}
    quality = study_fit(study_record(fit, records), records)
    assert quality.flags == ["H0 = 0.02 outside the data range [0, 0.008]: the flow rate does not "
                             "saturate within the fill heights run"]
    fit["params"]["H0"] = 0.003
    fit["stderr"]["H0"] = 0.0003
    assert study_fit(study_record(fit, records), records).flags == []


def test_a_study_without_enough_runs_shows_why_it_has_no_fit():
    quality = study_fit(study_record({"law": "beverloo", "error": "needs at least 3 successful silo runs"}, []), [])
    assert quality.flagged and "needs at least 3" in quality.flags[0]


def test_the_page_flags_a_bad_run_fit_at_the_top(silo_run, tmp_path):
    """A run folder whose metrics hold the issue's Janssen fit: banner, red row, the reasons."""
    import json
    import shutil

    from orchestrator.report import build_report

    run = shutil.copytree(silo_run[1].run_dir, tmp_path / silo_run[1].run_dir.name)
    metrics = json.loads((run / "metrics.json").read_text())
    metrics.update(janssen_sigma_sat_pa=40.0, janssen_sigma_sat_stderr_pa=30.0, janssen_length_m=0.02,
                   janssen_length_stderr_m=0.03, janssen_fit_chi2_reduced=88.0, janssen_fill_height_m=0.0135)
    (run / "metrics.json").write_text(json.dumps(metrics))
    page = build_report([run], tmp_path / "report").read_text()
    assert "⚠ 1 of 1 fits flagged" in page and 'class="flagged"' in page
    assert "outside the data range" in page and "χ²_red = 88 (unweighted)" in page


def test_friction_sweep_gives_q_against_phi_with_its_linear_fit():
    """Runs differing only in µ, Q exactly linear in φ (as thesis Fig. 3.10 fits it): the section
    appears, the fit recovers the line and passes; a run differing in more than µ is left out."""
    records = silo_records([1000.0] * 4, [10.0] * 4, [2.5e-3] * 4)
    phi = np.array([0.50, 0.53, 0.56, 0.59])
    for r, mu, p in zip(records, (0.1, 0.3, 0.5, 0.7), phi):
        r.fields["material.friction"] = mu
        r.metrics.update(orifice_packing_fraction=float(p), flow_rate_grains_per_s=float(5000.0 * p - 1500.0))
    stranger = silo_records([1000.0], [10.0], [3e-3])[0]
    stranger.fields["material.friction"] = 0.9
    section, = packing_sections(records + [stranger])
    assert "4 silo runs differing only in material.friction" in section.text
    fit, = section.fits
    assert fit.params["slope"] == pytest.approx(5000.0, rel=1e-9) and fit.params["intercept"] == pytest.approx(-1500.0, rel=1e-9)
    assert fit.flags == [] and len(section.figures) == 1
