"""Error types shared by every layer; the CLI maps them to exit codes.

``InputError`` (exit 2) is raised before any solver starts, for a value a user can fix.
``SolverError`` (exit 1) is raised when a real solver fails; it carries the log tail.
"""

from __future__ import annotations


class GrainflowError(Exception):
    """Base class of grainflow's own errors."""

    exit_code = 1


class InputError(GrainflowError, ValueError):
    """Bad user input: names the field, the value and the allowed range."""

    exit_code = 2


class SolverError(GrainflowError):
    """A solver ran and failed (error message, lost atoms, divergence, NaN)."""

    exit_code = 1

    def __init__(self, message: str, log_tail: str = "") -> None:
        self.log_tail = log_tail
        full = message if not log_tail else f"{message}\n--- log tail ---\n{log_tail}"
        super().__init__(full)


class MissingDependencyError(GrainflowError):
    """A solver or library needed by the scene is not installed."""

    exit_code = 1
