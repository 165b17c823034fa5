"""``grainflow report``: one self-contained HTML comparison of runs (never runs a solver)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from orchestrator.cli.output import JsonOption, emit_json, reported_errors


def report(
    paths: Optional[List[Path]] = typer.Argument(
        None, help="Run folders (results/<name>-<hash>) and study folders (results/studies/<name>-<hash>)."),
    out: Path = typer.Option(Path("report"), "--out", "-o",
                             help="Folder for index.html (an earlier report there is replaced)."),
    where: Optional[str] = typer.Option(
        None, "--where",
        help="Also report the runs of the catalogue matching this filter, e.g. \"engine = 'analytic'\"."),
    root: Path = typer.Option(Path("results"), "--root", help="Results root the --where filter queries."),
    title: str = typer.Option("grainflow report", "--title", help="Title of the page."),
    as_json: bool = JsonOption,
) -> None:
    """Compare runs in one HTML page: differing parameters, key metrics with units, the thesis's
    comparisons, fit quality, every run's figures (all embedded: the file works alone)."""
    from orchestrator.catalogue import CATALOGUE_FILE
    from orchestrator.report import build_report

    # `results/*` also names the root's catalogue (and its -wal/-shm files while it is open)
    paths = [path for path in paths or [] if not path.name.startswith(CATALOGUE_FILE)]
    with reported_errors(as_json):
        page = build_report(paths, out, root=root, where=where, title=title)
    if as_json:
        emit_json({"status": "ok", "report": str(page)})
    else:
        typer.echo(str(page))
