"""Local µ(I) rheology (thesis §4.2, eq. 4.4) and its well-posedness (Barker et al., JFM 2015).

µ(I) = µs + (µ2 - µs) / (I0/I + 1),  I = |γ̇| d / sqrt(P/ρs)   (4.2, 4.4).
All quantities here are dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from .errors import require, require_all


@dataclass(frozen=True)
class MuIRheology:
    """Parameters of µ(I) (4.4): static friction ``mu_s``, limiting friction ``mu_2``, scale ``I0``.

    Defaults are the glass beads of the thesis: µs = tan 20.9°, µ2 = tan 32.76°, I0 = 0.279.
    """

    mu_s: float = 0.3819
    mu_2: float = 0.6435
    I0: float = 0.279

    def __post_init__(self) -> None:
        require(self.mu_s > 0, "mu_s", self.mu_s, "(0, inf)")
        require(self.mu_2 > self.mu_s, "mu_2", self.mu_2, f"(mu_s = {self.mu_s}, inf)")
        require(self.I0 > 0, "I0", self.I0, "(0, inf)")

    @property
    def delta_mu(self) -> float:
        """µ2 - µs, the friction range that sets every flow threshold of chapter 5."""
        return self.mu_2 - self.mu_s

    def mu_of_I(self, I: ArrayLike) -> NDArray[np.float64]:
        """Effective friction µ(I) = µs + (µ2 − µs) I/(I0 + I) (eq. 4.4), I-first so that I = 0 gives µs.

        Parameters
        ----------
        I : array_like
            Inertial numbers (4.2), ≥ 0.

        Returns
        -------
        ndarray
            µ(I), shaped like ``I``.

        Raises
        ------
        DomainError
            For a negative I.
        """
        I = np.asarray(I, dtype=float)
        require_all(I >= 0, "I", I, "[0, inf)")
        return self.mu_s + self.delta_mu * I / (self.I0 + I)

    def I_of_mu(self, mu: ArrayLike) -> NDArray[np.float64]:
        """Inverse of (4.4): I = I0 (µ − µs)/(µ2 − µ).

        Parameters
        ----------
        mu : array_like
            Friction value(s) in [µs, µ2).

        Returns
        -------
        ndarray
            I, shaped like ``mu``.

        Raises
        ------
        DomainError
            Outside [µs, µ2), the values µ(I) takes.
        """
        mu = np.asarray(mu, dtype=float)
        require_all((mu >= self.mu_s) & (mu < self.mu_2), "mu", mu,
                    f"[mu_s = {self.mu_s}, mu_2 = {self.mu_2})", "µ(I) only takes values in [µs, µ2)")
        return self.I0 * (mu - self.mu_s) / (self.mu_2 - mu)

    def dmu_dI(self, I: ArrayLike) -> NDArray[np.float64]:
        """Derivative µ'(I) = (µ2 − µs) I0/(I0 + I)².

        Parameters
        ----------
        I : array_like
            Where to differentiate, I ≥ 0.

        Returns
        -------
        ndarray
            µ'(I) > 0, shaped like ``I``.
        """
        I = np.asarray(I, dtype=float)
        return self.delta_mu * self.I0 / (self.I0 + I) ** 2

    def barker_criterion(self, I: ArrayLike) -> NDArray[np.float64]:
        """Barker et al. (JFM 2015) discriminant 4𝓘² − 4𝓘 + µ²(1 − 𝓘/2)², 𝓘 = I µ'(I)/µ(I).

        Incompressible 2-D µ(I) is well posed where this is negative (see :meth:`is_well_posed`).

        Parameters
        ----------
        I : array_like
            Inertial numbers to test, ≥ 0.

        Returns
        -------
        ndarray
            The discriminant, shaped like ``I``.

        Raises
        ------
        DomainError
            For a negative I.
        """
        I = np.asarray(I, dtype=float)
        mu = self.mu_of_I(I)
        nu = I * self.dmu_dI(I) / mu
        return 4.0 * nu**2 - 4.0 * nu + mu**2 * (1.0 - nu / 2.0) ** 2

    def is_well_posed(self, I: ArrayLike) -> NDArray[np.bool_]:
        """Where the incompressible µ(I) equations are well posed (Barker et al. 2015).

        Parameters
        ----------
        I : array_like
            As for :meth:`barker_criterion`.

        Returns
        -------
        ndarray of bool
            True where :meth:`barker_criterion` is negative.
        """
        return self.barker_criterion(I) < 0.0

    def well_posed_range(self) -> tuple[float, float]:
        """The well-posed window of I; glass beads give about (0.0194, 0.852).

        The discriminant tends to µs² > 0 as I → 0 and to µ2² > 0 as I → ∞; it is negative around its
        minimum, which is bracketed on a log grid before refining with brentq.

        Returns
        -------
        (float, float)
            (I_min, I_max).

        Raises
        ------
        DomainError
            If the criterion is positive for every I (no well-posed window).
        """
        grid = np.logspace(-8, 8, 321)
        values = self.barker_criterion(grid)
        inside = np.flatnonzero(values < 0)
        require(inside.size > 0, "rheology", self, "parameters with a well-posed window",
                "the Barker criterion is positive for every I")
        lo, hi = inside[0], inside[-1]
        f = lambda logI: float(self.barker_criterion(np.exp(logI)))  # noqa: E731
        ln = np.log(grid)
        return (float(np.exp(brentq(f, ln[lo - 1], ln[lo], xtol=1e-14))),
                float(np.exp(brentq(f, ln[hi], ln[hi + 1], xtol=1e-14))))


GLASS_BEADS = MuIRheology()
"""The thesis's glass beads (µs = 0.3819, µ2 = 0.6435, I0 = 0.279), the default everywhere."""
