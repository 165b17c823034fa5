"""The summary table of a report: one row per run, the fields that tell the runs apart, key metrics.

Columns: the run folder, its status and wall time, then every scene field whose value differs
between the runs (a sweep's parameter, the engine of an engine comparison; never the fields all
runs share), then the key metrics of the runs' engines and geometries (:data:`KEY_METRICS`),
each with its unit (:mod:`orchestrator.report.units`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from orchestrator.report.records import RunRecord
from orchestrator.report.units import metric_unit, scene_field_unit

#: the metrics a summary shows when a run has them, by geometry kind, in this order
KEY_METRICS_BY_KIND: dict[str, tuple[str, ...]] = {
    "silo": (
        "flow_rate_grains_per_s", "flow_rate_ci95", "flow_rate_beverloo_literature",
        "orifice_packing_fraction", "steady_window_s", "mean_overlap_over_d",
        "janssen_length_m", "janssen_length_over_d", "janssen_fill_height_m", "janssen_K",
        "janssen_mu_wall_implied", "janssen_fit_chi2_reduced", "janssen_load_balance",
    ),
    "collision": (
        "restitution_measured", "restitution_relative_error", "contact_time_measured",
        "contact_time_relative_error",
    ),
    "channel": (
        "lambda", "eps", "alpha", "beta", "lambda_c", "static_height", "u_max", "l2_error",
        "mass_balance_error", "outlet_peak_to_mean", "newton_iterations", "converged",
    ),
}
#: every key metric, in order (for callers that want one list)
KEY_METRICS: tuple[str, ...] = tuple(dict.fromkeys(k for keys in KEY_METRICS_BY_KIND.values() for k in keys))
#: scene fields that never tell runs apart in a table (free text)
IGNORED_FIELDS = ("description",)


@dataclass(frozen=True)
class Column:
    """A summary column: its key, header (with unit) and group (``run``, ``scene``, ``metric``)."""

    key: str
    unit: str
    group: str

    @property
    def header(self) -> str:
        shown = self.unit and self.unit not in ("count", "text", "bool")
        return f"{self.key} [{self.unit}]" if shown else self.key


def differing_fields(records: list[RunRecord]) -> list[str]:
    """The scene fields (dotted) whose values are not the same in every run that has them, engine
    first (a field only some runs have, such as another geometry's, differs only among those)."""
    keys = dict.fromkeys(k for r in records for k in r.fields if k not in IGNORED_FIELDS)
    differing = [k for k in keys if len({repr(r.fields[k]) for r in records if r.fields.get(k) is not None}) > 1]
    return sorted(differing, key=lambda k: (k != "engine", k))


def summary_columns(records: list[RunRecord]) -> list[Column]:
    """The columns of :func:`summary_table` for ``records``."""
    columns = [Column("run", "", "run"), Column("status", "", "run"), Column("wall_seconds", "s", "run")]
    for key in differing_fields(records):
        scene = next(r.scene for r in records if key in r.fields)
        columns.append(Column(key, scene_field_unit(scene, key) or "", "scene"))
    kinds = {r.scene.geometry.kind for r in records}
    for kind, keys in KEY_METRICS_BY_KIND.items():
        if kind in kinds:
            columns += [Column(k, metric_unit(k) or "", "metric") for k in keys
                        if any(k in r.metrics for r in records)]
    return columns


def summary_rows(records: list[RunRecord]) -> tuple[list[Column], list[dict[str, Any]]]:
    """The columns of the summary and one ``{column key: value}`` per run (lists as text).

    Parameters
    ----------
    records : list of RunRecord
        The runs, in report order.

    Returns
    -------
    (list of Column, list of dict)
        Missing values are None.
    """
    columns = summary_columns(records)
    rows = []
    for r in records:
        facts: dict[str, Any] = {"run": r.path.name, "status": r.status, "wall_seconds": r.wall_seconds}
        row = {}
        for c in columns:
            source = facts if c.group == "run" else r.fields if c.group == "scene" else r.metrics
            value = source.get(c.key)
            row[c.key] = value if not isinstance(value, (list, dict)) else str(value)
        rows.append(row)
    return columns, rows


def summary_table(records: list[RunRecord]) -> pd.DataFrame:
    """:func:`summary_rows` of ``records`` as a DataFrame, one row per run, whose headers carry
    the units (``flow_rate_grains_per_s [grains/s]``)."""
    columns, rows = summary_rows(records)
    return pd.DataFrame([[row[c.key] for c in columns] for row in rows], columns=[c.header for c in columns])


def shared_fields(records: list[RunRecord],
                  keys: tuple[str, ...] = ("engine", "geometry.kind", "geometry.flow")) -> dict[str, Any]:
    """Of ``keys``, those every run has with the same value (what the table leaves out)."""
    shared = {}
    for key in keys:
        values = {repr(r.fields.get(key)) for r in records}
        if len(values) == 1 and records[0].fields.get(key) is not None:
            shared[key] = records[0].fields[key]
    return shared
