"""``grainflow check``: what is installed (solvers, MPI, Python libraries)."""

from __future__ import annotations

import typer

from orchestrator.cli.output import JsonOption, emit_json, err


def check(as_json: bool = JsonOption) -> None:
    """Report what is installed (LIGGGHTS, MPI, DOLFINx, PETSc, numba); exit 1 if something is missing."""
    from orchestrator.environment import DEBIAN_PACKAGES, detect

    env = detect()
    if as_json:
        emit_json(env.to_dict())
    else:
        typer.echo(f"grainflow {env.grainflow} on Python {env.python} ({env.platform})")
        for c in env.components:
            mark = "ok     " if c.found else "MISSING"
            where = f"  {c.location}" if c.location else ""
            typer.echo(f"  {mark} {c.name:10s} {c.version or '':10s}{where}")
            if not c.found and c.hint:
                typer.echo(f"          hint: {c.hint}")
    if not env.ok:
        err.print(f"install what is missing with: make demo (Debian packages: {DEBIAN_PACKAGES})")
        raise typer.Exit(1)
