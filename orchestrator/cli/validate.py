"""``grainflow validate``: check a scene without running it; print what it derives, with units."""

from __future__ import annotations

from pathlib import Path
from typing import Any, List, Optional

import typer

from orchestrator.cli.output import JsonOption, SetOption, emit_json, reported_errors

#: unit of each derived quantity (orchestrator.scene.derived.derived_summary), by its last key;
#: "1" marks a dimensionless number
DERIVED_UNITS = {
    "lambda": "1", "eps": "1", "alpha": "1", "beta": "1", "phi": "1",
    "grain_mass": "kg", "reduced_mass": "kg", "contact_time": "s", "restitution": "1",
    "kn": "N/m", "kt": "N/m", "gamma_n": "1/s", "gamma_t": "1/s", "time_step": "s",
    "characteristic_velocity": "m/s", "dt_over_tc": "1",
}


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'a': {'b': 1}} → {'a.b': 1}."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def unit_of(key: str) -> str:
    """Unit of a flattened derived key ('grain_grain.kn' → 'N/m'); '' when unknown."""
    return DERIVED_UNITS.get(key.rsplit(".", 1)[-1], "")


def validate(
    scene_file: Path = typer.Argument(..., help="Scene TOML file."),
    set_: Optional[List[str]] = SetOption,
    as_json: bool = JsonOption,
) -> None:
    """Check a scene without running it; print its run folder name and derived quantities
    with their units (Λ, ε, α or β for channels; t_c [s], e_n, k_n [N/m], γ_n [1/s] and dt/t_c for
    DEM contacts)."""
    from orchestrator.engines import get_engine
    from orchestrator.scene import load_scene, run_directory_name
    from orchestrator.scene.derived import derived_summary

    with reported_errors(as_json):
        scene = load_scene(scene_file, set_ or [])
        get_engine(scene.engine).check(scene)
        derived = derived_summary(scene)
    flat = flatten(derived)
    units = {key: unit_of(key) for key in flat}
    report = {"status": "ok", "run_dir_name": run_directory_name(scene), "derived": derived,
              "units": units}
    if as_json:
        emit_json(report)
        return
    typer.echo(f"valid: {scene_file} → results/{report['run_dir_name']}/")
    for key, value in flat.items():
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        unit = {"": "", "1": "(dimensionless)"}.get(units[key], f"[{units[key]}]")
        typer.echo(f"  {key:40s} {shown:>14s} {unit}".rstrip())
