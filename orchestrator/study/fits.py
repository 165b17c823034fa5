"""Laws fitted across a study's runs (thesis §3.4): Beverloo (C, k), Janssen (Q0, H0), Q(φ).

Only successful runs that have the metrics a law needs enter the fit; the points used, the fit
with its 1-σ errors and a figure are written into the study folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.figures import plt
from orchestrator.io.atomic import atomic_write
from orchestrator.scene import SILO_GEOMETRIES, Scene
from orchestrator.theory.silo import (
    beverloo_flow_rate,
    fit_beverloo,
    fit_janssen_flow_rate,
    fit_linear,
    janssen_flow_rate,
)

Q_KEY = "flow_rate_grains_per_s"
PHI_KEY = "orifice_packing_fraction"
#: a 95 % interval of a normal estimate is ±1.96 σ
CI95_PER_SIGMA = 1.96


def _usable(scenes: list[Scene], rows: list[dict[str, Any]]) -> list[tuple[Scene, dict[str, Any]]]:
    return [
        (s, r) for s, r in zip(scenes, rows)
        if r.get("status") == "ok" and Q_KEY in r and isinstance(s.geometry, SILO_GEOMETRIES)
    ]


def fit_study(law: str, scenes: list[Scene], rows: list[dict[str, Any]], folder: Path) -> dict[str, Any]:
    """Fit ``law`` to the study's successful silo runs and draw the fit.

    Parameters
    ----------
    law : {"beverloo", "janssen", "linear_q_phi"}
        Beverloo's Q(D) (3.16), Janssen's Q(H) (Fig. 3.7), or Q linear in the orifice packing.
    scenes : list of Scene
        The study's scenes.
    rows : list of dict
        Their rows (flow rate [grains/s] and its 95 % interval as weights).
    folder : Path
        Where the figure goes.

    Returns
    -------
    dict
        JSON-ready: the fitted parameters with errors, or ``error`` with the reason (fewer than 3
        usable runs, a fit that failed).
    """
    pairs = _usable(scenes, rows)
    if len(pairs) < 3:
        return {"law": law, "error": f"needs at least 3 successful silo runs with {Q_KEY}, got {len(pairs)}"}
    q = np.array([r[Q_KEY] for _, r in pairs])
    ci = np.array([r.get("flow_rate_ci95") or 0.0 for _, r in pairs])
    sigma = ci / CI95_PER_SIGMA if np.all(ci > 0) else None
    d = pairs[0][0].material.diameter
    fig, ax = plt.subplots(figsize=(4.5, 4.0), layout="tight")
    if law == "beverloo":
        # a rectangle's hydraulic diameter, a circular orifice's diameter (each shape's beverloo_diameter)
        D = np.array([s.geometry.beverloo_diameter for s, _ in pairs])
        phi = float(np.mean([r.get(PHI_KEY, 0.6) for _, r in pairs]))
        fit = fit_beverloo(D, q, d, phi, sigma=sigma)
        xs = np.linspace(D.min(), D.max(), 200)
        ax.plot(xs / d, beverloo_flow_rate(xs, d, fit.params["C"], fit.params["k"], phi), "-", label="Beverloo fit")
        x_plot, xlabel, extra = D / d, "orifice D/d (hydraulic diameter of a rectangle)", {"phi_used": phi}
    elif law == "janssen":
        H = np.array([s.geometry.fill_height for s, _ in pairs], dtype=float)
        fit = fit_janssen_flow_rate(H, q, sigma=sigma)
        xs = np.linspace(0, H.max(), 200)
        ax.plot(xs / d, janssen_flow_rate(xs, fit.params["Q0"], fit.params["H0"]), "-", label="Q0(1-exp(-H/H0))")
        x_plot, xlabel, extra = H / d, "fill height H/d", {"H0_over_d": fit.params["H0"] / d}
    elif law == "linear_q_phi":
        phi_values = np.array([r[PHI_KEY] for _, r in pairs])
        fit = fit_linear(phi_values, q, sigma=sigma)
        xs = np.linspace(phi_values.min(), phi_values.max(), 50)
        ax.plot(xs, fit.params["slope"] * xs + fit.params["intercept"], "-", label="linear fit")
        x_plot, xlabel, extra = phi_values, "packing fraction at the orifice φ", {}
    else:
        raise ValueError(f"unknown law {law!r}")
    ax.errorbar(x_plot, q, yerr=ci if sigma is not None else None, fmt="o", capsize=3, label="runs")
    fitted = ", ".join(f"{name} = {value:.3g} ± {fit.stderr[name]:.2g}" for name, value in fit.params.items())
    ax.set(xlabel=xlabel, ylabel="Q [grains/s]")
    ax.set_title(f"{law} fit: {fitted}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    atomic_write(folder / f"fit_{law}.png", lambda h: fig.savefig(h, format="png", dpi=120))
    plt.close(fig)
    return {"law": law, **fit.to_dict(), **extra, "figure": str(folder / f"fit_{law}.png")}
