"""Plots of a fuzzy system: its membership functions, and each output as a surface and a rule heat map.

The surfaces are the paper's Fig. 10 (the Kp and Kd factor surfaces of the scheduler over the
normalised error and error rate); the heat maps show the rule levels behind them, one cell per rule.
Object-oriented matplotlib on the Agg canvas (no pyplot state), so it runs headless.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from armtune.control.fuzzy import FuzzySystem, GaussianSets
from armtune.control.rules import SchedulerRules
from armtune.errors import FuzzyError
from armtune.plotting.sim import save_figure

__all__ = ["plot_memberships", "plot_rule_surfaces"]


def _system(rules: FuzzySystem | SchedulerRules) -> FuzzySystem:
    if isinstance(rules, SchedulerRules):
        return rules.system
    if isinstance(rules, FuzzySystem):
        return rules
    raise FuzzyError(f"expected a FuzzySystem or SchedulerRules, got {type(rules).__name__}")


def plot_memberships(
    rules: FuzzySystem | SchedulerRules | GaussianSets,
    path: str | Path,
    *,
    title: str | None = None,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write the membership functions of every input (one panel each) to ``path``.

    Each panel shows the Gaussian sets over the input's normalised universe, labelled at their
    centres, with the crossing level of neighbouring sets marked. ``extra_formats``: see
    :func:`armtune.plotting.sim.save_figure`.
    """
    if isinstance(rules, GaussianSets):
        named = [("normalised input", rules)]
    else:
        system = _system(rules)
        named = list(zip(system.input_names, system.inputs, strict=True))
        if isinstance(rules, SchedulerRules):
            named = [("e / e_max and de / de_max (shared sets)", rules.sets)]
    fig = Figure(figsize=(6.5, 2.8 * len(named)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(named), 1, squeeze=False)[:, 0])
    for ax, (name, sets) in zip(axes, named, strict=True):
        lo, hi = sets.universe
        x = np.linspace(lo, hi, 801)
        mu = sets.memberships(x)
        for i, lab in enumerate(sets.labels):
            ax.plot(x, mu[:, i], lw=1.5, label=lab)
            ax.annotate(lab, (sets.centers[i], 1.02), ha="center", va="bottom", fontsize="small")
        if sets.m > 1:
            mid = 0.5 * (sets.centers[:-1] + sets.centers[1:])
            cross = sets.memberships(mid)[np.arange(sets.m - 1), np.arange(sets.m - 1)]
            ax.plot(mid, cross, "k.", ms=4, label="crossings")
        ax.set_xlim(lo, hi)
        ax.set_ylim(0.0, 1.12)
        ax.set_xlabel(name)
        ax.set_ylabel("membership")
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=min(6, len(named[0][1].labels) + 1), fontsize="small", loc="lower center")
    name = getattr(rules, "name", "")
    fig.suptitle(title or f"Membership functions{f' of {name!r}' if name else ''}", fontsize=10)
    return save_figure(fig, path, dpi, extra_formats)


def plot_rule_surfaces(
    rules: FuzzySystem | SchedulerRules,
    path: str | Path,
    *,
    resolution: int = 61,
    title: str | None = None,
    cmap: str = "viridis",
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write each output of a two-input system as a 3-D surface (top row) and a rule heat map (bottom row).

    The surface is the crisp output over the normalised inputs (the paper's Fig. 10); the heat map
    shows the rule levels, one annotated cell per (input 1 set, input 2 set), rows for input 1.
    ``extra_formats``: see :func:`armtune.plotting.sim.save_figure`.

    Raises
    ------
    FuzzyError
        If the system does not have exactly two inputs.
    """
    system = _system(rules)
    if system.n_inputs != 2:
        raise FuzzyError(f"output surfaces need a two-input system, this one has {system.n_inputs}")
    s1, s2 = system.inputs
    x = np.linspace(*s1.universe, resolution)
    y = np.linspace(*s2.universe, resolution)
    X, Y = np.meshgrid(x, y, indexing="ij")
    Z = system.evaluate(np.stack([X, Y], axis=-1))
    n_out = system.n_outputs
    fig = Figure(figsize=(5.0 * n_out, 9.0), layout="constrained")
    n1, n2 = system.input_names
    for o, out in enumerate(system.output_names):
        ax = fig.add_subplot(2, n_out, o + 1, projection="3d")
        ax.plot_surface(X, Y, Z[..., o], cmap=cmap, linewidth=0, antialiased=True)
        ax.set_xlabel(f"{n1} (normalised)")
        ax.set_ylabel(f"{n2} (normalised)")
        ax.set_zlabel(out)
        ax.set_title(f"{out}: output surface", fontsize=9)
        ax.view_init(elev=28, azim=-130)
        hm = fig.add_subplot(2, n_out, n_out + o + 1)
        table = system.table(o)
        im = hm.imshow(table, cmap=cmap, origin="upper", aspect="equal")
        mid = 0.5 * (float(table.min()) + float(table.max()))
        for i in range(table.shape[0]):
            for j in range(table.shape[1]):
                color = "black" if table[i, j] >= mid else "white"
                hm.text(j, i, f"{table[i, j]:.3g}", ha="center", va="center", fontsize=8, color=color)
        hm.set_xticks(range(s2.m), s2.labels)
        hm.set_yticks(range(s1.m), s1.labels)
        hm.set_xlabel(n2)
        hm.set_ylabel(n1)
        hm.set_title(f"{out}: rule levels", fontsize=9)
        fig.colorbar(im, ax=hm, shrink=0.8)
    label = system.name or "fuzzy system"
    fig.suptitle(title or f"Rule tables of {label!r}", fontsize=10)
    return save_figure(fig, path, dpi, extra_formats)
