"""``grainflow report``: an HTML comparison of run directories (never runs a solver)."""

from __future__ import annotations

from pathlib import Path
from typing import List

import typer

from orchestrator.cli.output import JsonOption, emit_json, reported_errors


def report(
    run_dirs: List[Path] = typer.Argument(..., help="Run directories (results/<name>-<hash>)."),
    out: Path = typer.Option(Path("report"), "--out", "-o", help="Folder for index.html."),
    as_json: bool = JsonOption,
) -> None:
    """Compare runs in an HTML page: metrics table, overlaid profiles against theory, figures."""
    from orchestrator.catalogue import CATALOGUE_FILE
    from orchestrator.report import build_report

    # `results/*` also names the root's catalogue (and its -wal/-shm files while it is open)
    run_dirs = [path for path in run_dirs if not path.name.startswith(CATALOGUE_FILE)]
    with reported_errors(as_json):
        page = build_report(run_dirs, out)
    if as_json:
        emit_json({"status": "ok", "report": str(page)})
    else:
        typer.echo(str(page))
