"""Timings of the theory library (issue 3 targets: Λ_c 30 × 30 map < 1 s, 1000-point profile < 5 ms).

Run: ``.venv/bin/python bench/bench_theory.py``. Prints the best of several repeats; no assertions,
since the machine is shared and timings are for reading, not for gating.
"""

from __future__ import annotations

import timeit

import numpy as np

from orchestrator.theory.couette import critical_lambda_map, solve_couette
from orchestrator.theory.poiseuille import solve_poiseuille


def best(stmt, number: int, repeat: int = 5) -> float:
    """Best time per call [s] over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def main() -> None:
    y = np.linspace(0.0, 1.0, 1000)
    rows = [
        ("Λ_c map 30 × 30 (Annex C grid)", best(critical_lambda_map, 1), 1.0),
        ("Couette profile, 1000 pts, Λ < Λ_c (solve + evaluate)",
         best(lambda: solve_couette(1.5, 1e-2, 1e-2).velocity(y), 200), 5e-3),
        ("Couette profile, 1000 pts, Λ = 100 Λ_c (two zones)",
         best(lambda: solve_couette(219.6, 1e-2, 1e-2).velocity(y), 200), 5e-3),
        ("Couette profile, 1000 pts, k1 within 1e-12 of µ2",
         best(lambda: solve_couette(1e-11, 1e-2, 1.0).velocity(y), 200), 5e-3),
        ("Poiseuille profile, 1000 pts, consistent",
         best(lambda: solve_poiseuille(1.0, 20.0, "consistent").velocity(y), 200), 5e-3),
    ]
    width = max(len(name) for name, _, _ in rows)
    for name, seconds, target in rows:
        print(f"{name:<{width}}  {seconds * 1e3:9.3f} ms   (target {target * 1e3:g} ms)")


if __name__ == "__main__":
    main()
