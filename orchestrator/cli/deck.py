"""``grainflow deck``: the LIGGGHTS input deck of a scene, written without running it."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from orchestrator.cli.output import JsonOption, SetOption, emit_json, reported_errors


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

    with reported_errors(as_json):
        scene = load_scene(scene_file, set_ or [])
        engine = get_engine(scene.engine)
        if not hasattr(engine, "write_inputs"):
            raise InputError(f"engine = '{scene.engine}': has no input deck; use engine = 'liggghts'")
        engine.check(scene)
        files = engine.write_inputs(scene, out)
    if as_json:
        emit_json({"status": "ok", "files": [str(f) for f in files]})
    else:
        for f in files:
            typer.echo(str(f))
