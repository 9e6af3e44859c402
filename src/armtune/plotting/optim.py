"""Figures of the optimiser study: the paper's Fig. 3 (good point set vs random), Fig. 4 (convergence
factors) and Fig. 5 (convergence curves), plus a single run's convergence curve.

matplotlib's object-oriented API on the Agg canvas (no pyplot, no global state), so it runs headless.
The figure functions take ``extra_formats`` (e.g. ``("svg",)``): further files beside the PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from armtune.analysis.comparison_tables import curve_quartiles
from armtune.optim.dbo import linear_factor, sine_factor
from armtune.optim.init import good_point_population, random_population
from armtune.optim.result import Result
from armtune.plotting.sim import save_extra_formats, save_figure

__all__ = [
    "plot_best_cost",
    "plot_convergence",
    "plot_convergence_factors",
    "plot_initial_populations",
    "plot_result",
    "plot_simulation_curves",
]


def _new(figsize: tuple[float, float], ncols: int = 1, nrows: int = 1) -> tuple[Figure, Any]:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _save(fig: Figure, path: str | Path | None, dpi: int, extra_formats: Sequence[str] = ()) -> Figure:
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi, metadata={"Software": None})
        save_extra_formats(fig, path, dpi, extra_formats)
    return fig


def _panels(names: Sequence[str], width: float, height: float) -> tuple[Figure, list[Any]]:
    """A figure of one panel per name, two columns, the unused panels hidden."""
    ncols = min(2, len(names)) or 1
    nrows = int(np.ceil(len(names) / ncols)) or 1
    fig, ax = _new((width * ncols, height * nrows), ncols=ncols, nrows=nrows)
    for k in range(len(names), nrows * ncols):
        ax[k // ncols, k % ncols].set_visible(False)
    return fig, [ax[k // ncols, k % ncols] for k in range(len(names))]


def plot_initial_populations(
    path: str | Path | None = None,
    *,
    n: int = 100,
    seed: int = 0,
    prime: str | int = "paper",
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Figure:
    """Good-point-set vs uniform random initial population of ``n`` points in ``[0, 1]^2`` (Fig. 3).

    Parameters
    ----------
    path : str or Path, optional
        PNG to write.
    n : int
        Points.
    seed : int
        Seed of the random population.
    prime : {"paper", "classical"} or int
        Good-point-set prime (7 and the classical choice agree in 2-D).
    """
    lo, hi = np.zeros(2), np.ones(2)
    gps = good_point_population(n, lo, hi, prime)
    rnd = random_population(n, lo, hi, np.random.default_rng(seed))
    fig, ax = _new((8.0, 4.0), ncols=2)
    for a, X, title in ((ax[0, 0], gps, "good point set (eq. 12-13)"), (ax[0, 1], rnd, "uniform random")):
        a.scatter(X[:, 0], X[:, 1], s=10)
        a.set_title(f"{title}, {n} points")
        a.set_xlim(0, 1)
        a.set_ylim(0, 1)
        a.set_aspect("equal")
        a.set_xlabel("x1")
        a.set_ylabel("x2")
    return _save(fig, path, dpi, extra_formats)


def plot_convergence_factors(
    path: str | Path | None = None,
    *,
    ks: Sequence[float] = (0.5, 1.0, 1.2, 2.0, 3.0),
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Figure:
    """Sine convergence factor ``(1 + cos(pi (t/T)^k)) / 2`` for several ``k``, and ``1 - t/T`` (Fig. 4)."""
    frac = np.linspace(0.0, 1.0, 501)
    fig, ax = _new((6.0, 4.0))
    a = ax[0, 0]
    a.plot(frac, linear_factor(frac), "k--", label="DBO: 1 - t/T")
    for k in ks:
        a.plot(frac, sine_factor(frac, k), label=f"I-DBO sine, k = {k:g}" + (" (paper)" if k == 1.2 else ""))
    a.set_xlabel("t / T")
    a.set_ylabel("convergence factor R")
    a.legend()
    a.grid(alpha=0.3)
    return _save(fig, path, dpi, extra_formats)


def plot_convergence(
    curves: Mapping[str, Mapping[str, Sequence[Result]]],
    path: str | Path | None = None,
    *,
    optima: Mapping[str, float] | None = None,
    maximize: Mapping[str, bool] | None = None,
    title: str = "",
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Figure:
    """Median best-so-far (feasible designs only) against evaluations, one panel per problem (Fig. 5).

    Parameters
    ----------
    curves : mapping problem -> mapping algorithm -> runs
        The runs to draw, by problem and algorithm name.
    optima : mapping problem -> known optimum, optional
        If given (minimisation), the panels show the gap ``f - f*`` on a log scale.
    maximize : mapping problem -> bool, optional
        Problems that are maximised; their panels show the median itself, never the gap to ``optima``.
    """
    fig, panels = _panels(list(curves), 6.0, 4.0)
    for a, prob in zip(panels, curves, strict=True):
        mx = bool(maximize and maximize.get(prob, False))
        f_star = None if optima is None else optima.get(prob)
        for alg, runs in curves[prob].items():
            if not runs:
                continue
            n = max(r.n_evals for r in runs)
            grid = np.unique(np.linspace(1, n, 300).astype(int))
            med = curve_quartiles(runs, grid, feasible=True, what="fitness")[1]
            if f_star is not None and not mx:
                gap = np.maximum(med - f_star, 1e-12 * max(abs(f_star), 1e-300))
                a.plot(grid, gap, label=alg)
            else:
                a.plot(grid, med, label=alg)
        if f_star is not None and not mx:
            a.set_yscale("log")
            a.set_ylabel("median best-so-far f - f* (feasible)")
        else:
            a.set_ylabel("median best-so-far (feasible)")
        a.set_xlabel("objective evaluations")
        a.set_title(prob)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _save(fig, path, dpi, extra_formats)


def plot_simulation_curves(
    curves: Mapping[str, Mapping[str, Sequence[Result]]],
    path: str | Path | None = None,
    *,
    title: str = "",
    ylabel: str = "best cost so far",
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
    feasible_only: bool = False,
) -> Figure:
    """Median best-so-far cost and its interquartile band against simulations, one panel per budget.

    For tuning runs (every evaluation one simulation): log scales on both axes, since costs of the
    first random candidates can be orders of magnitude above the optimum.

    Parameters
    ----------
    curves : mapping panel title -> mapping algorithm -> runs
        The runs of each algorithm (seeds) in each panel (a budget).
    feasible_only : bool
        Draw each run's best feasible cost so far (a run counts from its first feasible candidate).
    """
    fig, panels = _panels(list(curves), 6.5, 4.5)
    for a, panel in zip(panels, curves, strict=True):
        for i, (alg, runs) in enumerate(curves[panel].items()):
            if not runs:
                continue
            n = max(r.n_evals for r in runs)
            grid = np.unique(np.geomspace(1, n, 200).astype(int))
            q = curve_quartiles(runs, grid, feasible_only)
            ok = np.isfinite(q[1])
            if not ok.any():
                continue
            q25, med, q75 = q[:, ok]
            color = f"C{i % 10}"
            a.plot(grid[ok], med, color=color, linestyle="-" if i < 10 else "--", label=alg)
            a.fill_between(grid[ok], q25, q75, color=color, alpha=0.15, linewidth=0)
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("simulations")
        a.set_ylabel(f"{ylabel} (median, quartiles)")
        a.set_title(panel)
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7, ncol=2)
    if title:
        fig.suptitle(title)
    return _save(fig, path, dpi, extra_formats)


def plot_result(result: Result, ax: Any = None, path: str | Path | None = None, dpi: int = 120) -> Figure:
    """Best-so-far handled fitness of one run against evaluations."""
    if ax is None:
        fig, axes = _new((6.0, 4.0))
        ax = axes[0, 0]
    else:
        fig = ax.figure
    y = result.history_evals
    ax.plot(np.arange(1, y.size + 1), y)
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel(f"best-so-far fitness [{result.handling}]")
    ax.set_title(f"{result.algorithm} on {result.problem}")
    ax.grid(alpha=0.3)
    return _save(fig, path, dpi)


def plot_best_cost(
    evals: np.ndarray,
    best: np.ndarray,
    path: str | Path,
    *,
    label: str = "I-DBO",
    ylabel: str = "best cost",
    title: str = "",
    extra_formats: Sequence[str] = (),
) -> Path:
    """One tuning run's best cost against the number of closed-loop simulations (a step curve); the
    median over runs of several optimisers is :func:`plot_convergence`."""
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.step(evals, best, where="post", marker="o", ms=3, label=label)
    ax.set_xlabel("simulations (objective evaluations)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title or "Tuning convergence", fontsize=10)
    return save_figure(fig, path, extra_formats=extra_formats)
