"""Per-joint figures of controllers' runs: scheduled gains (Fig. 12), adaptive vs ideal torque (Fig. 13)
and one metric per joint for several controllers.

Object-oriented matplotlib on the Agg canvas (no pyplot state). Every function takes ``extra_formats``
(e.g. ``("svg",)``), written beside the PNG by :func:`armtune.plotting.sim.save_figure`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from armtune.plotting.sim import save_figure

if TYPE_CHECKING:
    from armtune.sim.result import SimulationResult

__all__ = ["plot_bars", "plot_gains", "plot_torques"]


def plot_gains(
    result: SimulationResult,
    path: str | Path,
    *,
    candidate: int = 0,
    kp: Sequence[float] | None = None,
    kd: Sequence[float] | None = None,
    title: str = "",
    extra_formats: Sequence[str] = (),
) -> Path:
    """Fig. 12: the scheduler's Kp and Kd per joint over time, raw (thin) and low-pass filtered (thick).

    With ``kp``/``kd`` (base gains, shape (n,)) the effective gains are drawn; otherwise the factors.
    """
    assert result.gains is not None
    t, n = result.t, result.q_ref.shape[1]
    g = result.gains[candidate]
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for row, (name, base) in enumerate((("Kp", kp), ("Kd", kd))):
        ax = axes[row]
        scale = np.ones(n) if base is None else np.asarray(base, dtype=float)
        for j in range(n):
            raw = g[:, row * n + j] * scale[j]
            filt = g[:, (2 + row) * n + j] * scale[j]
            ax.plot(t, raw, color=f"C{j}", lw=0.5, alpha=0.45)
            ax.plot(t, filt, color=f"C{j}", lw=1.4, label=f"joint {j + 1}")
        unit = "factor" if base is None else ("[1/s^2]" if name == "Kp" else "[1/s]")
        ax.set_ylabel(f"{name} {unit}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=min(n, 6), fontsize="small", loc="upper right")
    axes[1].set_xlabel("time [s]")
    fig.suptitle(
        title or "Adapted gains: raw scheduler output (thin) and after the eq. (29) filter (thick)",
        fontsize=10,
    )
    return save_figure(fig, path, extra_formats=extra_formats)


def plot_torques(
    result: SimulationResult,
    path: str | Path,
    *,
    candidate: int = 0,
    title: str = "",
    extra_formats: Sequence[str] = (),
) -> Path:
    """Fig. 13: applied (adaptive) torque against the ideal nominal computed torque, per joint."""
    assert result.tau is not None
    t, n = result.t, result.q_ref.shape[1]
    fig = Figure(figsize=(11, 8), layout="constrained")
    axes = fig.subplots(int(np.ceil(n / 2)), 2, sharex=True).ravel()
    for j in range(n):
        ax = axes[j]
        ax.plot(t, result.tau_ideal[:, j], color="k", lw=1.0, ls="--", label="ideal M0 qdd_d + C0 qd_d + G0")
        ax.plot(t, result.tau[candidate, :, j], color=f"C{j}", lw=1.0, label="applied")
        ax.set_ylabel(f"tau{j + 1} [N m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    for ax in axes[-2:]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title or "Adaptive vs ideal computed torque", fontsize=10)
    return save_figure(fig, path, extra_formats=extra_formats)


def plot_bars(
    values: Mapping[str, np.ndarray],
    path: str | Path,
    *,
    ylabel: str,
    title: str = "",
    log: bool = True,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Per-joint bars of one metric for several controllers (``values[name]`` shape (n,))."""
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    names = list(values)
    n = len(next(iter(values.values())))
    width = 0.8 / len(names)
    x = np.arange(n)
    for i, name in enumerate(names):
        ax.bar(x + (i - (len(names) - 1) / 2) * width, values[name], width, label=name)
    ax.set_xticks(x, [f"joint {j + 1}" for j in range(n)])
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    ax.set_title(title, fontsize=10)
    return save_figure(fig, path, extra_formats=extra_formats)
