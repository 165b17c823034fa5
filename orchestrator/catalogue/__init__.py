"""The results catalogue: an SQLite index of every run under a results root (see docs/catalogue.md).

The run folders stay the truth: :func:`reindex` rebuilds the index from them, and
:func:`orchestrator.execute.execute` calls :func:`try_record` when a run starts and ends.

>>> from orchestrator.catalogue import runs
>>> runs("results", where="engine = 'liggghts' and material.friction > 0.3")  # doctest: +SKIP
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Optional, Sequence

from orchestrator.catalogue.export import to_frame, write_csv, write_parquet
from orchestrator.catalogue.index import CATALOGUE_FILE, ReindexSummary, catalogue_path, record, reindex
from orchestrator.catalogue.table import RunTable, find

if TYPE_CHECKING:
    import pandas as pd


class CatalogueWarning(UserWarning):
    """The catalogue could not be updated; the run itself is unaffected (``grainflow runs reindex``)."""


def runs(root: str | Path = "results", where: Optional[str] = None, fields: Optional[Sequence[str]] = None) -> "pd.DataFrame":
    """The runs under ``root`` matching ``where``, one row each (columns empty for all are dropped).

    Parameters
    ----------
    root
        Results root folder (holds the run folders and ``catalogue.sqlite``).
    where
        Filter in the catalogue's language, e.g. ``"engine = 'fenicsx' and l2_error < 1e-3"``.
    fields
        Columns to return (default: every field that any selected run has).

    Raises
    ------
    orchestrator.errors.InputError
        Unknown field or bad filter syntax (the message names it).
    """
    return to_frame(find(root, where, fields, drop_empty=fields is None))


def try_record(run_dir: str | Path) -> None:
    """:func:`record`, warning instead of raising: a broken catalogue never fails a run."""
    try:
        record(run_dir)
    except Exception as exc:  # sqlite3 errors, a full disk, a read-only root: all leave the run intact
        warnings.warn(
            f"catalogue of {Path(run_dir).parent} not updated for {Path(run_dir).name} "
            f"({type(exc).__name__}: {exc}); `grainflow runs reindex` rebuilds it",
            CatalogueWarning,
            stacklevel=2,
        )


__all__ = [
    "CATALOGUE_FILE",
    "CatalogueWarning",
    "ReindexSummary",
    "RunTable",
    "catalogue_path",
    "find",
    "record",
    "reindex",
    "runs",
    "to_frame",
    "try_record",
    "write_csv",
    "write_parquet",
]
