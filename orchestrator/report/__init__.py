"""Comparison reports: read runs, studies or a catalogue query (never run a solver), write one
self-contained HTML page (docs/report.md).

``build_report(paths, out, root=..., where=...)`` writes ``out/index.html`` — the summary table
(the scene fields that differ between the runs, each engine's key metrics with units, links to
the run folders), the studies and their fits, the comparisons the runs allow (Q against D with
Beverloo, Q against φ, channel profiles against the semi-analytic ones with residuals, engines on
the same scene, accuracy against cost), every fit's quality with its flags, and each run's own
figures — plus ``summary.csv`` and ``summary.json``.

Modules: :mod:`.records` (reading runs and studies), :mod:`.units` (the unit of every metric),
:mod:`.summary` (the table), :mod:`.fitcheck` (fit quality), :mod:`.compare` (the comparisons),
:mod:`.figures` (their plots), :mod:`.html` (the page), :mod:`.build` (putting them together).
"""

from orchestrator.report.build import build_report
from orchestrator.report.records import RunRecord, StudyRecord, collect, read_run, read_study
from orchestrator.report.summary import KEY_METRICS, summary_table
from orchestrator.report.units import metric_unit

__all__ = ["KEY_METRICS", "RunRecord", "StudyRecord", "build_report", "collect", "metric_unit", "read_run",
           "read_study", "summary_table"]
