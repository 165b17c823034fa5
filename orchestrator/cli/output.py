"""What every ``grainflow`` command prints: one JSON object, or messages on stderr, and exit codes.

Exit codes: 0 success, 1 a solver or environment failure, 2 bad input (nothing was run).
:func:`reported_errors` is the single place that turns an exception into a message and a code.
"""

from __future__ import annotations

import errno
import json
import os
import sys
from contextlib import contextmanager
from typing import Any, Iterator

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from orchestrator.errors import GrainflowError

err = Console(stderr=True, soft_wrap=True)  # never re-wrap messages that scripts grep

#: OSError numbers that mean "the path the user gave cannot be used" (exit 2), not a failure
BAD_PATH_ERRNOS = frozenset({errno.EEXIST, errno.ENOTDIR, errno.EISDIR, errno.ENOENT, errno.EACCES,
                             errno.EPERM, errno.EROFS, errno.ENAMETOOLONG})

SetOption = typer.Option(
    None,
    "--set",
    help="Override a scene field, e.g. --set material.friction=0.3 (repeatable; validated like the "
         "file; lists as TOML: --set 'outputs=[\"profile\"]', see docs/scenes.md).",
)
JsonOption = typer.Option(False, "--json", help="Print one JSON object on stdout (for scripts).")


def emit_json(obj: Any) -> None:
    """One JSON object on stdout (no NaN: scripts parse it with strict parsers)."""
    typer.echo(json.dumps(obj, indent=2, sort_keys=True, default=str, allow_nan=False))


def fail(message: str, exit_code: int, as_json: bool) -> None:
    """Print ``message`` (stderr, and as a JSON error object with ``--json``), exit ``exit_code``."""
    if as_json:
        emit_json({"status": "error", "error": message, "exit_code": exit_code})
    err.print(f"[bold red]error:[/] {message}", markup=True, highlight=False)
    raise typer.Exit(exit_code)


def os_error_message(exc: OSError) -> tuple[str, int]:
    """(message naming the path, exit code) of an OSError: 2 for an unusable path, else 1."""
    where = f": {exc.filename}" if exc.filename else ""
    also = f" -> {exc.filename2}" if getattr(exc, "filename2", None) else ""
    text = exc.strerror or str(exc)
    return f"{text}{where}{also}", 2 if exc.errno in BAD_PATH_ERRNOS else 1


@contextmanager
def reported_errors(as_json: bool) -> Iterator[None]:
    """Turn grainflow's errors and path errors raised inside the block into message + exit code."""
    try:
        yield
    except GrainflowError as exc:
        fail(str(exc), exc.exit_code, as_json)
    except OSError as exc:
        fail(*os_error_message(exc), as_json)


def show_progress() -> bool:
    """Progress bars on an interactive terminal only; CI logs stay quiet."""
    return sys.stderr.isatty() and not os.environ.get("CI")


class ProgressBar:
    """A rich progress bar fed by an engine's progress callback."""

    def __init__(self, label: str) -> None:
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.percentage:>5.1f}%"),
            TimeElapsedColumn(),
            TextColumn("{task.fields[status]}"),
            console=err,
            transient=True,
        )
        self.task = self.progress.add_task(label, total=1.0, status="")

    def __call__(self, fraction: float, message: str) -> None:
        self.progress.update(self.task, completed=min(max(fraction, 0.0), 1.0), status=message)

    def __enter__(self) -> "ProgressBar":
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()
