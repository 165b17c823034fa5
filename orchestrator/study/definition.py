"""Study definitions: one base scene and the parameters to vary, read from TOML.

Example (``workflows/studies/orifice_sweep.toml``)::

    name = "orifice_sweep"
    scene = "../scenes/silo_small.toml"      # relative to this file
    set = ["numerics.duration=0.3"]          # applied to every run

    [sweep]                                  # dotted scene field → values
    mode = "zip"                             # "grid": Cartesian product; "zip": element-wise
    "geometry.orifice_x" = [0.003, 0.004, 0.005]
    "geometry.orifice_y" = [0.003, 0.004, 0.005]

    [executor]
    kind = "local"                           # "local" process pool or "dask" (cluster)
    workers = 2
    np = 1                                   # MPI ranks per run

    [fit]                                    # optional: a law fitted to the study's metrics
    law = "beverloo"
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from orchestrator.errors import InputError
from orchestrator.scene import Scene, apply_overrides, scene_from_dict
from orchestrator.scene.loading import read_toml, set_dotted
from orchestrator.scene.model import Text, bounded_integer


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Executor(_Strict):
    """Where the runs of a study execute."""

    kind: Literal["local", "dask"] = "local"
    workers: bounded_integer(1, 4096) = 1
    np: bounded_integer(1, 1024) = 1
    address: Optional[Text] = Field(
        None, description="dask scheduler address (tcp://host:8786); default: a local cluster"
    )


class Fit(_Strict):
    """A theory law fitted across the study's runs (see orchestrator.study.fits)."""

    law: Literal["beverloo", "janssen", "linear_q_phi"]


class Sweep(_Strict):
    model_config = ConfigDict(extra="allow", frozen=True)
    mode: Literal["grid", "zip"] = "grid"

    @model_validator(mode="after")
    def _values_are_lists_of_values(self) -> "Sweep":
        for key, values in (self.model_extra or {}).items():
            if isinstance(values, dict):
                raise ValueError(
                    f"sweep.{key}: a table, not a list of values; quote a dotted scene field: "
                    f'"{key}.<field>" = [...]'
                )
            if isinstance(values, list) and not values:
                raise ValueError(f"sweep.{key} = []: give at least one value (an empty list runs nothing)")
        return self

    def parameters(self) -> dict[str, list[Any]]:
        """Dotted scene field → its values (a single value counts as a list of one).

        Returns
        -------
        dict of str to list
            In the order of the file.
        """
        extra = self.model_extra or {}
        return {key: list(values) if isinstance(values, list) else [values] for key, values in extra.items()}


class Study(_Strict):
    """A validated study: ``points`` are the override lists of its runs, in order."""

    name: Annotated[Text, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")]
    scene: Text
    description: Text = ""
    set: tuple[Text, ...] = ()
    sweep: Sweep = Sweep()
    executor: Executor = Executor()
    fit: Optional[Fit] = None

    @model_validator(mode="after")
    def _zip_lengths(self) -> "Study":
        params = self.sweep.parameters()
        if self.sweep.mode == "zip" and len({len(v) for v in params.values()}) > 1:
            lengths = ", ".join(f"{k}: {len(v)}" for k, v in params.items())
            raise ValueError(f"sweep: mode = 'zip' needs lists of equal length (got {lengths})")
        return self

    def points(self) -> list[dict[str, Any]]:
        """The runs of the study.

        Returns
        -------
        list of dict
            One ``{dotted scene field: value}`` per run (``[{}]`` without a sweep: the base scene).
        """
        params = self.sweep.parameters()
        if not params:
            return [{}]
        keys = list(params)
        combos = (
            zip(*params.values()) if self.sweep.mode == "zip" else itertools.product(*params.values())
        )
        return [dict(zip(keys, combo)) for combo in combos]


def load_study(path: str | Path) -> tuple[Study, list[Scene]]:
    """Read a study and validate every scene it implies, before anything runs.

    Parameters
    ----------
    path : str or Path
        The study's TOML file; its ``scene`` is relative to it.

    Returns
    -------
    (Study, list of Scene)
        The study and its validated scenes, one per point, in order.

    Raises
    ------
    InputError
        For an unreadable study or scene file, a bad study field, or any point's invalid scene.
    """
    path = Path(path)
    raw = read_toml(path, "study")
    try:
        study = Study.model_validate(raw)
    except ValidationError as exc:
        lines = [
            f"{'.'.join(map(str, e['loc'])) or 'study'}"
            + (f" = {e['input']!r}" if e["type"] not in ("missing", "extra_forbidden") and e["loc"] else "")
            + f": {str(e['msg']).removeprefix('Value error, ')}"
            for e in exc.errors()
        ]
        raise InputError(f"invalid study {path}:\n  " + "\n  ".join(lines)) from None
    try:
        base = apply_overrides(read_toml((path.parent / study.scene).resolve()), study.set)
    except InputError as exc:
        raise InputError(f"study {path}: scene = {study.scene!r}: {exc}") from None
    scenes = []
    for index, point in enumerate(study.points()):
        raw = apply_overrides(base, [])
        for key, value in point.items():
            set_dotted(raw, key, value)
        scenes.append(scene_from_dict(raw, source=f"{path} run {index} {point}"))
    return study, scenes
