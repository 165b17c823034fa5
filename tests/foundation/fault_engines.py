"""Engines for the fault tests, each wrapping the real semi-analytic engine: they mark in the run
folder that they started, and wait before running (or fail), so that a test can kill them or start
a second process against the same run folder."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from orchestrator.engines import get_engine
from orchestrator.errors import SolverError


class SlowEngine:
    """Writes ``started``, waits ``delay`` seconds, then runs the analytic engine."""

    name = "analytic"

    def __init__(self, delay: float) -> None:
        self.delay = delay

    def check(self, scene: Any) -> None:
        get_engine("analytic").check(scene)

    def run(self, scene: Any, run: Any, options: Any) -> dict[str, Any]:
        (Path(run.path) / "started").write_text("yes")
        time.sleep(self.delay)
        return get_engine("analytic").run(scene, run, options)


class SlowFailingEngine(SlowEngine):
    """As :class:`SlowEngine`, then fails as a solver does."""

    def run(self, scene: Any, run: Any, options: Any) -> dict[str, Any]:
        super().run(scene, run, options)
        raise SolverError("diverged at step 3 (test engine)")
