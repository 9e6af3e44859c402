"""The rows of a controller comparison: how each run ended, the same rows over mass-mismatched draws,
a tuned row with its box, run, draws and margins, and a tuned point's distance to its box's bounds.

The Table 4 experiments compare rows (a name and a controller) on one scenario; these are the pieces
they share besides the recipe of :mod:`armtune.tuning.recipes`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtune.analysis.loop_margins import loop_margins, worst_margins
from armtune.analysis.margins import Margins
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.control.base import Controller
from armtune.disturbances.draws import mismatch_draws
from armtune.robot.model import RobotModel
from armtune.sim.result import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.sim.sensing import Sensing
from armtune.tuning.problem import TuningResult
from armtune.tuning.robust import RobustScenario

__all__ = [
    "RowTotals",
    "RowsResult",
    "TunedRow",
    "bound_distance",
    "edge_flags",
    "joint_shares",
    "mismatch_runs",
    "outcome",
    "step_note",
    "tuned_rows",
    "tuning_record",
]


def outcome(run: SimulationResult, b: int = 0) -> str:
    """``"ok"`` or how candidate ``b`` of ``run`` stopped: ``"diverged at t = 3.21 s"``."""
    status = run.status[b]
    if status == "ok":
        return "ok"
    return f"{status.replace('_', ' ')} at t = {float(run.t[int(run.fail_step[b])]):.3g} s"


class RowTotals:
    """``total``, ``per_joint`` and ``stopped`` of a comparison whose ``runs`` map each row to its run."""

    runs: Mapping[str, SimulationResult]

    def total(self, row: str, metric: str) -> float:
        """``metric`` of ``row``'s run (candidate 0) summed over the joints."""
        return float(self.runs[row].metric(metric)[0])

    def per_joint(self, row: str, metric: str) -> np.ndarray:
        """``metric`` of ``row``'s run (candidate 0) per joint, shape (n,)."""
        return self.runs[row].metric(metric, total=False)[0]

    def stopped(self, row: str) -> str:
        """``" (diverged at t = ... s)"`` for a row that did not run to the end (:func:`outcome`), else ''."""
        state = outcome(self.runs[row])
        return "" if state == "ok" else f" ({state})"


@dataclass(frozen=True)
class RowsResult(RowTotals):
    """A comparison's result: its config, its results folder and its rows' controllers."""

    config: Any
    out_dir: Path
    controllers: dict[str, Controller]


def step_note(runs: Sequence[SimulationResult]) -> str:
    """The step check's warning of the first flagged run (run under ``step_check = "warn"``), or ''."""
    for run in runs:
        flag = run.extra.get("step_check")
        if flag and not flag["ok"]:
            return f"Step check (run anyway, step_check = 'warn'): {flag['message']}."
    return ""


def bound_distance(x: Sequence[float], box: Sequence[Sequence[float]]) -> np.ndarray:
    """Each coordinate's distance to the nearer bound of its interval, a fraction of the range.

    Parameters
    ----------
    x : sequence of float, shape (d,)
        The point [each coordinate in its interval's units].
    box : sequence of (low, high), shape (d, 2)

    Returns
    -------
    ndarray, shape (d,)
        ``min(x - low, high - x) / (high - low)``: 0 on a bound, 0.5 in the middle.
    """
    x = np.asarray(x, dtype=float)
    lo = np.array([b[0] for b in box], dtype=float)
    hi = np.array([b[1] for b in box], dtype=float)
    return np.minimum(x - lo, hi - x) / (hi - lo)


def tuning_record(tuning: TuningResult, **extra: object) -> dict[str, object]:
    """``tuning``'s JSON summary (:meth:`~armtune.tuning.TuningResult.as_dict`), then ``extra``, then its
    convergence ``{"evals": ..., "best": ...}`` (evaluations spent, best cost per iteration)."""
    evals, best = tuning.convergence()
    return tuning.as_dict() | extra | {"convergence": {"evals": evals, "best": best}}


def mismatch_runs(
    scenario: Scenario,
    controllers: Mapping[str, Controller],
    metrics: Sequence[str],
    *,
    count: int,
    spread: float,
    seed: int,
    preset: str,
    finish: Callable[[RobotModel], RobotModel] | None = None,
) -> dict[str, dict[str, np.ndarray]]:
    """Every row on ``count`` plants with a random +-``spread`` mass mismatch each, under as many
    disturbance realisations of ``preset`` (:func:`~armtune.disturbances.draws.mismatch_draws`; the
    disturbance and the masses from the two children of ``SeedSequence(seed)``), with no re-tuning.

    Parameters
    ----------
    scenario : Scenario
        The rows' scenario: its nominal model, motion and loop.
    controllers : mapping of str to Controller
        The rows, simulated as they are (tuned ones included).
    metrics : sequence of str
        Tracking metrics to keep (:meth:`~armtune.sim.SimulationResult.metric`, totals over the joints).
    count, spread, seed, preset
        Draws, relative mass spread, root seed and disturbance preset.
    finish : callable, optional
        Applied to every drawn plant (the scenario's unmodelled friction).

    Returns
    -------
    dict
        Per row, ``{metric: ndarray, shape (count,)}`` and ``"ok"`` (1.0 where the run ended normally);
        empty when ``count`` is 0.
    """
    if count == 0:
        return {}
    dist_seq, mass_seq = np.random.SeedSequence(seed).spawn(2)
    reference = scenario.reference
    plants, dist = mismatch_draws(
        scenario.nominal,
        mass_seq,
        dist_seq,
        spread=spread,
        preset=preset,
        T=len(reference.t),
        dt=reference.dt,
        count=count,
        finish=finish,
    )
    draws = scenario.replace(plant=plants, disturbance=dist, seeds={"robustness": seed})
    out: dict[str, dict[str, np.ndarray]] = {}
    for row, ctrl in controllers.items():
        res = draws.simulate([ctrl] * count)
        out[row] = {m: res.metric(m) for m in metrics} | {"ok": res.ok.astype(float)}
    return out


@dataclass(frozen=True, eq=False)
class TunedRow:
    """One tuned row on one tuning problem.

    Attributes
    ----------
    row, problem : str
        The row (its control structure) and the problem it was tuned on.
    tuning : TuningResult
    box : ((kp_low, kp_high), (kd_low, kd_high)[, (fc_low, fc_high)])
        The search box [law's units; the filter's cutoff in Hz].
    run : SimulationResult
        The tuned controller on the scenario's own plant and disturbance.
    draw_iae : ndarray, shape (K,)
        Its IAE on each robust draw [rad s].
    margins : Margins
        Its loops' margins, fields of shape (F, K, n, 3): scheduler corners, draws, joints, cases.
    sensing : Sensing
        The loop it runs (the scenario's, or with the tuned filter cutoff).
    """

    row: str
    problem: str
    tuning: TuningResult
    box: tuple[tuple[float, float], ...]
    run: SimulationResult
    draw_iae: np.ndarray
    margins: Margins
    sensing: Sensing

    @property
    def label(self) -> str:
        return f"{self.row}, {self.problem}"

    @property
    def gains(self) -> tuple[float, float]:
        return float(self.tuning.x[0]), float(self.tuning.x[1])

    def iae(self) -> float:
        """IAE on the scenario's own plant, summed over the joints [rad s]."""
        return float(self.run.metric("IAE")[0])

    def worst(self) -> dict[str, np.ndarray]:
        """:func:`~armtune.analysis.loop_margins.worst_margins` of the row's loops, per joint and case."""
        return worst_margins(self.margins)

    def meets(self, requirements: Requirements) -> bool:
        """PM and GM at least the required on every joint, case, corner and draw, every loop stable."""
        w = self.worst()
        return bool(
            w["stable"].all()
            and (w["phase_margin"] >= requirements.phase_margin_min).all()
            and (w["gain_margin_db"] >= requirements.gain_margin_min).all()
        )

    @property
    def cutoff(self) -> float:
        """The velocity filter's cutoff [Hz] (tuned, or the scenario's)."""
        return float(self.sensing.velocity_cutoff)

    def bound_distance(self) -> np.ndarray:
        """Each tuned variable's distance to the nearer bound of its box, a fraction of the range
        (Kp, Kd and, with a tuned filter, the cutoff)."""
        return bound_distance(self.tuning.x, self.box)


def tuned_rows(
    scenario: Scenario,
    draws: RobustScenario,
    requirements: Requirements,
    template: Controller,
    row: str,
    found: Mapping[str, tuple[TuningResult, tuple[tuple[float, float], ...], Sensing]],
) -> dict[str, TunedRow]:
    """The :class:`TunedRow` of each problem's tuning of one control structure (``found``, as
    :func:`~armtune.tuning.recipes.tune_problems` returns it): every tuned controller with its own
    sensing on the scenario and on ``draws`` (one batch each), and its loops' margins on every draw.

    Returns
    -------
    dict
        Keyed ``"<row>, <problem>"``, in ``found``'s order.
    """
    ctrls, sensing = [t.controller for t, _, _ in found.values()], [s for _, _, s in found.values()]
    nominal = scenario.simulate(ctrls, sensing=sensing)
    on_draws = draws.simulate(ctrls, sensing=sensing).metric("IAE").reshape(len(ctrls), draws.draws)
    out = {}
    for i, (problem, (t, box, own)) in enumerate(found.items()):
        loops = [
            dataclasses.replace(lp, velocity_cutoff=own.velocity_cutoff, velocity_order=own.velocity_order)
            for lp in draws.loops
        ]
        checks = LoopRequirements(requirements, scenario, template, draws.plants, loops=loops)
        margins = loop_margins(checks, t.controller)
        out[f"{row}, {problem}"] = TunedRow(
            row, problem, t, box, nominal.select(i), on_draws[i], margins, own
        )
    return out


def edge_flags(
    x: Sequence[float], box: Sequence[Sequence[float]], land: Any, edge: float, inside: float
) -> dict[str, Any]:
    """A tuned point ``x`` = (Kp, Kd) against its box and its template's cost landscape ``land``
    (:class:`~armtune.tuning.cost_landscape.Landscape`).

    Returns
    -------
    dict
        ``kp``, ``kd``; ``bound_distance`` (:func:`bound_distance`); ``on_edge``, some coordinate within
        ``edge`` of its range from a bound; ``inside``, every one at least ``inside`` from both; the
        landscape's ``grid_minimum`` (Kp, Kd) and ``grid_cells_from_tuned``, its distance in cells.
    """
    d = bound_distance(x, box)
    return {
        "kp": x[0],
        "kd": x[1],
        "bound_distance": d.tolist(),
        "on_edge": bool(np.any(d < edge)),
        "inside": bool(np.all(d >= inside)),
        "grid_minimum": list(land.best[:2]),
        "grid_cells_from_tuned": land.cell_distance(*x),
    }


def joint_shares(runs: Mapping[str, SimulationResult]) -> list[dict[str, Any]]:
    """Per run (candidate 0): its ``status`` (:func:`outcome`), ``ISE`` and ``IAE`` summed over the joints
    [rad^2 s, rad s], the last joint's share of the IAE ``joint6_IAE_share``, ``ISE_over_IAE`` [rad]
    (NaN both where the IAE is not finite) and the last joint's ``max_error_joint6`` [rad] (the keys
    name joint 6, the xArm6's last)."""
    rows = []
    for name, run in runs.items():
        iae, ise = run.metric("IAE", total=False)[0], run.metric("ISE", total=False)[0]
        finite = np.isfinite(iae.sum())
        rows.append(
            {
                "row": name,
                "status": outcome(run),
                "ISE": float(ise.sum()),
                "IAE": float(iae.sum()),
                "joint6_IAE_share": float(iae[-1] / iae.sum()) if finite else float("nan"),
                "ISE_over_IAE": float(ise.sum() / iae.sum()) if finite else float("nan"),
                "max_error_joint6": float(run.metric("max_abs_error", total=False)[0][-1]),
            }
        )
    return rows
