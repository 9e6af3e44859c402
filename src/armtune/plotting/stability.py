"""The cost landscape over (Kp, Kd) with the stability boundary, and the loop margins per joint.

Object-oriented matplotlib on the Agg canvas (no pyplot state), so it runs headless.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from armtune.plotting.sim import save_figure

if TYPE_CHECKING:
    from armtune.analysis.stability import StabilityRegion, StabilityReport
    from armtune.tuning.cost_landscape import Landscape

__all__ = ["landscape_figure", "margins_figure", "plot_landscape", "plot_margins"]

_BOUNDARY_COLOR = "#d62728"


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def landscape_figure(
    landscape: Landscape,
    *,
    tuned: tuple[float, float] | None = None,
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
    region: StabilityRegion | None = None,
    log: bool = True,
    title: str | None = None,
) -> Figure:
    """The landscape as a heat map, with the grid minimum, and optionally the tuned point, the box and
    the stability boundary.

    Parameters
    ----------
    landscape : Landscape
        The cost over the (Kp, Kd) grid.
    tuned : (kp, kd), optional
        A tuned gain pair, marked with a star.
    box : ((kp_low, kp_high), (kd_low, kd_high)), optional
        The search box, drawn as a rectangle.
    region : StabilityRegion, optional
        Its boundary (the level 1 of the worst spectral radius) is drawn as a contour on its own grid;
        its unstable side is hatched.
    log : bool
        Colour by log10 of the cost (when every finite cost is positive).
    title : str, optional
        Figure title; by default the metric and the controller.
    """
    fig = Figure(figsize=(7.0, 6.0))
    ax = fig.add_subplot(1, 1, 1)
    cost = np.where(landscape.ok, landscape.cost, np.nan)
    use_log = log and landscape.ok.any() and bool(np.all(cost[landscape.ok] > 0))
    shown = np.log10(cost) if use_log else cost
    ax.set_facecolor("0.75")
    mesh = ax.pcolormesh(
        landscape.kp, landscape.kd, np.ma.masked_invalid(shown).T, shading="nearest", cmap="viridis"
    )
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(f"log10 {landscape.metric}" if use_log else landscape.metric)
    handles: list = []
    if not landscape.ok.all():
        handles.append(Patch(facecolor="0.75", label="failed (no finite cost)"))
    idx = landscape.argmin
    if idx is not None:
        ax.plot(
            landscape.kp[idx[0]],
            landscape.kd[idx[1]],
            "o",
            mfc="none",
            mec="white",
            ms=11,
            mew=2,
            label="grid minimum",
        )
        handles.append(
            Line2D([], [], ls="none", marker="o", mfc="none", mec="black", ms=9, mew=2, label="grid minimum")
        )
    if region is not None:
        ax.contourf(
            region.kp, region.kd, region.max_radius.T, levels=[1.0, np.inf], colors="none", hatches=["//"]
        )
        ax.contour(
            region.kp, region.kd, region.max_radius.T, levels=[1.0], colors=_BOUNDARY_COLOR, linewidths=2.0
        )
        handles.append(Line2D([], [], color=_BOUNDARY_COLOR, lw=2.0, label="stability boundary"))
    if box is not None:
        (p0, p1), (d0, d1) = box
        ax.add_patch(
            Rectangle((p0, d0), p1 - p0, d1 - d0, fill=False, ec="white", ls="--", lw=1.5, label="search box")
        )
        handles.append(Line2D([], [], color="black", ls="--", lw=1.5, label="search box"))
    if tuned is not None:
        handles += ax.plot(tuned[0], tuned[1], "*", color="#ff7f0e", mec="black", ms=16, label="tuned")
    ax.set_xlabel(_label("Kp", landscape.units[0]))
    ax.set_ylabel(_label("Kd", landscape.units[1]))
    pad_p = 0.5 * (landscape.kp[1] - landscape.kp[0]) if landscape.kp.size > 1 else 1.0
    pad_d = 0.5 * (landscape.kd[1] - landscape.kd[0]) if landscape.kd.size > 1 else 1.0
    ax.set_xlim(landscape.kp[0] - pad_p, landscape.kp[-1] + pad_p)
    ax.set_ylim(landscape.kd[0] - pad_d, landscape.kd[-1] + pad_d)
    ax.set_title(title or f"{landscape.metric} over (Kp, Kd): {landscape.controller}", fontsize=9)
    if handles:
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.12),
            ncol=3,
            fontsize=8,
            frameon=False,
        )
    fig.tight_layout()
    return fig


def plot_landscape(
    landscape: Landscape,
    path: str | Path,
    *,
    tuned: tuple[float, float] | None = None,
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
    region: StabilityRegion | None = None,
    log: bool = True,
    title: str | None = None,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write :func:`landscape_figure` to ``path`` (``extra_formats``: see :func:`save_figure`)."""
    fig = landscape_figure(landscape, tuned=tuned, box=box, region=region, log=log, title=title)
    return save_figure(fig, path, dpi=dpi, extra_formats=extra_formats)


def margins_figure(report: StabilityReport, *, title: str | None = None) -> Figure:
    """Phase and gain margins of every joint at its three inertia cases, as grouped bars.

    Unstable loops are drawn hatched in red; an infinite gain margin is drawn at the top of the axis
    and labelled.
    """
    from armtune.analysis.stability import CASES

    lin = report.linearisation
    n = lin.n
    pm = report.phase_margin
    gm = np.array([[a.gain_margin_db for a in row] for row in report.analyses])
    stable = np.array([[a.stable for a in row] for row in report.analyses])
    fig = Figure(figsize=(max(6.0, 1.2 * n + 3.0), 5.6))
    axes = fig.subplots(2, 1, sharex=True)
    x = np.arange(n)
    width = 0.8 / len(CASES)
    colors = ("#9ecae1", "#4292c6", "#08519c")
    finite = gm[np.isfinite(gm)]
    top = max(float(finite.max()) * 1.15, 10.0) if finite.size else 40.0
    for c, case in enumerate(CASES):
        xs = x + (c - 1) * width
        for ax, values in ((axes[0], pm[:, c]), (axes[1], np.where(np.isfinite(gm[:, c]), gm[:, c], top))):
            bars = ax.bar(xs, values, width, color=colors[c], label=f"{case} inertia")
            for b, ok in zip(bars, stable[:, c], strict=True):
                if not ok:
                    b.set_hatch("xx")
                    b.set_edgecolor(_BOUNDARY_COLOR)
        for j in np.nonzero(~np.isfinite(gm[:, c]))[0]:
            axes[1].text(xs[j], top, "inf", ha="center", va="bottom", fontsize=7)
    for ax in axes:
        ax.axhline(0.0, color="black", lw=0.8)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("phase margin [deg]")
    axes[1].set_ylabel("gain margin [dB]")
    axes[1].set_xticks(x, lin.joint_names)
    axes[1].set_xlabel("joint")
    axes[0].legend(fontsize=8, ncol=3, loc="upper right")
    if np.all(lin.kp == lin.kp[0]) and np.all(lin.kd == lin.kd[0]):
        gains = f"{lin.kp[0]:g}/{lin.kd[0]:g}"
    else:
        gains = ", ".join(f"{p:g}/{d:g}" for p, d in zip(lin.kp, lin.kd, strict=True))
    axes[0].set_title(title or f"loop margins, Kp/Kd = {gains}\n{report.loop.describe()}", fontsize=9)
    fig.tight_layout()
    return fig


def plot_margins(
    report: StabilityReport,
    path: str | Path,
    *,
    title: str | None = None,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write :func:`margins_figure` to ``path``."""
    return save_figure(margins_figure(report, title=title), path, dpi=dpi, extra_formats=extra_formats)
