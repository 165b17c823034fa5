"""``grainflow theory``: closed forms and fits from :mod:`orchestrator.theory` on the command line.

Each command prints a short human-readable report, or with ``--json`` exactly one JSON object on
stdout (non-finite numbers become ``null``). Out-of-domain input prints the reason on stderr and
exits with status 2.
"""

from __future__ import annotations

import csv
import json
import math
from enum import Enum
from pathlib import Path
from typing import Any, Callable, List, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from orchestrator.theory import DomainError
from orchestrator.theory.contact import contact_parameters
from orchestrator.theory.couette import (lambda_c_power_law, lambda_c_simplified, solve_couette,
                                         critical_lambda)
from orchestrator.theory.poiseuille import solve_poiseuille
from orchestrator.theory.silo import beverloo_flow_rate, fit_beverloo, hydraulic_diameter

theory_app = typer.Typer(help="Closed-form theory: Couette and Poiseuille µ(I) profiles, "
                              "contact parameters, Beverloo flow rates (thesis ch. 2-5).",
                         no_args_is_help=True, rich_markup_mode=None)


class PoiseuilleVariant(str, Enum):
    """The two Poiseuille variants of :mod:`orchestrator.theory.poiseuille`."""

    thesis = "thesis"
    consistent = "consistent"


class ContactPair(str, Enum):
    """Contact kinds of :func:`orchestrator.theory.contact.effective_mass`."""

    grain_grain = "grain-grain"
    grain_wall = "grain-wall"


def _clean(value: Any) -> Any:
    """Make a value JSON-safe: numpy to Python, non-finite floats to None, recursively."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _emit(result: dict[str, Any], as_json: bool, title: str) -> None:
    """Print ``result`` as one JSON object or as a table of its scalar entries (+ profile if any)."""
    result = _clean(result)
    if as_json:
        typer.echo(json.dumps(result, allow_nan=False))
        return
    console = Console()
    table = Table(title=title, show_header=False)
    for key, value in result.items():
        if not isinstance(value, (list, dict)):
            table.add_row(key, "inf" if value is None else
                          f"{value:.6g}" if isinstance(value, float) else str(value))
    console.print(table)
    columns = [k for k, v in result.items() if isinstance(v, list) and k in ("y", "u", "shear_rate",
                                                                              "D", "Q")]
    if columns:
        profile = Table(*columns, title="profile")
        for row in zip(*(result[c] for c in columns)):
            profile.add_row(*(f"{v:.6g}" for v in row))
        console.print(profile)
    if "fit" in result:
        console.print(result["fit"])


def _run(build: Callable[[], dict[str, Any]], as_json: bool, title: str) -> None:
    """Evaluate ``build`` and print it; a DomainError goes to stderr with exit status 2."""
    try:
        result = build()
    except DomainError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    _emit(result, as_json, title)


@theory_app.command()
def couette(eps: float = typer.Option(..., "--eps", help="ε = ρ g d / P0"),
            alpha: float = typer.Option(..., "--alpha", help="α = U0 / sqrt(P0/ρs)"),
            lam: Optional[float] = typer.Option(None, "--lambda", help="Λ = H/d; prints the profile"),
            points: int = typer.Option(101, "--points", min=2, help="profile points in y* ∈ [0, 1]"),
            as_json: bool = typer.Option(False, "--json", help="one JSON object on stdout")) -> None:
    """Plane Couette with gravity (§5.3): Λ_c and, with --lambda, the velocity profile u*(y*)."""
    def build() -> dict[str, Any]:
        result: dict[str, Any] = {
            "eps": eps, "alpha": alpha, "lambda_c": critical_lambda(eps, alpha),
            "lambda_c_power_law": float(lambda_c_power_law(eps, alpha)) if eps > 0 else math.inf,
            "lambda_c_simplified": float(lambda_c_simplified(eps, alpha)) if eps > 0 else math.inf,
        }
        if lam is not None:
            sol = solve_couette(lam, eps, alpha)
            y = np.linspace(0.0, 1.0, points)
            result.update({"lambda": lam, "k1": sol.k1, "two_zone": sol.two_zone,
                           "static_height": sol.static_height, "y": y,
                           "u": sol.velocity(y), "shear_rate": sol.shear_rate(y)})
        return result
    _run(build, as_json, "plane Couette (thesis §5.3)")


@theory_app.command()
def poiseuille(beta: float = typer.Option(..., "--beta", help="β = sqrt(-K H / P0)"),
               lam: float = typer.Option(..., "--lambda", help="Λ = H/d"),
               variant: PoiseuilleVariant = typer.Option(PoiseuilleVariant.consistent, "--variant"),
               points: int = typer.Option(101, "--points", min=2, help="profile points in y* ∈ [0, 1]"),
               as_json: bool = typer.Option(False, "--json", help="one JSON object on stdout")) -> None:
    """Plane Poiseuille without gravity (§5.4): Umax, plug and profile u*(y*) of one variant."""
    def build() -> dict[str, Any]:
        sol = solve_poiseuille(beta, lam, variant.value)
        y = np.linspace(0.0, 1.0, points)
        return {"variant": variant.value, "beta": beta, "lambda": lam, "u_max": sol.u_max,
                "flows": sol.flows, "plug_half_width": sol.plug_half_width,
                "y": y, "u": sol.velocity(y)}
    _run(build, as_json, f"plane Poiseuille, {variant.value} variant (thesis §5.4)")


@theory_app.command()
def contact(d: float = typer.Option(..., "--d", help="grain diameter [m]"),
            density: float = typer.Option(..., "--density", help="grain density [kg/m³]"),
            en: float = typer.Option(..., "--en", help="normal restitution e_n in (0, 1]"),
            tc: float = typer.Option(..., "--tc", help="collision time t_c [s]"),
            pair: ContactPair = typer.Option(ContactPair.grain_grain, "--pair"),
            kt_ratio: Optional[float] = typer.Option(None, "--kt-ratio",
                                                     help="k_t/k_n (default: the bound 2.12)"),
            dt_fraction: float = typer.Option(1.0 / 50.0, "--dt-fraction", help="dt / t_c"),
            as_json: bool = typer.Option(False, "--json", help="one JSON object on stdout")) -> None:
    """Spring-dashpot parameters (§2.4): k_n, γ_n, k_t bound and time step from (e_n, t_c)."""
    _run(lambda: contact_parameters(d, density, en, tc, pair.value, kt_ratio, dt_fraction).to_dict(),
         as_json, "contact parameters (thesis §2.4)")


def _read_flow_rates(path: Path) -> tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Columns D [m], Q [grains/s] and optional sigma of a CSV file with a header row."""
    try:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        D = np.array([float(r["D"]) for r in rows])
        Q = np.array([float(r["Q"]) for r in rows])
        sigma = np.array([float(r["sigma"]) for r in rows]) if rows and "sigma" in rows[0] else None
    except (OSError, KeyError, ValueError) as exc:
        raise DomainError(f"fit file = {str(path)!r} is outside readable CSV files with columns "
                          f"D,Q[,sigma]: {exc}") from exc
    return D, Q, sigma


@theory_app.command()
def beverloo(d: float = typer.Option(..., "--d", help="grain diameter [m]"),
             phi: float = typer.Option(0.6, "--phi", help="packing fraction at the orifice"),
             orifice: List[float] = typer.Option([], "--orifice", help="orifice diameter D [m] (repeat)"),
             lx: List[float] = typer.Option([], "--lx", help="rectangular orifice side L_tx [m] (repeat)"),
             ly: List[float] = typer.Option([], "--ly", help="rectangular orifice side L_ty [m] (repeat)"),
             C: float = typer.Option(0.58, "--C", help="Beverloo constant C"),
             k: float = typer.Option(1.4, "--k", help="Beverloo constant k"),
             dim: int = typer.Option(3, "--dim", help="3 (Q ∝ (D-kd)^5/2) or 2 ((D-kd)^3/2)"),
             fit: Optional[Path] = typer.Option(None, "--fit", help="CSV D,Q[,sigma]: fit C and k"),
             as_json: bool = typer.Option(False, "--json", help="one JSON object on stdout")) -> None:
    """Beverloo flow rate Q [grains/s] (3.16) at given orifices, and/or a fit of (C, k) to data.

    Rectangular orifices (--lx/--ly pairs) use the hydraulic diameter 2 Lx Ly/(Lx + Ly).
    """
    def build() -> dict[str, Any]:
        if len(lx) != len(ly):
            raise DomainError(f"len(--ly) = {len(ly)} is outside {{len(--lx) = {len(lx)}}}: "
                              "rectangular orifices need one --ly per --lx")
        D = np.concatenate([np.asarray(orifice, dtype=float),
                            hydraulic_diameter(lx, ly) if lx else np.empty(0)])
        result: dict[str, Any] = {"d": d, "phi": phi, "dim": dim}
        c_used, k_used = C, k
        if fit is not None:
            D_data, Q_data, sigma = _read_flow_rates(fit)
            fitted = fit_beverloo(D_data, Q_data, d, phi, dim, sigma)
            c_used, k_used = fitted.params["C"], fitted.params["k"]
            result["fit"] = fitted.to_dict()
        elif D.size == 0:
            raise DomainError("orifices = [] is outside non-empty lists: give --orifice, --lx/--ly "
                              "or --fit")
        result.update({"C": c_used, "k": k_used, "D": D,
                       "Q": beverloo_flow_rate(D, d, c_used, k_used, phi, dim)})
        return result
    _run(build, as_json, "Beverloo flow rate (thesis §3.2.2)")
