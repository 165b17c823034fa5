"""Writers at once: processes that catalogue runs simultaneously, and add new columns while doing so,
leave a consistent catalogue holding every run."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path

import tomli_w

from orchestrator.catalogue import find
from orchestrator.catalogue.index import catalogue_path
from orchestrator.study import load_study, run_study

from .conftest import COUETTE, REPO

RUNS_PER_WRITER = 150

_WRITER = """
import json, shutil, sys, time
from pathlib import Path
from orchestrator.catalogue import record
source, root, tag, count = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
Path(root, f"ready-{tag}").touch()
while not Path(root, "go").exists():
    time.sleep(0.001)
for i in range(count):
    folder = root / f"{tag}_{i:04d}-{i:012x}"
    shutil.copytree(source, folder)
    metrics = json.loads((folder / "metrics.json").read_text())
    # a metric only this writer has, so both add columns while the other writes rows
    metrics[f"only_{tag}_{i % 7}"] = i
    (folder / "metrics.json").write_text(json.dumps(metrics))
    record(folder)
"""


def test_two_processes_recording_at_once_lose_nothing(sweep, tmp_path):
    source = next(p for p in sweep.iterdir() if p.is_dir())
    root = tmp_path / "shared"
    root.mkdir()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    writers = [
        subprocess.Popen([sys.executable, "-c", _WRITER, str(source), str(root), tag, str(RUNS_PER_WRITER)],
                         env=env, stderr=subprocess.PIPE, text=True)
        for tag in ("a", "b")
    ]
    try:
        while not all((root / f"ready-{tag}").exists() for tag in ("a", "b")):
            assert all(w.poll() is None for w in writers), [w.stderr.read() for w in writers]
            time.sleep(0.01)
        (root / "go").touch()  # start both at the same instant, so their transactions interleave
        errors = [w.communicate(timeout=300)[1] for w in writers]
    finally:
        for w in writers:
            if w.poll() is None:
                w.kill()
    assert [w.returncode for w in writers] == [0, 0], errors
    assert not any("CatalogueWarning" in e or "locked" in e for e in errors), errors

    with closing(sqlite3.connect(catalogue_path(root))) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    table = find(root, fields=["run", "status", "metrics.only_a_3", "metrics.only_b_3"])
    assert len(table.rows) == 2 * RUNS_PER_WRITER and {row[1] for row in table.rows} == {"ok"}
    by_run = {row[0]: row for row in table.rows}
    assert by_run[f"a_0003-{3:012x}"][2:] == (3, None) and by_run[f"b_0010-{10:012x}"][2:] == (None, 10)
    assert not list(root.glob(".catalogue.sqlite.*"))  # the losing draft of the first creation is gone


def test_a_study_on_a_process_pool_catalogues_every_run(tmp_path):
    study_file = tmp_path / "study.toml"
    study_file.write_text(tomli_w.dumps({
        "name": "u0_sweep", "scene": str(COUETTE),
        "sweep": {"geometry.plate_velocity": [0.05, 0.1, 0.15, 0.2]},
        "executor": {"kind": "local", "workers": 2},
    }))
    study, scenes = load_study(study_file)
    result = run_study(study, scenes, tmp_path / "results")
    table = find(tmp_path / "results", fields=["run", "status", "geometry.plate_velocity", "alpha"])
    assert sorted(table.rows) == sorted(
        (Path(r["run_dir"]).name, "ok", r["geometry.plate_velocity"], r["alpha"]) for r in result.rows)
    assert len(table.rows) == 4  # the study folder (results/studies/) is not a run
