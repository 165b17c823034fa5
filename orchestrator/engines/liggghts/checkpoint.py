"""Checkpoints of a LIGGGHTS silo discharge, and resuming from the last one.

During the discharge the deck writes a restart file every few recycling chunks
(``write_restart checkpoint.<step>.restart``: grains, box, pair style and the contact history of
pair and wall contacts, the state of the mass-flow counter and of the insertion fixes), then one
line ``cycle chunk time step [count]`` in ``checkpoints.txt``: a line names a restart file that is complete.
grainflow also asks for one when 10 minutes of wall time have passed since the last
(:class:`WallClockRequests`).

A rerun of an interrupted run (:func:`resume_point`) reads the last line, drops the rows of
``flow.txt`` and the snapshots of the particle dump written after it (the series stays
continuous: no gap, no duplicate), and runs a resume deck (the same template with ``resume``
set) that reads the restart file, declares the fixes again under the same IDs (LIGGGHTS keeps
no fix in a restart file, only their state) and continues the discharge loop at the next chunk.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from orchestrator.io.atomic import atomic_write_text

CHECKPOINTS_FILE = "checkpoints.txt"
RESTART_PATTERN = "checkpoint.*.restart"
#: recycling seeds of the rest of the cycle a resumed discharge starts in
RESUME_SEEDS_FILE = "seeds_resume.txt"
RESUME_DECK = "in.resume.liggghts"
#: default: the discharge in this many parts (a checkpoint between two) ...
DEFAULT_CHECKPOINTS = 4
#: ... and, whatever the interval, one at least every this many seconds of wall time [s], on
#: request of grainflow (:class:`WallClockRequests`): a killed thesis-size run loses 10 min at most
MAX_WALL_BETWEEN_CHECKPOINTS = 600.0
#: the file the deck includes after every chunk; it sets ``wall_due`` to 0, or to 1 for a checkpoint now
REQUEST_FILE = "checkpoint_request.in"
NO_REQUEST = "variable        wall_due string 0\n"
REQUEST = "variable        wall_due string 1\n"


@dataclass(frozen=True)
class Checkpoint:
    """A complete restart file of the discharge, written after ``chunk`` of ``cycle``."""

    cycle: int
    chunk: int
    step: int
    count: int  # grains counted by the flow counter so far (0 without the flow_rate output)
    restart_file: str  # in the work folder


@dataclass(frozen=True)
class ResumePoint:
    """Where a resume deck starts: the restart file and the next chunk of the discharge loop."""

    restart_file: str
    cycle: int
    chunk: int
    seed_file: str
    time: float  # of the checkpoint [s]
    count: int  # of the flow counter at the checkpoint


def checkpoint_chunks(interval: Optional[float], chunk_time: float, n_chunks: int) -> int:
    """Recycling chunks between two checkpoints by simulated time.

    Parameters
    ----------
    interval
        ``numerics.checkpoint_interval`` [s of simulated time]; None: the discharge in
        :data:`DEFAULT_CHECKPOINTS` parts.
    chunk_time
        Simulated time of one chunk [s].
    n_chunks
        Chunks of the discharge.

    Returns
    -------
    int
        At least 1.
    """
    if interval is not None:
        return max(1, round(interval / chunk_time))
    return max(1, math.ceil(n_chunks / DEFAULT_CHECKPOINTS))


class WallClockRequests:
    """Asks the running deck for a checkpoint once ``interval`` seconds of wall time have passed
    since the last one (or since the start): a thread rewrites :data:`REQUEST_FILE`, which the
    deck includes after every chunk, and withdraws the request once a checkpoint line appears.

    Parameters
    ----------
    work
        The run's work folder (the deck's current directory).
    interval
        Wall-clock seconds between two checkpoints at most; default
        :data:`MAX_WALL_BETWEEN_CHECKPOINTS` (read at the call).
    """

    def __init__(self, work: Path, interval: Optional[float] = None) -> None:
        self.work = work
        self.interval = MAX_WALL_BETWEEN_CHECKPOINTS if interval is None else interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="grainflow-checkpoint-clock", daemon=True)

    def _lines(self) -> int:
        try:
            return len((self.work / CHECKPOINTS_FILE).read_text().splitlines())
        except FileNotFoundError:
            return 0

    def _watch(self) -> None:
        seen, since, requested = self._lines(), time.monotonic(), False
        while not self._stop.wait(min(1.0, self.interval / 4)):
            lines = self._lines()
            if lines != seen:  # a checkpoint was written (by the schedule or on request)
                seen, since = lines, time.monotonic()
                if requested:
                    atomic_write_text(self.work / REQUEST_FILE, NO_REQUEST)
                    requested = False
            elif not requested and time.monotonic() - since >= self.interval:
                atomic_write_text(self.work / REQUEST_FILE, REQUEST)
                requested = True

    def __enter__(self) -> "WallClockRequests":
        atomic_write_text(self.work / REQUEST_FILE, NO_REQUEST)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        atomic_write_text(self.work / REQUEST_FILE, NO_REQUEST)


def last_checkpoint(work: Path) -> Optional[Checkpoint]:
    """The last checkpoint of ``work/checkpoints.txt`` whose restart file exists.

    Parameters
    ----------
    work
        The run's work folder.

    Returns
    -------
    Checkpoint or None
        None without a (complete) checkpoint.
    """
    try:
        lines = (work / CHECKPOINTS_FILE).read_text().splitlines()
    except FileNotFoundError:
        return None
    for line in reversed(lines):
        words = line.split()
        if len(words) not in (4, 5):  # a line cut by a kill
            continue
        try:
            cycle, chunk, step = int(words[0]), int(words[1]), int(words[3])
            count = round(float(words[4])) if len(words) == 5 else 0
        except ValueError:
            continue
        restart = f"checkpoint.{step}.restart"
        if (work / restart).is_file():
            return Checkpoint(cycle, chunk, step, count, restart)
    return None


def resume_point(checkpoint: Checkpoint, seed_cycles: int, cycle_chunks: int,
                 time_step: float) -> Optional[ResumePoint]:
    """The chunk after ``checkpoint``, or None if it was the last one of the discharge.

    Parameters
    ----------
    checkpoint
        The last checkpoint.
    seed_cycles, cycle_chunks
        Cycles of the discharge loop and chunks per cycle.
    time_step
        The deck's time step [s] (the checkpoint's time is its step times this).

    Returns
    -------
    ResumePoint or None
    """
    cycle, chunk = checkpoint.cycle, checkpoint.chunk + 1
    if chunk > cycle_chunks:
        cycle, chunk = cycle + 1, 1
    if cycle > seed_cycles:
        return None
    seed_file = RESUME_SEEDS_FILE if chunk > 1 else "seeds.txt"
    return ResumePoint(checkpoint.restart_file, cycle, chunk, seed_file, checkpoint.step * time_step,
                       checkpoint.count)


def truncate_flow(path: Path, time: float) -> int:
    """Drop the rows of the flow table ``path`` after ``time`` (the resumed run appends them again).

    Parameters
    ----------
    path
        ``work/flow.txt`` (comment lines start with ``#``; the first column is the time [s]).
    time
        The checkpoint's simulated time [s].

    Returns
    -------
    int
        Rows kept.
    """
    if not path.exists():
        return 0
    kept, rows = [], 0
    # a relative tolerance on the time: LIGGGHTS prints it to 6 digits, the checkpoint line too
    limit = time * (1.0 + 1e-9)
    for line in path.read_text().splitlines(keepends=True):
        if line.startswith("#"):
            kept.append(line)
            continue
        words = line.split()
        if not line.endswith("\n") or not words:  # cut by the kill
            continue
        if float(words[0]) <= limit:
            kept.append(line)
            rows += 1
    path.write_text("".join(kept))
    return rows


def truncate_dump(path: Path, step: int, every: int) -> None:
    """Drop the snapshots of the LIGGGHTS text dump ``path`` that the resumed run writes again.

    A dump declared anew writes a snapshot at its first step when the step is a multiple of its
    interval, so a snapshot at the checkpoint's own step goes too in that case.

    Parameters
    ----------
    path
        ``work/dump.grains`` (``ITEM: TIMESTEP`` opens each snapshot).
    step
        The checkpoint's time step.
    every
        Steps between two snapshots.
    """
    last_kept = step - 1 if step % every == 0 else step
    if not path.exists():
        return
    with open(path, "rb+") as handle:
        offset, cut = 0, None
        expect_step = False
        for line in handle:
            if not line.endswith(b"\n"):  # a line cut by the kill
                cut = offset if cut is None else cut
                break
            if expect_step:
                if int(line) > last_kept:
                    cut = start
                    break
                expect_step = False
            if line.startswith(b"ITEM: TIMESTEP"):
                start, expect_step = offset, True
            offset += len(line)
        if cut is not None:
            handle.truncate(cut)


def remove_restarts(work: Path) -> None:
    """Remove the restart files of a finished discharge (they only serve to resume it)."""
    for restart in work.glob(RESTART_PATTERN):
        restart.unlink(missing_ok=True)
