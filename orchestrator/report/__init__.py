"""Comparison reports: read run directories (never run a solver), write HTML with figures.

``build_report(run_dirs, out)`` writes ``out/index.html``: a table of key metrics per run, the
comparison figures, and each run's own figures (with its error if it failed); beside it
``out/summary.csv``/``summary.json`` (the table) and ``out/figures/``. The comparison figures are

* per channel flow kind, every run's ``profile.csv`` overlaid with the semi-analytic profile of
  the first run's groups (Couette, or the consistent Poiseuille variant; none for the inlet);
* with two or more silo runs, the flow rate Q against the packing fraction at the orifice.

Modules: :mod:`.records` (reading a run), :mod:`.summary` (the table), :mod:`.figures`,
:mod:`.html` (the page), :mod:`.build` (putting them together).
"""

from orchestrator.report.build import build_report
from orchestrator.report.records import RunRecord, read_run
from orchestrator.report.summary import KEY_METRICS, summary_table

__all__ = ["KEY_METRICS", "RunRecord", "build_report", "read_run", "summary_table"]
