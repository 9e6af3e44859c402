"""The cost landscape over (Kp, Kd) with the phase-margin contours, the stability boundary and the
tuned points of several problems: where the margin requirements cut the map.

Object-oriented matplotlib on the Agg canvas (no pyplot state), so it runs headless.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from armtune.plotting.sim import save_figure

if TYPE_CHECKING:
    from armtune.tuning.cost_landscape import Landscape

__all__ = ["margin_landscape_figure", "plot_margin_landscape"]

_BOUNDARY_COLOR = "#d62728"
_CONTOUR_COLORS = ("#fdb863", "#e7298a", "#66c2a5", "#2c7bb6")
_MARKERS = ("*", "P", "X", "D")
_POINT_COLORS = ("#ff7f0e", "#e377c2", "#17becf", "#bcbd22")


Box = tuple[tuple[float, float], tuple[float, float]]


def margin_landscape_figure(
    landscape: Landscape,
    *,
    kp: np.ndarray,
    kd: np.ndarray,
    phase_margin: np.ndarray,
    stable: np.ndarray,
    levels: Sequence[float] = (30.0, 45.0, 60.0),
    tuned: Mapping[str, tuple[float, float]] | None = None,
    boxes: Mapping[str, Box] | None = None,
    title: str | None = None,
) -> Figure:
    """The cost map (log10 where every finite cost is positive) with phase-margin contours.

    Parameters
    ----------
    landscape : Landscape
        The cost over its (Kp, Kd) grid.
    kp, kd : ndarray, shapes (a,), (b,)
        The grid of the margins [the landscape's units].
    phase_margin : ndarray, shape (a, b)
        The smallest phase margin over the loops at each cell [deg].
    stable : ndarray of bool, shape (a, b)
        Whether every loop's closed loop is stable at each cell; its boundary is drawn in red and the
        unstable side hatched.
    levels : sequence of float
        The phase-margin contours [deg].
    tuned : mapping of str to (kp, kd), optional
        Tuned points, one marker each, labelled by the key.
    boxes : mapping of str to ((kp_low, kp_high), (kd_low, kd_high)), optional
        Search boxes, dashed, labelled by the key.
    title : str, optional
        Figure title; by default the metric and the phase-margin contours are named.
    """
    pm = np.asarray(phase_margin, dtype=float)
    st = np.asarray(stable, dtype=bool)
    if pm.shape != (len(kp), len(kd)) or st.shape != pm.shape:
        raise ValueError(
            f"phase_margin {pm.shape} and stable {st.shape} must have the grid's shape {(len(kp), len(kd))}"
        )
    fig = Figure(figsize=(7.5, 6.2))
    ax = fig.add_subplot(1, 1, 1)
    cost = np.where(landscape.ok, landscape.cost, np.nan)
    use_log = landscape.ok.any() and bool(np.all(cost[landscape.ok] > 0))
    shown = np.log10(cost) if use_log else cost
    ax.set_facecolor("0.75")
    mesh = ax.pcolormesh(
        landscape.kp, landscape.kd, np.ma.masked_invalid(shown).T, shading="nearest", cmap="viridis"
    )
    fig.colorbar(mesh, ax=ax).set_label(f"log10 {landscape.metric}" if use_log else landscape.metric)
    handles: list = []
    shown_pm = np.where(st, pm, np.nan)
    for i, level in enumerate(levels):
        color = _CONTOUR_COLORS[i % len(_CONTOUR_COLORS)]
        if np.nanmin(shown_pm, initial=np.inf) < level < np.nanmax(shown_pm, initial=-np.inf):
            cs = ax.contour(kp, kd, shown_pm.T, levels=[level], colors=color, linewidths=1.6)
            ax.clabel(cs, fmt=f"{level:g} deg", fontsize=7)
        handles.append(Line2D([], [], color=color, lw=1.6, label=f"PM = {level:g} deg"))
    if st.any() and not st.all():
        grid = st.astype(float).T
        ax.contourf(kp, kd, grid, levels=[-0.5, 0.5], colors="none", hatches=["//"])
        ax.contour(kp, kd, grid, levels=[0.5], colors=_BOUNDARY_COLOR, linewidths=2.0)
        handles.append(Line2D([], [], color=_BOUNDARY_COLOR, lw=2.0, label="stability boundary"))
    for i, (name, box) in enumerate((boxes or {}).items()):
        (p0, p1), (d0, d1) = box
        ls = ("--", ":", "-.")[i % 3]
        ax.add_patch(Rectangle((p0, d0), p1 - p0, d1 - d0, fill=False, ec="white", ls=ls, lw=1.4))
        handles.append(Line2D([], [], color="black", ls=ls, lw=1.4, label=f"box: {name}"))
    for i, (name, (x, y)) in enumerate((tuned or {}).items()):
        handles += ax.plot(
            x,
            y,
            _MARKERS[i % len(_MARKERS)],
            color=_POINT_COLORS[i % len(_POINT_COLORS)],
            mec="black",
            ms=14,
            ls="none",
            label=f"tuned: {name}",
        )
    u = landscape.units
    ax.set_xlabel(f"Kp [{u[0]}]" if u[0] else "Kp")
    ax.set_ylabel(f"Kd [{u[1]}]" if u[1] else "Kd")
    pad_p = 0.5 * (landscape.kp[1] - landscape.kp[0]) if landscape.kp.size > 1 else 1.0
    pad_d = 0.5 * (landscape.kd[1] - landscape.kd[0]) if landscape.kd.size > 1 else 1.0
    ax.set_xlim(landscape.kp[0] - pad_p, landscape.kp[-1] + pad_p)
    ax.set_ylim(landscape.kd[0] - pad_d, landscape.kd[-1] + pad_d)
    text = title or f"{landscape.metric} over (Kp, Kd) with phase-margin contours"
    ax.set_title(textwrap.fill(text, 80), fontsize=9)
    ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False
    )
    fig.tight_layout()
    return fig


def plot_margin_landscape(
    landscape: Landscape,
    path: str | Path,
    *,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
    **options: Any,
) -> Path:
    """Write :func:`margin_landscape_figure` of ``landscape`` with its keywords ``options`` (``kp``,
    ``kd``, ``phase_margin``, ``stable`` required) to ``path`` (``extra_formats``: see
    :func:`save_figure`)."""
    return save_figure(
        margin_landscape_figure(landscape, **options), path, dpi=dpi, extra_formats=extra_formats
    )
