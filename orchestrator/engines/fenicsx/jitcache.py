"""Stale locks in DOLFINx's JIT form cache: found and removed before a solve, explained after a timeout.

FFCx (0.5 and 0.9 alike) marks a form module as "being compiled" by creating ``<module>.c`` in
the cache folder (``~/.cache/fenics`` by default, :func:`compat.jit_settings`) and as "ready" by
``<module>.c.cached`` once the compiler is done. A process killed in between leaves the ``.c``
without its ready file, and every later compile of that form waits the JIT timeout (10 s) for a
compile that will never end, then fails with "JIT compilation timed out".

Before compiling, grainflow removes every such lock older than :data:`STALE_LOCK_AGE`; a lock
younger than that may be a compile in progress in another process and is left alone. If a
solve still times out on one, the lock waited on for the whole timeout is removed and a
:class:`SolverError` says so: the next run compiles the form afresh.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path
from typing import Optional

from orchestrator.errors import SolverError

#: [s] a compile lock older than this is stale. The largest form grainflow compiles (the 2-D µ(I)
#: Taylor–Hood Jacobian) takes a few seconds to compile here; two minutes leaves a wide margin for
#: a loaded machine, and is far shorter than the time a user takes to notice and rerun.
STALE_LOCK_AGE = 120.0
_TIMEOUT_MESSAGE = "JIT compilation timed out"
_LOCK_IN_MESSAGE = re.compile(r"remove (\S+\.c)\b")


def _ready_marker(lock: Path) -> Path:
    return lock.with_name(lock.name + ".cached")


def stale_locks(cache_dir: Path, older_than: float = STALE_LOCK_AGE, now: Optional[float] = None) -> list[Path]:
    """Compile locks in ``cache_dir`` that no compile will ever complete.

    Parameters
    ----------
    cache_dir
        The JIT cache folder.
    older_than
        Age [s] (by modification time) past which a lock without its ready file is stale.
    now
        Current time [s since the epoch]; default ``time.time()``.

    Returns
    -------
    list of Path
        The ``<module>.c`` files without ``<module>.c.cached`` older than ``older_than``, sorted.
    """
    now = time.time() if now is None else now
    found = []
    for lock in cache_dir.glob("*.c"):
        try:
            if not _ready_marker(lock).exists() and now - lock.stat().st_mtime > older_than:
                found.append(lock)
        except FileNotFoundError:  # completed or removed by another process meanwhile
            continue
    return sorted(found)


def _remove(lock: Path) -> None:
    """Remove a compile lock and the partial build beside it (``.o``, an ``.so`` without ready file)."""
    module = lock.name.removesuffix(".c")
    for leftover in [lock, *lock.parent.glob(f"{module}.*o")]:
        leftover.unlink(missing_ok=True)


def remove_stale_locks(cache_dir: Path) -> list[Path]:
    """Remove :func:`stale_locks` of ``cache_dir`` and say so on stderr.

    Parameters
    ----------
    cache_dir
        The JIT cache folder.

    Returns
    -------
    list of Path
        The locks removed.
    """
    removed = stale_locks(cache_dir) if cache_dir.is_dir() else []
    for lock in removed:
        _remove(lock)
    if removed:
        print(f"grainflow: removed {len(removed)} stale DOLFINx JIT lock(s) left by a killed compile in "
              f"{cache_dir}: {', '.join(p.name for p in removed)}", file=sys.stderr, flush=True)
    return removed


def is_jit_timeout(exc: BaseException) -> bool:
    """Whether ``exc`` is FFCx giving up on a compile lock (raw, or wrapped by DOLFINx under MPI)."""
    return _TIMEOUT_MESSAGE in str(exc)


def timeout_error(exc: BaseException, cache_dir: Path, timeout: float) -> SolverError:
    """The :class:`SolverError` for a JIT timeout, after removing the lock it waited on.

    Parameters
    ----------
    exc
        The TimeoutError (or DOLFINx's RuntimeError around it) naming the lock.
    cache_dir
        The JIT cache folder.
    timeout
        The JIT timeout [s] that ran out.

    Returns
    -------
    SolverError
        Says which lock was waited on, that it was removed, and that a rerun compiles the form.
    """
    match = _LOCK_IN_MESSAGE.search(str(exc))
    lock = Path(match.group(1)) if match else None
    if lock is not None and not _ready_marker(lock).exists():
        _remove(lock)
        fixed = "removed it: run again and the form is compiled afresh"
    else:
        fixed = f"could not tell which lock: remove the '*.c' files without '*.c.cached' in {cache_dir}"
    where = lock.name if lock is not None else "a form"
    return SolverError(
        f"DOLFINx JIT compilation timed out after {timeout:g} s waiting for {where} in {cache_dir}: "
        f"the lock of a compile that was killed (or is still running elsewhere); {fixed}")
