"""A robust-tuned controller's cost on each of its K draws, with the mean and the CVaR marked."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from armtune.plotting.sim import new_figure, save_figure

__all__ = ["plot_draw_costs"]


def plot_draw_costs(
    costs: Mapping[str, np.ndarray],
    path: str | Path | None = None,
    *,
    alpha: float = 0.9,
    ylabel: str = "cost",
    title: str = "",
    extra_formats: Sequence[str] = (),
) -> Figure:
    """Sorted per-draw costs of one or more controllers, their mean (dashed) and CVaR_alpha (dotted).

    Parameters
    ----------
    costs : mapping of str to ndarray, shape (K,)
        Each controller's cost on every draw (+inf for a failed draw is drawn at the top edge).
    path : str or Path, optional
        File to write (format from the suffix); none by default.
    alpha : float
        CVaR level of the dotted lines.
    ylabel, title : str
        Label of the cost axis and figure title (none when empty).
    extra_formats : sequence of str
        Further formats written beside ``path`` (e.g. ``("svg",)``).

    Returns
    -------
    Figure
    """
    from armtune.analysis.risk import risk_measure

    fig, ax = new_figure((7, 4.5))
    for i, (name, values) in enumerate(costs.items()):
        v = np.sort(np.asarray(values, dtype=float))
        K = len(v)
        color = f"C{i}"
        ax.plot(np.arange(1, K + 1), v, "o-", color=color, ms=4, label=name)
        mean, cvar = risk_measure(v, "mean"), risk_measure(v, "cvar", alpha)
        ax.axhline(float(mean), color=color, ls="--", lw=1, label=f"{name}: mean {float(mean):.4g}")
        ax.axhline(
            float(cvar), color=color, ls=":", lw=1.5, label=f"{name}: CVaR$_{{{alpha:g}}}$ {float(cvar):.4g}"
        )
    ax.set_xlabel("draw (sorted by cost)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "Cost over the disturbance and mass-mismatch draws", fontsize=10)
    if path is not None:
        save_figure(fig, path, extra_formats=extra_formats)
    return fig
