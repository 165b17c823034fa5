"""Redraw the thesis's chapter-5 figures (Figs 5.2-5.5, 5.7, 5.8) from orchestrator.theory.

Usage: ``.venv/bin/python workflows/thesis_figures_ch5.py --out DIR`` writes one PNG per figure.

Choices that differ from the printed thesis, and why:
* Fig. 5.2 uses the groups of the thesis's physical example (ρ = 1500 kg/m³, d = 0.5 mm,
  P0 = 1000 Pa, U0 = 0.1 m/s: ε ≈ 0.0074, α ≈ 0.158, Λ_c ≈ 10) and Λ = Λ_c × (1/4, 1/2, 1, 2, 4, 10)
  as in Annex B; the caption's "ε = 0.05, α = 0.07" gives Λ_c ≈ 2.6, incompatible with the
  curves it describes (Λ = 5 and 10 below Λ_c, 20-100 above).
* Figs 5.7 and 5.8 add the consistent Poiseuille variant next to the thesis's one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from orchestrator.theory.couette import (  # noqa: E402
    couette_groups, critical_lambda, critical_lambda_map, lambda_c_power_law, solve_couette)
from orchestrator.theory.poiseuille import (  # noqa: E402
    beta_asymptote_thesis, beta_range_consistent, solve_poiseuille, umax_small_beta)

Y = np.linspace(0.0, 1.0, 801)


def fig_5_2(out: Path) -> Path:
    """Couette velocity profiles u*(y*) below, at and above Λ_c (two zones)."""
    g = couette_groups(H=0.01, d=0.5e-3, U0=0.1, P0=1000.0, rho_s=2500.0, phi=0.6)
    lam_c = critical_lambda(g.eps, g.alpha)
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for factor in (0.25, 0.5, 1.0, 2.0, 4.0, 10.0):
        sol = solve_couette(factor * lam_c, g.eps, g.alpha)
        label = rf"$\Lambda_c = {lam_c:.3g}$" if factor == 1.0 else rf"$\Lambda = {factor * lam_c:.3g}$"
        ax.plot(sol.velocity(Y), Y, lw=2.2 if factor == 1.0 else 1.2, label=label)
    ax.set(xlabel=r"$u^* = u/U_0$", ylabel=r"$y^* = y/H$",
           title=rf"Fig. 5.2 — plane Couette, $\varepsilon = {g.eps:.3g}$, $\alpha = {g.alpha:.3g}$")
    ax.legend(fontsize=8)
    return _save(fig, out / "fig5_2_couette_profiles.png")


def fig_5_3(out: Path) -> Path:
    """Λ_c versus α for several ε, linear and log-log (slope 1/2)."""
    alpha = np.logspace(-2, 0, 60)
    curves = {rf"$\varepsilon = {eps:g}$": [critical_lambda(eps, a) for a in alpha] for eps in (0.01, 0.02, 0.05, 0.1)}
    reference = (lambda_c_power_law(0.01, alpha), r"$2.2\sqrt{\alpha/\varepsilon}$, $\varepsilon=0.01$")
    fig = _lambda_c_panels(alpha, curves, r"$\alpha$", "Fig. 5.3", reference)
    return _save(fig, out / "fig5_3_lambda_c_vs_alpha.png")


def fig_5_4(out: Path) -> Path:
    """Λ_c versus 1/ε for several α, linear and log-log (slope 1/2)."""
    inv_eps = np.logspace(0, 2, 60)
    curves = {rf"$\alpha = {alpha:g}$": [critical_lambda(1.0 / x, alpha) for x in inv_eps]
              for alpha in (0.01, 0.05, 0.1, 0.5)}
    fig = _lambda_c_panels(inv_eps, curves, r"$1/\varepsilon$", "Fig. 5.4")
    return _save(fig, out / "fig5_4_lambda_c_vs_inv_eps.png")


def _lambda_c_panels(x: np.ndarray, curves: dict[str, list[float]], xlabel: str, figure: str,
                     reference: tuple[np.ndarray, str] | None = None) -> plt.Figure:
    """Λ_c curves against ``x``, (a) linear and (b) log-log, with an optional dashed reference on (b)."""
    fig, (lin, log) = plt.subplots(1, 2, figsize=(10, 4.2))
    for label, lam in curves.items():
        for ax in (lin, log):
            ax.plot(x, lam, label=label)
    if reference is not None:
        log.plot(x, reference[0], "k--", lw=0.8, label=reference[1])
    log.set(xscale="log", yscale="log")
    for ax, panel in ((lin, "(a)"), (log, "(b)")):
        ax.set(xlabel=xlabel, ylabel=r"$\Lambda_c$", title=f"{figure} {panel}")
        ax.legend(fontsize=8)
    return fig


def fig_5_5(out: Path) -> Path:
    """Annex C map of Λ_c and where the law 2.2 sqrt(α/ε) holds (and Λ_c > 1)."""
    m = critical_lambda_map()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    extent = (*m.log_inv_sqrt_eps[[0, -1]], *m.log_sqrt_alpha[[0, -1]])
    im = left.imshow(np.log10(m.lambda_c), origin="lower", extent=extent, aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=left, label=r"$\log_{10}\Lambda_c$")
    left.contour(m.log_inv_sqrt_eps, m.log_sqrt_alpha, m.lambda_c, levels=[1.0], colors="w")
    left.set_title(r"Fig. 5.5 (a) — $\Lambda_c$ (white: $\Lambda_c = 1$)")
    err = 100 * m.relative_error
    im = right.imshow(err, origin="lower", extent=extent, aspect="auto", cmap="coolwarm",
                      vmin=-np.abs(err).max(), vmax=np.abs(err).max())
    fig.colorbar(im, ax=right, label=r"$(2.2\sqrt{\alpha/\varepsilon} - \Lambda_c)/\Lambda_c$ [%]")
    right.contour(m.log_inv_sqrt_eps, m.log_sqrt_alpha, m.valid(0.05).astype(float), levels=[0.5], colors="k")
    right.set_title("(b) error of the law (5.9); black: |err| = 5 % and Λc > 1")
    for ax in (left, right):
        ax.set(xlabel=r"$\log_{10}(\varepsilon^{-1/2})$", ylabel=r"$\log_{10}(\alpha^{1/2})$")
    return _save(fig, out / "fig5_5_lambda_c_map.png")


def fig_5_7(out: Path) -> Path:
    """Poiseuille profiles u*/Umax: thesis variant (Λ = 20) tends to the parabola as β → 0."""
    fig, (th, co) = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    for beta in (0.02, 0.31, 0.65, 0.72):
        sol = solve_poiseuille(beta, 20.0, "thesis")
        th.plot(sol.velocity(Y) / sol.u_max, Y, label=rf"$\beta = {beta:g}$")
    lo, hi = beta_range_consistent()
    for beta in np.linspace(lo, hi, 6)[1:-1]:
        sol = solve_poiseuille(float(beta), 20.0, "consistent")
        co.plot(sol.velocity(Y) / sol.u_max, Y, label=rf"$\beta = {beta:.3f}$")
    for ax in (th, co):
        ax.plot(4 * Y * (1 - Y), Y, "k", lw=0.8, label="parabola")
        ax.set(xlabel=r"$u^*/U^*_{max}$")
        ax.legend(fontsize=8)
    th.set(ylabel=r"$y^*$", title="Fig. 5.7 — thesis variant (5.19), Λ = 20")
    co.set_title("consistent variant (central plug), Λ = 20")
    return _save(fig, out / "fig5_7_poiseuille_profiles.png")


def fig_5_8(out: Path) -> Path:
    """Umax(β) at Λ = 20: thesis variant, its Newtonian limit (5.21, 5.28), consistent variant."""
    beta_a = beta_asymptote_thesis()
    beta = beta_a * (1 - np.logspace(-4, 0, 300)[::-1] * (1 - 1e-3))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(beta, [solve_poiseuille(float(b), 20.0, "thesis").u_max for b in beta], label="thesis variant")
    lo, hi = beta_range_consistent()
    b_co = np.linspace(1e-3, hi * (1 - 1e-5), 300)
    ax.plot(b_co, [solve_poiseuille(float(b), 20.0, "consistent").u_max for b in b_co],
            label="consistent variant")
    b_lin = np.linspace(0, hi, 10)
    ax.plot(b_lin, umax_small_beta(b_lin, 20.0), "k--", lw=0.8, label=r"Newtonian, $\eta_{newton}$ (5.28)")
    ax.axvline(beta_a, color="grey", lw=0.6, ls=":")
    ax.axvline(lo, color="grey", lw=0.6, ls=":")
    ax.set(xlabel=r"$\beta$", ylabel=r"$U^*_{max}$", ylim=(0, 10),
           title=r"Fig. 5.8 — $U^*_{max}(\beta)$, Λ = 20")
    ax.legend(fontsize=8)
    return _save(fig, out / "fig5_8_poiseuille_umax.png")


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="directory for the PNG files")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for draw in (fig_5_2, fig_5_3, fig_5_4, fig_5_5, fig_5_7, fig_5_8):
        print(draw(args.out))


if __name__ == "__main__":
    main()
