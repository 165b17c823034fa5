"""``grainflow study``: a parameter sweep of one scene, with its table and optional fit."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from orchestrator.cli.output import JsonOption, ProgressBar, emit_json, err, reported_errors, show_progress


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

    with reported_errors(as_json):
        definition, scenes = load_study(study_file)
        if show_progress() and not as_json:
            with ProgressBar(definition.name) as bar:
                result = run_study(
                    definition, scenes, out,
                    progress=lambda done, total, row: bar(done / total, f"{done}/{total} runs"),
                )
        else:
            result = run_study(definition, scenes, out)
    if as_json:
        emit_json(result.to_dict())
    else:
        typer.echo(result.table().to_string(index=False))
        if result.fit:
            typer.echo(json.dumps({k: v for k, v in result.fit.items() if k != "covariance"}, indent=2))
        err.print(f"study folder: {result.path}")
    if result.failed:
        err.print(f"[red]{len(result.failed)} run(s) failed[/]; see study.json")
        raise typer.Exit(1)
