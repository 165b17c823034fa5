"""Faults of DOLFINx runs: the wall-time limit of a serial solve, non-finite metrics."""

from __future__ import annotations

import json

import pytest

from orchestrator.errors import SolverError
from orchestrator.execute import execute
from orchestrator.scene import load_scene

from .conftest import SCENES

#: [s] the budget; the full run below (1000 implicit steps) takes about 20 s here, so the limit
#: must cut it, and JIT compilation (counted in the budget) leaves steps to complete when cached
LIMIT = 4.0


def test_serial_wall_time_limit_stops_the_time_loop_and_says_what_was_done(tmp_path) -> None:
    scene = load_scene(SCENES / "channel_newtonian_fenicsx.toml",
                       ["numerics.duration=2000", f"numerics.wall_time_limit={LIMIT}"])
    with pytest.raises(SolverError, match=r"wall_time_limit = 4 s reached after [\d.]+ s; completed: \d+ of 1000 time steps") as caught:
        execute(scene, tmp_path)
    elapsed = float(str(caught.value).split("reached after ")[1].split(" s;")[0])
    assert elapsed >= LIMIT  # the check stops at the first step boundary past the limit
    done = int(str(caught.value).split("completed: ")[1].split(" of")[0])
    assert done < 1000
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
