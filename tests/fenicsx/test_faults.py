"""Faults of DOLFINx runs: the wall-time limit of a serial solve, non-finite metrics, a JIT
compile lock left by a killed compile."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.engines.fenicsx.jitcache import STALE_LOCK_AGE
from orchestrator.errors import SolverError
from orchestrator.execute import execute
from orchestrator.scene import load_scene

from .conftest import SCENES

REPO = Path(__file__).resolve().parents[2]

#: [s] the budget; the full run below (5000 implicit steps) takes 20 to 60 s here depending on the
#: load, so the limit must cut it, and JIT compilation (counted in the budget) leaves steps to
#: complete when cached
LIMIT = 4.0
STEPS = 5000


def test_serial_wall_time_limit_stops_the_time_loop_and_says_what_was_done(tmp_path) -> None:
    scene = load_scene(SCENES / "channel_newtonian_fenicsx.toml",
                       [f"numerics.duration={2.0 * STEPS}", f"numerics.wall_time_limit={LIMIT}"])
    with pytest.raises(SolverError, match=rf"wall_time_limit = 4 s reached after [\d.]+ s; completed: \d+ of {STEPS} time steps") as caught:
        execute(scene, tmp_path)
    elapsed = float(str(caught.value).split("reached after ")[1].split(" s;")[0])
    assert elapsed >= LIMIT  # the check stops at the first step boundary past the limit
    done = int(str(caught.value).split("completed: ")[1].split(" of")[0])
    assert done < STEPS
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "wall_time_limit" in manifest["error"]


def test_serial_wall_time_limit_stops_the_continuation(tmp_path) -> None:
    # a limit shorter than anything: stopped before the first level, nothing converged
    scene = load_scene(SCENES / "couette_fenicsx.toml", ["numerics.wall_time_limit=0.001"])
    with pytest.raises(SolverError, match=r"completed: 0 continuation level\(s\), regularisation reached none"):
        execute(scene, tmp_path)


def test_a_nan_metric_is_written_as_null_and_named(tmp_path) -> None:
    # P0 = 1e-3 Pa: ε = φρs g d/P0 ≈ 7e3, the semi-analytic reference overflows to NaN, so l2_error is NaN
    scene = load_scene(SCENES / "couette_fenicsx.toml", ["geometry.pressure=1e-3"])
    result = execute(scene, tmp_path)
    assert result.status == "ok"
    assert result.metrics["l2_error"] is None and "l2_error" in result.metrics["non_finite_metrics"]
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    metrics = json.loads((folder / "metrics.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert metrics["l2_error"] is None and metrics["non_finite_metrics"] == result.metrics["non_finite_metrics"]
    assert json.loads((folder / "manifest.json").read_text())["status"] == "ok"
    json.dumps(result.to_dict(), allow_nan=False)  # --json output is strict JSON too


def _grainflow_run(scene: str, out: Path, cache_home: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1", "PYTHONPATH": str(REPO), "XDG_CACHE_HOME": str(cache_home)}
    return subprocess.run([sys.executable, "-m", "orchestrator.cli.main", "run", scene, "--out", str(out),
                           "--force", "--json"], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


def _kill_during_compile(ready: Path) -> Path:
    """The state a kill during the compile of a form leaves: its 0-byte ``.c`` lock, no ready file,
    no library."""
    module = ready.name.removesuffix(".c.cached")
    for built in ready.parent.glob(f"{module}.*"):
        built.unlink()
    lock = ready.parent / f"{module}.c"
    lock.write_bytes(b"")
    return lock


def test_a_stale_jit_lock_of_a_real_form_is_removed_and_explained(tmp_path) -> None:
    scene = str(SCENES / "couette_fenicsx.toml")
    cache_home = tmp_path / "xdg-cache"  # a cache of its own: the forms are compiled here, cold
    first = _grainflow_run(scene, tmp_path / "results", cache_home)
    assert first.returncode == 0, first.stderr[-2000:]
    forms = sorted((cache_home / "fenics").glob("libffcx_forms_*.c.cached"))
    assert forms, "the solve compiled no form into the cache"

    # every form of the solve as a kill during its compile leaves it (which form a run compiles
    # first is DOLFINx's business). A lock younger than STALE_LOCK_AGE may be a compile in progress:
    # left alone, FFCx waits its timeout (10 s), then grainflow names the lock, removes it, says so
    locks = [_kill_during_compile(ready) for ready in forms]
    young = _grainflow_run(scene, tmp_path / "results", cache_home)
    assert young.returncode == 1
    error = json.loads(young.stdout)["error"]
    assert "JIT compilation timed out after 10 s waiting for libffcx_forms_" in error
    assert "removed it: run again" in error
    (waited_on,) = [lock for lock in locks if lock.name in error]
    assert not waited_on.exists()
    (folder,) = [p for p in (tmp_path / "results").iterdir() if p.is_dir()]
    assert json.loads((folder / "manifest.json").read_text())["status"] == "failed"

    # locks older than STALE_LOCK_AGE are removed before compiling: the run just works
    old = time.time() - STALE_LOCK_AGE - 60.0
    for lock in locks:
        lock.write_bytes(b"")
        os.utime(lock, (old, old))
    recovered = _grainflow_run(scene, tmp_path / "results", cache_home)
    assert recovered.returncode == 0, recovered.stderr[-2000:]
    assert f"removed {len(locks)} stale DOLFINx JIT lock(s) left by a killed compile" in recovered.stderr
    assert all(lock.name in recovered.stderr for lock in locks)
    assert json.loads(recovered.stdout)["status"] == "ok"
    assert not [lock for lock in locks if lock.exists() and not (lock.parent / (lock.name + ".cached")).exists()]


def _study(tmp_path: Path, scene: str, overrides: list[str], retries: int) -> tuple:
    from orchestrator.study import load_study

    path = tmp_path / "study.toml"
    path.write_text(f'name = "retries"\nscene = "{SCENES / scene}"\nset = {json.dumps(overrides)}\n'
                    f'retries = {retries}\n')
    return load_study(path)


def test_a_study_retries_a_timed_out_run_but_not_a_solver_error(tmp_path) -> None:
    from orchestrator.study import run_study

    # transient: a wall-clock limit (on a loaded machine another attempt may fit); retried
    study, scenes = _study(tmp_path, "couette_fenicsx.toml", ["numerics.wall_time_limit=0.001"], retries=2)
    (row,) = run_study(study, scenes, tmp_path / "results").rows
    assert row["status"] == "failed" and row["failure"] == "transient" and row["attempts"] == 3
    assert "wall_time_limit" in row["error"]

    # deterministic: ρU²/P0 = 24 switched on at once, the first step's line search fails, every time
    study, scenes = _study(tmp_path, "channel_fenicsx.toml",
                           ["geometry.inflow_velocity=4.0", "numerics.duration=0.4"], retries=2)
    (row,) = run_study(study, scenes, tmp_path / "results").rows
    assert row["status"] == "failed" and row["failure"] == "deterministic" and row["attempts"] == 1
    assert "time step 1/" in row["error"]
