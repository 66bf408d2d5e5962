"""Predicted-vs-simulated figure of a surrogate validation, drawn on matplotlib's Agg canvas
(no display, no pyplot state)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure


def predicted_vs_simulated(
    simulated,
    predicted,
    std=None,
    metrics: dict | None = None,
    units: str = "",
    title: str = "",
) -> Figure:
    """Scatter of predicted against simulated values (all grid points of all runs), the 1:1
    line, optional 1.96 std error bars, and R2 / RMSE in the corner.

    Parameters
    ----------
    simulated, predicted : array (n, m)
        Held-out or leave-one-out curves and the surrogate's predictions.
    std : array (n, m) or None
        Predictive standard deviation.
    metrics : dict or None
        The dict of :func:`calibration.surrogate.metrics` (its ``R2``, ``RMSE`` are shown).
    units : str
        Units of the values, for the axis labels.
    """
    simulated = np.atleast_2d(np.asarray(simulated, dtype=float))
    predicted = np.atleast_2d(np.asarray(predicted, dtype=float))
    if simulated.shape != predicted.shape:
        raise ValueError(f"shapes differ: {simulated.shape} vs {predicted.shape}")
    fig = Figure(figsize=(4.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    x, y = simulated.ravel(), predicted.ravel()
    if std is not None:
        ax.errorbar(x, y, yerr=1.96 * np.asarray(std, dtype=float).ravel(), fmt="none",
                    ecolor="0.7", elinewidth=0.8, zorder=1)
    ax.scatter(x, y, s=10, c=np.tile(np.arange(simulated.shape[1]), simulated.shape[0]),
               cmap="viridis", zorder=2)
    lo, hi = min(x.min(), y.min()), max(x.max(), y.max())
    ax.plot([lo, hi], [lo, hi], color="k", linewidth=0.8, zorder=0)
    label = f" [{units}]" if units else ""
    ax.set_xlabel("simulated" + label)
    ax.set_ylabel("predicted" + label)
    ax.set_aspect("equal", adjustable="datalim")
    if metrics is not None:
        ax.text(0.03, 0.97, f"R2 = {metrics['R2']:.4f}\nRMSE = {metrics['RMSE']:.3g}{label}",
                transform=ax.transAxes, va="top")
    if title:
        ax.set_title(title)
    return fig


def save_figure(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG under a temporary name and rename it (atomic overwrite)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", dpi=120)
    os.replace(tmp, path)
    return path
