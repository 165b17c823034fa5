"""``grainflow run``: one scene, into its results folder."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from orchestrator.cli.output import JsonOption, ProgressBar, SetOption, emit_json, err, reported_errors, show_progress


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

    with reported_errors(as_json):
        scene = load_scene(scene_file, set_ or [])
        if show_progress() and not as_json:
            with ProgressBar(scene.name) as bar:
                result = execute(scene, out, RunOptions(np=np_, progress=bar), force=force)
        else:
            result = execute(scene, out, RunOptions(np=np_), force=force)
    if as_json:
        emit_json(result.to_dict())
        return
    err.print(f"[green]{result.status}[/]{' (cached)' if result.cached else ''}: {result.run_dir}")
    for key, value in sorted(result.metrics.items()):
        if isinstance(value, (int, float, str, bool)) or value is None:
            typer.echo(f"  {key:32s} {value}")
