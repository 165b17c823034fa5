"""Cancellation-free elementary functions shared by the closed forms (private)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

# Taylor coefficients of (log(1+x) - x)/x² = Σ_{n>=2} (-1)^(n+1) x^(n-2)/n, highest order first
# for Horner. Below 1e-2 nine terms are exact to double precision (the next term is < 1e-19);
# above it the direct form loses < 2e-14 relative. scipy 1.10 only has a private _log1pmx.
_SERIES = tuple((-1.0) ** (n + 1) / n for n in range(10, 1, -1))
_SERIES_BELOW = 1e-2


def log1p_ratio(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """log(1 + x)/x for x >= 0, with its limit 1 at x = 0."""
    out = np.ones_like(x)
    np.divide(np.log1p(x), x, out=out, where=x != 0)
    return out


def log1pmx_x2(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """(log(1 + x) - x)/x² for x >= 0, with its limit -1/2 at x = 0."""
    small = x < _SERIES_BELOW
    xs = np.where(small, x, 0.0)
    series = np.zeros_like(xs)
    for coeff in _SERIES:
        series = series * xs + coeff
    xl = np.where(small, 1.0, x)
    return np.where(small, series, (np.log1p(xl) - xl) / (xl * xl))


def log1p_ratio_scalar(x: float) -> float:
    """Scalar :func:`log1p_ratio` for the root finders' inner loops (``math`` is ~10x faster)."""
    return math.log1p(x) / x if x != 0 else 1.0


def log1pmx_x2_scalar(x: float) -> float:
    """Scalar :func:`log1pmx_x2`."""
    if x < _SERIES_BELOW:
        series = 0.0
        for coeff in _SERIES:
            series = series * x + coeff
        return series
    return (math.log1p(x) - x) / (x * x)
