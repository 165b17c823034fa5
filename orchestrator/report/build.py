"""``build_report``: read run directories, write the summary files, figures and index.html."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from orchestrator.errors import InputError
from orchestrator.figures import plt
from orchestrator.io.atomic import atomic_write, atomic_write_json, atomic_write_text
from orchestrator.report.figures import comparison_figures
from orchestrator.report.html import render_page, run_section
from orchestrator.report.records import read_run
from orchestrator.report.summary import summary_table


def build_report(run_dirs: list[str | Path], out: str | Path) -> Path:
    """Write ``out/index.html`` comparing ``run_dirs``; returns its path.

    Also writes ``out/summary.csv``, ``out/summary.json`` and ``out/figures/*.png``.

    Raises
    ------
    InputError
        Without run directories, or for a folder that is not a run directory.
    OSError
        If ``out`` cannot be created or written.
    """
    if not run_dirs:
        raise InputError("report: give at least one run directory")
    records = [read_run(p) for p in run_dirs]
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    table = summary_table(records)
    atomic_write_text(out / "summary.csv", table.to_csv(index=False, float_format="%.10g"))
    atomic_write_json(out / "summary.json", json.loads(table.to_json(orient="records")))

    comparison: list[str] = []
    for name, fig in comparison_figures(records).items():
        if fig is not None:
            atomic_write(out / "figures" / f"{name}.png", lambda h, f=fig: f.savefig(h, format="png", dpi=120))
            plt.close(fig)
            comparison.append(f"figures/{name}.png")

    sections = []
    for r in records:
        images = []
        for fig_path in r.figures:
            target = out / "figures" / f"{r.path.name}-{fig_path.name}"
            shutil.copyfile(fig_path, target)
            images.append((f"figures/{target.name}", fig_path.stem))
        sections.append(run_section(r, images))
    return atomic_write_text(out / "index.html", render_page(table, comparison, sections))
