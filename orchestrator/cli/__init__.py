"""The ``grainflow`` command line: one module per command, registered here.

Exit codes: 0 success, 1 a solver or environment failure, 2 bad input (nothing was run).
``--json`` prints exactly one JSON object on stdout; human messages go to stderr
(:mod:`orchestrator.cli.output`).
"""

from __future__ import annotations

import sys

import typer

from orchestrator.cli.check import check
from orchestrator.cli.deck import deck
from orchestrator.cli.output import emit_json
from orchestrator.cli.report import report
from orchestrator.cli.run import run
from orchestrator.cli.runs import runs_app
from orchestrator.cli.study import study
from orchestrator.cli.theory import theory_app
from orchestrator.cli.validate import validate

app = typer.Typer(
    name="grainflow",
    help=(
        "Dense granular flow with LIGGGHTS (DEM) and DOLFINx (µ(I) continuum).\n\n"
        "Write a scene (TOML), run it, read the results folder. Typical session:\n\n"
        "  grainflow check                       # what is installed\n\n"
        "  grainflow run workflows/scenes/couette_fenicsx.toml\n\n"
        "  grainflow run silo.toml --set geometry.orifice_x=0.003 --np 2\n\n"
        "  grainflow report results/*            # compare runs\n\n"
        "Exit codes: 0 ok, 1 solver/environment failure, 2 bad input."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[m]", "[fit]" are units and TOML tables, not markup
)
for command in (run, validate, deck, study, report, check):
    app.command()(command)
app.add_typer(theory_app, name="theory")
app.add_typer(runs_app, name="runs")

#: click's base exception class, whichever click typer runs on (PyPI typer vendors its own copy)
ClickException = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


def main() -> None:  # console-script entry point
    """Run the command line; a usage error with ``--json`` is also one JSON object on stdout."""
    try:
        code = app(standalone_mode=False)
    except ClickException as exc:  # bad options: click's message, exit 2, never a traceback
        if "--json" in sys.argv[1:]:
            emit_json({"status": "error", "error": exc.format_message(), "exit_code": exc.exit_code})
        exc.show()
        sys.exit(exc.exit_code)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)
