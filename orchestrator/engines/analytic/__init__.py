"""The ``analytic`` engine: the semi-analytic steady channel profiles of thesis chapter 5.

It writes what a solver would (``profile.csv`` with dimensionless ``y``, ``u``; metrics; a figure),
so a report compares DOLFINx, DEM and theory through one format. The solutions and the names of
their metrics come from :func:`orchestrator.scene.derived.semi_analytic_reference`.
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
from orchestrator.scene.derived import channel_groups, semi_analytic_reference
from orchestrator.theory.channel import ChannelReference
from orchestrator.theory.errors import DomainError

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
        self._reference(scene)

    @staticmethod
    def _reference(scene: Scene) -> ChannelReference:
        try:
            reference = semi_analytic_reference(scene)
            reference.primary  # noqa: B018  (raises when the consistent variant is undefined)
        except DomainError as exc:
            fields = ("geometry.plate_velocity, geometry.pressure" if scene.geometry.flow == "couette"
                      else "geometry.pressure_gradient, geometry.pressure")
            raise InputError(f"scene outside the semi-analytic domain ({fields} set the groups): {exc}") from None
        return reference

    def run(self, scene: Scene, run: RunDirectory, options: RunOptions) -> dict[str, Any]:
        reference = self._reference(scene)
        y = np.linspace(0.0, 1.0, PROFILE_POINTS)
        metrics: dict[str, Any] = {**channel_groups(scene).to_dict(), "flow": scene.geometry.flow,
                                   **reference.metrics()}
        primary = reference.primary
        profile = pd.DataFrame({"y": y, "u": primary.velocity(y), "shear_rate": primary.shear_rate(y)})
        # this engine's own result is the reference: report it under the names solvers use too
        if reference.couette is not None:
            metrics.update(k1=primary.k1, static_height=primary.static_height, lambda_c=primary.lambda_c)
        else:
            metrics.update(u_max=primary.u_max, flows=primary.flows,
                           plug_half_width=primary.plug_half_width)
        if scene.wants(Output.PROFILE):
            run.write_table("profile", profile, folder=None)
            if "thesis" in reference.poiseuille:
                thesis = reference.poiseuille["thesis"]
                run.write_table("profile_thesis", pd.DataFrame({"y": y, "u": thesis.velocity(y)}),
                                folder=None)
            lines = {("semi-analytic" if name == "couette" else name): (y, u)
                     for name, u in reference.profiles(y).items()}
            run.save_figure("profile", profile_figure(scene.name, lines))
        options.progress(1.0, "done")
        return metrics
