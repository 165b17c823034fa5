"""The ``analytic`` engine: the semi-analytic steady channel profiles of thesis chapter 5.

It writes what a solver would (``profile.csv`` with dimensionless ``y``, ``u``; metrics; a figure),
so a report compares DOLFINx, DEM and theory through one format.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pandas as pd

from orchestrator.engines.base import RunOptions
from orchestrator.errors import InputError
from orchestrator.figures import profile_figure
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import Output, Scene
from orchestrator.scene.derived import channel_groups, mu_i_rheology
from orchestrator.theory.errors import DomainError
from orchestrator.theory.couette import solve_couette
from orchestrator.theory.poiseuille import solve_poiseuille

#: sample points across the channel (the closed forms are exact, so this only sets plot density)
PROFILE_POINTS = 401


class AnalyticEngine:
    """Semi-analytic Couette (§5.3) and Poiseuille (§5.4, both variants) profiles."""

    name: ClassVar[str] = "analytic"

    def check(self, scene: Scene) -> None:
        geo = scene.geometry
        if geo.kind != "channel" or geo.flow not in ("couette", "poiseuille"):
            raise InputError(
                f"geometry.flow = '{getattr(geo, 'flow', geo.kind)}': the analytic engine solves "
                "fully developed 'couette' and 'poiseuille' channels only"
            )
        if scene.rheology.model != "mu_i":
            raise InputError("rheology.model = 'newtonian': the analytic engine solves µ(I) profiles")
        try:
            self._solve(scene)
        except DomainError as exc:
            raise InputError(f"scene outside the semi-analytic domain: {exc}") from None

    def _solve(self, scene: Scene) -> tuple[dict[str, float], dict[str, Any]]:
        groups = channel_groups(scene)
        rheology = mu_i_rheology(scene)
        if scene.geometry.flow == "couette":
            sol = solve_couette(groups["lambda"], groups["eps"], groups["alpha"], rheology)
            return groups, {"couette": sol}
        solutions: dict[str, Any] = {
            "consistent": solve_poiseuille(groups["beta"], groups["lambda"], "consistent", rheology)
        }
        try:  # the thesis variant only exists below its asymptote β = sqrt(2(µ2 - µs))
            solutions["thesis"] = solve_poiseuille(groups["beta"], groups["lambda"], "thesis", rheology)
        except DomainError as exc:
            solutions["thesis_undefined"] = str(exc)
        return groups, solutions

    def run(self, scene: Scene, run: RunDirectory, options: RunOptions) -> dict[str, Any]:
        groups, solutions = self._solve(scene)
        y = np.linspace(0.0, 1.0, PROFILE_POINTS)
        metrics: dict[str, Any] = {**groups, "flow": scene.geometry.flow}
        if "couette" in solutions:
            sol = solutions["couette"]
            profile = pd.DataFrame({"y": y, "u": sol.velocity(y), "shear_rate": sol.shear_rate(y)})
            metrics.update(lambda_c=sol.lambda_c, static_height=sol.static_height, k1=sol.k1)
            curves = {"semi-analytic": profile}
        else:
            curves = {}
            if "thesis_undefined" in solutions:
                metrics["thesis_variant_undefined"] = solutions.pop("thesis_undefined")
            for variant, sol in solutions.items():
                curves[variant] = pd.DataFrame({"y": y, "u": sol.velocity(y)})
                metrics[f"u_max_{variant}"] = sol.u_max
                metrics[f"flows_{variant}"] = sol.flows
                metrics[f"plug_half_width_{variant}"] = sol.plug_half_width
            profile = curves["consistent"]
            metrics.update(u_max=metrics["u_max_consistent"], flows=metrics["flows_consistent"])
        if scene.wants(Output.PROFILE):
            run.write_table("profile", profile, folder=None)
            if "thesis" in curves:
                run.write_table("profile_thesis", curves["thesis"], folder=None)
            lines = {name: (c["y"].to_numpy(), c["u"].to_numpy()) for name, c in curves.items()}
            run.save_figure("profile", profile_figure(scene.name, lines))
        options.progress(1.0, "done")
        return metrics
