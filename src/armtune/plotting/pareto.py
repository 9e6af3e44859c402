"""The Pareto front of a two-objective tuning run: the front, the other candidates and the knee."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from armtune.plotting.sim import new_figure, save_figure

if TYPE_CHECKING:
    from armtune.tuning.pareto import ParetoResult

__all__ = ["plot_pareto"]


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def plot_pareto(
    result: ParetoResult,
    path: str | Path | None = None,
    *,
    title: str = "",
    log: bool | None = None,
    extra_formats: Sequence[str] = (),
) -> Figure:
    """Front (line and points), every other feasible candidate evaluated (grey), the knee (star).

    Parameters
    ----------
    result : ParetoResult
        The Pareto tuning run: its front, knee and every candidate evaluated.
    path : str or Path, optional
        File to write (format from the suffix).
    title : str
        Figure title (none when empty).
    log : bool, optional
        Logarithmic axes; default: an axis whose front spans more than two decades is logarithmic.
    extra_formats : sequence of str
        Further formats beside ``path`` (``("svg",)``).

    Returns
    -------
    Figure
    """
    fig, ax = new_figure((7, 5))
    F, E = result.F, result.F_evaluated
    ok = np.all(np.isfinite(E), axis=1) if len(E) else np.zeros(0, bool)
    if ok.any():
        ax.scatter(E[ok, 0], E[ok, 1], s=8, c="0.7", label=f"evaluated ({int(ok.sum())} feasible)")
    ax.plot(F[:, 0], F[:, 1], "-o", ms=4, color="C0", label=f"Pareto front ({len(F)} points)")
    k = F[result.knee]
    ax.plot(k[0], k[1], "*", ms=16, color="C3", mec="k", label="knee", zorder=5)
    ax.annotate(f"knee ({k[0]:.4g}, {k[1]:.4g})", k, xytext=(12, 12), textcoords="offset points", fontsize=9)
    for values, setter in ((F[:, 0], ax.set_xscale), (F[:, 1], ax.set_yscale)):
        wide = values.min() > 0 and values.max() / values.min() > 100.0
        if (wide if log is None else log) and values.min() > 0:
            setter("log")
    ax.set_xlabel(_label(result.objectives[0], result.units[0]))
    ax.set_ylabel(_label(result.objectives[1], result.units[1]))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=9)
    budget = f"{result.evaluations} evaluations, {result.generations} generations"
    robust = f"; {result.robustness.describe()}" if result.robustness is not None else ""
    ax.set_title(title or f"NSGA-II Pareto front ({budget}{robust})", fontsize=10)
    if path is not None:
        save_figure(fig, path, extra_formats=extra_formats)
    return fig
