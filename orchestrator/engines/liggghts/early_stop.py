"""Stop a LIGGGHTS discharge once Q is known to the scene's target precision.

The deck of a scene with ``numerics.target_precision`` reads a control file (``stop.in``) after
every chunk of the discharge and leaves the loop once it says ``grainflow_stop = 1``. While
LIGGGHTS runs, :class:`PrecisionWatch` follows ``flow.txt`` (LIGGGHTS's ``fix print`` flushes each
row), asks :func:`~orchestrator.analysis.precision.discharge_precision` every
:data:`POLL_INTERVAL` seconds whether the target is met
(:func:`~orchestrator.analysis.precision.stop_discharge`, the same estimate as the run's reported
Q ± CI), and writes the control file when it is. The decision is taken on whole strides of the
record (:data:`CHECK_STRIDE`), not on whatever the watch found when it woke, and the analysis cuts
the record where it was taken: the rows LIGGGHTS wrote while the stop reached it (up to a poll
interval and a chunk) stay in ``work/flow.txt`` but are not analysed, so a scene gives the same
Q every time it runs.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Optional

import numpy as np

from orchestrator.analysis.precision import EarlyStop, stop_discharge
from orchestrator.engines.liggghts.deck import STOP_FILE_STOP
from orchestrator.io.atomic import atomic_write_text

#: Seconds of wall time between two looks at the flow record.
POLL_INTERVAL = 0.5
#: Rows the flow record needs before the first look (the window needs 20 samples, MSER keeps half).
MIN_ROWS = 40
#: The stop is decided on the record's first n rows, n = MIN_ROWS, MIN_ROWS + CHECK_STRIDE, …,
#: whenever the watch happens to look: the decision, and the record analysed (cut at it), are the
#: same every time the scene runs, although LIGGGHTS stops a little later each time.
CHECK_STRIDE = 5


def read_flow_rows(path: Path) -> np.ndarray:
    """The complete rows (time, count, mass, atoms, inside) of a flow record still being written.

    A last line without its newline is still being written and is left out; no file yet: no rows.
    """
    try:
        text = path.read_text()
    except FileNotFoundError:
        return np.empty((0, 5))
    lines = text.split("\n")[:-1]  # the part after the last newline is incomplete (or empty)
    rows = [line.split() for line in lines if line and not line.startswith("#")]
    rows = [r for r in rows if len(r) == 5]
    return np.array(rows, dtype=float) if rows else np.empty((0, 5))


class PrecisionWatch:
    """Follows ``flow_file`` and writes ``stop_file`` once Q meets ``target``.

    Run :meth:`follow` on a thread; it returns when ``done`` is set. :meth:`outcome` then says how
    the discharge ended.
    """

    def __init__(self, flow_file: Path, stop_file: Path, target: float, planned: float) -> None:
        self.flow_file, self.stop_file = flow_file, stop_file
        self.target, self.planned = target, planned
        self.decided_at: Optional[float] = None
        self.decided_rows: Optional[int] = None  # the record's rows the decision was made on
        self.relative_ci95: Optional[float] = None
        self._next_check = MIN_ROWS
        # wall clock when the first flow row was seen (the opening, to within POLL_INTERVAL) and
        # when LIGGGHTS ended: the discharge's wall time
        self._opened_wall: Optional[float] = None
        self._ended_wall: Optional[float] = None

    def follow(self, done: threading.Event) -> None:
        """Look at the record every POLL_INTERVAL s until ``done``; stop the run when it is known."""
        while not done.wait(POLL_INTERVAL):
            if self.decided_at is None:
                self._look()
        self._ended_wall = time.perf_counter()

    def _look(self) -> None:
        rows = read_flow_rows(self.flow_file)
        if rows.shape[0] and self._opened_wall is None:
            self._opened_wall = time.perf_counter()
        while self._next_check <= rows.shape[0]:
            n = self._next_check
            t = rows[:n, 0] - rows[0, 0]
            precision = stop_discharge(t, rows[:n, 1], self.target)
            if precision is not None:
                self.decided_at, self.decided_rows = float(t[-1]), n
                self.relative_ci95 = precision.rate.relative_ci95
                atomic_write_text(self.stop_file, STOP_FILE_STOP)
                return
            self._next_check += CHECK_STRIDE

    def outcome(self, simulated: float) -> EarlyStop:
        """How the discharge ended, once :meth:`follow` has returned: ``simulated`` s after the
        opening."""
        if self._opened_wall is None or self._ended_wall is None:
            wall = math.nan
        else:
            wall = self._ended_wall - self._opened_wall
        return EarlyStop(self.target, self.planned, simulated, wall, self.decided_at, self.relative_ci95)
