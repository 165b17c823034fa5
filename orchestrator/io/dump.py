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
without raising: every snapshot yielded is complete.
"""

from __future__ import annotations

import gzip
import itertools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterator, Optional, Sequence

import numpy as np
import pandas as pd
from numpy.typing import NDArray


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
        """One column as a 1-D view."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"column {name!r} not in this dump (has: {', '.join(self.columns)})") from None

    def frame(self) -> pd.DataFrame:
        """The snapshot as a DataFrame (``id``/``type`` as integers)."""
        frame = pd.DataFrame(self.data, columns=list(self.columns))
        for name in ("id", "type"):
            if name in frame:
                frame[name] = frame[name].astype(np.int64)
        return frame


def _open(path: Path) -> IO[bytes]:
    return gzip.open(path, "rb") if path.suffix == ".gz" else open(path, "rb", buffering=1 << 20)


def _parse_block(lines: list[bytes], ncolumns: int) -> Optional[NDArray[np.float64]]:
    """The atom lines as an (n, ncolumns) array, or None if the block is incomplete."""
    if not lines:
        return np.empty((0, ncolumns))
    values = np.fromstring(b"".join(lines), dtype=np.float64, sep=" ")  # C parser, no Python loop
    if values.size != len(lines) * ncolumns:
        return None
    return values.reshape(len(lines), ncolumns)


def iter_dump(path: str | Path, columns: Optional[Sequence[str]] = None) -> Iterator[Snapshot]:
    """Yield the snapshots of ``path`` one by one; ``columns`` keeps only those columns."""
    path = Path(path)
    with _open(path) as handle:
        timestep: Optional[int] = None
        natoms: Optional[int] = None
        box = np.zeros((3, 2))
        while True:
            line = handle.readline()
            if not line:
                return
            if not line.startswith(b"ITEM:"):
                continue  # values of a block this reader does not know
            item = line[5:].strip()
            if item == b"TIMESTEP":
                timestep = int(handle.readline())
            elif item.startswith(b"NUMBER OF ATOMS"):
                natoms = int(handle.readline())
            elif item.startswith(b"BOX BOUNDS"):
                rows = [handle.readline().split() for _ in range(3)]
                box = np.array([[float(v) for v in row[:2]] for row in rows])
            elif item.startswith(b"ATOMS"):
                names = tuple(item.decode().split()[1:])
                if timestep is None or natoms is None:
                    raise ValueError(f"{path}: ATOMS block before TIMESTEP / NUMBER OF ATOMS")
                data = _parse_block(list(itertools.islice(handle, natoms)), len(names))
                if data is None:
                    return  # truncated snapshot (the run was killed while writing it)
                if columns is not None:
                    missing = [c for c in columns if c not in names]
                    if missing:
                        raise KeyError(f"{path}: columns {missing} not in dump (has: {', '.join(names)})")
                    data = data[:, [names.index(c) for c in columns]]
                    names = tuple(columns)
                yield Snapshot(timestep, box.copy(), names, data)
                timestep, natoms = None, None


def snapshot_to_vtk(snapshot: Snapshot, path: str | Path) -> Path:
    """Write the particles of ``snapshot`` as a VTK PolyData file (``.vtp``) for ParaView:
    points at (x, y, z), every other column as a point array (``radius`` for glyph scaling)."""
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
