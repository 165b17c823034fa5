"""workflows/api_tour.py, the notebook tour of docs/api.md, runs as written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

from orchestrator.paths import WORKFLOWS


def test_api_tour_runs_and_writes_its_reports(tmp_path, browser):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    res = subprocess.run([sys.executable, str(WORKFLOWS / "api_tour.py"), "--out", str(tmp_path / "tour")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "4 runs, 0 failed" in res.stdout and "3 runs with U0 >= 0.05 m/s" in res.stdout
    study = pd.read_csv(tmp_path / "tour" / "report_study" / "summary.csv")
    assert len(study) == 4 and "geometry.plate_velocity [m/s]" in study.columns
    query = pd.read_csv(tmp_path / "tour" / "report_query" / "summary.csv")
    assert len(query) == 2
    view = browser(tmp_path / "tour" / "report_study" / "index.html")
    assert view.broken == [] and view.console_errors == [] and len(view.images) == 5
