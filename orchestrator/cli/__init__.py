"""The ``grainflow`` command line.

Exit codes: 0 success, 1 a solver or environment failure, 2 bad input (nothing was run).
``--json`` prints exactly one JSON object on stdout; human messages go to stderr.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any, List, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from orchestrator.cli.theory import theory_app
from orchestrator.errors import GrainflowError

app = typer.Typer(
    name="grainflow",
    help=(
        "Dense granular flow with LIGGGHTS (DEM) and DOLFINx (µ(I) continuum).\n\n"
        "Write a scene (TOML), run it, read the results folder. Typical session:\n\n"
        "  grainflow check                       # what is installed\n\n"
        "  grainflow run workflows/scenes/couette_fenicsx.toml\n\n"
        "  grainflow run silo.toml --set geometry.orifice_x=0.003 --np 2\n\n"
        "  grainflow report results/*            # compare runs\n\n"
        "Exit codes: 0 ok, 1 solver/environment failure, 2 bad input."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[m]", "[fit]" are units and TOML tables, not markup
)
app.add_typer(theory_app, name="theory")

err = Console(stderr=True, soft_wrap=True)  # never re-wrap messages that scripts grep

SetOption = typer.Option(
    None,
    "--set",
    help="Override a scene field, e.g. --set material.friction=0.3 (repeatable; validated like the file).",
)
JsonOption = typer.Option(False, "--json", help="Print one JSON object on stdout (for scripts).")


def _emit_json(obj: Any) -> None:
    typer.echo(json.dumps(obj, indent=2, sort_keys=True, default=str, allow_nan=False))


def _fail(exc: GrainflowError, as_json: bool) -> None:
    if as_json:
        _emit_json({"status": "error", "error": str(exc), "exit_code": exc.exit_code})
    err.print(f"[bold red]error:[/] {exc}", markup=True, highlight=False)
    raise typer.Exit(exc.exit_code)


def show_progress() -> bool:
    """Progress bars on an interactive terminal only; CI logs stay quiet."""
    return sys.stderr.isatty() and not os.environ.get("CI")


class _Bar:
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

    def __enter__(self) -> "_Bar":
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()


@app.command()
def run(
    scene_file: Path = typer.Argument(..., help="Scene TOML file (see workflows/scenes/)."),
    out: Path = typer.Option(Path("results"), "--out", "-o", help="Results root folder."),
    np_: int = typer.Option(1, "--np", min=1, max=1024, help="MPI ranks for the solver."),
    set_: Optional[List[str]] = SetOption,
    force: bool = typer.Option(False, "--force", help="Run again even if a complete run exists."),
    as_json: bool = JsonOption,
) -> None:
    """Run one scene; results go to OUT/<name>-<hash>/ (same scene → same folder, reused)."""
    from orchestrator.engines import RunOptions
    from orchestrator.execute import execute
    from orchestrator.scene import load_scene

    try:
        scene = load_scene(scene_file, set_ or [])
        if show_progress() and not as_json:
            with _Bar(scene.name) as bar:
                result = execute(scene, out, RunOptions(np=np_, progress=bar), force=force)
        else:
            result = execute(scene, out, RunOptions(np=np_), force=force)
    except GrainflowError as exc:
        _fail(exc, as_json)
        return
    if as_json:
        _emit_json(result.to_dict())
        return
    err.print(f"[green]{result.status}[/]{' (cached)' if result.cached else ''}: {result.run_dir}")
    for key, value in sorted(result.metrics.items()):
        if isinstance(value, (int, float, str, bool)) or value is None:
            typer.echo(f"  {key:32s} {value}")


@app.command()
def validate(
    scene_file: Path = typer.Argument(..., help="Scene TOML file."),
    set_: Optional[List[str]] = SetOption,
    as_json: bool = JsonOption,
) -> None:
    """Check a scene without running it; print its run folder name and derived quantities
    (Λ, ε, α or β for channels; t_c, e_n, k_n, γ_n and dt/t_c for DEM contacts)."""
    from orchestrator.engines import get_engine
    from orchestrator.scene import load_scene, run_directory_name
    from orchestrator.scene.derived import derived_summary

    try:
        scene = load_scene(scene_file, set_ or [])
        get_engine(scene.engine).check(scene)
        derived = derived_summary(scene)
    except GrainflowError as exc:
        _fail(exc, as_json)
        return
    report = {"status": "ok", "run_dir_name": run_directory_name(scene), "derived": derived}
    if as_json:
        _emit_json(report)
        return
    typer.echo(f"valid: {scene_file} → results/{report['run_dir_name']}/")
    for key, value in _flatten(derived).items():
        typer.echo(f"  {key:40s} {value:.6g}" if isinstance(value, float) else f"  {key:40s} {value}")


def _flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


@app.command()
def deck(
    scene_file: Path = typer.Argument(..., help="Scene TOML file with engine = 'liggghts'."),
    out: Path = typer.Option(Path("deck"), "--out", "-o", help="Folder for the deck and meshes."),
    set_: Optional[List[str]] = SetOption,
    as_json: bool = JsonOption,
) -> None:
    """Write the LIGGGHTS input deck and STL meshes of a scene without running it."""
    from orchestrator.engines import get_engine
    from orchestrator.errors import InputError
    from orchestrator.scene import load_scene

    try:
        scene = load_scene(scene_file, set_ or [])
        engine = get_engine(scene.engine)
        if not hasattr(engine, "write_inputs"):
            raise InputError(f"engine = '{scene.engine}': has no input deck; use engine = 'liggghts'")
        engine.check(scene)
        files = engine.write_inputs(scene, out)
    except GrainflowError as exc:
        _fail(exc, as_json)
        return
    if as_json:
        _emit_json({"status": "ok", "files": [str(f) for f in files]})
    else:
        for f in files:
            typer.echo(str(f))


@app.command()
def study(
    study_file: Path = typer.Argument(..., help="Study TOML file (see workflows/studies/)."),
    out: Path = typer.Option(Path("results"), "--out", "-o", help="Results root folder."),
    as_json: bool = JsonOption,
) -> None:
    """Run a parameter sweep of one scene (every run validated first); completed runs are reused.

    The study folder OUT/studies/<name>-<hash>/ holds study.json, table.csv and, when the study
    names a [fit], the fitted law with its uncertainties and a figure. Exit 1 if any run failed.
    """
    from orchestrator.study import load_study, run_study

    try:
        definition, scenes = load_study(study_file)
        if show_progress() and not as_json:
            with _Bar(definition.name) as bar:
                result = run_study(
                    definition, scenes, out,
                    progress=lambda done, total, row: bar(done / total, f"{done}/{total} runs"),
                )
        else:
            result = run_study(definition, scenes, out)
    except GrainflowError as exc:
        _fail(exc, as_json)
        return
    if as_json:
        _emit_json(result.to_dict())
    else:
        typer.echo(result.table().to_string(index=False))
        if result.fit:
            typer.echo(json.dumps({k: v for k, v in result.fit.items() if k != "covariance"}, indent=2))
        err.print(f"study folder: {result.path}")
    if result.failed:
        err.print(f"[red]{len(result.failed)} run(s) failed[/]; see study.json")
        raise typer.Exit(1)


@app.command()
def report(
    run_dirs: List[Path] = typer.Argument(..., help="Run directories (results/<name>-<hash>)."),
    out: Path = typer.Option(Path("report"), "--out", "-o", help="Folder for index.html."),
    as_json: bool = JsonOption,
) -> None:
    """Compare runs in an HTML page: metrics table, overlaid profiles against theory, figures."""
    from orchestrator.report import build_report

    try:
        page = build_report(list(run_dirs), out)
    except GrainflowError as exc:
        _fail(exc, as_json)
        return
    if as_json:
        _emit_json({"status": "ok", "report": str(page)})
    else:
        typer.echo(str(page))


@app.command()
def check(as_json: bool = JsonOption) -> None:
    """Report what is installed (LIGGGHTS, MPI, DOLFINx, PETSc, numba); exit 1 if something is missing."""
    from orchestrator.environment import DEBIAN_PACKAGES, detect

    env = detect()
    if as_json:
        _emit_json(env.to_dict())
    else:
        typer.echo(f"grainflow {env.grainflow} on Python {env.python} ({env.platform})")
        for c in env.components:
            mark = "ok     " if c.found else "MISSING"
            where = f"  {c.location}" if c.location else ""
            typer.echo(f"  {mark} {c.name:10s} {c.version or '':10s}{where}")
            if not c.found and c.hint:
                typer.echo(f"          hint: {c.hint}")
    if not env.ok:
        err.print(f"install what is missing with: make demo (Debian packages: {DEBIAN_PACKAGES})")
        raise typer.Exit(1)


def main() -> None:  # console-script entry point
    app()
