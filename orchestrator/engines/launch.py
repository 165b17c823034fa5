"""Starting a solver process: the MPI launch, a clean environment, a child that dies with grainflow.

Both solvers that run as separate processes (LIGGGHTS, and DOLFINx under ``mpirun``) start here,
so they get the same rules:

* **MPI**: ``mpirun -np N --oversubscribe`` (OpenMPI, Debian's ``openmpi-bin``: more ranks than
  cores is the user's choice, not an error), plus ``--allow-run-as-root`` only when running as
  root (OpenMPI refuses root without it; adding it otherwise hides nothing but is noise);
* **environment**: grainflow may itself be an MPI singleton (importing dolfinx, petsc4py or
  mpi4py initialises MPI), and a child ``mpirun`` that inherits its OpenMPI/PMIx variables thinks
  it is nested and exits at once with code 1 and no output: :func:`child_environment` drops them;
* **process group**: the child starts its own session, so stopping it (:func:`stop`) kills the
  MPI ranks with it and a Ctrl-C in the terminal reaches grainflow only, which then stops it;
* **parent death**: in its own session the child would outlive a ``kill -9`` of grainflow. It is
  started under ``setpriv --pdeathsig KILL`` (util-linux, always on Debian): Linux sends it
  SIGKILL as soon as the thread that started it dies. Under ``mpirun`` the death signal reaches
  ``mpirun``, whose ranks then abort on losing their launcher.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path
from typing import IO, Optional, Sequence

from orchestrator.errors import MissingDependencyError, SolverError

#: Variables of an MPI process (OpenMPI, PMIx, OPAL/ORTE, MPICH's Hydra and PMI) that a child
#: launcher must not inherit.
MPI_ENV_PREFIXES = ("OMPI_", "PMIX_", "OPAL_", "ORTE_", "HYDRA_", "PMI_")
#: Lines of a solver's log quoted in a SolverError.
LOG_TAIL_LINES = 40


def child_environment() -> dict[str, str]:
    """The environment of a solver process.

    Returns
    -------
    dict
        Python's view of the environment (MPI_Init's C-level setenv calls are not in
        ``os.environ``) without the variables of :data:`MPI_ENV_PREFIXES`.
    """
    return {k: v for k, v in os.environ.items() if not k.startswith(MPI_ENV_PREFIXES)}


def executable(name: str, hint: str) -> str:
    """The path of ``name`` on PATH.

    Raises
    ------
    MissingDependencyError
        If it is not there; the message ends with ``hint`` (how to install it).
    """
    path = shutil.which(name)
    if path is None:
        raise MissingDependencyError(f"{name} not found on PATH: {hint}")
    return path


def mpi_command(np_: int, command: Sequence[str]) -> list[str]:
    """``command`` as it is launched on ``np_`` ranks: unchanged for one, under ``mpirun`` else.

    Raises
    ------
    MissingDependencyError
        If ``np_ > 1`` and ``mpirun`` is not installed.
    """
    if np_ <= 1:
        return list(command)
    prefix = [executable("mpirun", "apt-get install openmpi-bin"), "-np", str(np_), "--oversubscribe"]
    if os.geteuid() == 0:
        prefix.append("--allow-run-as-root")
    return prefix + list(command)


def _dies_with_parent(command: Sequence[str]) -> list[str]:
    setpriv = shutil.which("setpriv")
    return ([setpriv, "--pdeathsig", "KILL", "--"] if setpriv else []) + list(command)


def start(command: Sequence[str], cwd: Optional[Path] = None, stdout: Optional[IO[str]] = None,
          text: bool = True) -> subprocess.Popen:
    """Start a solver process under the rules of this module.

    Parameters
    ----------
    command : sequence of str
        The command (already under :func:`mpi_command` if it runs on several ranks).
    cwd : Path, optional
        Its working directory.
    stdout : file, optional
        Where its output (stdout and stderr together) goes; None: a pipe, line-buffered text
        read as UTF-8 with bad bytes replaced (a stray byte must not kill the reader).
    text : bool
        Whether a pipe carries text.

    Returns
    -------
    subprocess.Popen
    """
    pipe = stdout is None
    return subprocess.Popen(
        _dies_with_parent(command), cwd=cwd, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE if pipe else stdout, stderr=subprocess.STDOUT,
        text=text if pipe else None, encoding="utf-8" if pipe and text else None,
        errors="replace" if pipe and text else None, bufsize=1 if pipe and text else -1,
        env=child_environment(), start_new_session=True,
    )


def stop(proc: subprocess.Popen) -> int:
    """Kill ``proc``'s whole process group (its MPI ranks too) if it still runs; its exit code."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:  # ended between the poll and the kill
            pass
    return proc.wait()


def log_tail(log: Path, lines: int = LOG_TAIL_LINES) -> str:
    """The last ``lines`` lines of the text file ``log`` (bad bytes replaced)."""
    return "\n".join(log.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:])


def run_logged(command: Sequence[str], log: Path, timeout: Optional[float] = None,
               cwd: Optional[Path] = None) -> int:
    """Run ``command`` to its end with its output in ``log``.

    Parameters
    ----------
    command : sequence of str
        As for :func:`start`.
    log : Path
        Receives stdout and stderr.
    timeout : float, optional
        Wall-clock limit [s].
    cwd : Path, optional
        Working directory.

    Returns
    -------
    int
        The exit code.

    Raises
    ------
    SolverError
        If the wall-clock limit is reached (the process group is killed first).
    """
    with open(log, "w", encoding="utf-8") as handle:
        proc = start(command, cwd, stdout=handle)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop(proc)
            raise SolverError(f"wall-clock limit of {timeout:g} s reached: {Path(command[0]).name} stopped",
                              log_tail(log))
        finally:
            stop(proc)  # an interrupt while waiting must not leave it running
