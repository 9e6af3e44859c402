"""The sections a controller comparison's report repeats: the realistic loop and the tuner in words,
the robustness table over mass-mismatched draws, each tuning's budget line, the per-row metric record
and the per-joint IAE of each row.

The Table 4 experiments compare rows (a name and a controller) on one scenario
(:mod:`armtune.tuning.rows`); each writes its report from these sections and its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from armtune.analysis.tables import cell, md_table
from armtune.sim.result import SimulationResult
from armtune.tuning.problem import TuningResult

__all__ = [
    "STATISTICS",
    "box_words",
    "iae_bars",
    "loop_words",
    "metric_record",
    "robustness_section",
    "robustness_table",
    "tuner_words",
    "tuning_lines",
    "tuning_words",
]

#: The statistics :func:`robustness_table` may give, by their column name.
STATISTICS = {"mean": np.mean, "std": np.std, "min": np.min, "max": np.max}


def loop_words(cfg: Any) -> str:
    """The plant, disturbance and realistic loop of a config in one sentence, without its end:
    robot and armature [kg m^2], unmodelled friction [N m s/rad, N m], disturbance preset and seed,
    control period [ms], velocity estimate and filter [Hz], delay [samples], actuator lag [ms].

    Parameters
    ----------
    cfg : ScenarioConfig
        Read: ``robot``, ``plant``, ``disturbance``, ``simulation`` and its ``sensing``.
    """
    s = cfg.simulation.sensing
    return (
        f"Plant: {cfg.robot.name}, armature {cfg.robot.armature:g} kg m^2, unmodelled friction (viscous "
        f"{cfg.plant.viscous:g} N m s/rad, Coulomb {cfg.plant.coulomb:g} N m); '{cfg.disturbance.preset}' "
        f"disturbance (seed {cfg.disturbance.seed}); {cfg.simulation.dt * 1e3:g} ms. Loop: velocity "
        f"'{s.velocity}' (low-pass {s.velocity_cutoff:g} Hz, order {s.velocity_order}), delay {s.delay} "
        f"samples, actuator lag {s.actuator_tau * 1e3:g} ms"
    )


def tuner_words(o: Any) -> str:
    """The cost and the tuner of an optimizer section in words, without the sentence's end: the
    tracking metric, every nonzero penalty weight, the optimiser, population and iterations.

    Parameters
    ----------
    o : OptimizerV2Section
        Read: ``cost``, ``torque_rate_weight``, ``feedback_weight``, ``effort_weight``, ``name``,
        ``population``, ``iterations``.
    """
    return (
        f"Cost: {o.cost} + {o.torque_rate_weight:g} x torque-rate integral"
        + (f" + {o.feedback_weight:g} x feedback effort" if o.feedback_weight else "")
        + (f" + {o.effort_weight:g} x effort" if o.effort_weight else "")
        + f"; tuner {o.name}, population {o.population}, {o.iterations} iterations"
    )


def box_words(kp_bounds: Sequence[float], kd_bounds: Sequence[float]) -> str:
    """``"Kp in [lo, hi], Kd in [lo, hi]"`` (``%g``) of a (Kp, Kd) box [law's units]."""
    return f"Kp in [{kp_bounds[0]:g}, {kp_bounds[1]:g}], Kd in [{kd_bounds[0]:g}, {kd_bounds[1]:g}]"


def robustness_table(
    robustness: Mapping[str, Mapping[str, np.ndarray]], columns: Sequence[tuple[str, str]]
) -> list[str]:
    """The Markdown table of the rows over the mass-mismatched draws
    (:func:`~armtune.tuning.rows.mismatch_runs`): per row, each (metric, statistic) of ``columns`` over
    the draws (:data:`STATISTICS`, in 4 significant digits) and ``runs ok`` as ``ok/draws``.

    Parameters
    ----------
    robustness : mapping of str to mapping
        Per row (in the table's order), ``{metric: ndarray, shape (K,)}`` and ``"ok"`` (1.0 where the
        run ended normally).
    columns : sequence of (str, str)
        ``(metric, statistic)``, e.g. ``("IAE", "mean")``: the column ``"IAE mean"``.
    """
    return md_table(
        ["controller", *(f"{m} {s}" for m, s in columns), "runs ok"],
        (
            [row, *(cell(STATISTICS[s](r[m])) for m, s in columns), f"{int(r['ok'].sum())}/{len(r['ok'])}"]
            for row, r in robustness.items()
        ),
    )


def robustness_section(
    robustness: Mapping[str, Mapping[str, np.ndarray]],
    section: Any,
    columns: Sequence[tuple[str, str]],
    mismatch: str,
) -> list[str | list[str]]:
    """The Markdown blocks of the robustness runs: a heading ``"## Robustness: K disturbance seeds x
    +-S % <mismatch>"`` and :func:`robustness_table` of ``columns``; none without runs.

    Parameters
    ----------
    robustness : mapping of str to mapping
        :func:`robustness_table`'s, per row (empty: no robustness runs).
    section : RobustnessSection
        Read: ``seeds`` and ``mass_spread`` (a fraction, printed in %).
    columns : sequence of (str, str)
        :func:`robustness_table`'s ``(metric, statistic)`` columns.
    mismatch : str
        The heading's end after the mass spread, ``"mass (same gains)"``.
    """
    if not robustness:
        return []
    heading = (
        f"## Robustness: {section.seeds} disturbance seeds x +-{100 * section.mass_spread:g} % {mismatch}"
    )
    return [heading, robustness_table(robustness, columns)]


def tuning_lines(tunings: Mapping[str, TuningResult], feasible: Sequence[str] = ()) -> list[str]:
    """A Markdown list of tunings: ``"- label: <tuning_words>, cost C."`` per tuning (cost in
    :func:`~armtune.analysis.tables.cell`'s digits), ``", feasible: yes"`` (or ``no``) before the end
    for the labels in ``feasible`` (the tunings under requirements)."""
    return [
        f"- {label}: {tuning_words(t)}, cost {cell(t.cost)}"
        + (f", feasible: {'yes' if t.feasible else 'no'}." if label in feasible else ".")
        for label, t in tunings.items()
    ]


def tuning_words(t: TuningResult, simulations: bool = False) -> str:
    """A tuning's budget in words: ``"E evaluations in I iterations (F candidates stopped as failed)"``,
    with ``", S simulations"`` after the iterations when ``simulations``."""
    sims = f", {t.simulations} simulations" if simulations else ""
    return (
        f"{t.optimizer.n_evals} evaluations in {t.optimizer.n_iters} iterations{sims} "
        f"({t.failures} candidates stopped as failed)"
    )


def metric_record(runs: Mapping[str, SimulationResult], metrics: Sequence[str]) -> dict[str, Any]:
    """Per run (candidate 0) and metric, ``{"total": float, "joints": ndarray, shape (n,)}``: the sum
    over the joints and the joints' values (:meth:`~armtune.sim.SimulationResult.metric`)."""
    return {
        row: {m: {"total": float(run.metric(m)[0]), "joints": run.metric(m, total=False)[0]} for m in metrics}
        for row, run in runs.items()
    }


def iae_bars(runs: Mapping[str, SimulationResult], labels: Mapping[str, str] | None = None) -> dict:
    """Per run (candidate 0), its IAE per joint [rad s], NaN where not finite (a bar chart's bars),
    keyed by ``labels[row]`` (default the row)."""
    labels = labels or {}
    return {
        labels.get(row, row): np.where(np.isfinite(v), v, np.nan)
        for row, run in runs.items()
        for v in [run.metric("IAE", total=False)[0]]
    }
