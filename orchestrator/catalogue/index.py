"""The SQLite store of the catalogue: ``<results root>/catalogue.sqlite``, one row per run folder.

Schema: one wide table ``runs``, a column per field (``"material.friction"``,
``"metrics.flow_rate"``, ...), added with ``ALTER TABLE ... ADD COLUMN`` the first time a run
brings a new field. Columns are declared without a type, so each value keeps the type it has in
the run's files (numbers compare as numbers, text as text). A filter then reads one row per run
with no join, which keeps a scan of 10 000 runs within milliseconds (bench/bench_catalogue.py);
a key/value table would need a join per field named in the filter, and a rebuilt pivot to print
it. The price is SQLite's limit of 2000 columns, far above the few hundred fields of all engines.

Writers: WAL journal (readers never block the writer, nor the reverse), a busy timeout for two
writers, and one ``BEGIN IMMEDIATE`` transaction per run, so a crash leaves either the old or the
new row. Columns whose name starts with ``_`` are bookkeeping, not fields.

A run's status is not stored as such: ``recorded_status`` is what its manifest says, and the
``status`` field is computed when read (:func:`status_sql`), because a run left ``running`` turns
``interrupted`` the moment its process dies, with nobody there to write it.
"""

from __future__ import annotations

import os
import platform
import sqlite3
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Optional

from orchestrator.catalogue.row import RUN_FIELDS, is_run_folder, read_row, source_mtime_ns
from orchestrator.io.rundir import STATUS_FAILED, STATUS_OK, classify_status

CATALOGUE_FILE = "catalogue.sqlite"
SCHEMA_VERSION = 1
BUSY_TIMEOUT_SECONDS = 60.0  # a study's workers finish together: each waits for the others' rows
_MTIME = "_source_mtime_ns"
_STATUS_FUNCTION = "grainflow_status"


@dataclass(frozen=True)
class ReindexSummary:
    """What :func:`reindex` did: folders read, rows unchanged, rows removed (folder gone)."""

    recorded: int
    unchanged: int
    removed: int


def catalogue_path(root: str | Path) -> Path:
    return Path(root) / CATALOGUE_FILE


def quote(name: str) -> str:
    """``name`` as an SQL identifier, escaped (field names a user types are first checked against
    the catalogue's columns: see table.field_table)."""
    return '"' + name.replace('"', '""') + '"'


def status_sql() -> str:
    """SQL for the ``status`` field: the recorded one, or ``running``/``interrupted`` as of now."""
    return (
        f"CASE WHEN recorded_status IN ('{STATUS_OK}', '{STATUS_FAILED}') THEN recorded_status "
        f"ELSE {_STATUS_FUNCTION}(recorded_status, host, pid) END"
    )


def connect(root: str | Path) -> sqlite3.Connection:
    """Open (creating if needed) the catalogue of ``root``; the caller closes it."""
    path = catalogue_path(root)
    if not path.exists():
        _create(path)
    conn = _open(path)
    try:
        if conn.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
            conn.execute("PRAGMA journal_mode=WAL")
        this_host = platform.node()
        conn.create_function(
            _STATUS_FUNCTION, 3,
            lambda status, host, pid: classify_status({"status": status, "host": host, "pid": pid}, this_host),
        )
        _ensure_schema(conn)
    except BaseException:
        conn.close()
        raise
    return conn


def _open(path: Path) -> sqlite3.Connection:
    # isolation_level=None: no implicit transactions, ours are explicit BEGIN IMMEDIATE
    conn = sqlite3.connect(path, timeout=BUSY_TIMEOUT_SECONDS, isolation_level=None)
    conn.execute("PRAGMA synchronous=NORMAL")  # in WAL: durable at checkpoints, never corrupt
    return conn


def _create(path: Path) -> None:
    """Make an empty catalogue in WAL mode under another name, then link it into place.

    Two processes that find no catalogue both build one and the first link wins: nobody ever
    opens a half-made file, nor switches a file to WAL while another process uses it.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    draft = path.with_name(f".{path.name}.{os.getpid()}.new")
    try:
        with closing(_open(draft)) as conn:
            conn.execute("PRAGMA journal_mode=WAL")  # recorded in the file: every opener is in WAL
            _ensure_schema(conn)
        os.link(draft, path)
    except FileExistsError:
        pass
    finally:
        draft.unlink(missing_ok=True)


def _ensure_schema(conn: sqlite3.Connection) -> None:
    if conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION:
        return
    with _transaction(conn):
        if conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION:
            return  # another process made it while we waited
        # an older layout is rebuilt from the folders, which hold everything it held
        conn.execute("DROP TABLE IF EXISTS runs")
        fixed = ", ".join(quote(name) for name in RUN_FIELDS[1:])
        conn.execute(f"CREATE TABLE runs (run TEXT PRIMARY KEY, {fixed}, {_MTIME} INTEGER)")
        conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")


class _transaction:
    """``BEGIN IMMEDIATE`` … ``COMMIT`` (``ROLLBACK`` on error): the write lock is taken up front,
    so two writers queue on the busy timeout instead of failing on a lock upgrade."""

    def __init__(self, conn: sqlite3.Connection) -> None:
        self.conn = conn

    def __enter__(self) -> sqlite3.Connection:
        self.conn.execute("BEGIN IMMEDIATE")
        return self.conn

    def __exit__(self, kind: Optional[type], *exc: object) -> None:
        self.conn.execute("COMMIT" if kind is None else "ROLLBACK")


def columns(conn: sqlite3.Connection) -> list[str]:
    """Field columns of the catalogue, in table order (bookkeeping columns left out)."""
    return [row[1] for row in conn.execute("PRAGMA table_info(runs)") if not row[1].startswith("_")]


def upsert(conn: sqlite3.Connection, row: Mapping[str, Any], mtime_ns: int) -> bool:
    """Write ``row`` in one transaction, unless the catalogue holds a newer read of the same run.

    Returns whether the row was written.
    """
    with _transaction(conn):
        stored = conn.execute(f"SELECT {_MTIME} FROM runs WHERE run = ?", (row["run"],)).fetchone()
        if stored is not None and stored[0] > mtime_ns:
            return False  # a slower reader of an older state must not undo a newer row
        for name in set(row) - set(columns(conn)):
            conn.execute(f"ALTER TABLE runs ADD COLUMN {quote(name)}")
        names = [*row, _MTIME]
        conn.execute(
            f"INSERT OR REPLACE INTO runs ({', '.join(map(quote, names))}) VALUES ({', '.join('?' * len(names))})",
            [*row.values(), mtime_ns],
        )
    return True


def record(run_dir: str | Path) -> None:
    """Catalogue the run folder ``run_dir`` in the catalogue of its parent folder."""
    folder = Path(run_dir)
    mtime = source_mtime_ns(folder)
    with closing(connect(folder.parent)) as conn:
        upsert(conn, read_row(folder), mtime)


def run_folders(root: str | Path) -> list[Path]:
    """The run folders directly under ``root`` (sorted by name)."""
    with os.scandir(root) as entries:
        return sorted(Path(e.path) for e in entries if e.is_dir() and is_run_folder(Path(e.path)))


def reindex(
    root: str | Path, full: bool = False, progress: Optional[Callable[[Iterable[Path]], Iterable[Path]]] = None
) -> ReindexSummary:
    """Bring the catalogue of ``root`` in line with its run folders; remove rows whose folder is gone.

    Folders whose files are unchanged since they were catalogued are skipped unless ``full``.
    ``progress`` wraps the folder sequence (e.g. ``rich.progress.track``).
    """
    folders = run_folders(root)
    recorded = unchanged = 0
    with closing(connect(root)) as conn:
        known = dict(conn.execute(f"SELECT run, {_MTIME} FROM runs").fetchall())
        for folder in (progress(folders) if progress else folders):
            mtime = source_mtime_ns(folder)
            if not full and known.get(folder.name) == mtime:
                unchanged += 1
                continue
            recorded += upsert(conn, read_row(folder), mtime)
        gone = sorted(set(known) - {folder.name for folder in folders})
        with _transaction(conn):
            conn.executemany("DELETE FROM runs WHERE run = ?", [(name,) for name in gone])
    return ReindexSummary(recorded, unchanged, len(gone))


def select(
    conn: sqlite3.Connection, expressions: Mapping[str, str], where: str = "", params: Iterable[Any] = ()
) -> Iterator[tuple[Any, ...]]:
    """Rows of ``SELECT <expressions> FROM runs [WHERE where]``, by run name; ``expressions`` maps an
    output label to a trusted SQL expression."""
    items = ", ".join(f"{sql} AS {quote(label)}" for label, sql in expressions.items())
    condition = f" WHERE {where}" if where else ""
    return conn.execute(f"SELECT {items} FROM runs{condition} ORDER BY run", list(params))
