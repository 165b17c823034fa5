"""``grainflow runs`` end to end, in a subprocess, on real analytic runs."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.catalogue.index import catalogue_path

from .conftest import GRAINFLOW, PLATE_VELOCITIES, REPO, grainflow


def test_list_shows_every_run_with_its_status(sweep):
    human = grainflow("runs", "list", str(sweep), cwd=sweep)
    assert human.returncode == 0, human.stderr
    names = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert all(name in human.stdout for name in names) and human.stdout.count(" ok ") == 4
    listed = json.loads(grainflow("runs", "list", str(sweep), "--json", cwd=sweep).stdout)
    assert [r["run"] for r in listed] == names and {r["status"] for r in listed} == {"ok"}
    assert set(listed[0]) == {"run", "engine", "status", "start_time", "wall_seconds", "error"}


def test_list_indexes_a_root_that_has_no_catalogue_yet(sweep):
    catalogue_path(sweep).unlink()
    listed = json.loads(grainflow("runs", "list", str(sweep), "--json", cwd=sweep).stdout)
    assert len(listed) == 4 and catalogue_path(sweep).is_file()


def test_query_json_prints_the_selected_runs(sweep):
    res = grainflow("runs", "query", str(sweep), "--where", "engine = 'analytic' and geometry.plate_velocity > 0.06",
                    "--columns", "run,geometry.plate_velocity,alpha", "--json", cwd=sweep)
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert sorted(r["geometry.plate_velocity"] for r in rows) == [0.1, 0.1, 0.2]
    assert all(set(r) == {"run", "geometry.plate_velocity", "alpha"} for r in rows)
    everything = json.loads(grainflow("runs", "query", str(sweep), "-w", "alpha > 0.3", "--json", cwd=sweep).stdout)
    (row,) = everything
    assert row["geometry.plate_velocity"] == 0.2 and row["metrics.lambda_c"] > 0 and "versions.python" in row


def test_query_human_table_shows_the_filtered_fields(sweep):
    res = grainflow("runs", "query", str(sweep), "--where", "metrics.lambda_c > 10", cwd=sweep)
    assert res.returncode == 0, res.stderr
    header = res.stdout.splitlines()[0]
    assert all(label in header for label in ("run", "engine", "status", "metrics.lambda_c"))
    assert "1 run(s)" in res.stderr  # only U0 = 0.2 m/s has Λ_c > 10 in this sweep


@pytest.mark.parametrize(
    "where, message",
    [
        ("material.frictin > 0.3", "unknown field 'material.frictin'; close matches: material.friction"),
        ("engine = ", "expected a field, a number or a 'quoted string', found the end of the filter"),
    ],
)
def test_bad_filters_exit_2_and_say_why(sweep, where, message):
    res = grainflow("runs", "query", str(sweep), "--where", where, cwd=sweep)
    assert res.returncode == 2 and message in res.stderr and res.stdout == ""
    as_json = grainflow("runs", "query", str(sweep), "--where", where, "--json", cwd=sweep)
    assert as_json.returncode == 2 and json.loads(as_json.stdout)["status"] == "error"


def test_unknown_column_exits_2(sweep):
    res = grainflow("runs", "query", str(sweep), "--columns", "run,lamda", cwd=sweep)
    assert res.returncode == 2 and "unknown field 'lamda'; close matches: lambda" in res.stderr


def test_csv_export_round_trips_the_numbers(sweep, tmp_path):
    target = tmp_path / "runs.csv"
    res = grainflow("runs", "query", str(sweep), "--where", "name = 'couette_analytic'", "--csv", str(target),
                    "--json", cwd=sweep)
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    with target.open() as handle:
        written = list(csv.DictReader(handle))
    assert len(written) == len(PLATE_VELOCITIES)
    for row, line in zip(rows, written):
        assert float(line["metrics.alpha"]) == row["metrics.alpha"]  # shortest repr reads back exactly
        assert line["run"] == row["run"] and line["status"] == "ok"


def test_parquet_export(sweep, tmp_path):
    pytest.importorskip("pyarrow", reason="Parquet export is the optional extra grainflow[parquet]")
    target = tmp_path / "runs.parquet"
    res = grainflow("runs", "query", str(sweep), "--parquet", str(target), cwd=sweep)
    assert res.returncode == 0, res.stderr
    frame = pd.read_parquet(target)
    assert len(frame) == 4 and frame["metrics.lambda"].dtype == float
    assert sorted(frame["metrics.lambda"]) == [10.0, 10.0, 10.0, 20.0]  # Λ = H/d


def test_parquet_without_pyarrow_says_what_to_install(sweep, tmp_path):
    # the import of pyarrow really fails in this interpreter (a None entry in sys.modules)
    script = ("import sys; sys.modules['pyarrow'] = None; from orchestrator.cli import app; "
              "app(sys.argv[1:], prog_name='grainflow')")
    res = subprocess.run([sys.executable, "-c", script, "runs", "query", str(sweep), "--parquet",
                          str(tmp_path / "x.parquet")], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    assert res.returncode == 1 and "Parquet export needs pyarrow" in res.stderr
    assert "pip install pyarrow" in res.stderr and not (tmp_path / "x.parquet").exists()


def test_show_prints_every_field_of_one_run(sweep):
    folder = sorted(p for p in sweep.iterdir() if p.name.startswith("poiseuille_like"))[0]
    by_hash = grainflow("runs", "show", folder.name.rpartition("-")[2][:6], "--root", str(sweep), "--json", cwd=sweep)
    assert by_hash.returncode == 0, by_hash.stderr
    shown = json.loads(by_hash.stdout)
    assert shown["run"] == folder.name and shown["status"] == "ok"
    assert shown["geometry.height"] == 0.01 and shown["metrics.lambda"] == 20.0
    human = grainflow("runs", "show", str(folder), cwd=sweep).stdout
    assert "metrics.lambda" in human and "material.diameter" in human


def test_show_of_an_unknown_or_ambiguous_run_exits_2(sweep):
    missing = grainflow("runs", "show", "couette_analytic-000", "--root", str(sweep), cwd=sweep)
    assert missing.returncode == 2 and "no such run" in missing.stderr and "close matches: couette_analytic-" in missing.stderr
    ambiguous = grainflow("runs", "show", "couette", "--root", str(sweep), cwd=sweep)
    assert ambiguous.returncode == 2 and "ambiguous" in ambiguous.stderr


def test_reindex_after_folders_are_removed(sweep):
    for folder in [p for p in sweep.iterdir() if p.name.startswith("couette")]:
        shutil.rmtree(folder)
    res = grainflow("runs", "reindex", str(sweep), "--json", cwd=sweep)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) | {"catalogue": None} == {
        "status": "ok", "recorded": 0, "unchanged": 1, "removed": 3, "catalogue": None}
    assert len(json.loads(grainflow("runs", "list", str(sweep), "--json", cwd=sweep).stdout)) == 1
    missing = grainflow("runs", "reindex", str(sweep / "nowhere"), cwd=sweep)
    assert missing.returncode == 2 and "not a folder" in missing.stderr


def test_runs_is_a_command_of_grainflow(tmp_path):
    res = grainflow("runs", "--help", cwd=tmp_path)
    assert res.returncode == 0 and all(cmd in res.stdout for cmd in ("list", "show", "query", "reindex"))
    assert GRAINFLOW[-1] == "orchestrator.cli.main"


def test_report_of_a_results_glob_leaves_the_catalogue_out(sweep, tmp_path):
    assert catalogue_path(sweep).is_file()
    everything = sorted(str(p) for p in sweep.iterdir())  # what the shell makes of results/*
    res = grainflow("report", *everything, "--out", str(tmp_path / "report"), "--json", cwd=sweep)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "report" / "index.html").is_file()
