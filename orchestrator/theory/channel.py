"""The semi-analytic reference of a fully developed channel (thesis §5.3, §5.4), in one place.

Every consumer of "the theory for this channel" (the ``analytic`` engine, the FEM comparison,
the report's overlays) builds it with :func:`channel_reference` and names its numbers with
:meth:`ChannelReference.metrics`, so the three cannot drift apart.

Plane Couette has one solution (:func:`orchestrator.theory.couette.solve_couette`). Plane
Poiseuille has two variants (:mod:`orchestrator.theory.poiseuille`): ``consistent`` (the one a
regularised solver converges to, the primary curve) and ``thesis`` (eqs. 5.16-5.21, defined only
below β = sqrt(2(µ2 - µs))). A variant outside its domain is recorded, with the reason, in
:attr:`ChannelReference.undefined` instead of raising.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Mapping, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .couette import CouetteSolution, solve_couette
from .errors import DomainError, require
from .poiseuille import PoiseuilleSolution, Variant, solve_poiseuille
from .rheology import GLASS_BEADS, MuIRheology

Flow = Literal["couette", "poiseuille"]
#: Poiseuille variants in the order they are reported; the first is the primary reference
POISEUILLE_VARIANTS: tuple[Variant, ...] = ("consistent", "thesis")


@dataclass(frozen=True)
class ChannelReference:
    """Semi-analytic solution(s) of one channel.

    Attributes
    ----------
    flow : {'couette', 'poiseuille'}
    couette : CouetteSolution or None
        The Couette solution (``flow == 'couette'``).
    poiseuille : mapping of variant name to PoiseuilleSolution
        The Poiseuille variants that are defined for these groups.
    undefined : mapping of variant name to str
        The Poiseuille variants that are not, with the :class:`DomainError` message.
    """

    flow: Flow
    couette: Optional[CouetteSolution] = None
    poiseuille: Mapping[str, PoiseuilleSolution] = field(default_factory=dict)
    undefined: Mapping[str, str] = field(default_factory=dict)

    @property
    def primary(self) -> CouetteSolution | PoiseuilleSolution:
        """The curve a solver is compared with: Couette, or the ``consistent`` Poiseuille variant.

        Raises
        ------
        DomainError
            If the consistent Poiseuille variant is undefined for these groups.
        """
        if self.couette is not None:
            return self.couette
        if "consistent" not in self.poiseuille:
            raise DomainError(self.undefined["consistent"])
        return self.poiseuille["consistent"]

    def profiles(self, y: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """u*(y*) of every defined solution, keyed ``'couette'`` or by Poiseuille variant.

        Parameters
        ----------
        y : array_like
            Positions y* = y/H in [0, 1].
        """
        if self.couette is not None:
            return {"couette": self.couette.velocity(y)}
        return {variant: sol.velocity(y) for variant, sol in self.poiseuille.items()}

    def metrics(self) -> dict[str, object]:
        """The reference's numbers under the names every engine and report uses.

        Couette: ``k1_semi_analytic`` (τ/P0), ``static_height_semi_analytic`` (units of H),
        ``lambda_c_semi_analytic`` (Λ_c, eq. 5.9). Poiseuille, for each variant v:
        ``u_max_v`` (units of sqrt(-KH/ρs)), ``flows_v``, ``plug_half_width_v`` (units of H),
        or ``v_undefined`` (the reason) when the variant has no solution.
        """
        if self.couette is not None:
            sol = self.couette
            return {"k1_semi_analytic": sol.k1, "static_height_semi_analytic": sol.static_height,
                    "lambda_c_semi_analytic": sol.lambda_c}
        metrics: dict[str, object] = {}
        for variant in POISEUILLE_VARIANTS:
            if variant in self.undefined:
                metrics[f"{variant}_undefined"] = self.undefined[variant]
                continue
            sol = self.poiseuille[variant]
            metrics.update({f"u_max_{variant}": sol.u_max, f"flows_{variant}": sol.flows,
                            f"plug_half_width_{variant}": sol.plug_half_width})
        return metrics


def channel_reference(flow: str, lam: float, *, eps: float = 0.0, alpha: Optional[float] = None,
                      beta: Optional[float] = None,
                      rheology: MuIRheology = GLASS_BEADS) -> ChannelReference:
    """Semi-analytic reference of a fully developed channel.

    Parameters
    ----------
    flow : {'couette', 'poiseuille'}
    lam : float
        Λ = H/d (dimensionless).
    eps : float, optional
        ε = ρgd/P0 (Couette only; 0 without gravity).
    alpha : float, optional
        α = U0/sqrt(P0/ρs) (required for Couette).
    beta : float, optional
        β = sqrt(-KH/P0) (required for Poiseuille).
    rheology : MuIRheology, optional
        µ(I) parameters (eq. 4.4); the thesis's glass beads by default.

    Returns
    -------
    ChannelReference

    Raises
    ------
    DomainError
        For an unknown ``flow``, a missing group, or Couette groups outside
        :func:`~orchestrator.theory.couette.solve_couette`'s domain. Poiseuille variants outside
        their domain do not raise: they are listed in :attr:`ChannelReference.undefined`.
    """
    require(flow in ("couette", "poiseuille"), "flow", flow, "{'couette', 'poiseuille'}")
    if flow == "couette":
        require(alpha is not None, "alpha", alpha, "(0, inf)", "Couette needs α")
        return ChannelReference("couette", couette=solve_couette(lam, eps, alpha, rheology))
    require(beta is not None, "beta", beta, "(0, inf)", "Poiseuille needs β")
    solutions: dict[str, PoiseuilleSolution] = {}
    undefined: dict[str, str] = {}
    for variant in POISEUILLE_VARIANTS:
        try:
            solutions[variant] = solve_poiseuille(beta, lam, variant, rheology)
        except DomainError as exc:
            undefined[variant] = str(exc)
    return ChannelReference("poiseuille", poiseuille=solutions, undefined=undefined)
