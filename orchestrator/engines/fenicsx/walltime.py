"""The wall-clock budget of a DOLFINx solve (``numerics.wall_time_limit``).

Under ``mpirun`` the parent kills the worker at the limit; a serial solve runs in grainflow's own
process, so it checks the budget itself, between continuation levels and between time steps: the
unit of work that is complete. Every rank must stop at the same point, so the check is collective.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

from mpi4py import MPI

from orchestrator.errors import SolverError


class WallTimeExceeded(SolverError):
    """The solve used its ``wall_time_limit``; the message says what was completed."""


@dataclass(frozen=True)
class WallClock:
    """A budget of ``limit`` wall-clock seconds from creation (None: no limit)."""

    limit: Optional[float] = None
    start: float = field(default_factory=time.monotonic)

    def elapsed(self) -> float:
        """Seconds since the budget started."""
        return time.monotonic() - self.start

    def check(self, comm: MPI.Comm, completed: Callable[[], str]) -> None:
        """Raise :class:`WallTimeExceeded` on every rank once any rank is past the limit.

        Parameters
        ----------
        comm
            The solve's communicator (every rank must call this at the same point).
        completed
            Describes what is complete so far, for the message (called only on expiry).

        Raises
        ------
        WallTimeExceeded
            Past the limit: ``wall_time_limit = L s reached after E s; completed: ...``.
        """
        if self.limit is None:
            return
        elapsed = self.elapsed()
        if comm.allreduce(elapsed > self.limit, op=MPI.LOR):
            raise WallTimeExceeded(f"wall_time_limit = {self.limit:g} s reached after {elapsed:.3g} s; "
                                   f"completed: {completed()}")


#: the budget of a solve without a limit
UNLIMITED = WallClock()
