"""The one launcher of solver processes (orchestrator/engines/launch.py), used by LIGGGHTS and DOLFINx."""

from __future__ import annotations

import os
import shutil
import sys

import pytest

from orchestrator.engines import launch
from orchestrator.errors import SolverError


def test_child_environment_drops_every_mpi_launcher_variable(monkeypatch):
    for prefix in launch.MPI_ENV_PREFIXES:
        monkeypatch.setenv(f"{prefix}GRAINFLOW_TEST", "1")
    monkeypatch.setenv("GRAINFLOW_KEPT", "yes")
    env = launch.child_environment()
    assert not [k for k in env if k.endswith("GRAINFLOW_TEST")]
    assert env["GRAINFLOW_KEPT"] == "yes"


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")
def test_mpi_command_one_rank_is_the_command_itself_and_root_only_flag():
    assert launch.mpi_command(1, ["solver", "-x"]) == ["solver", "-x"]
    command = launch.mpi_command(3, ["solver", "-x"])
    assert command[1:4] == ["-np", "3", "--oversubscribe"]
    assert ("--allow-run-as-root" in command) == (os.geteuid() == 0)
    assert command[-2:] == ["solver", "-x"]


def test_run_logged_stops_the_process_group_at_the_wall_clock_limit(tmp_path):
    """A child that would sleep for a minute, and its own child: both gone at the limit."""
    script = ("import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']);"
              " print('started', flush=True); time.sleep(60)")
    log = tmp_path / "log.txt"
    with pytest.raises(SolverError, match="wall-clock limit of 1 s") as info:
        launch.run_logged([sys.executable, "-c", script], log, timeout=1.0)
    assert "started" in info.value.log_tail


def test_stop_signals_raise_inside_a_run_and_an_ignored_hangup_stays_ignored():
    """SIGTERM inside the block raises RunTerminated (exit 143); under nohup (SIGHUP ignored) a
    hang-up does nothing; the handlers the caller had are back afterwards."""
    import signal
    import time

    from orchestrator.execute import RunTerminated, stop_signals_raise

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(RunTerminated, match="terminated by SIGTERM") as info:
        with stop_signals_raise():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # interrupted by the handler at once
    assert info.value.exit_code == 128 + signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    hangup = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with stop_signals_raise():
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.1)
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, hangup)
