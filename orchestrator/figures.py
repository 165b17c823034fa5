"""Figure helpers shared by engines and reports (matplotlib, Agg backend, no display needed)."""

from __future__ import annotations

from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


#: Margins [inches] left, right, bottom, top of :func:`fixed_layout_figure`: room for tick labels of
#: up to six characters, an axis label and a title at the default font sizes.
FIXED_MARGINS = (0.85, 0.2, 0.6, 0.4)


def fixed_layout_figure(width: float, height: float, rows: int = 1, sharex: bool = False,
                        margins: tuple[float, float, float, float] = FIXED_MARGINS) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` stacked axes with fixed margins [inches], and its axes.

    A tight layout draws a figure twice (once to measure its labels); fixed margins draw it once,
    about half the cost: this is for the figures every run renders after its solver has finished.
    """
    fig = Figure(figsize=(width, height))
    left, right, bottom, top = margins
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, hspace=0.35 * rows / max(height - bottom - top, 1e-9))
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes


def profile_figure(
    title: str,
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    xlabel: str = r"$u^* = u/U$",
    ylabel: str = r"$y^* = y/H$",
) -> Figure:
    """Velocity profiles u*(y*) across a channel, the thesis's way (y up, u along x)."""
    fig, ax = plt.subplots(figsize=(4.5, 4.0), layout="tight")
    styles = ["-", "--", ":", "-."]
    for i, (name, (y, u)) in enumerate(curves.items()):
        ax.plot(u, y, styles[i % len(styles)], label=name, lw=1.6)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title, ylim=(0, 1))
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    return fig
