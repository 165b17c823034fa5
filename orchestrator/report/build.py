"""``build_report``: read runs, studies or a catalogue query; write one self-contained page.

The output folder holds ``index.html`` (figures embedded), ``summary.csv`` and ``summary.json``
(the summary table; JSON with the units of its columns). Whatever an earlier report left there
(the ``figures/`` folder of older reports) is removed first.
"""

from __future__ import annotations

import datetime as _dt
import html
import shutil
from pathlib import Path
from typing import Iterable, Optional

from orchestrator.errors import InputError
from orchestrator.io.atomic import atomic_write_json, atomic_write_text, csv_text
from orchestrator.report import html as page
from orchestrator.report.compare import comparison_sections, distinguishing_label
from orchestrator.report.fitcheck import janssen_wall_fit, study_fit
from orchestrator.report.records import RunRecord, collect
from orchestrator.report.summary import shared_fields, summary_rows, summary_table

#: what a report writes into its folder (anything else there is left alone)
REPORT_FILES = ("index.html", "summary.csv", "summary.json")
#: what older reports wrote beside index.html and this one no longer does
STALE_FOLDERS = ("figures",)


def clean_output(out: Path) -> None:
    """Remove an earlier report's files from ``out`` (created if missing).

    Raises
    ------
    InputError
        If ``out/index.html`` exists and is not a grainflow report (it is not ours to replace).
    """
    out.mkdir(parents=True, exist_ok=True)
    index = out / "index.html"
    if index.exists():
        head = index.read_text(encoding="utf-8", errors="replace")[:4000]
        if page.GENERATOR not in head and "<title>grainflow report</title>" not in head:
            raise InputError(f"--out {out}: holds an index.html that is not a grainflow report; "
                             "choose another folder")
        for name in STALE_FOLDERS:
            shutil.rmtree(out / name, ignore_errors=True)
        for name in REPORT_FILES:
            (out / name).unlink(missing_ok=True)


def run_heading(record: RunRecord, records: list[RunRecord]) -> str:
    """``name (engine)``, and what tells it apart from the other runs of the same scene name."""
    namesakes = [r for r in records if r.scene.name == record.scene.name]
    if len(namesakes) < 2:
        return record.label
    return f"{record.label}: {distinguishing_label(record, namesakes, skip=('engine',))}"


def build_report(
    paths: Iterable[str | Path] = (),
    out: str | Path = "report",
    *,
    root: Optional[str | Path] = None,
    where: Optional[str] = None,
    title: str = "grainflow report",
) -> Path:
    """Write ``out/index.html`` comparing runs; returns its path.

    Parameters
    ----------
    paths : iterable of str or Path
        Run folders and study folders (see :func:`orchestrator.report.records.collect`).
    out : str or Path
        The report's folder.
    root : str or Path, optional
        Results root whose catalogue ``where`` queries (default ``results``).
    where : str, optional
        Catalogue filter selecting more runs (``"engine = 'fenicsx'"``).
    title : str
        The page's title.

    Returns
    -------
    Path
        ``out/index.html``.

    Raises
    ------
    InputError
        Nothing to report, a folder that is no run or study, a bad filter, or an ``out`` holding
        another page.
    OSError
        If ``out`` cannot be written.
    """
    records, studies = collect(paths, root, where)
    out = Path(out)
    clean_output(out)
    columns, rows = summary_rows(records)
    atomic_write_text(out / "summary.csv", csv_text(summary_table(records)))
    atomic_write_json(out / "summary.json", {"units": {c.key: c.unit for c in columns}, "runs": rows})

    sections = comparison_sections(records)
    run_fits = [f for f in map(janssen_wall_fit, records) if f is not None]
    study_fits = [study_fit(s, records) for s in studies]
    fits = [f for s in sections for f in s.fits] + [f for f in study_fits if f is not None] + run_fits
    shared = shared_fields(records)
    intro = (f"<p>{len(records)} runs ({sum(r.ok for r in records)} ok)"
             + (f" from {len(studies)} studies" if studies else "")
             + (f", catalogue query <code>{html.escape(where)}</code>" if where else "")
             + "".join(f"; {html.escape(k)} = {html.escape(str(v))}" for k, v in shared.items())
             + f". Written {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC.</p>")
    text = page.render_page(
        title=title,
        intro=intro,
        summary=page.summary_html(columns, rows, records, out),
        studies=[page.study_html(s, f, out) for s, f in zip(studies, study_fits)],
        comparisons=[page.section_html(s) for s in sections],
        fits=fits,
        runs=[page.run_html(r, out, run_heading(r, records)) for r in records],
    )
    return atomic_write_text(out / "index.html", text)
