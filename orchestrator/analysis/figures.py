"""Figures of one silo run, after the thesis's Figs 3.7–3.18 (what a single run can show).

Every silo run renders these once its solver has finished, so they use fixed margins
(:func:`~orchestrator.figures.fixed_layout_figure`), drawn once instead of twice.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from matplotlib.figure import Figure

from orchestrator.analysis.discharge import SteadyWindow, flow_rate_series
from orchestrator.analysis.profiles import KinematicFit
from orchestrator.figures import fixed_layout_figure
from orchestrator.theory.silo import FitResult, janssen_wall_stress, kinematic_velocity


def discharge_figure(t: np.ndarray, count: np.ndarray, window: SteadyWindow, rate: float, ci: float,
                     rate_window: float) -> Figure:
    """Cumulative count N(t) with the steady window and its fitted slope, and Q(t) below."""
    fig, (top, bottom) = fixed_layout_figure(5.0, 5.5, rows=2, sharex=True)
    top.plot(t, count, lw=1.4, label="grains through the counting plane")
    top.axvspan(window.start, window.end, color="C1", alpha=0.15, label="steady window")
    n0 = np.interp(window.start, t, count)
    top.plot([window.start, window.end], [n0, n0 + rate * (window.end - window.start)], "k--", lw=1,
             label=f"Q = {rate:.4g} ± {ci:.2g} grains/s")
    top.set(ylabel="N(t)")
    top.legend(frameon=False, fontsize=8)
    centres, rates = flow_rate_series(t, count, rate_window)
    bottom.plot(centres, rates, "o-", ms=3)
    bottom.axhspan(rate - ci, rate + ci, color="C1", alpha=0.2)
    bottom.set(xlabel="t after opening [s]", ylabel="Q [grains/s]")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return fig


def series_figure(t: np.ndarray, values: np.ndarray, ylabel: str, title: str) -> Figure:
    """One quantity against time (N in the silo, φ at the orifice)."""
    fig, (ax,) = fixed_layout_figure(5.0, 3.2)
    ax.plot(t, values, lw=1.2)
    ax.set(xlabel="t after opening [s]", ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    return fig


def profiles_figure(x: np.ndarray, profiles: np.ndarray, fit: KinematicFit, x_centre: float, d: float) -> Figure:
    """v_z(x) at each height with the fitted kinematic profile (thesis Figs 3.13–3.18)."""
    fig, (ax,) = fixed_layout_figure(5.5, 4.0)
    for k, (zk, row) in enumerate(zip(fit.heights, profiles)):
        ax.plot((x - x_centre) / d, row, "o", ms=2.5, color=f"C{k % 10}", label=f"z = {zk / d:.3g} d")
        if np.isfinite(fit.b[k]):
            model = -kinematic_velocity(x - x_centre, zk, fit.b[k], fit.flux[k], dim=2)
            ax.plot((x - x_centre) / d, model, "-", lw=1, color=f"C{k % 10}")
    ax.set(xlabel="(x - x_orifice) / d", ylabel="v_z [m/s]", title="vertical velocity, kinematic fits")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, fontsize=7)
    return fig


def b_figure(fit: KinematicFit, d: float) -> Figure:
    """Fitted b(z)/d against z/d (thesis Fig. 3.14)."""
    fig, (ax,) = fixed_layout_figure(4.5, 3.4)
    ax.errorbar(fit.heights / d, fit.b / d, yerr=fit.b_stderr / d, fmt="o-", ms=4, capsize=2)
    ax.set(xlabel="z / d", ylabel="b / d", title="kinematic model: fitted b(z)")
    ax.grid(alpha=0.3)
    return fig


def janssen_figure(z: np.ndarray, sigma_w: np.ndarray, sem: Optional[np.ndarray], h: float,
                   fit: Optional[FitResult], d: float) -> Figure:
    """Wall stress σw(z) of the settled column with Janssen's fit (thesis 3.3, times K)."""
    fig, (ax,) = fixed_layout_figure(4.5, 3.6)
    ax.errorbar(sigma_w, z / d, xerr=sem, fmt="o", ms=3, capsize=2, label="DEM, walls")
    if fit is not None:
        zs = np.linspace(0.0, h, 200)
        label = f"Janssen: λ = {fit.params['lam'] / d:.3g} d"
        ax.plot(janssen_wall_stress(zs, h, fit.params["sigma_sat"], fit.params["lam"]), zs / d, "-", label=label)
    ax.set(xlabel="σ_w [Pa]", ylabel="z / d", title="normal stress on the walls, settled column")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, fontsize=8)
    return fig
