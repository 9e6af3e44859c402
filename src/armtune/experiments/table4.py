"""The paper's Table 4, redone: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance.

The three rows share the motion (the paper's circle through inverse kinematics), the disturbance
realisation and the plant (by default the xArm6 with 0.05 kg m^2 of armature on every joint and
xarm_description's joint friction, which the nominal model omits). **PD**: computed torque (eq. 4, or
eq. 6-8 with ``law = "cascade"``) at ``[controller] kp, kd``; **fuzzy-PD**: the same gains scheduled
online by the fuzzy rule table, its inputs scaled from the PD run, filtered (eq. 29); **DBO-fuzzy-PD**:
the scheduler over base gains tuned in ``[optimizer]``'s box and budget (the recipe of
:func:`~armtune.tuning.recipes.pd_fuzzy_tuned`). Then the same rows over ``[robustness] seeds``
disturbance draws on mass-mismatched plants, and the paper's gains under both readings of its PD law.
The files written and how to read them: ``docs/experiment-table4.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from armtune.analysis.metrics import CARTESIAN_COLUMNS, cartesian_metrics
from armtune.analysis.tables import cell, csv_text, md_blocks, md_table, metric_rows
from armtune.campaign.runs import Note, declare_run
from armtune.control import CascadePD, ComputedTorquePD, Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.experiments.outputs import files_writer
from armtune.experiments.paper import is_paper_scenario, scenario_words
from armtune.experiments.schema import ControlledExperimentConfig
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import (
    PAPER_GAINS,
    PAPER_TABLE4,
    TABLE4_ROWS,
    Table4Progress,
    check_rows,
    pd_fuzzy_tuned,
    robustness_runs,
)
from armtune.tuning.row_tables import iae_bars, metric_record, robustness_section, tuning_words
from armtune.tuning.rows import RowsResult, outcome, step_note, tuning_record
from armtune.tuning.sections import (  # noqa: F401  (the [controller] and [fuzzy] sections, imported from here)
    ControllerSection,
    FuzzySection,
    OptimizerSection,
    RobustnessSection,
)

__all__ = ["PAPER_TABLE4", "ROWS", "Table4Config", "Table4Progress", "Table4Result", "markdown", "run_table4"]

EXPERIMENT_ID = "table4-v1"
ROWS = TABLE4_ROWS
METRICS = ("ISE", "IAE", "ISE_sum", "IAE_sum", "ITAE", "max_abs_error")


class Table4Config(ControlledExperimentConfig):
    """``table4``: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle (the scenario's sections and
    the experiment's own: ``[controller]``, ``[fuzzy]``, ``[optimizer]``, ``[robustness]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance"
    OUTPUTS = "Table 4, Figs. 8-13"
    SEEDS: ClassVar[Mapping[str, str]] = {
        "disturbance": "disturbance.seed",
        "tuning": "optimizer.seed",
        "robustness": "robustness.seed",
    }

    optimizer: OptimizerSection
    robustness: RobustnessSection


@dataclass(frozen=True)
class Table4Result(RowsResult):
    """Everything the experiment computed (``config``: its :class:`Table4Config`; arrays per controller
    in ``ROWS`` order)."""

    paper_run: dict[str, SimulationResult]
    tuning: TuningResult
    robustness: dict[str, dict[str, np.ndarray]]
    readings: dict[str, dict[str, float]]
    scenario: Scenario
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def runs(self) -> dict[str, SimulationResult]:
        return self.paper_run

    def timing(self) -> dict[str, Any]:
        """This process's wall times and simulation count (the manifest's ``timing``, never a table)."""
        return {"tuning": self.tuning.timing()}


def _reading_controllers() -> tuple[tuple[str, Controller], ...]:
    return (
        ("paper gains, eq. 4 (parallel)", ComputedTorquePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])),
        ("paper gains, eq. 6-8 (cascade)", CascadePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])),
    )


def preflight(cfg: Table4Config) -> Scenario:
    """What the run checks before simulating: robot, motion (IK, limits), disturbance, and the step
    against every controller it will run (the PD row, the fuzzy scheduler's largest factors on the
    PD gains and on the corner of the tuner's box, the paper's gains under both readings).

    Raises
    ------
    ConfigError
        One line naming the field (``simulation.dt = ...: ...``, ``robot.name = ..., motion...``).
    """
    scenario = cfg.build()
    check_rows(cfg, scenario, scheduler=True)
    for _, reading in _reading_controllers():
        cfg.preflight(scenario, [reading])
    return scenario


def _run(cfg: Table4Config, out: Path, resume: bool, note: Note) -> Table4Result:
    note(Table4Progress("reference motion (IK through the circle)"))
    scenario = preflight(cfg)
    note(Table4Progress("PD run (scales the fuzzy inputs)"))
    o = cfg.optimizer
    trio = pd_fuzzy_tuned(
        scenario,
        cfg.controller.build(),
        **cfg.fuzzy.scheduler(),
        on_tuning=lambda: note(Table4Progress("tuning", 0, o.iterations)),
        **o.tuning(),
        checkpoint=out / "checkpoint" / "tuning.json",
        resume=resume,
        callback=lambda info: note(Table4Progress("tuning", info.iteration, o.iterations, float(info.f))),
        requirements=None,
    )
    controllers = trio.controllers()
    note(Table4Progress("final runs"))
    scheduled = scenario.simulate([trio.fuzzy, trio.tuning.controller], record=True)
    paper_run = {"PD": trio.pd_run, "fuzzy-PD": scheduled.select(0), "DBO-fuzzy-PD": scheduled.select(1)}
    robustness = robustness_runs(cfg, scenario, controllers, METRICS, note)
    note(Table4Progress("readings of the paper's gains"))
    readings = {}
    for name, ctrl in _reading_controllers():
        r = scenario.simulate([ctrl])
        readings[name] = {m: float(r.metric(m)[0]) for m in METRICS} | {"status": outcome(r)}
    return Table4Result(cfg, out, controllers, paper_run, trio.tuning, robustness, readings, scenario)


def flange_errors(res: Table4Result) -> dict[str, dict[str, float]]:
    """Per controller, the flange position [mm] and orientation [deg] errors (RMS, max) through FK."""
    nominal = res.scenario.nominal
    return {row: cartesian_metrics(nominal, res.runs[row].q[0], res.runs[row].q_ref) for row in ROWS}


def table_rows(res: Table4Result) -> list[dict[str, Any]]:
    """One row per controller, joint (1..n, 'total' and 'flange') and metric."""
    rows = []
    for row, flange in flange_errors(res).items():
        rows += metric_rows({row: res.runs[row]}, METRICS)
        rows += [
            {"controller": row, "joint": "flange", "metric": f"{m}_{CARTESIAN_COLUMNS[m]}", "value": v}
            for m, v in flange.items()
        ]
    return rows


def ordering(res: Table4Result) -> dict[str, bool]:
    """Whether DBO-fuzzy-PD < fuzzy-PD < PD holds, for IAE and ISE, on the run's scenario (the paper's,
    or the user's arm and motion) and on the mean over realisations."""
    checks = {}
    where = "paper scenario" if is_paper_scenario(res.config) else "this scenario"
    for m in ("IAE", "ISE"):
        a, b, c = (res.total(r, m) for r in ("DBO-fuzzy-PD", "fuzzy-PD", "PD"))
        checks[f"{m}, {where}: DBO-fuzzy-PD < fuzzy-PD < PD"] = bool(a < b < c)
        if res.robustness:
            a, b, c = (float(res.robustness[r][m].mean()) for r in ("DBO-fuzzy-PD", "fuzzy-PD", "PD"))
            checks[f"{m}, mean over seeds: DBO-fuzzy-PD < fuzzy-PD < PD"] = bool(a < b < c)
    return checks


def markdown(res: Table4Result) -> str:
    """Table 4 (ours beside the paper's on the paper's scenario), per-joint IAE, robustness, readings,
    and the tuning. On another arm, motion or disturbance: the run's numbers only, with its joint count
    and motion."""
    cfg, n = res.config, len(res.per_joint("PD", "IAE"))
    paper = is_paper_scenario(cfg)
    t, c, o, sim, rb = res.tuning, cfg.controller, cfg.optimizer, cfg.simulation, cfg.robustness
    title = f"# Table 4 ({cfg.experiment}): PD, fuzzy-PD and DBO-fuzzy-PD"
    sums = ("ISE", "IAE", "ISE_sum", "IAE_sum")
    flange = ["position RMS [mm]", "position max [mm]", "orientation RMS [deg]", "orientation max [deg]"]
    ratio = res.total("PD", "IAE") / res.total("DBO-fuzzy-PD", "IAE")
    share = res.per_joint("PD", "IAE")[-1] / res.total("PD", "IAE")
    stats = [("IAE", "mean"), ("IAE", "std"), ("IAE", "min"), ("IAE", "max"), ("ISE", "mean"), ("ISE", "std")]
    warned = step_note(list(res.runs.values()))
    lines = md_blocks(
        f"{title} on the reference circle" if paper else f"{title}, {scenario_words(cfg, n)}",
        f"**{warned}**" if warned else None,
        [
            *([] if paper else [f"Motion: {cfg.motion.describe()}."]),
            f"Plant: {cfg.robot.name} with armature {cfg.robot.armature:g} kg m^2 (in the nominal model too) "
            f"and unmodelled joint friction (viscous {cfg.plant.viscous:g} N m s/rad, Coulomb "
            f"{cfg.plant.coulomb:g} N m); '{cfg.disturbance.preset}' disturbance (seed "
            f"{cfg.disturbance.seed}); {sim.integrator} at {sim.dt * 1e3:g} ms; law: {c.law} "
            f"({'eq. 4' if c.law == 'parallel' else 'eq. 6-8'}), model on the {c.model_state} state.",
            f"PD and fuzzy-PD gains: Kp = {c.kp:g}, Kd = {c.kd:g} (our choice: the paper does not "
            f"say). Rule table '{cfg.fuzzy.rules}', alpha = {cfg.fuzzy.alpha:g}. DBO-fuzzy-PD base gains "
            f"tuned by {o.name} (population {o.population}, {o.iterations} iterations, cost {o.cost}"
            + (f" + {o.effort_weight:g} x effort" if o.effort_weight else "")
            + f"): Kp = {t.x[0]:.4f}, Kd = {t.x[1]:.4f}"
            + (f" (paper: {PAPER_GAINS[0]}, {PAPER_GAINS[1]})." if paper else "."),
        ],
        "## Totals over the six joints, paper scenario" if paper else f"## Totals over the {n} joints",
        "ISE and IAE are trapezoid integrals over time [rad^2 s, rad s]; the *_sum columns are the "
        "per-sample sums of the authors' code at the 1 kHz control rate [rad^2, rad]"
        + (" (they scale with the logging rate, which the paper does not give)." if paper else "."),
        md_table(
            ["controller", *((f"{m} (ours)" for m in sums) if paper else sums)]
            + (["ISE (paper)", "IAE (paper)"] if paper else []),
            (
                [row + res.stopped(row), *(cell(res.total(row, m)) for m in sums)]
                + ([PAPER_TABLE4[row]["ISE"], PAPER_TABLE4[row]["IAE"]] if paper else [])
                for row in ROWS
            ),
        ),
        "Flange (Cartesian) tracking, through forward kinematics of the recorded and desired joint angles:",
        md_table(
            ["controller", *flange],
            ([row, *(cell(e[k]) for k in CARTESIAN_COLUMNS)] for row, e in flange_errors(res).items()),
        ),
        f"PD / DBO-fuzzy-PD total IAE: ours {ratio:.2f}, paper {1.9876 / 0.1843:.2f}."
        if paper
        else f"PD / DBO-fuzzy-PD total IAE: {ratio:.2f}.",
        "## Per joint (IAE, rad s)",
        md_table(
            ["controller", *(f"joint {j + 1}" for j in range(n))],
            [[row + res.stopped(row), *map(cell, res.per_joint(row, "IAE"))] for row in ROWS]
            + ([["DBO-fuzzy-PD (paper)", *PAPER_TABLE4["DBO-fuzzy-PD"]["IAE_joints"]]] if paper else []),
        ),
        f"Joint {n}'s share of the PD row's IAE: "
        + (
            f"ours {100 * share:.0f} %, paper {100 * 1.4545 / 1.9876:.0f} %."
            if paper
            else f"{100 * share:.0f} %."
        ),
        *robustness_section(res.robustness, rb, stats, "mass mismatch (same gains, no re-tuning)"),
        "## Orderings",
        [f"- {name}: {'holds' if ok else 'does NOT hold'}" for name, ok in ordering(res).items()],
        "## The paper's tuned gains under both readings of its PD law"
        if paper
        else f"## The gains Kp = {PAPER_GAINS[0]}, Kd = {PAPER_GAINS[1]} under both readings of the PD law",
        md_table(
            ["reading", "IAE", "ISE", "max abs error", "status"],
            (
                [name, *(cell(r[m]) for m in ("IAE", "ISE", "max_abs_error")), r["status"]]
                for name, r in res.readings.items()
            ),
        ),
        "## Tuning",
        f"{tuning_words(t, simulations=True)}. Wall times are in manifest.json.",
    )
    return "\n".join([*lines, ""])


def tables(res: Table4Result) -> dict[str, Any]:
    """The files of the run by name: table4.csv, robustness.csv (with draws), table4.md, metrics.json,
    tuning.json and series.npz (the reference, the PD row's ideal torque and wrench, every row's q and
    torque and, scheduled, its gains)."""
    header = ["controller", "joint", "metric", "value"]
    files = {"table4.csv": csv_text(header, ([r[k] for k in header] for r in table_rows(res)))}
    if res.robustness:
        rows = [
            [row, s, *(repr(float(r[m][s])) for m in METRICS), int(r["ok"][s])]
            for row, r in res.robustness.items()
            for s in range(len(r["IAE"]))
        ]
        files["robustness.csv"] = csv_text(["controller", "seed", *METRICS, "ok"], rows)
    record: dict[str, Any] = {
        "experiment": res.config.experiment,
        "paper_scenario": metric_record(res.runs, METRICS),
    }
    if is_paper_scenario(res.config):
        record["paper"] = PAPER_TABLE4
    record |= {
        "readings": res.readings,
        "ordering": ordering(res),
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }
    reference, pd = res.scenario.reference, res.runs["PD"]
    series = {"t": reference.t, "q_ref": reference.q, "qd_ref": reference.qd}
    series |= {"tau_ideal": pd.tau_ideal, "wrench": pd.disturbance.wrench[0]}
    for row, run in res.runs.items():
        key = row.replace("-", "_")
        series[f"{key}_q"], series[f"{key}_tau"] = run.q[0], run.tau[0]
        if run.gains is not None:
            series[f"{key}_gains"] = run.gains[0]
    return files | {
        "table4.md": markdown(res),
        "metrics.json": record,
        "tuning.json": tuning_record(res.tuning),
        "series.npz": series,
    }


def reference_title(cfg: Any, n: int) -> str:
    """Fig. 8's title: the paper's circle on the paper's scenario, else the joint count and motion run."""
    if is_paper_scenario(cfg):
        return "Fig. 8: reference q, qd, qdd and jerk (paper circle through IK)"
    return f"Fig. 8: reference q, qd, qdd and jerk ({scenario_words(cfg, n)})"


def figures(res: Table4Result, extra_formats: tuple[str, ...]) -> dict[str, Path]:
    """Figs. 8-13 of the paper, the tuning's convergence, the IAE per joint and the animation."""
    from armtune.plotting.animation import run_animation
    from armtune.plotting.control import plot_bars, plot_gains, plot_torques
    from armtune.plotting.fuzzy import plot_rule_surfaces
    from armtune.plotting.optim import plot_best_cost
    from armtune.plotting.trajectories import plot_trajectory

    out, cfg, kw = res.out_dir, res.config, {"extra_formats": extra_formats}
    nominal, reference, dbo = res.scenario.nominal, res.scenario.reference, res.runs["DBO-fuzzy-PD"]
    fuzzy = res.controllers["fuzzy-PD"]
    assert isinstance(fuzzy, FuzzyPD)
    title = reference_title(cfg, reference.n)
    files = {"fig8": plot_trajectory(reference, out / "fig8_reference.png", robot=nominal, title=title, **kw)}
    title = "Fig. 9: tracking under disturbance, PD" + res.stopped("PD")
    files["fig9"] = res.runs["PD"].plot(out / "fig9_pd_tracking.png", title=title, **kw)
    files["fig10"] = plot_rule_surfaces(fuzzy.rules, out / "fig10_rules.png", **kw)
    title = "Fig. 11: tracking under disturbance, DBO-fuzzy-PD" + res.stopped("DBO-fuzzy-PD")
    files["fig11"] = dbo.plot(out / "fig11_dbo_fuzzy_pd_tracking.png", title=title, **kw)
    kp, kd = res.controllers["DBO-fuzzy-PD"].gains(reference.n)
    title = "Fig. 12: DBO-fuzzy-PD gains, raw (thin) and after the eq. (29) filter (thick)"
    files["fig12"] = plot_gains(dbo, out / "fig12_gains.png", kp=kp, kd=kd, title=title, **kw)
    title = "Fig. 13: DBO-fuzzy-PD torque against the ideal computed torque"
    files["fig13"] = plot_torques(dbo, out / "fig13_torque.png", title=title, **kw)
    title, label = "DBO-fuzzy-PD tuning: best cost per iteration", cfg.optimizer.name
    files["convergence"] = plot_best_cost(
        *res.tuning.convergence(),
        out / "convergence.png",
        label=label,
        ylabel=f"best {cfg.optimizer.cost}",
        title=title,
        **kw,
    )
    bars = iae_bars(res.runs, {row: row + res.stopped(row) for row in ROWS})
    where = "paper scenario" if is_paper_scenario(cfg) else scenario_words(cfg, reference.n)
    title = f"IAE per joint, {where}"
    files["iae_per_joint"] = plot_bars(
        bars, out / "iae_per_joint.png", ylabel="IAE [rad s]", title=title, **kw
    )
    files["animation"] = run_animation(
        cfg.robot.name, nominal, dbo.t, dbo.q[0], dbo.q_ref, out / "animation.gif", title="DBO-fuzzy-PD"
    )
    return files


run_table4 = declare_run(
    "run_table4",
    Table4Config,
    _run,
    files_writer(tables, figures),
    summary="Run (or resume) the Table 4 experiment and write its tables and figures.",
    defaults="the paper's budget and our documented scenario",
    resume="the tuning from ``out_dir/checkpoint/tuning.json``",
)
