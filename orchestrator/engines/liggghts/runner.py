"""Running LIGGGHTS: subprocess, live progress from thermo output, wall-clock limit, failures.

The process is started by :mod:`orchestrator.engines.launch` (MPI, environment, its own process
group, death with grainflow). LIGGGHTS writes its screen through C stdio: into a pipe that is block-buffered, and an
``MPI_Abort`` (how LIGGGHTS stops on most errors) discards the buffer, so the ERROR line would be
lost. The process is therefore started under ``stdbuf -oL -eL`` (line-buffered), and the screen
text — complete up to the failure — is what grainflow parses and archives. LIGGGHTS's own log file
is kept too, but it is block-buffered and may be truncated after an abort.
"""

from __future__ import annotations

import contextlib
import math
import queue
import re
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, TextIO

from orchestrator.engines import launch
from orchestrator.engines.base import ProgressCallback, no_progress
from orchestrator.environment import LIGGGHTS_EXECUTABLE
from orchestrator.errors import SolverError

#: Dangerous neighbour-list builds tolerated per run (a dangerous build may miss contacts).
DANGEROUS_BUILDS_MAX = 0
#: Seconds between two progress callbacks.
PROGRESS_INTERVAL = 0.5

_FAILURE_PATTERNS: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"Lost atoms", re.I), "lost atoms (time step too large or grains escaping the box?)"),
    (re.compile(r"neighbor list overflow|neigh_modify one", re.I), "neighbour list overflow"),
    (re.compile(r"^ERROR", re.M), "LIGGGHTS error"),
)
_DANGEROUS = re.compile(r"Dangerous builds\s*=\s*(\d+)")
_NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|nan|inf|-nan)"


@dataclass
class ThermoState:
    """What the thermo output has said so far."""

    columns: list[str] = field(default_factory=list)
    time: float = 0.0  # simulated time [s]
    step: int = 0
    atoms: Optional[int] = None
    rows: int = 0


def parse_thermo_line(line: str, state: ThermoState) -> Optional[dict[str, float]]:
    """Update ``state`` from one screen line; returns the row if it is a thermo row.

    A header (``Step Time Atoms ...``) sets the columns; a row has as many numbers as columns.
    """
    words = line.split()
    if not words:
        return None
    if words[0] == "Step":
        state.columns = words
        return None
    if not state.columns or len(words) != len(state.columns):
        return None
    if not all(re.fullmatch(_NUMBER, w, re.I) for w in words):
        return None
    row = {name: float(w) for name, w in zip(state.columns, words)}
    state.rows += 1
    state.step = int(row.get("Step", state.step))
    state.time = row.get("Time", state.time)
    if "Atoms" in row and math.isfinite(row["Atoms"]):
        state.atoms = int(row["Atoms"])
    return row


def liggghts_command(deck: str, np_: int, log: str) -> list[str]:
    """``liggghts -in deck`` (under ``mpirun -np N`` if ``np_ > 1``), line-buffered through ``stdbuf``.

    Raises
    ------
    MissingDependencyError
        If LIGGGHTS (or, for ``np_ > 1``, mpirun) is not installed.
    """
    exe = launch.executable(LIGGGHTS_EXECUTABLE, "apt-get install liggghts (or: make demo)")
    command = launch.mpi_command(np_, [exe, "-in", deck, "-log", log, "-echo", "none", "-nocite"])
    stdbuf = shutil.which("stdbuf")
    return ([stdbuf, "-oL", "-eL"] if stdbuf else []) + command


@dataclass
class RunOutcome:
    """A finished LIGGGHTS run: exit code, wall time, the screen text and dangerous builds."""

    returncode: int
    wall_seconds: float
    screen: str
    dangerous_builds: int
    thermo_rows: int
    warnings: list[str]


def _match_failure(line: str) -> Optional[str]:
    for pattern, label in _FAILURE_PATTERNS:
        if pattern.search(line):
            return f"{label}: {line.strip()}"
    return None


def _format_eta(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


@dataclass
class _Screen:
    """LIGGGHTS's screen as it arrives: kept, streamed to a file, and scanned for failures."""

    sink: Optional[TextIO]
    lines: list[str] = field(default_factory=list)
    state: ThermoState = field(default_factory=ThermoState)
    dangerous: int = 0
    failure: Optional[str] = None
    stop_now: bool = False  # a failure LIGGGHTS will not stop on by itself

    def take(self, line: str) -> Optional[dict[str, float]]:
        """Keep ``line``, record the first failure it shows; its thermo row, if it is one."""
        self.lines.append(line)
        if self.sink is not None:
            self.sink.write(line)
        row = parse_thermo_line(line, self.state)
        found = _DANGEROUS.search(line)
        if found:
            self.dangerous += int(found.group(1))
        if self.failure is not None:
            return row
        if row is not None and not all(math.isfinite(v) for v in row.values()):
            self.failure, self.stop_now = f"non-finite thermo values at step {self.state.step}: {line.strip()}", True
        elif self.dangerous > DANGEROUS_BUILDS_MAX:
            self.failure = f"{self.dangerous} dangerous neighbour-list builds (more than {DANGEROUS_BUILDS_MAX})"
            self.stop_now = True
        else:  # LIGGGHTS stops by itself after these: keep reading, for the whole message
            self.failure = _match_failure(line)
        return row

    def tail(self, n: int = launch.LOG_TAIL_LINES) -> str:
        return "".join(self.lines[-n:])


def _pump(proc: subprocess.Popen) -> queue.Queue[Optional[str]]:
    """A queue of ``proc``'s output lines, filled by a reader thread; None once the output ends."""
    lines: queue.Queue[Optional[str]] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        try:
            for text in proc.stdout:
                lines.put(text)
        finally:  # whatever happens to the reader, the main loop must learn the output has ended
            lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return lines


def _follow(lines: queue.Queue[Optional[str]], screen: _Screen, start: float, total_time: Optional[float],
            progress: ProgressCallback, wall_time_limit: Optional[float]) -> bool:
    """Read the screen until its end (True) or a reason to stop LIGGGHTS (False), reporting progress."""
    last_report = 0.0
    while True:
        elapsed = time.perf_counter() - start
        if wall_time_limit is not None and elapsed > wall_time_limit:
            screen.failure = f"wall-clock limit of {wall_time_limit:g} s reached at t = {screen.state.time:g} s (simulated)"
            return False
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            continue
        if line is None:
            return True
        row = screen.take(line)
        if screen.stop_now:
            return False
        if screen.failure is None and row is not None and total_time and elapsed - last_report >= PROGRESS_INTERVAL:
            last_report = elapsed
            state = screen.state
            fraction = min(state.time / total_time, 1.0)
            rate = state.step / elapsed if elapsed > 0 else 0.0
            eta = elapsed * (1 - fraction) / fraction if fraction > 0 else math.inf
            progress(fraction, f"t = {state.time:.4g} s, {rate:.0f} steps/s, ETA {_format_eta(eta)}")


def _finish(proc: subprocess.Popen, lines: queue.Queue[Optional[str]], screen: _Screen, ended: bool) -> int:
    """Let a process whose output has ended exit, stop one that still runs, and read what it
    wrote before it ended (the ERROR line of an abort); its exit code."""
    if ended:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
    returncode = launch.stop(proc)
    while not ended:
        try:
            line = lines.get(timeout=1.0)
        except queue.Empty:
            break
        if line is None:
            break
        screen.take(line)
    return returncode


def run_liggghts(
    deck: Path,
    cwd: Path,
    np_: int = 1,
    total_time: Optional[float] = None,
    progress: ProgressCallback = no_progress,
    wall_time_limit: Optional[float] = None,
    screen_path: Optional[Path] = None,
    on_start: Optional[Callable[[subprocess.Popen], None]] = None,
) -> RunOutcome:
    """Run ``deck`` in ``cwd``; report progress from thermo rows; raise SolverError on failure.

    Parameters
    ----------
    deck : Path
        The input deck (run as ``-in deck.name`` in ``cwd``).
    cwd : Path
        Working directory: the deck's files are read and LIGGGHTS's outputs written there.
    np_ : int
        MPI ranks.
    total_time : float, optional
        Simulated time expected [s] (for the fraction and ETA of ``progress``).
    progress : callable
        ``progress(fraction, message)``, every PROGRESS_INTERVAL s at most.
    wall_time_limit : float, optional
        Wall-clock limit [s].
    screen_path : Path, optional
        Receives the screen as it arrives (line-buffered), so a killed run keeps its output.
    on_start : callable, optional
        Called with the process once it is started.

    Returns
    -------
    RunOutcome

    Raises
    ------
    SolverError
        Non-zero exit, an ``ERROR`` line, lost atoms, neighbour overflow, NaN/inf in a thermo row,
        more than DANGEROUS_BUILDS_MAX dangerous builds, the wall-clock limit; with the screen's tail.
    """
    command = liggghts_command(deck.name, np_, "log.liggghts")
    start = time.perf_counter()
    proc = launch.start(command, cwd)
    if on_start is not None:
        on_start(proc)
    lines = _pump(proc)
    sink = open(screen_path, "w", encoding="utf-8", buffering=1) if screen_path else contextlib.nullcontext()
    with sink as handle:
        screen = _Screen(handle)
        ended = False
        try:
            ended = _follow(lines, screen, start, total_time, progress, wall_time_limit)
        finally:  # a limit, NaN or an interrupt: stop the whole process group
            returncode = _finish(proc, lines, screen, ended)
    wall = time.perf_counter() - start
    failure = screen.failure
    if failure is None and returncode != 0:
        failure = f"liggghts exited with code {returncode}" + (
            f" (killed by signal {-returncode})" if returncode < 0 else ""
        )
    if failure is not None:
        raise SolverError(f"LIGGGHTS failed: {failure}", screen.tail())
    progress(1.0, f"done in {wall:.1f} s")
    warnings = sorted({line.strip() for line in screen.lines if line.startswith("WARNING")})
    return RunOutcome(returncode, wall, "".join(screen.lines), screen.dangerous, screen.state.rows, warnings)
