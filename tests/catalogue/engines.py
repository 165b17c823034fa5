"""Engines for the catalogue tests, each wrapping the real semi-analytic engine: one that reads the
catalogue while it runs, one that waits (to be killed), one that fails after writing a table."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from orchestrator.catalogue import find
from orchestrator.engines import get_engine


class _Analytic:
    name = "analytic"

    def check(self, scene: Any) -> None:
        get_engine("analytic").check(scene)


class ProbeEngine(_Analytic):
    """Runs the analytic engine and notes the catalogue's view of its own run while running."""

    def __init__(self) -> None:
        self.seen_while_running: list[dict[str, Any]] = []

    def run(self, scene: Any, run: Any, options: Any) -> dict[str, Any]:
        self.seen_while_running = list(find(run.path.parent, f"run = '{run.path.name}'").records())
        return get_engine("analytic").run(scene, run, options)


class WaitingEngine(_Analytic):
    """Writes ``started`` in the run folder, then sleeps: a long solver for a test to kill."""

    def run(self, scene: Any, run: Any, options: Any) -> dict[str, Any]:
        (Path(run.path) / "started").write_text("yes")
        time.sleep(600)
        raise AssertionError("a WaitingEngine run is meant to be killed")


class FailingEngine(_Analytic):
    """Writes part of its results and fails as a solver does."""

    def run(self, scene: Any, run: Any, options: Any) -> dict[str, Any]:
        from orchestrator.errors import SolverError

        get_engine("analytic").run(scene, run, options)
        raise SolverError("diverged at step 3 (test engine)")
