"""Figure helpers shared by the scenarios (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray


def new_figure(rows: int = 2, *, title: str | None = None, height: float = 3.0) -> tuple[Figure, list]:
    """A figure with ``rows`` stacked axes sharing the time axis."""
    fig, axes = plt.subplots(rows, 1, figsize=(8.0, height * rows), sharex=True, squeeze=False)
    if title:
        fig.suptitle(title)
    return fig, list(axes[:, 0])


def plot_pair(
    ax,
    t: NDArray[np.float64],
    true: NDArray[np.float64],
    est: NDArray[np.float64] | None,
    *,
    label: str,
    est_label: str | None = None,
    ylabel: str,
) -> None:
    """Plot a signal and (dashed) its estimate on ``ax`` with legend and labels."""
    ax.plot(t, true, "-", lw=1.4, label=label)
    if est is not None:
        ax.plot(t, est, "--", lw=1.2, label=est_label or f"estimate of {label}")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def save(fig: Figure, path: Path, *, xlabel: str = "time t [s]") -> Path:
    """Label the bottom axis, save as PNG (120 dpi) and close the figure."""
    axes = fig.get_axes()
    if axes:
        axes[-1].set_xlabel(xlabel)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def stack_plot(
    path: Path,
    t: NDArray[np.float64],
    series: Sequence[tuple[str, str, Sequence[tuple[str, NDArray[np.float64], str]]]],
    *,
    title: str,
) -> Path:
    """Save a figure of stacked axes.

    ``series`` is a list of ``(ylabel, _unused_title, [(label, values, style), ...])``.
    """
    fig, axes = new_figure(len(series), title=title)
    for ax, (ylabel, _sub, lines) in zip(axes, series, strict=True):
        for label, values, style in lines:
            ax.plot(t, values, style, lw=1.2, label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return save(fig, path)
