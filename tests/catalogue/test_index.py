"""The catalogue as written by real runs: what a row holds, record/reindex round trip, the execute hook."""

from __future__ import annotations

import json
import shutil
import sqlite3
import warnings
from contextlib import closing

import pytest

from orchestrator.catalogue import CatalogueWarning, find, record, reindex, runs
from orchestrator.catalogue.index import catalogue_path
from orchestrator.errors import SolverError
from orchestrator.execute import execute

from .conftest import PLATE_VELOCITIES, couette
from .engines import FailingEngine, ProbeEngine


def test_every_run_is_catalogued_with_scene_fields_metrics_and_run_facts(sweep):
    frame = runs(sweep).set_index("run")
    assert len(frame) == 4 and set(frame["status"]) == {"ok"}
    swept = frame[frame["name"] == "couette_analytic"].sort_values("geometry.plate_velocity")
    assert list(swept["geometry.plate_velocity"]) == list(PLATE_VELOCITIES)
    # α = U0 / sqrt(P0/ρs) with P0 = 1000 Pa, ρs = 2500 kg/m³ (the scene's own numbers)
    assert list(swept["metrics.alpha"]) == pytest.approx([u0 / (1000 / 2500) ** 0.5 for u0 in PLATE_VELOCITIES])
    for name, row in frame.iterrows():
        folder = sweep / name
        metrics = json.loads((folder / "metrics.json").read_text())
        manifest = json.loads((folder / "manifest.json").read_text())
        assert row["metrics.lambda"] == metrics["lambda"] and row["metrics.flow"] == metrics["flow"]
        assert row["hash"] == manifest["scene_hash"] == name.rpartition("-")[2]
        assert row["wall_seconds"] == manifest["wall_seconds"] and row["pid"] == manifest["pid"]
        assert row["versions.python"] == manifest["versions"]["python"]
    # lists are JSON text, numbers stay numbers (compared numerically by SQLite)
    assert json.loads(frame["effects"].iloc[0]) == ["gravity", "hydrostatic_pressure"]
    assert frame["material.diameter"].dtype == float


def test_reindex_rebuilds_the_same_rows_from_the_folders(sweep):
    before = runs(sweep)
    catalogue_path(sweep).unlink()
    summary = reindex(sweep)
    assert (summary.recorded, summary.unchanged, summary.removed) == (4, 0, 0)
    after = runs(sweep)
    assert after.columns.tolist() == before.columns.tolist()
    assert after.equals(before)


def test_reindex_removes_runs_whose_folder_is_gone_and_skips_unchanged_ones(sweep):
    gone = sorted(p for p in sweep.iterdir() if p.is_dir())[0]
    shutil.rmtree(gone)
    summary = reindex(sweep)
    assert (summary.recorded, summary.unchanged, summary.removed) == (0, 3, 1)
    assert gone.name not in set(runs(sweep)["run"])
    assert reindex(sweep, full=True).recorded == 3


def test_record_replaces_the_row_of_a_rerun(sweep):
    folder = next(p for p in sweep.iterdir() if p.is_dir())
    metrics = json.loads((folder / "metrics.json").read_text())
    (folder / "metrics.json").write_text(json.dumps({**metrics, "lambda": 99.0}))
    record(folder)
    (row,) = find(sweep, f"run = '{folder.name}'", ["metrics.lambda"]).rows
    assert row == (99.0,)


def test_execute_records_the_run_as_running_then_ok(tmp_path):
    engine = ProbeEngine()
    result = execute(couette(), tmp_path, engine=engine)
    (during,) = engine.seen_while_running
    assert during["status"] == "running" and during["end_time"] is None
    (after,) = find(tmp_path).records()
    assert after["status"] == "ok" and after["wall_seconds"] is not None
    assert after["run"] == result.run_dir.name


def test_a_failed_run_is_catalogued_as_failed_with_its_error(tmp_path):
    with pytest.raises(SolverError, match="diverged"):
        execute(couette(), tmp_path, engine=FailingEngine())
    (row,) = find(tmp_path, "status = 'failed'").records()
    assert "diverged at step 3" in row["error"] and row["end_time"] is not None
    assert not any(name.startswith("metrics.") for name in row)  # metrics of a failed run are not kept


def test_a_broken_catalogue_warns_and_never_fails_the_run(tmp_path):
    catalogue_path(tmp_path).mkdir(parents=True)  # a folder where the database file should be
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = execute(couette(), tmp_path)
    assert result.status == "ok" and (result.run_dir / "metrics.json").is_file()
    messages = [str(w.message) for w in caught if issubclass(w.category, CatalogueWarning)]
    assert len(messages) == 2 and "runs reindex" in messages[0]  # at start and at end


def test_the_catalogue_is_in_wal_mode_and_consistent(sweep):
    with closing(sqlite3.connect(catalogue_path(sweep))) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
