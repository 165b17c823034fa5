"""Stale runs: a manifest left 'running' by a process killed with SIGKILL is listed 'interrupted'."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from orchestrator.catalogue import find
from orchestrator.io.rundir import classify_status

from .conftest import REPO, grainflow

HOST = "node-a"


@pytest.mark.parametrize(
    "manifest, alive, expected",
    [
        ({"status": "ok", "host": HOST, "pid": 7}, False, "ok"),  # a finished run is never stale
        ({"status": "failed", "host": HOST, "pid": 7}, False, "failed"),
        ({"status": "running", "host": HOST, "pid": 7}, True, "running"),
        ({"status": "running", "host": HOST, "pid": 7}, False, "interrupted"),
        ({"status": "running", "host": "node-b", "pid": 7}, False, "running"),  # cannot see node-b's PIDs
        ({"status": "running", "host": HOST}, False, "running"),  # written before PIDs were recorded
        ({"host": HOST, "pid": 7}, True, "failed"),  # no status: not a result to trust
    ],
)
def test_classify_status(manifest, alive, expected):
    probed: list[int] = []

    def pid_alive(pid: int) -> bool:
        probed.append(pid)
        return alive

    assert classify_status(manifest, HOST, pid_alive) == expected
    assert probed == ([7] if manifest.get("status") == "running" and manifest.get("host") == HOST and "pid" in manifest else [])


_KILLABLE_RUN = """
import sys
from orchestrator.execute import execute
from tests.catalogue.conftest import couette
from tests.catalogue.engines import WaitingEngine
execute(couette(), sys.argv[1], engine=WaitingEngine())
"""


def test_a_run_killed_with_sigkill_is_listed_as_interrupted(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    process = subprocess.Popen([sys.executable, "-c", _KILLABLE_RUN, str(tmp_path)], cwd=REPO, env=env)
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob("*/started")):
            assert process.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
        (live,) = find(tmp_path).records()
        assert live["status"] == "running" and live["pid"] == process.pid
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)  # reaped: its PID no longer exists
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert json.loads((folder / "manifest.json").read_text())["status"] == "running"  # nobody rewrote it
    assert find(tmp_path, fields=["status", "recorded_status"]).rows == [("interrupted", "running")]
    assert [r["run"] for r in find(tmp_path, "status = 'interrupted'").records()] == [folder.name]
    assert list(find(tmp_path, "status = 'running'").records()) == []

    listed = grainflow("runs", "list", str(tmp_path), "--json", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert [r["status"] for r in json.loads(listed.stdout)] == ["interrupted"]
    shown = grainflow("runs", "show", str(folder), "--json", cwd=tmp_path)
    assert json.loads(shown.stdout)["status"] == "interrupted"
