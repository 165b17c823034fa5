"""What every engine provides; the registry lives in :mod:`orchestrator.engines`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Optional, Protocol

from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import Scene

#: progress(fraction in [0, 1], short status text such as "t = 0.12 s, 3400 steps/s, ETA 40 s")
ProgressCallback = Callable[[float, str], None]


def no_progress(fraction: float, message: str) -> None:
    """Progress sink that ignores everything (tests, scripts)."""


@dataclass(frozen=True)
class RunOptions:
    """How to run, as opposed to what to simulate (not part of the scene hash)."""

    np: int = 1
    progress: ProgressCallback = no_progress
    wall_time_limit: Optional[float] = None  # s; overrides numerics.wall_time_limit
    resume: bool = False  # the run was interrupted: continue from its last checkpoint if it has one


class Engine(Protocol):
    """An engine turns a validated scene into files of a run directory and a metrics dict."""

    name: ClassVar[str]

    def check(self, scene: Scene) -> None:
        """Raise InputError / MissingDependencyError before anything runs."""

    def run(self, scene: Scene, run: RunDirectory, options: RunOptions) -> dict[str, Any]:
        """Simulate, write outputs into ``run`` and return the metrics (JSON-serialisable).

        On failure raise :class:`orchestrator.errors.SolverError`; files already written stay.
        """
