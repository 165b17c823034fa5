"""What accuracy costs: mesh size × element degree × δ → error vs semi-analytic, Newton iterations,
wall time, for the fully developed Couette (Λ = 3Λ_c, static layer) and Poiseuille (β = 1) cases.

Writes ``bench/results/fenicsx_bench.csv`` and ``fenicsx_bench.png`` (log–log error vs cells and
vs wall time) and prints the observed convergence order per (case, degree, δ).
Usage: ``python bench/bench_fenicsx.py [--quick]``. Serial; a few minutes on one core.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.analysis.channel import relative_l2
from orchestrator.engines.fenicsx import channel1d
from orchestrator.engines.fenicsx.forms import MuIClosure
from orchestrator.figures import plt
from orchestrator.theory.channel import channel_reference
from orchestrator.theory.couette import critical_lambda
from orchestrator.theory.rheology import MuIRheology

RHEOLOGY = MuIRheology()
EPS, ALPHA = 0.05, 0.07          # thesis Fig. 5.2
BETA, LAM_P = 1.0, 20.0
OUT = Path(__file__).resolve().parent / "results"


def case(flow: str, cells: int, degree: int, delta: float) -> channel1d.Channel1D:
    """The 1-D problem of one bench point (mixed form, sqrt regularisation, continuation 1 → δ)."""
    if flow == "couette":
        lam, eps, drive = 3.0 * critical_lambda(EPS, ALPHA), EPS, ALPHA
    else:
        lam, eps, drive = LAM_P, 0.0, BETA
    r = RHEOLOGY
    return channel1d.Channel1D(flow=flow, lam=lam, eps=eps, drive=drive,
                               closure=MuIClosure(r.mu_s, r.mu_2, r.I0, drive / lam, "sqrt", delta),
                               cells=cells, degree=degree, mixed=True, drop_grad_eta=False, start=1.0, factor=10.0, rtol=1e-10,
                               max_iterations=100, pressure_floor=1e-3)


def reference(flow: str, spec: channel1d.Channel1D, y: np.ndarray) -> np.ndarray:
    if flow == "couette":
        return channel_reference(flow, spec.lam, eps=spec.eps, alpha=spec.drive, rheology=RHEOLOGY).primary.velocity(y)
    return channel_reference(flow, spec.lam, beta=spec.drive, rheology=RHEOLOGY).primary.velocity(y)


def measure(flow: str, cells: int, degree: int, delta: float) -> dict:
    spec = case(flow, cells, degree, delta)
    channel1d.solve(case(flow, 4, degree, 1.0))  # JIT-compile the forms outside the timing
    t0 = time.perf_counter()
    try:
        result = channel1d.solve(spec)
    except Exception as exc:  # a failed point is a result of the bench, not a crash
        return {"flow": flow, "cells": cells, "degree": degree, "delta": delta, "converged": False,
                "error": np.nan, "newton_iterations": np.nan, "wall_time": time.perf_counter() - t0,
                "note": type(exc).__name__}
    wall = time.perf_counter() - t0
    err = relative_l2(result.y, result.u, reference(flow, spec, result.y))
    return {"flow": flow, "cells": cells, "degree": degree, "delta": delta, "converged": True,
            "error": err, "newton_iterations": result.history.newton_iterations,
            "wall_time": wall, "note": ""}


def observed_orders(table: pd.DataFrame) -> pd.DataFrame:
    """Least-squares slope of log(error) vs log(h) per (flow, degree, δ)."""
    rows = []
    for (flow, degree, delta), group in table[table.converged].groupby(["flow", "degree", "delta"]):
        if len(group) >= 2:
            slope = np.polyfit(np.log(1.0 / group.cells), np.log(group.error), 1)[0]
            rows.append({"flow": flow, "degree": degree, "delta": delta, "order": slope})
    return pd.DataFrame(rows)


def figure(table: pd.DataFrame) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for (flow, degree, delta), g in table[table.converged].groupby(["flow", "degree", "delta"]):
        label = f"{flow} P{degree} δ={delta:g}"
        axes[0].loglog(g.cells, g.error, "o-", label=label)
        axes[1].loglog(g.wall_time, g.error, "o-", label=label)
    axes[0].set(xlabel="cells across H", ylabel="relative L2 error of u*")
    axes[1].set(xlabel="wall time [s]", ylabel="relative L2 error of u*")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, frameon=False)
    fig.savefig(OUT / "fenicsx_bench.png", dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer points (CI smoke run)")
    args = parser.parse_args()
    cells = [16, 32, 64] if args.quick else [16, 32, 64, 128, 256, 512]
    degrees = [1, 2] if args.quick else [1, 2, 3]
    deltas = [1e-4, 1e-8] if args.quick else [1e-2, 1e-4, 1e-6, 1e-8]
    OUT.mkdir(parents=True, exist_ok=True)
    rows = [measure(flow, n, k, d) for flow in ("couette", "poiseuille")
            for k in degrees for d in deltas for n in cells]
    table = pd.DataFrame(rows)
    table.to_csv(OUT / "fenicsx_bench.csv", index=False, float_format="%.6g")
    figure(table)
    print(table.to_string(index=False))
    print("\nobserved convergence order (slope of log error vs log h):")
    print(observed_orders(table).to_string(index=False))


if __name__ == "__main__":
    main()
