"""What is installed: solver executables and library versions (for `grainflow check` and manifests)."""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import platform
import re
import shutil
import subprocess
from dataclasses import asdict, dataclass, field
from typing import Optional

import orchestrator

LIGGGHTS_EXECUTABLE = "liggghts"
DEBIAN_PACKAGES = "liggghts python3-dolfinx python3-petsc4py python3-numba openmpi-bin"


@dataclass(frozen=True)
class Component:
    """One dependency: whether it was found, its version and where."""

    name: str
    found: bool
    version: Optional[str] = None
    location: Optional[str] = None
    hint: Optional[str] = None


@dataclass(frozen=True)
class Environment:
    """Everything `grainflow check` reports."""

    grainflow: str
    python: str
    platform: str
    host: str
    components: list[Component] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(c.found for c in self.components)

    def to_dict(self) -> dict:
        data = asdict(self)
        data["ok"] = self.ok
        return data


#: importable module → distribution name in the package metadata
DISTRIBUTIONS = {
    "dolfinx": "fenics-dolfinx",
    "petsc4py": "petsc4py",
    "numba": "numba",
    "numpy": "numpy",
    "scipy": "scipy",
}


def _module(name: str, dist: str) -> Component:
    """Import ``name`` for real (what `grainflow check` must prove), reporting its version."""
    try:
        module = importlib.import_module(name)
    except Exception as exc:  # an import can fail with anything (ABI errors included)
        return Component(name, False, hint=f"install {dist} ({type(exc).__name__}: {exc})")
    version = getattr(module, "__version__", None)
    return Component(name, True, str(version) if version else None, getattr(module, "__file__", None))


def liggghts_component() -> Component:
    """Locate ``liggghts`` and read its version banner."""
    path = shutil.which(LIGGGHTS_EXECUTABLE)
    if path is None:
        return Component("liggghts", False, hint="apt-get install liggghts (or: make demo)")
    try:  # -log none: otherwise LIGGGHTS leaves a log.liggghts in the caller's folder
        banner = subprocess.run(
            [path, "-h", "-log", "none"],
            capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL,
        ).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        return Component("liggghts", False, location=path, hint=f"cannot run {path}: {exc}")
    match = re.search(r"Version\s+LIGGGHTS-\w+\s+([\d.]+)", banner)
    return Component("liggghts", True, match.group(1) if match else None, path)


def mpi_component() -> Component:
    """Locate ``mpirun`` and read its version."""
    path = shutil.which("mpirun")
    if path is None:
        return Component("mpi", False, hint="apt-get install openmpi-bin")
    out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30).stdout
    match = re.search(r"\(Open MPI\)\s+([\d.]+)", out) or re.search(r"([\d]+\.[\d.]+)", out)
    return Component("mpi", True, match.group(1) if match else None, path)


def installed_versions() -> dict[str, Optional[str]]:
    """Versions from package metadata, without importing anything (cheap enough for every run's
    manifest: importing dolfinx, petsc4py and numba costs about 2 s)."""
    versions: dict[str, Optional[str]] = {}
    for module, dist in DISTRIBUTIONS.items():
        try:
            versions[module] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[module] = None
    return versions


@functools.lru_cache(maxsize=1)
def manifest_versions() -> dict[str, Optional[str]]:
    """What a run's manifest records: grainflow, Python, LIGGGHTS, MPI and the Python libraries."""
    return {
        "grainflow": orchestrator.__version__,
        "python": platform.python_version(),
        "liggghts": liggghts_component().version,
        "mpi": mpi_component().version,
        **installed_versions(),
    }


@functools.lru_cache(maxsize=1)
def detect() -> Environment:
    """Probe the machine once per process."""
    components = [
        liggghts_component(),
        mpi_component(),
        _module("dolfinx", "python3-dolfinx (Debian); not usable from PyPI"),
        _module("petsc4py", "python3-petsc4py (Debian)"),
        _module("numba", "python3-numba (Debian)"),
        _module("numpy", "numpy"),
        _module("scipy", "scipy"),
    ]
    return Environment(
        grainflow=orchestrator.__version__,
        python=platform.python_version(),
        platform=platform.platform(),
        host=platform.node(),
        components=components,
    )
