"""Error type of the theory layer (kept free of any other grainflow import)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


class DomainError(ValueError):
    """An input lies outside the domain where a closed form or law is defined.

    The message names the parameter, its value and the allowed range, e.g.
    ``beta = 0.8 is outside (0, 0.7233): Umax diverges at sqrt(2 (mu_2 - mu_s))``.
    Being a ``ValueError``, callers that do not know grainflow still catch it.
    """


def require(condition: bool, name: str, value: object, allowed: str, why: str = "") -> None:
    """Raise :class:`DomainError` naming ``name = value`` and the allowed range unless ``condition``.

    Parameters
    ----------
    condition : bool
        True when the value is acceptable.
    name : str
        The parameter's name, as the caller's user knows it.
    value : object
        Its value.
    allowed : str
        The allowed range, e.g. ``"(0, inf)"``.
    why : str
        Optional reason, appended to the message.

    Raises
    ------
    DomainError
        When ``condition`` is false.
    """
    if not condition:
        tail = f": {why}" if why else ""
        raise DomainError(f"{name} = {value!r} is outside {allowed}{tail}")


def require_all(ok: ArrayLike, name: str, values: ArrayLike, allowed: str, why: str = "") -> None:
    """Array form of :func:`require`: the message quotes the first offending element.

    Parameters
    ----------
    ok : array_like of bool
        True where the values are acceptable.
    name : str
        The parameter's name.
    values : array_like
        The values, broadcastable to ``ok``.
    allowed : str
        The allowed range.
    why : str
        Optional reason.

    Raises
    ------
    DomainError
        When any element of ``ok`` is false.
    """
    ok = np.asarray(ok, dtype=bool)
    if not ok.all():
        bad = np.broadcast_to(np.asarray(values, dtype=float), ok.shape)[~ok].flat[0]
        require(False, name, float(bad), allowed, why)
