"""Faults of the run itself: a killed run reads 'interrupted' (dead PID or stale heartbeat) in
reports and reruns, and two processes running one scene into one results folder never both write it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.execute import execute
from orchestrator.io.rundir import HEARTBEAT_STALE_AFTER, RunDirectory, classify_status
from orchestrator.report.records import read_run
from orchestrator.scene import load_scene

REPO = Path(__file__).resolve().parents[2]
COUETTE = REPO / "workflows" / "scenes" / "couette_analytic.toml"
HOST = "node-a"
NOW = 1_000_000.0
FRESH, STALE = NOW - 5.0, NOW - HEARTBEAT_STALE_AFTER - 1.0

_RUN = """
import sys
from orchestrator.io import rundir
rundir.HEARTBEAT_INTERVAL = 0.2  # beats the test can watch
from orchestrator.execute import execute
from orchestrator.scene import load_scene
from tests.foundation.fault_engines import SlowEngine, SlowFailingEngine
engine = {"slow": SlowEngine, "failing": SlowFailingEngine}[sys.argv[2]](float(sys.argv[3]))
result = execute(load_scene(sys.argv[4]), sys.argv[1], engine=engine)
print(result.cached, result.note, sep="|")
"""


def _start(root: Path, kind: str, delay: float) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-c", _RUN, str(root), kind, str(delay), str(COUETTE)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(condition, process: subprocess.Popen, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f"{what}: the run ended early: {process.communicate()}"
        assert time.monotonic() < deadline, f"{what}: timed out"
        time.sleep(0.05)


@pytest.mark.parametrize(
    "manifest, alive, heartbeat, expected",
    [
        ({"status": "running", "host": "node-b", "pid": 7}, True, FRESH, "running"),  # alive elsewhere
        ({"status": "running", "host": "node-b", "pid": 7}, True, STALE, "interrupted"),  # died elsewhere
        ({"status": "running", "host": HOST, "pid": 7}, True, STALE, "interrupted"),  # PID reused
        ({"status": "running", "host": HOST, "pid": 7}, False, FRESH, "interrupted"),  # dead: no need to wait
        ({"status": "running", "host": HOST, "pid": 7}, True, FRESH, "running"),
        ({"status": "running"}, True, STALE, "interrupted"),  # neither host nor PID: the heartbeat decides
        ({"status": "ok", "host": HOST, "pid": 7}, False, STALE, "ok"),  # a finished run is never stale
    ],
)
def test_classify_status_with_a_heartbeat(manifest, alive, heartbeat, expected):
    assert classify_status(manifest, HOST, lambda pid: alive, heartbeat=heartbeat, now=NOW) == expected


def test_a_killed_run_reads_interrupted_by_its_heartbeat_and_a_rerun_says_so(tmp_path):
    root = tmp_path / "results"
    process = _start(root, "slow", 600.0)
    try:
        _wait_for(lambda: list(root.glob("*/started")), process, "start")
        (folder,) = [p for p in root.iterdir() if p.is_dir()]
        run = RunDirectory(root, load_scene(COUETTE))
        assert run.path == folder
        first = run.read_heartbeat()
        assert first is not None and abs(time.time() - first) < 30
        _wait_for(lambda: (run.read_heartbeat() or 0) > first, process, "a second heartbeat")
        assert run.status() == "running"
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    manifest = run.read_manifest()
    assert manifest["status"] == "running"  # nobody rewrote it
    last_beat = run.read_heartbeat()
    # seen from another machine the PID cannot be probed: only the heartbeat's age tells
    elsewhere = {**manifest, "host": "another-machine"}
    assert classify_status(elsewhere, HOST, heartbeat=last_beat, now=last_beat + 1.0) == "running"
    assert classify_status(elsewhere, HOST, heartbeat=last_beat,
                           now=last_beat + HEARTBEAT_STALE_AFTER + 1.0) == "interrupted"
    # the same seen by `grainflow runs`: a run folder of another machine, by its heartbeat alone
    (folder / "manifest.json").write_text(json.dumps(elsewhere))
    for beat, expected in ((time.time(), "running"), (time.time() - HEARTBEAT_STALE_AFTER - 1.0, "interrupted")):
        (folder / "heartbeat").write_text(f"{beat:.3f}\n")
        listed = _grainflow("runs", "list", str(root), "--json", cwd=tmp_path)
        assert [r["status"] for r in json.loads(listed.stdout)] == [expected], listed.stderr
    (folder / "manifest.json").write_text(json.dumps(manifest))
    (folder / "heartbeat").write_text(f"{last_beat:.3f}\n")
    # on this host the PID is dead: interrupted at once, in the report as in the run folder
    assert run.status() == "interrupted"
    assert read_run(folder).manifest["status"] == "interrupted"
    page = _grainflow("report", str(folder), "--out", str(tmp_path / "report"), "--json", cwd=tmp_path)
    assert page.returncode == 0, page.stderr
    assert "interrupted" in Path(json.loads(page.stdout)["report"]).read_text()

    result = execute(load_scene(COUETTE), root)
    assert result.status == "ok" and not result.cached
    assert "interrupted: running it again" in result.note
    after = run.read_manifest()
    assert after["status"] == "ok" and after["previous_status"] == "interrupted"
    assert run.read_heartbeat() is None  # removed once the run ended
    assert read_run(folder).manifest["status"] == "ok"


def _race(root: Path, first_kind: str) -> tuple[subprocess.Popen, subprocess.Popen, tuple[str, str], str, dict]:
    """A first run (``first_kind``, 3 s long) and, once it has started, a second of the same scene
    into the same folder; both processes, the first's (stdout, stderr), the second's stderr and
    (cached, note) line split, and the final manifest."""
    first = _start(root, first_kind, 3.0)
    _wait_for(lambda: list(root.glob("*/started")), first, "start")
    second = _start(root, "slow", 0.0)
    out_second, err_second = second.communicate(timeout=120)
    out_first, err_first = first.communicate(timeout=120)
    assert second.returncode == 0, (err_first, err_second)
    (folder,) = [p for p in root.iterdir() if p.is_dir()]
    manifest = json.loads((folder / "manifest.json").read_text())
    return first, second, (out_first, err_first), err_second, {"second": out_second.strip().split("|"), **manifest}


def test_a_second_process_waits_for_the_first_and_reuses_its_result(tmp_path):
    first, _, (out_first, err_first), err_second, manifest = _race(tmp_path / "results", "slow")
    assert first.returncode == 0 and out_first.strip() == "False|None", err_first  # the first ran it
    cached, note = manifest["second"]
    assert cached == "True" and "reused its result" in note
    assert f"being run by PID {first.pid}" in err_second and "waiting" in err_second
    assert manifest["status"] == "ok" and manifest["pid"] == first.pid  # written by the first only


def test_a_second_process_reruns_what_the_first_failed(tmp_path):
    first, second, _, _, manifest = _race(tmp_path / "results", "failing")
    assert first.returncode != 0
    cached, note = manifest["second"]
    assert cached == "False" and "which ended failed: running it again" in note
    assert manifest["status"] == "ok" and manifest["pid"] == second.pid
    assert manifest["previous_status"] == "failed"


# ---- studies: what a rerun reuses, --workers ------------------------------------------------------
def _grainflow(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1", "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "orchestrator.cli.main", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def _study_file(tmp_path: Path, workers: int = 1) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(f'name = "velocities"\nscene = "{COUETTE}"\n'
                    f'[sweep]\n"geometry.plate_velocity" = [0.05, 0.1, 0.2]\n'
                    f'[executor]\nworkers = {workers}\n')
    return path


def test_a_study_rerun_says_how_many_runs_it_reuses_and_workers_override_the_file(tmp_path):
    study, out = _study_file(tmp_path), tmp_path / "results"
    first = _grainflow("study", str(study), "--out", str(out), "--json", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "velocities: 0 reused, 3 to run" in first.stderr
    assert (json.loads(first.stdout)["n_reused"], json.loads(first.stdout)["n_to_run"]) == (0, 3)

    (one_run,) = [Path(r["run_dir"]) for r in json.loads(first.stdout)["runs"]
                  if r["geometry.plate_velocity"] == 0.1]
    (one_run / "metrics.json").unlink()  # no longer complete: that run is to run again
    again = _grainflow("study", str(study), "--out", str(out), "--workers", "2", "--json", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "velocities: 2 reused, 1 to run" in again.stderr
    summary = json.loads(again.stdout)
    assert (summary["n_reused"], summary["n_to_run"], summary["n_ok"]) == (2, 1, 3)
    assert sorted(r["cached"] for r in summary["runs"]) == [False, True, True]
    written = json.loads((Path(summary["study_dir"]) / "study.json").read_text())
    assert written["study"]["executor"]["workers"] == 2  # the flag, not the file's 1

    refused = _grainflow("study", str(study), "--out", str(out), "--workers", "0", cwd=tmp_path)
    assert refused.returncode == 2 and "--workers" in refused.stderr
