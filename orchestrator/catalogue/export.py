"""A :class:`~orchestrator.catalogue.table.RunTable` as a pandas DataFrame, CSV or Parquet file.

Numbers are written as Python prints them: the shortest text that reads back to the same float.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrator.catalogue.table import RunTable
from orchestrator.errors import MissingDependencyError
from orchestrator.io.atomic import atomic_write, atomic_write_text

if TYPE_CHECKING:  # pandas only for the frame and Parquet: listing runs need not import it
    import pandas as pd


def to_frame(table: RunTable) -> "pd.DataFrame":
    """One row per run, one column per label (numbers as float/int columns, the rest as objects)."""
    import pandas as pd

    return pd.DataFrame.from_records(table.rows, columns=table.labels)


def write_csv(table: RunTable, path: str | Path) -> Path:
    """Write ``table`` as CSV (empty cell for a missing value)."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(table.labels)
    writer.writerows([["" if v is None else v for v in record.values()] for record in table.records()])
    return atomic_write_text(path, text.getvalue())


def write_parquet(table: RunTable, path: str | Path) -> Path:
    """Write ``table`` as Parquet (needs pyarrow: ``pip install 'grainflow[parquet]'``).

    A column holding both numbers and text (a metric that is a number in one run and an error
    message in another) is written as text, since a Parquet column has one type.

    Raises
    ------
    MissingDependencyError
        pyarrow is not installed.
    """
    try:
        import pyarrow  # noqa: F401  (pandas writes Parquet through it)
    except ImportError as exc:
        raise MissingDependencyError(
            f"Parquet export needs pyarrow, which cannot be imported ({exc}): "
            "pip install pyarrow (the optional extra 'parquet' of grainflow); --csv FILE needs nothing more"
        ) from None
    frame = to_frame(table)
    for label in frame.columns[frame.dtypes == object]:
        kinds = {type(v) for v in frame[label] if v is not None}
        if str in kinds and len(kinds) > 1:
            frame[label] = [None if v is None else str(v) for v in frame[label]]
    return atomic_write(path, lambda handle: frame.to_parquet(handle, index=False))
