"""The report page: built from real runs, looked at in a real headless Chromium."""

from __future__ import annotations

import html
import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.errors import InputError
from orchestrator.report import build_report

from .conftest import PLATE_VELOCITIES, grainflow


@pytest.fixture(scope="module")
def study_report(results, tmp_path_factory) -> Path:
    """The report of the 20-run study, the FEM runs and the analytic twin."""
    out = tmp_path_factory.mktemp("report")
    return build_report([results.study, *results.fem, results.analytic_twin], out)


def test_study_report_renders_in_chromium_with_every_image(study_report, browser):
    view = browser(study_report)
    assert view.console_errors == []
    assert view.broken == []
    # 20 analytic runs and 4 more each show their profile figure, plus the comparison figures
    run_figures = [i for i in view.images if i["alt"] == "profile"]
    assert len(run_figures) == 24
    assert len(view.images) >= 24 + 2  # channel profiles and the FEM accuracy-against-cost page
    assert all(i["src"].startswith("data:image/") for i in view.images)
    assert "Summary" in view.text and "plate_velocity_sweep" in view.text


def test_the_page_copied_alone_still_shows_its_images(study_report, browser, tmp_path):
    alone = tmp_path / "elsewhere" / "copy.html"
    alone.parent.mkdir()
    shutil.copyfile(study_report, alone)
    view = browser(alone)
    assert view.broken == [] and view.console_errors == [] and len(view.images) >= 26


def test_summary_shows_the_swept_field_and_key_metrics_with_units(study_report):
    table = pd.read_csv(study_report.parent / "summary.csv")
    assert "geometry.plate_velocity [m/s]" in table.columns
    assert {"engine", "numerics.cells"} <= set(table.columns)  # the FEM runs and the twin differ in them
    assert {"static_height [1]", "lambda_c [1]", "l2_error [1]", "wall_seconds [s]"} <= set(table.columns)
    assert "material.diameter [m]" not in table.columns  # shared by every run: not a column
    assert sorted(table["geometry.plate_velocity [m/s]"].dropna().unique())[:20] == pytest.approx(sorted(set(PLATE_VELOCITIES)))
    units = json.loads((study_report.parent / "summary.json").read_text())["units"]
    assert units["geometry.plate_velocity"] == "m/s" and units["static_height"] == "1"


def test_run_links_are_relative_and_lead_to_the_run_folders(study_report, results):
    page = study_report.read_text()
    hrefs = re.findall(r'<a href="([^"]+)"', page)
    assert len(hrefs) >= 24
    assert not any(h.startswith(("/", "file:")) for h in hrefs)
    for href in hrefs:
        target = (study_report.parent / html.unescape(href)).resolve()
        assert target.is_dir() and ((target / "manifest.json").is_file() or (target / "study.json").is_file())


def test_comparison_sections_the_runs_allow(study_report):
    page = study_report.read_text()
    assert "Channel profiles: couette" in page
    assert "Accuracy against cost (FEM): couette_fenicsx" in page
    # the analytic engine on the finest FEM run's scene: the same scene, another engine
    assert "Engines on the same scene: couette_fenicsx" in page


def test_a_new_report_removes_the_files_of_an_earlier_one(results, tmp_path):
    out = tmp_path / "report"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "profiles_couette.png").write_bytes(b"an older report's figure")
    (out / "index.html").write_text("<html><head><title>grainflow report</title></head></html>")
    build_report([results.study], out)
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "summary.csv", "summary.json"]


def test_a_report_never_overwrites_another_page(results, tmp_path):
    (tmp_path / "index.html").write_text("<html><title>my notes</title></html>")
    with pytest.raises(InputError, match="not a grainflow report"):
        build_report([results.study], tmp_path)
    assert "my notes" in (tmp_path / "index.html").read_text()


def test_cli_reports_a_catalogue_query(results, tmp_path, browser):
    out = tmp_path / "query"
    res = grainflow("report", "--root", str(results.root), "--where", "geometry.plate_velocity >= 0.15",
                    "--out", str(out), "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(out / "summary.csv")
    expected = [v for v in PLATE_VELOCITIES if v >= 0.15]
    assert sorted(table["geometry.plate_velocity [m/s]"]) == pytest.approx(expected)
    assert browser(out / "index.html").broken == []


def test_cli_reports_a_whole_results_root(results, tmp_path):
    """``grainflow report results/*``: run folders, the catalogue and studies/ (each run once)."""
    out = tmp_path / "all"
    res = grainflow("report", *sorted(str(p) for p in results.root.iterdir() if p.suffix != ".toml"),
                    "--out", str(out), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert len(pd.read_csv(out / "summary.csv")) == 24
    # the root itself stands for the same: its run folders and its studies
    res = grainflow("report", str(results.root), "--out", str(tmp_path / "root"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert len(pd.read_csv(tmp_path / "root" / "summary.csv")) == 24
    assert "plate_velocity_sweep" in (tmp_path / "root" / "index.html").read_text()


def test_nothing_to_report_is_a_clear_error(results, tmp_path):
    res = grainflow("report", "--root", str(results.root), "--where", "engine = 'liggghts'",
                    "--out", str(tmp_path / "none"), cwd=tmp_path)
    assert res.returncode == 2 and "nothing to report" in res.stderr


def test_liggghts_runs_report_with_their_own_figures_and_a_dem_accuracy_page(silo_run, collisions, tmp_path, browser):
    page = build_report([silo_run[1].run_dir, *collisions], tmp_path / "dem")
    view = browser(page)
    assert view.broken == [] and view.console_errors == []
    silo_figures = sorted(p.stem for p in (silo_run[1].run_dir / "figures").glob("*.png"))
    assert silo_figures and {i["alt"] for i in view.images} >= set(silo_figures)
    text = page.read_text()
    # the finest step is the reference: its own deviation is 0, the others' are measured against it
    assert "Accuracy against cost (DEM): collision_liggghts" in text
    assert "from the finest run (time_step_fraction=0.01)" in text
    assert "Engines on the same scene: collision_liggghts" in text  # LIGGGHTS and the native DEM
    assert "native − liggghts (relative)" in html.unescape(text)
    table = pd.read_csv(page.parent / "summary.csv")
    assert {"numerics.time_step_fraction", "restitution_measured [1]", "flow_rate_grains_per_s [grains/s]"} <= set(table.columns)


def test_a_failed_run_is_reported_with_its_error_and_left_out_of_the_comparisons(results, tmp_path, browser):
    """A real DOLFINx failure (one Newton iteration allowed): status and error shown, no profile."""
    from orchestrator.errors import SolverError
    from orchestrator.execute import execute
    from orchestrator.paths import SCENES
    from orchestrator.scene import load_scene

    scene = load_scene(SCENES / "couette_fenicsx.toml", ["numerics.newton_max_iterations=1", "numerics.cells=8"])
    with pytest.raises(SolverError):
        execute(scene, tmp_path / "results")
    failed = next((tmp_path / "results").iterdir())
    page = build_report([failed, *results.fem], tmp_path / "report")
    text = page.read_text()
    assert '<b class="status-failed">failed</b>' in text and "<pre>" in text
    assert "4 runs (3 ok)" in text and "3 couette runs" in text  # the failed run is in no comparison
    assert browser(page).broken == []
