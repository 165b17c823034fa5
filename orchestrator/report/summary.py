"""The summary table of a report: one row per run."""

from __future__ import annotations

from typing import Any

import pandas as pd

from orchestrator.report.records import RunRecord

#: metrics shown in the summary table when present, in this order
KEY_METRICS = (
    "lambda", "eps", "alpha", "beta", "lambda_c", "static_height", "u_max",
    "flow_rate_grains_per_s", "flow_rate_ci95", "orifice_packing_fraction",
    "mean_overlap_over_d", "restitution_measured", "contact_time_measured", "newton_iterations",
    "converged", "l2_error",
)


def summary_table(records: list[RunRecord]) -> pd.DataFrame:
    """One row per run: identity, status, wall time and the :data:`KEY_METRICS` it has."""
    rows = []
    for r in records:
        row: dict[str, Any] = {
            "run": r.path.name,
            "engine": r.scene.engine,
            "geometry": r.scene.geometry.kind,
            "status": r.manifest.get("status"),
            "wall_seconds": r.manifest.get("wall_seconds"),
        }
        row.update({k: r.metrics[k] for k in KEY_METRICS if k in r.metrics})
        rows.append(row)
    return pd.DataFrame(rows)
