"""Figure helpers shared by engines and reports (matplotlib, Agg backend, no display needed)."""

from __future__ import annotations

from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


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
