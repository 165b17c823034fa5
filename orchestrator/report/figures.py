"""The comparison figures of a report, drawn from arrays (matplotlib, Agg backend).

Each function returns a figure the caller embeds and closes; none reads a file.
"""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np
from matplotlib.figure import Figure

from orchestrator.figures import plt

#: more curves than this share one colour scale and leave the legend to the first and last
LEGEND_LIMIT = 8


def _colours(n: int) -> list:
    return [plt.cm.viridis(x) for x in np.linspace(0.0, 0.9, max(n, 1))]


def profiles_with_residuals(
    title: str,
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    references: Mapping[str, Optional[tuple[np.ndarray, np.ndarray]]],
) -> Figure:
    """Velocity profiles u*(y*) against their semi-analytic references, and the residual panel.

    Parameters
    ----------
    title : str
        The figure's title.
    runs : mapping of str to (y*, u*)
        Each run's profile.
    references : mapping of str to (y*, u*) or None
        The reference of each run (same keys); None where the theory has none.

    Returns
    -------
    Figure
        Top: profiles (solid) and references (dashed, same colour). Bottom: u* − u*_ref at the
        run's points.
    """
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5.5, 6.0), layout="constrained",
                                      gridspec_kw={"height_ratios": (2, 1)})
    colours = _colours(len(runs))
    for i, (name, (y, u)) in enumerate(runs.items()):
        label = name if len(runs) <= LEGEND_LIMIT or i in (0, len(runs) - 1) else None
        top.plot(u, y, "-", color=colours[i], lw=1.5, label=label)
        reference = references.get(name)
        if reference is not None:
            y_ref, u_ref = reference
            top.plot(u_ref, y_ref, "--", color=colours[i], lw=1.0)
            bottom.plot(y, u - np.interp(y, y_ref, u_ref), "-", color=colours[i], lw=1.2)
    top.plot([], [], "k--", lw=1.0, label="semi-analytic")
    top.set(xlabel=r"$u^*$", ylabel=r"$y^* = y/H$", title=title, ylim=(0, 1))
    top.grid(alpha=0.3)
    top.legend(frameon=False, fontsize=7)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set(xlabel=r"$y^*$", ylabel=r"$u^* - u^*_{ref}$", title="residual")
    bottom.grid(alpha=0.3)
    return fig


def flow_rate_against_diameter(
    D_over_d: np.ndarray, q: np.ndarray, ci95: Optional[np.ndarray],
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str,
) -> Figure:
    """Q against D/d: the runs (95 % intervals) and the given curves (Beverloo fit, literature)."""
    fig, ax = plt.subplots(figsize=(5.0, 4.2), layout="constrained")
    ax.errorbar(D_over_d, q, yerr=ci95, fmt="o", capsize=3, label="runs")
    for style, (name, (x, y)) in zip(("-", "--", ":"), curves.items()):
        ax.plot(x, y, style, label=name)
    ax.set(xlabel="hydraulic diameter D/d", ylabel="Q [grains/s]", title=title)
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, fontsize=8)
    return fig


def flow_rate_against_packing(
    parameter: str, values: Sequence[float], phi: np.ndarray, q: np.ndarray,
    ci95: Optional[np.ndarray], line: Optional[tuple[np.ndarray, np.ndarray]],
) -> Figure:
    """Left: Q against φ at the orifice, coloured by the swept ``parameter`` (thesis Figs 3.10, 3.12);
    right: Q and φ against the parameter."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(9.0, 4.0), layout="constrained")
    points = left.scatter(phi, q, c=values, cmap="viridis", zorder=3)
    if ci95 is not None:
        left.errorbar(phi, q, yerr=ci95, fmt="none", ecolor="0.5", capsize=2, zorder=2)
    if line is not None:
        left.plot(*line, "k-", lw=1.0, label="linear fit")
        left.legend(frameon=False, fontsize=8)
    fig.colorbar(points, ax=left, label=parameter)
    left.set(xlabel=r"packing fraction at the orifice $\phi$", ylabel="Q [grains/s]",
             title=f"Q against φ ({parameter})")
    left.grid(alpha=0.3)
    order = np.argsort(values)
    right.plot(np.asarray(values)[order], q[order], "o-", label="Q")
    right.set(xlabel=parameter, ylabel="Q [grains/s]")
    twin = right.twinx()
    twin.plot(np.asarray(values)[order], phi[order], "s--", color="C1", label="φ")
    twin.set_ylabel("φ", color="C1")
    right.grid(alpha=0.3)
    return fig


def error_against_cost(
    points: Mapping[str, tuple[float, float]], xlabel: str, ylabel: str, title: str, log_error: bool,
) -> Figure:
    """Error against wall time, one labelled point per run (log-log, or log-linear when an error
    can be 0, as the reference run's own deviation is)."""
    fig, ax = plt.subplots(figsize=(5.5, 4.2), layout="constrained")
    wall = np.array([w for w, _ in points.values()])
    error = np.array([e for _, e in points.values()])
    order = np.argsort(wall)
    ax.plot(wall[order], error[order], "o-")
    for name, (w, e) in points.items():
        ax.annotate(name, (w, e), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xscale("log")
    if log_error and np.all(error > 0):
        ax.set_yscale("log")
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3, which="both")
    return fig
