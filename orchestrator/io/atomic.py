"""Atomic file writes: write to a temporary file beside the target, fsync, then rename.

A reader (or an interrupted run) therefore sees either the old complete file or the new complete
file, never a half-written one that looks complete.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, IO

import numpy as np

if TYPE_CHECKING:
    import pandas as pd


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: mode of files we create: what open() would give (0666 less the umask), not mkstemp's 0600
FILE_MODE = 0o666 & ~_umask()


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Create ``path`` atomically: ``write`` fills a temporary file beside it, which is fsynced and renamed.

    Parameters
    ----------
    path : str or Path
        The file to create; missing parent folders are created.
    write : callable
        Receives the binary file object and writes the content.

    Returns
    -------
    Path
        ``path``, complete on disk.

    Raises
    ------
    OSError
        If the folder cannot be written (the partial file is removed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_write` with one write).

    Parameters
    ----------
    path, data : str or Path, bytes
        The file and its whole content.

    Returns
    -------
    Path
        ``path``; what :func:`atomic_write` guarantees and raises holds.
    """
    return atomic_write(path, lambda handle: handle.write(data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically, UTF-8 encoded (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path, text : str or Path, str
        The file and its whole text.

    Returns
    -------
    Path
        ``path``.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def csv_text(frame: "pd.DataFrame") -> str:
    """CSV text of ``frame`` without its index, floats at their shortest round-trip precision.

    ``repr`` of a float (what pandas writes without a ``float_format``) is the shortest text that
    reads back to the same double: ``0.6``, not ``%.17g``'s ``0.59999999999999998``.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.

    Returns
    -------
    str
        The CSV text, a header line first.
    """
    return frame.to_csv(index=False)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot serialise {type(value).__name__} to JSON")


def to_json(obj: Any) -> str:
    """Indented, key-sorted JSON text of ``obj``, floats as their ``repr`` (shortest round trip).

    Parameters
    ----------
    obj : object
        JSON data; numpy scalars and arrays and Paths are converted.

    Returns
    -------
    str
        The text, ending in a newline.

    Raises
    ------
    ValueError
        For NaN or infinity (refused rather than written as invalid JSON).
    TypeError
        For an object JSON cannot represent.
    """
    return json.dumps(obj, indent=2, sort_keys=True, default=_json_default, allow_nan=False) + "\n"


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically.

    Parameters
    ----------
    path, obj : str or Path, object
        The file and the data :func:`to_json` turns into text.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError, TypeError
        As :func:`to_json`; nothing is written then.
    """
    return atomic_write_text(path, to_json(obj))
