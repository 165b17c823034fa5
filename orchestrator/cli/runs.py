"""``grainflow runs``: list, show and query the results catalogue; rebuild it from the run folders.

``--json`` prints exactly one JSON value on stdout; errors go to stderr with exit code 2 for a bad
filter, field or run name (see docs/catalogue.md for the filter language).
"""

from __future__ import annotations

import difflib
import json
import platform
from pathlib import Path
from typing import TYPE_CHECKING, Any, List, Optional

import typer

from orchestrator.cli.output import emit_json, err, reported_errors, show_progress
from orchestrator.errors import InputError

if TYPE_CHECKING:  # the catalogue is imported by the commands: `grainflow --help` need not load it
    from orchestrator.catalogue import RunTable

runs_app = typer.Typer(
    help="The results catalogue: every run under a results root, with filters on any scene field "
         "or metric (e.g. --where \"engine = 'liggghts' and material.friction > 0.3\").",
    no_args_is_help=True,
    rich_markup_mode=None,
)

RootArgument = typer.Argument(Path("results"), help="Results root folder (holds the run folders).")
JsonOption = typer.Option(False, "--json", help="Print one JSON value on stdout (for scripts).")


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    text = str(value)
    first = text.splitlines()[0] if text else ""
    return first if len(first) <= 60 else first[:57] + "..."


def _print_runs(table: "RunTable", as_json: bool) -> None:
    """One JSON array of objects, or a table to read with the run count on stderr."""
    records = list(table.records())
    if as_json:
        # one run a line: valid JSON that reads well, and written by json's C encoder (with indent=
        # json falls back to its Python encoder, ten times slower on 10 000 runs)
        lines = ",\n".join(json.dumps(r, sort_keys=True, default=str, allow_nan=False) for r in records)
        typer.echo(f"[\n{lines}\n]" if records else "[]")
        return
    # plain aligned columns: rich's Table takes seconds to lay out thousands of rows
    cells = [table.labels] + [[_cell(record[label]) for label in table.labels] for record in records]
    widths = [max(len(row[i]) for row in cells) for i in range(len(table.labels))]
    lines = ["  ".join(text.ljust(width) for text, width in zip(row, widths)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * width for width in widths))
    typer.echo("\n".join(lines))
    typer.echo(f"{len(records)} run(s)", err=True)


def _split(columns: Optional[str]) -> Optional[list[str]]:
    return [name.strip() for name in columns.split(",") if name.strip()] if columns else None


@runs_app.command("list")
def list_runs(root: Path = RootArgument, as_json: bool = JsonOption) -> None:
    """List every run under ROOT: engine, status (ok, failed, running, interrupted), start, wall time."""
    from orchestrator.catalogue import find
    from orchestrator.catalogue.table import SUMMARY_FIELDS

    with reported_errors(as_json):
        table = find(root, fields=SUMMARY_FIELDS)
    _print_runs(table, as_json)


@runs_app.command()
def query(
    root: Path = RootArgument,
    where: Optional[str] = typer.Option(
        None, "--where", "-w",
        help="Filter, e.g. \"engine = 'fenicsx' and (l2_error < 1e-3 or numerics.cells >= 128)\". "
             "Operators: = != < <= > >= like in, is [not] null, and or not, parentheses.",
    ),
    columns: Optional[str] = typer.Option(
        None, "--columns", "-c", help="Comma-separated fields to show (default: a summary and the filtered fields; "
                                      "with --json/--csv/--parquet every field any selected run has).",
    ),
    as_json: bool = JsonOption,
    csv_file: Optional[Path] = typer.Option(None, "--csv", help="Also write the selected runs to this CSV file."),
    parquet_file: Optional[Path] = typer.Option(
        None, "--parquet", help="Also write them to this Parquet file (needs pyarrow: grainflow[parquet])."
    ),
) -> None:
    """Select runs under ROOT with a filter on any scene field, metric or run fact."""
    from orchestrator.catalogue import find, write_csv, write_parquet
    from orchestrator.catalogue.query import compile_where

    fields = _split(columns)
    with reported_errors(as_json):
        if fields is None and not (as_json or csv_file or parquet_file):
            used = compile_where(where, _AnyField()).fields if where else []
            fields = list(dict.fromkeys(["run", "engine", "status", *used]))
        table = find(root, where, fields, drop_empty=fields is None)
        if csv_file:
            write_csv(table, csv_file)
        if parquet_file:
            write_parquet(table, parquet_file)
    _print_runs(table, as_json)


class _AnyField(dict):
    """A field table that knows every name: to read which fields a filter uses before opening
    the catalogue (names are checked against the real table afterwards)."""

    def __missing__(self, name: str) -> str:
        return "x"


@runs_app.command()
def show(
    run: str = typer.Argument(..., help="Run folder, its name (couette_analytic-6e9c811a5c2c) or a unique "
                                        "prefix of its name or hash."),
    root: Path = typer.Option(Path("results"), "--root", "-r", help="Results root to look RUN up in."),
    as_json: bool = JsonOption,
) -> None:
    """Every field of one run, read from its folder: run facts, scene, metrics, versions."""
    from orchestrator.catalogue.row import read_row
    from orchestrator.catalogue.table import default_fields
    from orchestrator.io.rundir import classify_status

    with reported_errors(as_json):
        folder = _find_run(run, root)
    row = read_row(folder)
    manifest_facts = {"status": row.pop("recorded_status", None), "host": row.get("host"), "pid": row.get("pid")}
    record = {"run": row.pop("run"), "folder": str(folder), "status": classify_status(manifest_facts, platform.node())}
    record.update((name, row[name]) for name in default_fields(list(row)) if name in row)
    if as_json:
        emit_json(record)
        return
    width = max(map(len, record))
    for key, value in record.items():
        if value is not None:
            typer.echo(f"{key:{width}s}  {value}")


def _find_run(run: str, root: Path) -> Path:
    """The run folder that ``run`` names: a path, a folder name under ``root``, or a unique prefix."""
    from orchestrator.catalogue.index import run_folders
    from orchestrator.catalogue.row import is_run_folder

    as_path = Path(run)
    for candidate in (as_path, root / run):
        if candidate.is_dir() and is_run_folder(candidate):
            return candidate
    if not root.is_dir():
        raise InputError(f"run {run!r}: not a run folder, and results root {root} does not exist")
    folders = run_folders(root)
    matches = [f for f in folders if f.name.startswith(run) or f.name.rpartition("-")[2].startswith(run)]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise InputError(f"run {run!r} is ambiguous under {root}: {', '.join(f.name for f in matches[:10])}")
    close = difflib.get_close_matches(run, [f.name for f in folders], n=5, cutoff=0.5)
    hint = f"; close matches: {', '.join(close)}" if close else ""
    raise InputError(f"run {run!r}: no such run under {root}{hint}")


@runs_app.command()
def reindex(
    root: Path = RootArgument,
    full: bool = typer.Option(False, "--full", help="Re-read every folder, not only those changed since."),
    as_json: bool = JsonOption,
) -> None:
    """Rebuild ROOT/catalogue.sqlite from the run folders (they are the truth); drop runs whose folder is gone."""
    from rich.progress import track

    from orchestrator.catalogue import catalogue_path, reindex as rebuild

    def progress(folders: List[Path]) -> Any:
        return track(folders, description="indexing", console=err, transient=True)

    with reported_errors(as_json):
        if not root.is_dir():
            raise InputError(f"results root {root}: not a folder")
        summary = rebuild(root, full=full, progress=progress if show_progress() and not as_json else None)
    facts = {"recorded": summary.recorded, "unchanged": summary.unchanged, "removed": summary.removed}
    if as_json:
        emit_json({"status": "ok", "catalogue": str(catalogue_path(root)), **facts})
    else:
        typer.echo(f"{catalogue_path(root)}: {summary.recorded} run(s) recorded, "
                   f"{summary.unchanged} unchanged, {summary.removed} removed")
