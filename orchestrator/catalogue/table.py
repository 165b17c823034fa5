"""Reading the catalogue: which fields exist, and the rows a filter selects, as a :class:`RunTable`.

Besides its columns, every catalogue has the field ``status`` (``ok``, ``failed``, ``running`` or
``interrupted``, as of the moment it is read) and, for each ``metrics.<name>`` no other field is
called ``<name>``, the short name ``<name>``: ``lambda_c > 9`` means ``metrics.lambda_c > 9``.
"""

from __future__ import annotations

import math
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Optional, Sequence

from orchestrator.catalogue.index import catalogue_path, columns, connect, quote, reindex, select, status_sql
from orchestrator.catalogue.query import compile_where, resolve_field
from orchestrator.catalogue.row import RUN_FIELDS
from orchestrator.errors import InputError

#: what ``grainflow runs list`` shows of each run
SUMMARY_FIELDS = ("run", "engine", "status", "start_time", "wall_seconds", "error")
_METRICS = "metrics."
_GROUPS = ("", _METRICS, "versions.", "manifest.")  # output order: scene and run fields first


@dataclass(frozen=True)
class RunTable:
    """Selected runs: ``labels`` name the columns of ``rows`` (one tuple per run, sorted by run)."""

    labels: list[str]
    rows: list[tuple[Any, ...]]

    def records(self) -> Iterator[dict[str, Any]]:
        """Rows as dicts, non-finite numbers as None (JSON has no inf)."""
        for row in self.rows:
            yield {label: _finite(value) for label, value in zip(self.labels, row)}


def field_table(column_names: Sequence[str]) -> dict[str, str]:
    """Field name → SQL expression, for the filter compiler and for ``--columns``."""
    fields = {name: quote(name) for name in column_names}
    fields["status"] = status_sql()
    for name in column_names:
        short = name.removeprefix(_METRICS)
        if name.startswith(_METRICS) and short not in fields:
            fields[short] = quote(name)
    return fields


def default_fields(column_names: Sequence[str]) -> list[str]:
    """Every field once, in reading order: run facts, scene, metrics, versions, other manifest."""
    run_facts = [name if name != "recorded_status" else "status" for name in RUN_FIELDS]

    def order(name: str) -> tuple[int, str]:
        group = max(i for i, prefix in enumerate(_GROUPS) if name.startswith(prefix))
        return group, name

    rest = sorted((n for n in column_names if n not in RUN_FIELDS), key=order)
    return run_facts + rest


def find(
    root: str | Path,
    where: Optional[str] = None,
    fields: Optional[Sequence[str]] = None,
    drop_empty: bool = False,
) -> RunTable:
    """Runs of the catalogue of ``root`` that match the filter ``where`` (all runs if None).

    ``fields`` chooses the columns (default: every field). With ``drop_empty``, columns that are
    empty in every selected row are left out (a table of FEM runs has no flow-rate column).
    A root with run folders but no catalogue yet is indexed first.

    Raises
    ------
    InputError
        ``root`` does not exist, or the filter or a field name is wrong.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"results root {root}: not a folder")
    if not catalogue_path(root).exists():
        reindex(root)
    with closing(connect(root)) as conn:
        known = field_table(columns(conn))
        labels = list(fields) if fields else default_fields(columns(conn))
        expressions = {label: resolve_field(label, known) for label in labels}
        condition = compile_where(where, known) if where and where.strip() else None
        selected = select(conn, expressions, condition.sql, condition.params) if condition else select(conn, expressions)
        rows = list(selected)
    table = RunTable(labels, rows)
    return _without_empty_columns(table) if drop_empty else table


def _without_empty_columns(table: RunTable) -> RunTable:
    if not table.rows:
        return table
    keep = [i for i in range(len(table.labels)) if any(row[i] is not None for row in table.rows)]
    return RunTable([table.labels[i] for i in keep], [tuple(row[i] for i in keep) for row in table.rows])


def _finite(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value
