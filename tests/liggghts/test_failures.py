"""Each failure class, provoked for real: the run fails with a clear error, status 'failed', and
what was complete stays on disk."""

from __future__ import annotations

import json
import signal
import threading

import pytest

from orchestrator.engines.base import RunOptions
from orchestrator.engines.liggghts.runner import run_liggghts
from orchestrator.errors import InputError, SolverError
from orchestrator.execute import execute
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import Scene

from .conftest import requires_liggghts, scene


def _manifest(run_dir) -> dict:
    return json.loads((run_dir / "manifest.json").read_text())


def _past_validation(name: str, **numerics) -> Scene:
    """A reference scene with ``numerics`` set past validation (``model_copy`` does not validate):
    the scene layer refuses these unstable steps; here LIGGGHTS's own failure must still be caught."""
    base = scene(name)
    return base.model_copy(update={"numerics": base.numerics.model_copy(update=numerics)})


@requires_liggghts
def test_time_step_far_too_large(tmp_path):
    """dt = 10 t_c: grains landing on the floor overlap by a diameter in one step and explode.

    LIGGGHTS 3.8.0 drops grains leaving a fixed box without the 'Lost atoms' error here; the
    first sign is dangerous neighbour-list builds (grains moving more than half the skin).
    """
    with pytest.raises(InputError, match="numerics.time_step = 0.002 s: velocity Verlet is unstable"):
        scene("silo_small", "numerics.time_step=2e-3")
    bad = _past_validation("silo_small", time_step=2e-3)
    with pytest.raises(SolverError, match="dangerous neighbour-list builds|lost atoms|non-finite") as info:
        execute(bad, tmp_path)
    assert "Dangerous builds" in info.value.log_tail or "Lost atoms" in info.value.log_tail
    run = RunDirectory(tmp_path, bad)
    assert _manifest(run.path)["status"] == "failed"
    assert (run.path / "logs" / "liggghts.screen").exists() and (run.path / "work" / "in.liggghts").exists()


@requires_liggghts
def test_collision_not_resolved_by_a_huge_time_step(tmp_path):
    with pytest.raises(SolverError, match="collision not resolved"):
        execute(_past_validation("collision_liggghts", time_step=3e-5), tmp_path)


@requires_liggghts
def test_liggghts_error_is_reported_with_its_message(tmp_path):
    """A command LIGGGHTS rejects: the ERROR line survives the MPI_Abort (line-buffered screen)."""
    deck = tmp_path / "in.bad"
    deck.write_text("units si\natom_style granular\nregion box block 0 1 0 1 0 1\ncreate_box 1 box\n"
                    "fix m all property/global kn peratomtypepair 1 1\nfix w all wall/gran nonsense\n")
    with pytest.raises(SolverError, match="LIGGGHTS error: ERROR") as info:
        run_liggghts(deck, tmp_path, screen_path=tmp_path / "screen.txt")
    assert "ERROR" in info.value.log_tail
    assert "ERROR" in (tmp_path / "screen.txt").read_text()


@requires_liggghts
def test_killed_process(tmp_path):
    engine_scene = scene("silo_small")
    from orchestrator.engines.liggghts.engine import LiggghtsEngine

    LiggghtsEngine().write_inputs(engine_scene, tmp_path)

    def kill_soon(proc) -> None:
        threading.Timer(2.0, proc.send_signal, args=(signal.SIGKILL,)).start()

    with pytest.raises(SolverError, match="killed by signal 9"):
        run_liggghts(tmp_path / "in.liggghts", tmp_path, total_time=0.27, on_start=kill_soon)


@requires_liggghts
def test_wall_clock_limit(tmp_path):
    limited = scene("silo_small")
    with pytest.raises(SolverError, match="wall-clock limit of 3 s"):
        execute(limited, tmp_path, RunOptions(wall_time_limit=3.0))
    run = RunDirectory(tmp_path, limited)
    manifest = _manifest(run.path)
    assert manifest["status"] == "failed" and "wall-clock" in manifest["error"]
    assert manifest["wall_seconds"] < 20
    assert "Step" in (run.path / "logs" / "liggghts.screen").read_text()  # the part that ran is kept


def test_orifice_smaller_than_a_grain_never_starts(tmp_path):
    with pytest.raises(InputError, match="geometry.orifice_y"):
        execute(scene("silo_small", "geometry.orifice_y=3e-4"), tmp_path)
    assert not any(tmp_path.iterdir())


@requires_liggghts
def test_interrupt_during_discharge_stops_the_dump_reader_and_keeps_the_complete_snapshots(tmp_path):
    """Ctrl-C while LIGGGHTS writes the dump (and the engine reads it): the run stops at once,
    is recorded as failed, and the dump and VTK files of the snapshots written so far stay."""
    from orchestrator.io.dump import iter_dump

    silo = scene("silo_small", "outputs=['flow_rate', 'particles_vtk']", "numerics.output_interval=2e-3")
    run = RunDirectory(tmp_path, silo)
    dump = run.work / "dump.grains"

    def interrupt_after_three_snapshots(fraction: float, message: str) -> None:
        if dump.exists() and len(list((run.work / "vtk").glob("*.vtp"))) >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute(silo, tmp_path, RunOptions(progress=interrupt_after_three_snapshots))
    manifest = _manifest(run.path)
    assert manifest["status"] == "failed" and "interrupted" in manifest["error"]
    assert manifest["wall_seconds"] < 120
    written = [s.timestep for s in iter_dump(dump)]
    vtk = sorted(run.work.glob("vtk/grains_*.vtp"))
    assert len(written) >= 3 and len(vtk) >= 3
    # every VTK file is of a complete snapshot of the dump (none half-written: they are atomic)
    assert {int(p.stem.split("_")[1]) for p in vtk} <= set(written)
    assert not list(run.work.glob("vtk/.*"))


def _grainflow_run(tmp_path, name: str = "silo_small"):
    """``grainflow run`` of a workflows scene as a separate process (its own Python, as a user runs it)."""
    import os
    import subprocess
    import sys

    from orchestrator.paths import PROJECT_ROOT, SCENES

    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    command = [sys.executable, "-m", "orchestrator.cli.main", "run", str(SCENES / f"{name}.toml"), "--out", str(tmp_path)]
    stderr = open(tmp_path / "grainflow.stderr", "w")
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr, env=env, cwd=tmp_path)


def _state(pid: int):
    """The /proc state letter of ``pid`` and its parent, or None if it is gone."""
    from pathlib import Path

    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return fields[0], int(fields[1])


def _alive(pid: int) -> bool:
    state = _state(pid)
    return state is not None and state[0] not in ("Z", "X")  # a zombie has ended; only its reaping is left


def _liggghts_child(parent: int, timeout: float = 60.0) -> int:
    """The pid of the LIGGGHTS process ``parent`` started (setpriv and stdbuf exec into it)."""
    import time
    from pathlib import Path

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            state = _state(int(proc.name))
            try:
                comm = (proc / "comm").read_text().strip()
            except OSError:
                continue
            if state is not None and state[1] == parent and comm == "liggghts":
                return int(proc.name)
        time.sleep(0.1)
    raise AssertionError(f"no liggghts child of {parent} within {timeout:g} s")


def _wait_for_screen(path, text: str, timeout: float = 60.0) -> None:
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        time.sleep(0.1)
    raise AssertionError(f"{path} has no '{text}' after {timeout:g} s")


def _gone_within(pid: int, seconds: float) -> bool:
    import time

    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return not _alive(pid)


@requires_liggghts
def test_kill_9_of_grainflow_takes_a_silent_liggghts_with_it(tmp_path):
    """LIGGGHTS runs in its own session (so Ctrl-C reaches grainflow only). After a ``kill -9``
    of grainflow it died only at its next screen write (SIGPIPE), which a long quiet stretch of
    a deck (a settle, sparse thermo output) puts off for as long as it lasts: here the collision
    deck runs 10^9 steps with no output at all. The parent-death signal ends it at once."""
    import os
    import re
    import subprocess
    import sys

    from orchestrator.engines.liggghts.deck import build_deck
    from orchestrator.paths import PROJECT_ROOT

    text = build_deck(scene("collision_liggghts")).text
    text = re.sub(r"^fix\s+trajectory .*$", "", text, flags=re.M)
    text = re.sub(r"^thermo\s+\d+", "thermo 0", re.sub(r"^run\s+\d+", "run 1000000000", text, flags=re.M), flags=re.M)
    (tmp_path / "in.quiet").write_text(text)
    runner = ("import sys; from pathlib import Path; from orchestrator.engines.liggghts.runner import run_liggghts; "
              "run_liggghts(Path(sys.argv[1]), Path(sys.argv[2]), screen_path=Path(sys.argv[2]) / 'screen.txt')")
    grainflow = subprocess.Popen([sys.executable, "-c", runner, str(tmp_path / "in.quiet"), str(tmp_path)],
                                 env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}, stdout=subprocess.DEVNULL)
    try:
        liggghts = _liggghts_child(grainflow.pid)
        _wait_for_screen(tmp_path / "screen.txt", "Step")  # past the setup: computing, silent
        os.kill(grainflow.pid, signal.SIGKILL)
        grainflow.wait(timeout=10)
        # the kernel sends SIGKILL at the parent's death: well under a second; 2 s for a loaded machine
        assert _gone_within(liggghts, 2.0), f"liggghts {liggghts} outlived grainflow"
    finally:
        if grainflow.poll() is None:
            grainflow.kill()
        if _alive(liggghts):
            os.kill(liggghts, signal.SIGKILL)


@requires_liggghts
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_or_sighup_records_the_run_as_failed_and_stops_liggghts(tmp_path, stop):
    """A kill (SIGTERM) or a closed terminal (SIGHUP) mid-run: grainflow stops LIGGGHTS, records
    status 'failed' with the signal as the reason, keeps the screen, and exits with 128 + signal."""
    import os

    grainflow = _grainflow_run(tmp_path)
    try:
        liggghts = _liggghts_child(grainflow.pid)
        run = RunDirectory(tmp_path, scene("silo_small"))
        _wait_for_screen(run.path / "logs" / "liggghts.screen", "Step")
        os.kill(grainflow.pid, stop)
        assert grainflow.wait(timeout=30) == 128 + stop
        assert _gone_within(liggghts, 2.0)
    finally:
        if grainflow.poll() is None:
            grainflow.kill()
    manifest = _manifest(run.path)
    assert manifest["status"] == "failed"
    assert f"terminated by {signal.Signals(stop).name}" in manifest["error"] and manifest["end_time"]
    assert "Step" in (run.path / "logs" / "liggghts.screen").read_text()  # the part that ran is kept
    assert f"terminated by {signal.Signals(stop).name}" in (tmp_path / "grainflow.stderr").read_text()
    assert not (run.path / "metrics.json").exists()


@requires_liggghts
def test_sigterm_stops_a_study_not_only_its_current_run(tmp_path):
    """A SIGTERM used to fail the run in progress and let the study go on to the next one (a
    kill had to be repeated once per run). Now the study stops, with exit 128 + SIGTERM."""
    import os
    import subprocess
    import sys

    from orchestrator.paths import PROJECT_ROOT

    study = tmp_path / "two_silos.toml"
    study.write_text(f"""name = "two_silos"
scene = "{PROJECT_ROOT / 'workflows' / 'scenes' / 'silo_small.toml'}"
[sweep]
seed = [1, 2]
""")
    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    with open(tmp_path / "grainflow.stderr", "w") as stderr:
        grainflow = subprocess.Popen([sys.executable, "-m", "orchestrator.cli.main", "study", str(study),
                                      "--out", str(tmp_path)], stdout=subprocess.DEVNULL, stderr=stderr,
                                     env=env, cwd=tmp_path)
    try:
        first_run = RunDirectory(tmp_path, scene("silo_small", "seed=1"))
        _wait_for_screen(first_run.path / "logs" / "liggghts.screen", "Step")  # the solver, not a version probe
        first = _liggghts_child(grainflow.pid)
        os.kill(grainflow.pid, signal.SIGTERM)
        assert grainflow.wait(timeout=30) == 128 + signal.SIGTERM
        assert _gone_within(first, 2.0)
    finally:
        if grainflow.poll() is None:
            grainflow.kill()
    started = [p for p in tmp_path.iterdir() if p.name.startswith("silo_small-")]
    assert len(started) == 1  # the second run never started
    assert _manifest(started[0])["status"] == "failed"
