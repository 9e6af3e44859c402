"""Figure of the Monte-Carlo experiment: the empirical CDF of each controller's IAE over the draws.

Object-oriented matplotlib on the Agg canvas (no pyplot state); ``extra_formats`` (e.g. ``("svg",)``)
are written beside the PNG by :func:`armtune.plotting.sim.save_figure`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from armtune.plotting.sim import save_figure

__all__ = ["empirical_cdf", "plot_iae_cdf"]


def empirical_cdf(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sorted x, k / N)``: the steps of the empirical CDF of ``x``, shape (N,) each."""
    s = np.sort(np.asarray(x, dtype=float))
    return s, np.arange(1, len(s) + 1) / len(s)


def plot_iae_cdf(
    samples: Mapping[str, np.ndarray],
    path: str | Path,
    *,
    markers: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
    title: str = "",
    log: bool = True,
    extra_formats: Sequence[str] = (),
) -> Path:
    """One CDF step curve per controller in one axes, with its p95 (dashed) and CVaR_95 (dotted); a
    second axes shows the same curves over IAE / median, so that the spreads compare when the
    controllers' levels differ by far more than their spreads.

    Parameters
    ----------
    samples : mapping of str to ndarray, shape (N,)
        IAE per draw [rad s]; inf (a stopped run) stays above every finite value (the curve ends below 1).
    path : str or Path
        The figure file (format from the suffix).
    markers : mapping, optional
        ``markers[name]["p95"]["value"]``, ``markers[name]["cvar95"]["value"]`` drawn as vertical lines.
    title : str
        Figure title (none when empty).
    log : bool
        Logarithmic IAE axis.
    extra_formats : sequence of str
        Further formats written beside ``path`` (e.g. ``("svg",)``).
    """
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    ax, rel = fig.subplots(1, 2, sharey=True)
    for i, (name, x) in enumerate(samples.items()):
        s, F = empirical_cdf(x)
        finite = np.isfinite(s)
        stopped = int((~finite).sum())
        label = name + (f" ({stopped} stopped)" if stopped else "")
        ax.step(s[finite], F[finite], where="post", color=f"C{i}", lw=1.5, label=label)
        median = float(np.median(s))
        if finite.any() and np.isfinite(median) and median > 0:
            rel.step(s[finite] / median, F[finite], where="post", color=f"C{i}", lw=1.5)
        if markers is not None and name in markers:
            for key, style in (("p95", "--"), ("cvar95", ":")):
                v = float(markers[name][key]["value"])
                if np.isfinite(v):
                    ax.axvline(v, color=f"C{i}", ls=style, lw=1.0)
    if log:
        ax.set_xscale("log")
    for a in (ax, rel):
        a.axhline(0.95, color="0.6", lw=0.6)
        a.grid(True, alpha=0.3)
    ax.set_xlabel("IAE over the motion [rad s]")
    rel.set_xlabel("IAE / its median over the draws")
    ax.set_ylabel("fraction of draws")
    ax.set_ylim(0.0, 1.02)
    ax.legend(title="dashed: p95, dotted: CVaR_95", fontsize="small", title_fontsize="small")
    fig.suptitle(title or "Empirical CDF of the IAE over the draws", fontsize=10)
    return save_figure(fig, path, extra_formats=extra_formats)
