"""Plot a closed-loop run: reference vs actual joints, tracking error, and torques.

Object-oriented matplotlib on the Agg canvas (no pyplot state), so it runs headless.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from armtune.sim.result import SimulationResult

__all__ = ["new_figure", "plot_tracking", "save_extra_formats", "save_figure"]


def new_figure(figsize: tuple[float, float], *subplots: int, **options: Any) -> tuple[Figure, Any]:
    """A constrained-layout figure on the Agg canvas and its axes (``Figure.subplots(*subplots,
    **options)``: one axes by default), drawn without pyplot state.

    Parameters
    ----------
    figsize : (float, float)
        Width and height [in].
    *subplots : int
        Rows and columns.
    **options
        Further keywords of ``Figure.subplots`` (``sharex=True``).
    """
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(*subplots, **options)


def save_figure(fig: Figure, path: str | Path, dpi: int = 120, extra_formats: Sequence[str] = ()) -> Path:
    """Render ``fig`` to ``path`` (format from the suffix), creating parent folders.

    Parameters
    ----------
    fig : Figure
        The matplotlib figure to render.
    path : str or Path
        Output file; its suffix picks the format.
    dpi : int
        Resolution of raster formats.
    extra_formats : sequence of str
        Further formats written beside ``path`` with the same stem, e.g. ``("svg",)`` writes
        ``name.svg`` next to ``name.png`` (vector files carry no date, so reruns give the same text).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=dpi)
    save_extra_formats(fig, path, dpi, extra_formats)
    return path


def save_extra_formats(fig: Figure, path: str | Path, dpi: int, extra_formats: Sequence[str]) -> None:
    """Write ``fig`` in each of ``extra_formats`` beside ``path`` (same stem), not ``path`` itself."""
    path = Path(path)
    for fmt in extra_formats:
        fmt = str(fmt).lstrip(".").lower()
        extra = path.with_suffix(f".{fmt}")
        if extra != path:
            fig.savefig(extra, dpi=dpi, metadata=_VECTOR_METADATA.get(fmt))


#: Metadata that keeps vector output free of timestamps.
_VECTOR_METADATA: dict[str, dict[str, None]] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}


def plot_tracking(
    result: SimulationResult,
    path: str | Path,
    *,
    candidate: int = 0,
    title: str | None = None,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write a three-panel tracking plot of one candidate of ``result`` to ``path``.

    Panels: reference (dashed) and actual joint angles [rad]; tracking error ``q_ref - q`` [rad];
    applied torque (solid) and the ideal nominal computed torque (dotted) [N m]. ``extra_formats``: see
    :func:`save_figure`.
    """
    assert result.q is not None and result.tau is not None
    t, n = result.t, result.q_ref.shape[1]
    q, tau = result.q[candidate], result.tau[candidate]
    end = len(t) if result.fail_step[candidate] < 0 else int(result.fail_step[candidate])
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    colors = [f"C{j}" for j in range(n)]
    for j in range(n):
        axes[0].plot(t, result.q_ref[:, j], "--", color=colors[j], lw=1.0)
        axes[0].plot(t[:end], q[:end, j], color=colors[j], lw=1.2, label=f"joint {j + 1}")
        axes[1].plot(t[:end], result.q_ref[:end, j] - q[:end, j], color=colors[j], lw=1.0)
        axes[2].plot(t[:end], tau[:end, j], color=colors[j], lw=1.0)
        axes[2].plot(t, result.tau_ideal[:, j], ":", color=colors[j], lw=1.0)
    axes[0].set_ylabel("q [rad] (dashed: reference)")
    axes[1].set_ylabel("error q_ref - q [rad]")
    axes[2].set_ylabel("torque [N m] (dotted: ideal)")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(ncol=min(n, 6), fontsize="small", loc="upper right")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    iae = float(np.sum(result.metrics["IAE"][candidate]))
    status = result.status[candidate]
    fig.suptitle(
        title or f"{result.controllers[candidate]}\nIAE {iae:.4g} rad s, status {status}", fontsize=10
    )
    return save_figure(fig, path, dpi, extra_formats)
