"""``grainflow theory``: closed forms and fits from :mod:`orchestrator.theory` on the command line.

Each command prints a short human-readable report, or with ``--json`` exactly one JSON object on
stdout (non-finite numbers become ``null``). Every option is checked against its allowed range
(:data:`RANGES`) before anything is computed: out-of-range or out-of-domain input prints a message
naming the option, its value and the range, and exits with status 2; a computation that fails
anyway (or would print NaN) exits with status 1. With ``--json`` a failure is the one object
``{"status": "error", "error": ..., "exit_code": ...}``. Never a traceback.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, Callable, List, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from orchestrator.cli.output import fail
from orchestrator.theory import GLASS_BEADS, DomainError, MuIRheology
from orchestrator.theory.contact import contact_parameters
from orchestrator.theory.couette import (critical_lambda, lambda_c_power_law, lambda_c_simplified,
                                         solve_couette)
from orchestrator.theory.errors import require
from orchestrator.theory.poiseuille import solve_poiseuille
from orchestrator.theory.silo import BEVERLOO_C, BEVERLOO_K, beverloo_flow_rate, fit_beverloo, hydraulic_diameter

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


@dataclass(frozen=True)
class Range:
    """An allowed interval of one option; ``check`` raises DomainError naming the option."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    why: str = ""

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}{unit}"

    def contains(self, value: float) -> bool:
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return math.isfinite(value) and above and below

    def check(self, option: str, value: float) -> None:
        require(self.contains(value), option, value, self.text(), self.why)


#: allowed range of every numeric option. Wide enough for any granular material and flow we know
#: of, narrow enough that every closed form stays inside floating-point range (tests/theory/test_cli.py
#: evaluates the corners).
RANGES: dict[str, Range] = {
    "--eps": Range(0.0, 10.0, why="ε = ρgd/P0"),
    "--alpha": Range(1e-6, 100.0, why="α = U0/sqrt(P0/ρs)"),
    "--lambda": Range(1e-3, 1e6, why="Λ = H/d, the gap in grain diameters"),
    "--beta": Range(1e-6, 10.0, why="β = sqrt(-KH/P0)"),
    "--mu-s": Range(0.0, 5.0, lo_open=True, why="static friction µs"),
    "--mu-2": Range(0.0, 5.0, lo_open=True, why="limiting friction µ2 (> µs)"),
    "--i0": Range(1e-6, 10.0, why="inertial-number scale I0 of µ(I)"),
    "--d": Range(1e-9, 1.0, unit="m", why="grain diameter"),
    "--density": Range(1.0, 1e5, unit="kg/m³", why="grain density"),
    "--tc": Range(1e-12, 1.0, unit="s", why="collision time"),
    "--kt-ratio": Range(1e-6, 10.0, why="k_t/k_n"),
    "--dt-fraction": Range(0.0, 0.5, lo_open=True, why="dt/t_c"),
    "--phi": Range(0.0, 1.0, lo_open=True, hi_open=True, why="packing fraction"),
    "--orifice": Range(0.0, 100.0, lo_open=True, unit="m", why="orifice diameter"),
    "--lx": Range(0.0, 100.0, lo_open=True, unit="m", why="orifice side"),
    "--ly": Range(0.0, 100.0, lo_open=True, unit="m", why="orifice side"),
    "--C": Range(0.0, 10.0, lo_open=True, why="Beverloo constant C"),
    "--k": Range(0.0, 10.0, why="Beverloo constant k"),
}

#: smallest ε > 0: below it the flow is the ε = 0 one to rounding, and the Λ_c root search
#: (which then diverges like ε^-1/2) has nothing left to converge on
MIN_POSITIVE_EPS = 1e-12
#: the theory's parameter names, as the options that set them (its messages name the former)
THEORY_NAMES = {"beta": "--beta", "lambda": "--lambda", "eps": "--eps", "alpha": "--alpha",
                "e_n": "--en", "t_c": "--tc", "d": "--d", "density": "--density", "mu_s": "--mu-s",
                "mu_2": "--mu-2", "I0": "--i0", "phi": "--phi", "kt_ratio": "--kt-ratio"}

#: numpy's polyfit warning (np.exceptions from numpy 1.25, Debian 13; np before, Debian 12)
RANK_WARNING = getattr(np, "exceptions", np).RankWarning

#: e_n of a grain-grain contact: its k_n and damping per unit mass, applied to a grain-wall pair
#: (twice the reduced mass), are overdamped once ln² e_n >= π² (e_n <= e^-π)
MIN_GRAIN_GRAIN_RESTITUTION = math.exp(-math.pi)


def check_options(**values: Any) -> None:
    """Check each ``option_name=value`` (underscores for dashes; lists checked element-wise)."""
    for name, value in values.items():
        option = "--" + name.replace("_", "-") if name not in ("C", "k") else f"--{name}"
        for item in value if isinstance(value, list) else [value]:
            if item is not None:
                RANGES[option].check(option, item)


def rheology_from(mu_s: float, mu_2: float, i0: float) -> MuIRheology:
    """µ(I) parameters (4.4) from the options, checked with the options' names."""
    check_options(mu_s=mu_s, mu_2=mu_2, i0=i0)
    require(mu_2 > mu_s, "--mu-2", mu_2, f"(--mu-s = {mu_s:g}, 5]", "µ(I) rises from µs to µ2")
    return MuIRheology(mu_s=mu_s, mu_2=mu_2, I0=i0)


def _has_nan(value: Any) -> bool:
    if isinstance(value, dict):
        return any(_has_nan(v) for v in value.values())
    if isinstance(value, (list, tuple, np.ndarray)):
        return bool(np.isnan(np.asarray(value, dtype=float)).any()) if len(value) else False
    return isinstance(value, (float, np.floating)) and math.isnan(value)


def as_option_message(message: str) -> str:
    """A theory message 'beta = 0.8 is outside ...' as '--beta = 0.8 is outside ...'."""
    name, sep, rest = message.partition(" = ")
    return f"{THEORY_NAMES[name]} = {rest}" if sep and name in THEORY_NAMES else message


def _run(build: Callable[[], dict[str, Any]], as_json: bool, title: str) -> None:
    """Evaluate ``build`` and print it: a DomainError exits 2, a numerical failure or NaN exits 1."""
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NaN is caught below, not warned about
            warnings.simplefilter("ignore", RANK_WARNING)    # a too-short fit is refused with a message
            result = build()
    except DomainError as exc:
        fail(as_option_message(str(exc)), 2, as_json)
    except (ArithmeticError, ValueError, RuntimeError, TypeError) as exc:
        fail(f"{title}: the computation failed for these inputs ({type(exc).__name__}: {exc}); "
              "nothing printed", 1, as_json)
    if _has_nan(result):
        fail(f"{title}: not representable in double precision for these inputs (NaN in the "
              "result, e.g. a flowing layer far thinner than a grain); nothing printed", 1, as_json)
    _emit(result, as_json, title)


def _in(option: str, text: str) -> str:
    """Help text of ``option`` with its allowed range."""
    return f"{text}; in {RANGES[option].text()}"


MuSOption = typer.Option(GLASS_BEADS.mu_s, "--mu-s", help=_in("--mu-s", "µs of µ(I) (default: glass beads)"))
Mu2Option = typer.Option(GLASS_BEADS.mu_2, "--mu-2", help=_in("--mu-2", "µ2 of µ(I) (default: glass beads), > µs"))
I0Option = typer.Option(GLASS_BEADS.I0, "--i0", help=_in("--i0", "I0 of µ(I) (default: glass beads)"))
PointsOption = typer.Option(101, "--points", min=2, max=100_001, help="profile points in y* ∈ [0, 1]")
JsonOption = typer.Option(False, "--json", help="one JSON object on stdout")


@theory_app.command()
def couette(eps: float = typer.Option(..., "--eps", help=f"ε = ρ g d / P0; in {{0}} ∪ [{MIN_POSITIVE_EPS:g}, {RANGES['--eps'].hi:g}]"),
            alpha: float = typer.Option(..., "--alpha", help=_in("--alpha", "α = U0 / sqrt(P0/ρs)")),
            lam: Optional[float] = typer.Option(None, "--lambda", help=_in("--lambda", "Λ = H/d; prints the profile")),
            mu_s: float = MuSOption, mu_2: float = Mu2Option, i0: float = I0Option,
            points: int = PointsOption, as_json: bool = JsonOption) -> None:
    """Plane Couette with gravity (§5.3): Λ_c and, with --lambda, the velocity profile u*(y*)."""
    def build() -> dict[str, Any]:
        check_options(eps=eps, alpha=alpha, **{"lambda": lam})
        require(eps == 0.0 or eps >= MIN_POSITIVE_EPS, "--eps", eps,
                f"{{0}} ∪ [{MIN_POSITIVE_EPS:g}, 10]", "ε > 0 this small is the ε = 0 flow to rounding")
        rheology = rheology_from(mu_s, mu_2, i0)
        result: dict[str, Any] = {
            "eps": eps, "alpha": alpha, "mu_s": mu_s, "mu_2": mu_2, "I0": i0,
            "lambda_c": critical_lambda(eps, alpha, rheology),
            "lambda_c_power_law": float(lambda_c_power_law(eps, alpha)) if eps > 0 else math.inf,
            "lambda_c_simplified": float(lambda_c_simplified(eps, alpha, rheology)) if eps > 0 else math.inf,
        }
        if lam is not None:
            sol = solve_couette(lam, eps, alpha, rheology)
            y = np.linspace(0.0, 1.0, points)
            result.update({"lambda": lam, "k1": sol.k1, "two_zone": sol.two_zone,
                           "static_height": sol.static_height, "y": y,
                           "u": sol.velocity(y), "shear_rate": sol.shear_rate(y)})
        return result
    _run(build, as_json, "plane Couette (thesis §5.3)")


@theory_app.command()
def poiseuille(beta: float = typer.Option(..., "--beta", help=_in("--beta", "β = sqrt(-K H / P0)")),
               lam: float = typer.Option(..., "--lambda", help=_in("--lambda", "Λ = H/d")),
               variant: PoiseuilleVariant = typer.Option(PoiseuilleVariant.consistent, "--variant"),
               mu_s: float = MuSOption, mu_2: float = Mu2Option, i0: float = I0Option,
               points: int = PointsOption, as_json: bool = JsonOption) -> None:
    """Plane Poiseuille without gravity (§5.4): Umax, plug and profile u*(y*) of one variant."""
    def build() -> dict[str, Any]:
        check_options(beta=beta, **{"lambda": lam})
        rheology = rheology_from(mu_s, mu_2, i0)
        sol = solve_poiseuille(beta, lam, variant.value, rheology)
        y = np.linspace(0.0, 1.0, points)
        return {"variant": variant.value, "beta": beta, "lambda": lam,
                "mu_s": mu_s, "mu_2": mu_2, "I0": i0, "u_max": sol.u_max,
                "flows": sol.flows, "plug_half_width": sol.plug_half_width,
                "y": y, "u": sol.velocity(y)}
    _run(build, as_json, f"plane Poiseuille, {variant.value} variant (thesis §5.4)")


@theory_app.command()
def contact(d: float = typer.Option(..., "--d", help=_in("--d", "grain diameter [m]")),
            density: float = typer.Option(..., "--density", help=_in("--density", "grain density [kg/m³]")),
            en: float = typer.Option(..., "--en", help=f"normal restitution e_n; in ({MIN_GRAIN_GRAIN_RESTITUTION:.4g}, 1] (grain-grain), (0, 1] (grain-wall)"),
            tc: float = typer.Option(..., "--tc", help=_in("--tc", "collision time t_c [s]")),
            pair: ContactPair = typer.Option(ContactPair.grain_grain, "--pair"),
            kt_ratio: Optional[float] = typer.Option(None, "--kt-ratio",
                                                     help=_in("--kt-ratio", "k_t/k_n (default: the bound 2.12)")),
            dt_fraction: float = typer.Option(1.0 / 50.0, "--dt-fraction", help=_in("--dt-fraction", "dt / t_c")),
            as_json: bool = JsonOption) -> None:
    """Spring-dashpot parameters (§2.4): k_n, γ_n, k_t bound and time step from (e_n, t_c)."""
    def build() -> dict[str, Any]:
        check_options(d=d, density=density, tc=tc, kt_ratio=kt_ratio, dt_fraction=dt_fraction)
        if pair is ContactPair.grain_grain:
            require(MIN_GRAIN_GRAIN_RESTITUTION < en <= 1.0, "--en", en,
                    f"({MIN_GRAIN_GRAIN_RESTITUTION:.4g}, 1]",
                    "below e^-π the same k_n and damping make the grain-wall contact overdamped")
        else:
            require(0.0 < en <= 1.0, "--en", en, "(0, 1]", "e_n = 0 needs infinite damping")
        return contact_parameters(d, density, en, tc, pair.value, kt_ratio, dt_fraction).to_dict()
    _run(build, as_json, "contact parameters (thesis §2.4)")


def _read_flow_rates(path: Path) -> tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Columns D [m], Q [grains/s] and optional sigma of a CSV file with a header row."""
    try:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        D = np.array([float(r["D"]) for r in rows])
        Q = np.array([float(r["Q"]) for r in rows])
        sigma = np.array([float(r["sigma"]) for r in rows]) if rows and "sigma" in rows[0] else None
    except (OSError, KeyError, ValueError, TypeError) as exc:  # TypeError: a short row gives None
        raise DomainError(f"--fit = {str(path)!r} is outside readable CSV files with columns "
                          f"D,Q[,sigma]: {exc}") from None
    require(D.size > 0, "--fit", str(path), "CSV files with at least one data row")
    for value in D:
        RANGES["--orifice"].check("--fit column D", float(value))
    return D, Q, sigma


@theory_app.command()
def beverloo(d: float = typer.Option(..., "--d", help=_in("--d", "grain diameter [m]")),
             phi: float = typer.Option(0.6, "--phi", help=_in("--phi", "packing fraction at the orifice")),
             orifice: List[float] = typer.Option([], "--orifice", help=_in("--orifice", "orifice diameter D [m] (repeat)")),
             lx: List[float] = typer.Option([], "--lx", help=_in("--lx", "rectangular orifice side L_tx [m] (repeat)")),
             ly: List[float] = typer.Option([], "--ly", help=_in("--ly", "rectangular orifice side L_ty [m] (repeat)")),
             C: float = typer.Option(BEVERLOO_C, "--C", help=_in("--C", "Beverloo constant C")),
             k: float = typer.Option(BEVERLOO_K, "--k", help=_in("--k", "Beverloo constant k")),
             dim: int = typer.Option(3, "--dim", min=2, max=3, help="3 (Q ∝ (D-kd)^5/2) or 2 ((D-kd)^3/2)"),
             fit: Optional[Path] = typer.Option(None, "--fit", help="CSV D,Q[,sigma]: fit C and k"),
             as_json: bool = JsonOption) -> None:
    """Beverloo flow rate Q [grains/s] (3.16) at given orifices, and/or a fit of (C, k) to data.

    Rectangular orifices (--lx/--ly pairs) use the hydraulic diameter 2 Lx Ly/(Lx + Ly). An orifice
    D <= k d gives Q = 0 (no flow through fewer than k grains).
    """
    def build() -> dict[str, Any]:
        check_options(d=d, phi=phi, orifice=list(orifice), lx=list(lx), ly=list(ly), C=C, k=k)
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
