"""Comparison reports: read run directories (never run a solver), write HTML with figures.

``build_report(run_dirs, out)`` writes ``out/index.html`` (a metrics table, comparison figures,
each run's own figures) and ``out/summary.csv``/``summary.json``. Channel runs are overlaid with
the semi-analytic profile of the same dimensionless groups; silo runs give Q against φ and D.
"""

from __future__ import annotations

import html
import json
import shutil
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import pandas as pd

from orchestrator.errors import InputError
from orchestrator.figures import plt, profile_figure
from orchestrator.io.atomic import atomic_write, atomic_write_json, atomic_write_text
from orchestrator.scene import Scene, scene_from_dict
from orchestrator.scene.derived import semi_analytic_reference
from orchestrator.theory.errors import DomainError

#: metrics shown in the summary table when present, in this order
KEY_METRICS = (
    "lambda", "eps", "alpha", "beta", "lambda_c", "static_height", "u_max",
    "flow_rate_grains_per_s", "flow_rate_ci95", "orifice_packing_fraction",
    "mean_overlap_over_d", "restitution_measured", "contact_time_measured", "newton_iterations",
    "converged", "l2_error",
)


@dataclass
class RunRecord:
    """What a report knows of one run directory."""

    path: Path
    scene: Scene
    manifest: dict[str, Any]
    metrics: dict[str, Any]
    profile: Optional[pd.DataFrame] = None
    figures: list[Path] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.scene.name} ({self.scene.engine})"


def read_run(path: str | Path) -> RunRecord:
    """Load a run directory written by :func:`orchestrator.execute.execute`."""
    path = Path(path)
    try:
        scene = scene_from_dict(tomllib.loads((path / "scene.toml").read_text()), source=str(path))
        manifest = json.loads((path / "manifest.json").read_text())
    except FileNotFoundError as exc:
        raise InputError(f"{path}: not a grainflow run directory ({exc.filename} missing)") from None
    metrics_file = path / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    profile_file = path / "profile.csv"
    profile = pd.read_csv(profile_file) if profile_file.exists() else None
    figures = sorted((path / "figures").glob("*.png")) if (path / "figures").is_dir() else []
    return RunRecord(path, scene, manifest, metrics, profile, figures)


def summary_table(records: list[RunRecord]) -> pd.DataFrame:
    """One row per run: identity, status, wall time and the key metrics it has."""
    rows = []
    for r in records:
        row: dict[str, Any] = {
            "run": r.path.name,
            "engine": r.scene.engine,
            "geometry": r.scene.geometry.kind,
            "status": r.manifest.get("status"),
            "wall_seconds": r.manifest.get("wall_seconds"),
        }
        row.update({k: r.metrics[k] for k in KEY_METRICS if k in r.metrics})
        rows.append(row)
    return pd.DataFrame(rows)


def _channel_comparisons(records: list[RunRecord]) -> dict[str, Any]:
    """Per flow kind: every channel profile, plus the semi-analytic curve of the first run's groups."""
    figures: dict[str, Any] = {}
    channel = [r for r in records if r.profile is not None and r.scene.geometry.kind == "channel"]
    for flow in sorted({r.scene.geometry.flow for r in channel}):
        runs = [r for r in channel if r.scene.geometry.flow == flow]
        curves = {r.label: (r.profile["y"].to_numpy(), r.profile["u"].to_numpy()) for r in runs}
        theory = _semi_analytic(runs[0].scene)
        if theory is not None:
            curves["semi-analytic"] = theory
        figures[f"profiles_{flow}"] = profile_figure(f"{flow} profiles", curves)
    return figures


def _semi_analytic(scene: Scene) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """The primary semi-analytic profile of a Couette/Poiseuille scene; None outside its domain."""
    if scene.geometry.flow not in ("couette", "poiseuille"):
        return None
    y = np.linspace(0.0, 1.0, 401)
    try:
        return y, semi_analytic_reference(scene).primary.velocity(y)
    except DomainError:
        return None


def _silo_comparison(records: list[RunRecord]):
    """Q against the orifice packing fraction (thesis Figs 3.10, 3.12) across silo runs."""
    silo = [r for r in records if "flow_rate_grains_per_s" in r.metrics and "orifice_packing_fraction" in r.metrics]
    if len(silo) < 2:
        return None
    fig, ax = plt.subplots(figsize=(4.5, 4.0), layout="tight")
    phi = [r.metrics["orifice_packing_fraction"] for r in silo]
    q = [r.metrics["flow_rate_grains_per_s"] for r in silo]
    err = [r.metrics.get("flow_rate_ci95", 0.0) for r in silo]
    ax.errorbar(phi, q, yerr=err, fmt="o", capsize=3)
    ax.set(xlabel=r"packing fraction at the orifice $\phi$", ylabel="Q [grains/s]", title="Q against φ")
    ax.grid(alpha=0.3)
    return fig


def build_report(run_dirs: list[str | Path], out: str | Path) -> Path:
    """Write ``out/index.html`` comparing ``run_dirs``; returns its path."""
    if not run_dirs:
        raise InputError("report: give at least one run directory")
    records = [read_run(p) for p in run_dirs]
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    table = summary_table(records)
    atomic_write_text(out / "summary.csv", table.to_csv(index=False, float_format="%.10g"))
    atomic_write_json(out / "summary.json", json.loads(table.to_json(orient="records")))

    comparison: list[str] = []
    figures = {**_channel_comparisons(records), "q_vs_phi": _silo_comparison(records)}
    for name, fig in figures.items():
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
            images.append(f'<img src="figures/{html.escape(target.name)}" alt="{html.escape(fig_path.stem)}">')
        error = r.manifest.get("error")
        sections.append(
            f"<h3>{html.escape(r.label)}</h3><p><code>{html.escape(str(r.path))}</code>"
            f" — status <b>{html.escape(str(r.manifest.get('status')))}</b></p>"
            + (f"<pre>{html.escape(error)}</pre>" if error else "")
            + "".join(images)
        )
    page = _PAGE.format(
        table=table.to_html(index=False, float_format=lambda v: f"{v:.6g}", border=0, na_rep=""),
        comparison="".join(f'<img src="{c}">' for c in comparison) or "<p>(nothing to overlay)</p>",
        runs="".join(sections),
    )
    return atomic_write_text(out / "index.html", page)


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
