"""The report's HTML page: summary table, comparison images, one section per run."""

from __future__ import annotations

import html

import pandas as pd

from orchestrator.report.records import RunRecord


def run_section(record: RunRecord, images: list[tuple[str, str]]) -> str:
    """One run: label, path, status, the error if it failed, and its figures ((page-relative
    source, alt text) pairs)."""
    error = record.manifest.get("error")
    return (
        f"<h3>{html.escape(record.label)}</h3><p><code>{html.escape(str(record.path))}</code>"
        f" — status <b>{html.escape(str(record.manifest.get('status')))}</b></p>"
        + (f"<pre>{html.escape(error)}</pre>" if error else "")
        + "".join(f'<img src="{html.escape(src)}" alt="{html.escape(alt)}">' for src, alt in images)
    )


def render_page(table: pd.DataFrame, comparison: list[str], sections: list[str]) -> str:
    """The whole page: ``table`` as HTML, the ``comparison`` images, then the run ``sections``."""
    return _PAGE.format(
        table=table.to_html(index=False, float_format=lambda v: f"{v:.6g}", border=0, na_rep=""),
        comparison="".join(f'<img src="{html.escape(c)}">' for c in comparison)
        or "<p>(nothing to overlay)</p>",
        runs="".join(sections),
    )


_PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>grainflow report</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1200px}}
table{{border-collapse:collapse}}td,th{{padding:.2em .6em;border-bottom:1px solid #ddd;text-align:right}}
img{{max-width:48%;margin:.3em}}pre{{background:#fee;padding:.5em;white-space:pre-wrap}}</style>
</head><body><h1>grainflow report</h1>
<h2>Summary</h2>{table}
<h2>Comparison</h2>{comparison}
<h2>Runs</h2>{runs}
</body></html>
"""
