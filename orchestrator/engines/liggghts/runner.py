"""Running LIGGGHTS: subprocess, live progress from thermo output, wall-clock limit, failures.

LIGGGHTS writes its screen through C stdio: into a pipe that is block-buffered, and an
``MPI_Abort`` (how LIGGGHTS stops on most errors) discards the buffer, so the ERROR line would be
lost. The process is therefore started under ``stdbuf -oL -eL`` (line-buffered), and the screen
text — complete up to the failure — is what grainflow parses and archives. LIGGGHTS's own log file
is kept too, but it is block-buffered and may be truncated after an abort.
"""

from __future__ import annotations

import math
import os
import queue
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from orchestrator.engines.base import ProgressCallback, no_progress
from orchestrator.environment import LIGGGHTS_EXECUTABLE
from orchestrator.errors import MissingDependencyError, SolverError

#: Lines of screen output quoted in a SolverError.
LOG_TAIL_LINES = 40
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
    """``liggghts -in deck`` (or under ``mpirun -np N``), line-buffered through ``stdbuf``."""
    exe = shutil.which(LIGGGHTS_EXECUTABLE)
    if exe is None:
        raise MissingDependencyError("liggghts not found on PATH: apt-get install liggghts (or: make demo)")
    command = [exe, "-in", deck, "-log", log, "-echo", "none", "-nocite"]
    if np_ > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            raise MissingDependencyError("mpirun not found: apt-get install openmpi-bin")
        prefix = [mpirun, "-np", str(np_)]
        if os.geteuid() == 0:
            prefix += ["--allow-run-as-root", "--oversubscribe"]
        command = prefix + command
    stdbuf = shutil.which("stdbuf")
    return ([stdbuf, "-oL", "-eL"] if stdbuf else []) + command


#: Environment variables an MPI singleton sets (grainflow may have initialised MPI by importing
#: dolfinx/petsc4py): a child ``mpirun`` that inherits them exits at once with code 1 and no output.
_MPI_ENV_PREFIXES = ("OMPI_", "PMIX_", "OPAL_", "ORTE_", "HYDRA_", "PMI_")


def child_environment() -> dict[str, str]:
    """The environment for LIGGGHTS: Python's view of it (MPI_Init's C-level setenv calls are not
    in ``os.environ``), without any MPI launcher variables."""
    return {k: v for k, v in os.environ.items() if not k.startswith(_MPI_ENV_PREFIXES)}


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


def _tail(lines: list[str], n: int = LOG_TAIL_LINES) -> str:
    return "".join(lines[-n:])


def _format_eta(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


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

    ``total_time`` [s] is the simulated time expected (for the fraction and ETA). The screen is
    streamed into ``screen_path`` as it arrives (line-buffered), so a killed run keeps its output.
    Failures: non-zero exit, an ``ERROR`` line, lost atoms, neighbour overflow, NaN/inf in a
    thermo row, more than DANGEROUS_BUILDS_MAX dangerous builds, the wall-clock limit.
    """
    command = liggghts_command(deck.name, np_, "log.liggghts")
    start = time.perf_counter()
    proc = subprocess.Popen(
        command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        text=True, encoding="utf-8", errors="replace",  # a stray byte must not kill the reader
        bufsize=1, env=child_environment(), start_new_session=True,  # own process group: mpirun ranks die with it
    )
    if on_start is not None:
        on_start(proc)
    lines: queue.Queue[Optional[str]] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        try:
            for text in proc.stdout:
                lines.put(text)
        finally:  # whatever happens to the reader, the main loop must learn the output has ended
            lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    screen: list[str] = []
    state = ThermoState()
    dangerous = 0
    failure: Optional[str] = None
    eof = False
    last_report = 0.0
    sink = open(screen_path, "w", encoding="utf-8", buffering=1) if screen_path else None  # line-buffered
    try:
        while True:
            elapsed = time.perf_counter() - start
            if wall_time_limit is not None and elapsed > wall_time_limit:
                failure = f"wall-clock limit of {wall_time_limit:g} s reached at t = {state.time:g} s (simulated)"
                break
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                continue
            if line is None:
                eof = True
                break
            screen.append(line)
            if sink:
                sink.write(line)
            row = parse_thermo_line(line, state)
            if row is not None and not all(math.isfinite(v) for v in row.values()):
                failure = f"non-finite thermo values at step {state.step}: {line.strip()}"
                break
            found = _DANGEROUS.search(line)
            if found:
                dangerous += int(found.group(1))
                if dangerous > DANGEROUS_BUILDS_MAX:
                    failure = f"{dangerous} dangerous neighbour-list builds (more than {DANGEROUS_BUILDS_MAX})"
                    break
            if failure is None:
                # LIGGGHTS stops by itself after these: keep reading, for the whole message
                failure = _match_failure(line)
            if failure is not None:
                continue
            if row is not None and total_time and elapsed - last_report >= PROGRESS_INTERVAL:
                last_report = elapsed
                fraction = min(state.time / total_time, 1.0)
                rate = state.step / elapsed if elapsed > 0 else 0.0
                eta = elapsed * (1 - fraction) / fraction if fraction > 0 else math.inf
                progress(fraction, f"t = {state.time:.4g} s, {rate:.0f} steps/s, ETA {_format_eta(eta)}")
    finally:
        if eof:  # the output is closed: the process is ending on its own
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        if proc.poll() is None:  # a limit, NaN or an interrupt: stop the whole process group
            os.killpg(proc.pid, signal.SIGKILL)
        returncode = proc.wait()
        while not eof:  # stopped early: what the process wrote before it ended (the ERROR line of an abort)
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                break
            if line is None:
                break
            screen.append(line)
            if sink:
                sink.write(line)
            failure = failure or _match_failure(line)
        if sink:
            sink.close()
    wall = time.perf_counter() - start
    if failure is None and returncode != 0:
        failure = f"liggghts exited with code {returncode}" + (
            f" (killed by signal {-returncode})" if returncode < 0 else ""
        )
    if failure is not None:
        raise SolverError(f"LIGGGHTS failed: {failure}", _tail(screen))
    progress(1.0, f"done in {wall:.1f} s")
    warnings = sorted({line.strip() for line in screen if line.startswith("WARNING")})
    return RunOutcome(returncode, wall, "".join(screen), dangerous, state.rows, warnings)
