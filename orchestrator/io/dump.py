"""Streaming reader of LIGGGHTS/LAMMPS ``dump custom`` text files (plain or ``.gz``).

A dump is a sequence of snapshots, each a few ``ITEM:`` header blocks followed by one line per
atom::

    ITEM: TIMESTEP / 1000
    ITEM: NUMBER OF ATOMS / 1500
    ITEM: BOX BOUNDS ff ff ff / three lines "lo hi"
    ITEM: ATOMS x y z vz radius / 1500 lines of numbers

:func:`iter_dump` yields one :class:`Snapshot` at a time, so memory is bounded by the largest
snapshot, not the file. ``ITEM:`` blocks it does not know (e.g. an ``ITEM: LABEL`` line that some
LIGGGHTS builds write) are skipped. A truncated last snapshot (a killed run) ends the iteration
without raising: every snapshot yielded is complete. The same reader follows a dump that a
running solver is still writing, so analysis can keep pace with the run.
"""

from __future__ import annotations

import gzip
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterator, Optional, Sequence
from xml.etree import ElementTree

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from orchestrator.io.atomic import atomic_write_text


@dataclass(frozen=True)
class Snapshot:
    """One dump snapshot: ``data[i, j]`` is column ``columns[j]`` of atom i (SI units)."""

    timestep: int
    box: NDArray[np.float64]  # (3, 2): lo, hi per axis [m]
    columns: tuple[str, ...]
    data: NDArray[np.float64]  # (natoms, ncolumns)

    @property
    def natoms(self) -> int:
        return int(self.data.shape[0])

    def column(self, name: str) -> NDArray[np.float64]:
        """One column as a 1-D view.

        Parameters
        ----------
        name : str
            A dump column (``x``, ``vz``, ``radius`` …).

        Returns
        -------
        ndarray
            Its values, one per atom (SI units).

        Raises
        ------
        KeyError
            If the dump has no such column (the message lists those it has).
        """
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"column {name!r} not in this dump (has: {', '.join(self.columns)})") from None

    def frame(self) -> pd.DataFrame:
        """The snapshot as a DataFrame.

        Returns
        -------
        pandas.DataFrame
            One row per atom; ``id`` and ``type`` as integers.
        """
        frame = pd.DataFrame(self.data, columns=list(self.columns))
        for name in ("id", "type"):
            if name in frame:
                frame[name] = frame[name].astype(np.int64)
        return frame


#: Bytes read at a time (a snapshot may span several chunks): with the snapshot being parsed, this
#: bounds the reader's memory.
CHUNK_BYTES = 1 << 18
#: Seconds between two looks at a growing dump that has no new data.
FOLLOW_POLL_SECONDS = 0.05


def _open(path: Path) -> IO[bytes]:
    return gzip.open(path, "rb") if path.suffix == ".gz" else open(path, "rb", buffering=0)


def _chunks(path: Path, writer_done: Optional[threading.Event]) -> Iterator[bytes]:
    """The bytes of ``path`` in chunks; if ``writer_done`` is given, follow the file as it grows
    (waiting for it to appear) until the event is set and everything written has been read."""
    if writer_done is not None:
        while not path.exists():
            if writer_done.is_set() and not path.exists():
                return  # the writer ended without ever opening its dump
            writer_done.wait(FOLLOW_POLL_SECONDS)
    with _open(path) as handle:
        while True:
            finished = writer_done is None or writer_done.is_set()  # before the read: no data lost
            chunk = handle.read(CHUNK_BYTES)
            if chunk:
                yield chunk
            elif finished:
                return
            else:
                writer_done.wait(FOLLOW_POLL_SECONDS)


def _line(buf: bytearray, pos: int) -> Optional[tuple[bytes, int]]:
    """The line at ``pos`` (without its newline) and where the next one starts; None if unfinished."""
    eol = buf.find(b"\n", pos)
    return None if eol < 0 else (buf[pos:eol], eol + 1)


def _lines_end(buf: bytearray, start: int, n: int) -> Optional[int]:
    """Where the ``n`` lines from ``start`` end (after the n-th newline); None if not all written."""
    if n == 0:
        return start
    following = buf.find(b"ITEM:", start)  # atom lines are numbers: the next block bounds them
    bound = following if following >= 0 else len(buf)
    available = buf.count(b"\n", start, bound)
    if available < n:
        return None
    if available == n:
        return buf.rfind(b"\n", start, bound) + 1
    end = start
    for _ in range(n):
        end = buf.index(b"\n", end) + 1
    return end


def _parse_snapshot(buf: bytearray, pos: int, path: Path) -> Optional[tuple[Snapshot, int]]:
    """The snapshot whose header starts at or after ``pos`` and where it ends; None if it is
    not completely in ``buf`` yet."""
    timestep: Optional[int] = None
    natoms: Optional[int] = None
    box = np.zeros((3, 2))
    while True:
        read = _line(buf, pos)
        if read is None:
            return None
        line, pos = read
        if not line.startswith(b"ITEM:"):
            continue  # values of a block this reader does not know (e.g. ITEM: LABEL)
        item = line[5:].strip()
        if item == b"TIMESTEP" or item.startswith(b"NUMBER OF ATOMS"):
            read = _line(buf, pos)
            if read is None:
                return None
            value, pos = int(read[0]), read[1]
            if item == b"TIMESTEP":
                timestep = value
            else:
                natoms = value
        elif item.startswith(b"BOX BOUNDS"):
            end = _lines_end(buf, pos, 3)
            if end is None:
                return None
            box = np.array([[float(v) for v in row.split()[:2]] for row in buf[pos:end].splitlines()])
            pos = end
        elif item.startswith(b"ATOMS"):
            if timestep is None or natoms is None:
                raise ValueError(f"{path}: ATOMS block before TIMESTEP / NUMBER OF ATOMS")
            names = tuple(item.decode().split()[1:])
            end = _lines_end(buf, pos, natoms)
            if end is None:
                return None
            block = bytes(memoryview(buf)[pos:end])  # np.fromstring takes immutable bytes only
            values = np.fromstring(block, dtype=np.float64, sep=" ")  # C parser, no Python loop
            if values.size != natoms * len(names):
                raise ValueError(f"{path}: snapshot at timestep {timestep} has {values.size} values "
                                 f"for {natoms} atoms x {len(names)} columns")
            return Snapshot(timestep, box, names, values.reshape(natoms, len(names))), end


def iter_dump(path: str | Path, columns: Optional[Sequence[str]] = None,
              writer_done: Optional[threading.Event] = None) -> Iterator[Snapshot]:
    """Yield the snapshots of a ``dump custom`` file one by one.

    With ``writer_done``, the dump is one a running solver is writing: snapshots are yielded as
    soon as they are complete, and the iteration ends once the event is set and the file is read
    to its end. Memory holds one snapshot and one chunk, whatever the file's length.

    Parameters
    ----------
    path : str or Path
        The dump (plain or ``.gz``).
    columns : sequence of str, optional
        Keep only these columns, in this order.
    writer_done : threading.Event, optional
        Set when the solver has stopped writing.

    Yields
    ------
    Snapshot
        Complete snapshots only; a truncated last one (a killed run) ends the iteration.

    Raises
    ------
    KeyError
        If a requested column is not in the dump.
    ValueError
        If a snapshot's number of values does not match its atoms × columns.
    """
    path = Path(path)
    buf, pos = bytearray(), 0
    for chunk in _chunks(path, writer_done):
        del buf[:pos]  # what was parsed goes, the start of an incomplete snapshot stays
        buf += chunk
        pos = 0
        while (parsed := _parse_snapshot(buf, pos, path)) is not None:
            snap, pos = parsed
            if columns is not None:
                snap = _select(snap, columns, path)
            yield snap
    # what is left is an incomplete snapshot (the run was killed while writing it): dropped


def _select(snap: Snapshot, columns: Sequence[str], path: Path) -> Snapshot:
    missing = [c for c in columns if c not in snap.columns]
    if missing:
        raise KeyError(f"{path}: columns {missing} not in dump (has: {', '.join(snap.columns)})")
    return Snapshot(snap.timestep, snap.box, tuple(columns),
                    snap.data[:, [snap.columns.index(c) for c in columns]])


def snapshot_to_vtk(snapshot: Snapshot, path: str | Path) -> Path:
    """Write the particles of ``snapshot`` as a VTK PolyData file (``.vtp``) for ParaView, atomically.

    Points at (x, y, z); every other column as a point array (``radius`` for glyph scaling), and
    ``velocity`` as a vector when vx, vy, vz are present.

    Parameters
    ----------
    snapshot : Snapshot
        It must have the columns x, y, z.
    path : str or Path
        The ``.vtp`` file.

    Returns
    -------
    Path
        ``path``, written beside as ``.part`` and renamed.

    Raises
    ------
    KeyError
        If x, y or z is missing.
    """
    import pyvista  # optional: only this function needs it

    points = np.column_stack([snapshot.column(c) for c in ("x", "y", "z")])
    cloud = pyvista.PolyData(points)
    for name in snapshot.columns:
        if name not in ("x", "y", "z"):
            cloud.point_data[name] = snapshot.column(name)
    velocity = [c for c in ("vx", "vy", "vz") if c in snapshot.columns]
    if len(velocity) == 3:
        cloud.point_data["velocity"] = np.column_stack([snapshot.column(c) for c in velocity])
    path = Path(path)
    partial = path.with_name(f".{path.stem}.part{path.suffix}")  # atomic: write, then rename
    cloud.save(partial)
    os.replace(partial, path)
    return path


def write_pvd(path: str | Path, datasets: Sequence[tuple[float, str | Path]]) -> Path:
    """Write a ParaView collection (``.pvd``): a time series of VTK files at their physical times.

    ParaView opens the series with these times (a bare ``grains_*.vtp`` glob only counts files).

    Parameters
    ----------
    path : str or Path
        The ``.pvd`` file; written atomically.
    datasets : sequence of (float, str or Path)
        (time [s], VTK file) pairs; files relative to the ``.pvd``'s folder (as ParaView reads
        them), in time order.

    Returns
    -------
    Path
        The collection file, complete on disk.

    Raises
    ------
    ValueError
        For a time that is not finite, or times out of order (nothing is written).
    """
    times = [float(t) for t, _ in datasets]
    if not all(np.isfinite(times)) or any(b < a for a, b in zip(times, times[1:])):
        raise ValueError(f"{path}: .pvd times must be finite and in increasing order, got {times}")
    root = ElementTree.Element("VTKFile", type="Collection", version="0.1")
    collection = ElementTree.SubElement(root, "Collection")
    for time, file in zip(times, (f for _, f in datasets)):
        ElementTree.SubElement(collection, "DataSet", timestep=repr(time), group="", part="0",
                               file=Path(file).as_posix())
    ElementTree.indent(root)
    text = '<?xml version="1.0"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"
    return atomic_write_text(path, text)


def write_step_series(folder: str | Path, time_step: float, stem: str = "grains") -> Optional[Path]:
    """``<folder>/<stem>.pvd`` over the files ``<stem>_<step>.vtp`` there, at step × ``time_step``.

    The DEM engines name each snapshot's file by its timestep (``grains_0000017500.vtp``); with a
    constant time step that gives its physical time.

    Parameters
    ----------
    folder : str or Path
        The folder of the ``.vtp`` files.
    time_step : float
        The run's time step [s].
    stem : str
        The files' name before ``_<step>``.

    Returns
    -------
    Path or None
        The collection file (:func:`write_pvd`), None when the folder holds no such file.
    """
    files = sorted((int(f.stem.rsplit("_", 1)[1]), f.name) for f in Path(folder).glob(f"{stem}_*.vtp")
                   if f.stem.rsplit("_", 1)[1].isdigit())
    if not files:
        return None
    return write_pvd(Path(folder) / f"{stem}.pvd", [(step * time_step, name) for step, name in files])
