"""The comparison figures of a report: channel profiles against theory, Q against φ for silos."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from matplotlib.figure import Figure

from orchestrator.figures import plt, profile_figure
from orchestrator.report.records import RunRecord
from orchestrator.scene import Scene
from orchestrator.scene.derived import semi_analytic_reference
from orchestrator.theory.errors import DomainError

#: points of the overlaid semi-analytic curve (the closed forms are exact: plot density only)
REFERENCE_POINTS = 401


def comparison_figures(records: list[RunRecord]) -> dict[str, Optional[Figure]]:
    """``profiles_<flow>`` per channel flow kind, and ``q_vs_phi`` (None below two silo runs)."""
    return {**channel_comparisons(records), "q_vs_phi": silo_comparison(records)}


def channel_comparisons(records: list[RunRecord]) -> dict[str, Any]:
    """Per flow kind: every channel profile, plus the semi-analytic curve of the first run's groups."""
    figures: dict[str, Any] = {}
    channel = [r for r in records if r.profile is not None and r.scene.geometry.kind == "channel"]
    for flow in sorted({r.scene.geometry.flow for r in channel}):
        runs = [r for r in channel if r.scene.geometry.flow == flow]
        curves = {r.label: (r.profile["y"].to_numpy(), r.profile["u"].to_numpy()) for r in runs}
        theory = semi_analytic_profile(runs[0].scene)
        if theory is not None:
            curves["semi-analytic"] = theory
        figures[f"profiles_{flow}"] = profile_figure(f"{flow} profiles", curves)
    return figures


def semi_analytic_profile(scene: Scene) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """(y*, u*) of the primary semi-analytic solution of a Couette/Poiseuille scene (consistent
    variant for Poiseuille); None for other flows and outside the theory's domain."""
    if scene.geometry.flow not in ("couette", "poiseuille"):
        return None
    y = np.linspace(0.0, 1.0, REFERENCE_POINTS)
    try:
        return y, semi_analytic_reference(scene).primary.velocity(y)
    except DomainError:
        return None


def silo_comparison(records: list[RunRecord]) -> Optional[Figure]:
    """Q against the orifice packing fraction (thesis Figs 3.10, 3.12) across two or more silo runs."""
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
