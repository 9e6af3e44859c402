"""The paper's Table 4, redone: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance.

A thin layer over the library. The three controllers share the motion (the paper's circle through
inverse kinematics), the disturbance realisation and the plant:

* **PD**: computed torque (eq. 4, or the cascade of eq. 6-8 when ``law = "cascade"``) with fixed
  gains ``[controller] kp, kd``. The paper does not say which gains its PD and fuzzy-PD rows use; we use
  Kp = 100, Kd = 20 by default, a critically damped loop at 10 rad/s (the sensible hand-tuned
  baseline; the paper's own DBO gains on eq. 4 are reported as a separate reading).
* **fuzzy-PD**: the same base gains, multiplied online by the fuzzy scheduler (rule table
  ``rules``, inputs scaled per joint from the PD run), low-pass filtered (eq. 29).
* **DBO-fuzzy-PD**: the same scheduler over base gains tuned by I-DBO in the paper's search box
  [0, 200]^2 with the paper's budget (population 30, 10 iterations), cost = the per-sample IAE sum
  of the authors' code (or any :class:`~armtune.tuning.problem.Cost`).

Then the same three controllers (no re-tuning) over ``[robustness] seeds`` disturbance realisations and
plants with a random +-``mass_spread`` mass mismatch each: mean and spread.

The default plant is the xArm6 with 0.05 kg m^2 of armature on every joint (known to the nominal
model too: the reflected rotor inertia of harmonic drives, which makes the light wrist controllable)
and xarm_description's joint friction (viscous 1.0 N m s/rad, Coulomb 1.0 N m), which the nominal
model omits. With that friction the wrist joints dominate the error, as joint 6 does in the paper.

Outputs in ``out_dir``: ``config.json``, ``table4.csv`` (controller x joint x metric), ``table4.md``
(ours beside the paper's), ``robustness.csv``, ``metrics.json``, ``series.npz``, ``tuning.json`` and the
checkpoint ``checkpoint/tuning.json`` (resume), and figures ``fig8_reference.png``,
``fig9_pd_tracking.png``, ``fig10_rules.png``, ``fig11_dbo_fuzzy_pd_tracking.png``, ``fig12_gains.png``,
``fig13_torque.png``, ``convergence.png``, ``iae_per_joint.png``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune._io import atomic_write_json, atomic_write_text
from armtune.analysis.metrics import CARTESIAN_COLUMNS, cartesian_metrics
from armtune.analysis.tables import cell, csv_text, md_table, metric_rows
from armtune.control import CascadePD, ComputedTorquePD, Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.experiments.paper import is_paper_scenario, scenario_words
from armtune.experiments.runs import Note, declare_run
from armtune.experiments.schema import ControlledExperimentConfig
from armtune.sections import NonNegativeInt, Section
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import (
    PAPER_GAINS,
    PAPER_TABLE4,
    TABLE4_ROWS,
    Table4Progress,
    pd_fuzzy_tuned,
    unit_fuzzy,
)
from armtune.tuning.rows import mismatch_runs, outcome, step_note, tuning_record
from armtune.tuning.sections import (  # noqa: F401  (the sections the other experiments import from here)
    RULE_SUFFIXES,
    Bounds,
    ControllerSection,
    FuzzySection,
    OptimizerSection,
    check_bounds,
)

__all__ = ["PAPER_TABLE4", "ROWS", "Table4Config", "Table4Progress", "Table4Result", "markdown", "run_table4"]

EXPERIMENT_ID = "table4-v1"
ROWS = TABLE4_ROWS
METRICS = ("ISE", "IAE", "ISE_sum", "IAE_sum", "ITAE", "max_abs_error")


class RobustnessSection(Section):
    """The same controllers over other disturbance draws and mass-mismatched plants."""

    seeds: NonNegativeInt = Field(20, description="realisations (0: skip)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.1, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(100, description="root seed of the realisations")


def table4_seeds(cfg: Any) -> dict[str, int]:
    """The seeds of a Table 4 config: the disturbance draw, the tuner, the robustness draws."""
    return {
        "disturbance": cfg.disturbance.seed,
        "tuning": cfg.optimizer.seed,
        "robustness": cfg.robustness.seed,
    }


class Table4Config(ControlledExperimentConfig):
    """``table4``: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle (the scenario's sections and
    the experiment's own: ``[controller]``, ``[fuzzy]``, ``[optimizer]``, ``[robustness]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance"
    OUTPUTS = "Table 4, Figs. 8-13"

    optimizer: OptimizerSection = Field(default_factory=OptimizerSection)
    robustness: RobustnessSection = Field(default_factory=RobustnessSection)

    def seeds(self) -> dict[str, int]:
        return table4_seeds(self)


class RowTotals:
    """``total`` and ``per_joint`` of a result whose ``runs`` map each row to its run."""

    runs: dict[str, SimulationResult]

    def total(self, row: str, metric: str) -> float:
        """``metric`` of ``row``'s run summed over the joints."""
        return float(self.runs[row].metric(metric)[0])

    def per_joint(self, row: str, metric: str) -> np.ndarray:
        """``metric`` of ``row``'s run per joint, shape (n,)."""
        return self.runs[row].metric(metric, total=False)[0]

    def stopped(self, row: str) -> str:
        """`` (diverged at t = ... s)`` for a row that did not run to the end, else ''."""
        state = outcome(self.runs[row])
        return "" if state == "ok" else f" ({state})"


@dataclass(frozen=True)
class RowsResult(RowTotals):
    """A comparison's result: its config, its results folder and its rows' controllers."""

    config: Any
    out_dir: Path
    controllers: dict[str, Controller]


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


def step_controllers(cfg: Any) -> tuple[Controller, FuzzyPD, FuzzyPD]:
    """What a preflight checks the step against: the ``[controller]`` PD row, the unit-scale scheduler
    over it (:func:`~armtune.tuning.recipes.unit_fuzzy`) and that scheduler at the upper corner of the
    ``[optimizer]`` box (the largest gains a tuner may try)."""
    pd = cfg.controller.build()
    fuzzy = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    o = cfg.optimizer
    return pd, fuzzy, fuzzy.with_gains(float(o.kp_bounds[1]), float(o.kd_bounds[1]))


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
    pd, fuzzy, corner = step_controllers(cfg)
    cfg.preflight(scenario, [pd])
    cfg.preflight(scenario, [fuzzy])
    cfg.check_step(scenario, [corner])
    for _, reading in _reading_controllers():
        cfg.preflight(scenario, [reading])
    return scenario


def robustness_runs(
    cfg: Any, scenario: Scenario, controllers: dict[str, Controller]
) -> dict[str, dict[str, np.ndarray]]:
    """:func:`~armtune.tuning.rows.mismatch_runs` of the rows under ``cfg``'s ``[robustness]``."""
    rb = cfg.robustness
    return mismatch_runs(
        scenario,
        controllers,
        METRICS,
        count=int(rb.seeds),
        spread=rb.mass_spread,
        seed=rb.seed,
        preset=cfg.disturbance.preset,
        finish=cfg.plant.apply,
    )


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
    rb = cfg.robustness
    note(Table4Progress(f"robustness ({rb.seeds} seeds, +-{100 * rb.mass_spread:g} % mass)"))
    robustness = robustness_runs(cfg, scenario, controllers)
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
    t, c, o, sim = res.tuning, cfg.controller, cfg.optimizer, cfg.simulation
    title = f"# Table 4 ({cfg.experiment}): PD, fuzzy-PD and DBO-fuzzy-PD"
    if paper:
        head = [f"{title} on the reference circle", ""]
    else:
        head = [f"{title}, {scenario_words(cfg, n)}", "", f"Motion: {cfg.motion.describe()}."]
    lines = [
        *head,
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
        "",
        "## Totals over the six joints, paper scenario" if paper else f"## Totals over the {n} joints",
        "",
        "ISE and IAE are trapezoid integrals over time [rad^2 s, rad s]; the *_sum columns are the "
        "per-sample sums of the authors' code at the 1 kHz control rate [rad^2, rad]"
        + (" (they scale with the logging rate, which the paper does not give)." if paper else "."),
        "",
    ]
    sums = ("ISE", "IAE", "ISE_sum", "IAE_sum")
    lines += md_table(
        ["controller", *((f"{m} (ours)" for m in sums) if paper else sums)]
        + (["ISE (paper)", "IAE (paper)"] if paper else []),
        (
            [row + res.stopped(row), *(cell(res.total(row, m)) for m in sums)]
            + ([PAPER_TABLE4[row]["ISE"], PAPER_TABLE4[row]["IAE"]] if paper else [])
            for row in ROWS
        ),
    )
    lines += [
        "",
        "Flange (Cartesian) tracking, through forward kinematics of the recorded and desired joint angles:",
        "",
        *md_table(
            ["controller", "position RMS [mm]", "position max [mm]", "orientation RMS [deg]"]
            + ["orientation max [deg]"],
            ([row, *(cell(e[k]) for k in CARTESIAN_COLUMNS)] for row, e in flange_errors(res).items()),
        ),
    ]
    ratio = res.total("PD", "IAE") / res.total("DBO-fuzzy-PD", "IAE")
    share = res.per_joint("PD", "IAE")[-1] / res.total("PD", "IAE")
    lines += [
        "",
        f"PD / DBO-fuzzy-PD total IAE: ours {ratio:.2f}, paper {1.9876 / 0.1843:.2f}."
        if paper
        else f"PD / DBO-fuzzy-PD total IAE: {ratio:.2f}.",
        "",
        "## Per joint (IAE, rad s)",
        "",
        *md_table(
            ["controller", *(f"joint {j + 1}" for j in range(n))],
            [[row + res.stopped(row), *map(cell, res.per_joint(row, "IAE"))] for row in ROWS]
            + ([["DBO-fuzzy-PD (paper)", *PAPER_TABLE4["DBO-fuzzy-PD"]["IAE_joints"]]] if paper else []),
        ),
        "",
        f"Joint {n}'s share of the PD row's IAE: "
        + (
            f"ours {100 * share:.0f} %, paper {100 * 1.4545 / 1.9876:.0f} %."
            if paper
            else f"{100 * share:.0f} %."
        ),
        "",
    ]
    if res.robustness:
        rb = cfg.robustness
        lines += [
            f"## Robustness: {rb.seeds} disturbance seeds x +-{100 * rb.mass_spread:g} % "
            "mass mismatch (same gains, no re-tuning)",
            "",
            *md_table(
                ["controller", "IAE mean", "IAE std", "IAE min", "IAE max", "ISE mean", "ISE std", "runs ok"],
                (
                    [row, *(cell(f(r["IAE"])) for f in (np.mean, np.std, np.min, np.max))]
                    + [cell(r["ISE"].mean()), cell(r["ISE"].std()), f"{int(r['ok'].sum())}/{len(r['IAE'])}"]
                    for row in ROWS
                    for r in [res.robustness[row]]
                ),
            ),
            "",
        ]
    lines += ["## Orderings", ""]
    lines += [f"- {name}: {'holds' if ok else 'does NOT hold'}" for name, ok in ordering(res).items()]
    lines += [
        "",
        "## The paper's tuned gains under both readings of its PD law"
        if paper
        else f"## The gains Kp = {PAPER_GAINS[0]}, Kd = {PAPER_GAINS[1]} under both readings of the PD law",
        "",
        *md_table(
            ["reading", "IAE", "ISE", "max abs error", "status"],
            (
                [name, cell(r["IAE"]), cell(r["ISE"]), cell(r["max_abs_error"]), r["status"]]
                for name, r in res.readings.items()
            ),
        ),
        "",
        "## Tuning",
        "",
        f"{t.optimizer.n_evals} evaluations in {t.optimizer.n_iters} iterations, {t.simulations} simulations "
        f"({t.failures} candidates stopped as failed). Wall times are in manifest.json.",
        "",
    ]
    warned = step_note(list(res.runs.values()))
    if warned:
        lines[2:2] = [f"**{warned}**", ""]
    return "\n".join(lines)


def _write(res: Table4Result, figures: bool, extra_formats: tuple[str, ...] = ()) -> None:
    out, files = res.out_dir, res.files
    atomic_write_json(out / "config.json", res.config.model_dump(mode="json"))
    header = ["controller", "joint", "metric", "value"]
    files["table4.csv"] = atomic_write_text(
        out / "table4.csv", csv_text(header, ([r[k] for k in header] for r in table_rows(res)))
    )
    if res.robustness:
        rows = [
            [row, s, *(repr(float(r[m][s])) for m in METRICS), int(r["ok"][s])]
            for row in ROWS
            for r in [res.robustness[row]]
            for s in range(len(r["IAE"]))
        ]
        files["robustness.csv"] = atomic_write_text(
            out / "robustness.csv", csv_text(["controller", "seed", *METRICS, "ok"], rows)
        )
    files["table4.md"] = atomic_write_text(out / "table4.md", markdown(res))
    metrics = {
        row: {m: {"total": res.total(row, m), "joints": res.per_joint(row, m)} for m in METRICS}
        for row in ROWS
    }
    record: dict[str, Any] = {"experiment": res.config.experiment, "paper_scenario": metrics}
    if is_paper_scenario(res.config):
        record["paper"] = PAPER_TABLE4
    record |= {
        "readings": res.readings,
        "ordering": ordering(res),
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }
    atomic_write_json(out / "metrics.json", record)
    atomic_write_json(out / "tuning.json", tuning_record(res.tuning))
    reference, pd = res.scenario.reference, res.runs["PD"]
    series = {"t": reference.t, "q_ref": reference.q, "qd_ref": reference.qd}
    series |= {"tau_ideal": pd.tau_ideal, "wrench": pd.disturbance.wrench[0]}
    for row in ROWS:
        run, key = res.runs[row], row.replace("-", "_")
        series[f"{key}_q"], series[f"{key}_tau"] = run.q[0], run.tau[0]
        if run.gains is not None:
            series[f"{key}_gains"] = run.gains[0]
    np.savez_compressed(out / "series.npz", **series)
    files["series.npz"] = out / "series.npz"
    if figures:
        _figures(res, extra_formats)


def reference_title(cfg: Any, n: int) -> str:
    """Fig. 8's title: the paper's circle on the paper's scenario, else the joint count and motion run."""
    if is_paper_scenario(cfg):
        return "Fig. 8: reference q, qd, qdd and jerk (paper circle through IK)"
    return f"Fig. 8: reference q, qd, qdd and jerk ({scenario_words(cfg, n)})"


def _figures(res: Table4Result, extra_formats: tuple[str, ...] = ()) -> None:
    from armtune.plotting.animation import run_animation
    from armtune.plotting.control import plot_bars, plot_gains, plot_torques
    from armtune.plotting.fuzzy import plot_rule_surfaces
    from armtune.plotting.optim import plot_best_cost
    from armtune.plotting.trajectories import plot_trajectory

    out, files, cfg, kw = res.out_dir, res.files, res.config, {"extra_formats": extra_formats}
    nominal, reference, dbo = res.scenario.nominal, res.scenario.reference, res.runs["DBO-fuzzy-PD"]
    title = reference_title(cfg, reference.n)
    files["fig8"] = plot_trajectory(reference, out / "fig8_reference.png", robot=nominal, title=title, **kw)
    title = "Fig. 9: tracking under disturbance, PD" + res.stopped("PD")
    files["fig9"] = res.runs["PD"].plot(out / "fig9_pd_tracking.png", title=title, **kw)
    fuzzy = res.controllers["fuzzy-PD"]
    assert isinstance(fuzzy, FuzzyPD)
    files["fig10"] = plot_rule_surfaces(fuzzy.rules, out / "fig10_rules.png", **kw)
    title = "Fig. 11: tracking under disturbance, DBO-fuzzy-PD" + res.stopped("DBO-fuzzy-PD")
    files["fig11"] = dbo.plot(out / "fig11_dbo_fuzzy_pd_tracking.png", title=title, **kw)
    kp, kd = res.controllers["DBO-fuzzy-PD"].gains(reference.n)
    title = "Fig. 12: DBO-fuzzy-PD gains, raw (thin) and after the eq. (29) filter (thick)"
    files["fig12"] = plot_gains(dbo, out / "fig12_gains.png", kp=kp, kd=kd, title=title, **kw)
    title = "Fig. 13: DBO-fuzzy-PD torque against the ideal computed torque"
    files["fig13"] = plot_torques(dbo, out / "fig13_torque.png", title=title, **kw)
    o = cfg.optimizer
    files["convergence"] = plot_best_cost(
        *res.tuning.convergence(),
        out / "convergence.png",
        label=o.name,
        ylabel=f"best {o.cost}",
        title="DBO-fuzzy-PD tuning: best cost per iteration",
        **kw,
    )
    bars = {
        row + res.stopped(row): np.where(np.isfinite(v), v, np.nan)
        for row in ROWS
        for v in [res.per_joint(row, "IAE")]
    }
    where = "paper scenario" if is_paper_scenario(cfg) else scenario_words(cfg, reference.n)
    files["iae_per_joint"] = plot_bars(
        bars, out / "iae_per_joint.png", ylabel="IAE [rad s]", title=f"IAE per joint, {where}", **kw
    )
    files["animation"] = run_animation(
        cfg.robot.name, nominal, dbo.t, dbo.q[0], dbo.q_ref, out / "animation.gif", title="DBO-fuzzy-PD"
    )


run_table4 = declare_run(
    "run_table4",
    Table4Config,
    _run,
    _write,
    """Run (or resume) the Table 4 experiment and write its tables and figures.

    Parameters
    ----------
    out_dir : str or Path
        Results folder (created).
    config : Table4Config, optional
        Defaults: the paper's budget and our documented scenario.
    resume : bool
        Continue the tuning from ``out_dir/checkpoint/tuning.json`` (bit-identical end result).
    figures : bool
        Write the PNG figures.
    progress : callable, optional
        Called with :class:`~armtune.tuning.recipes.Table4Progress` at every stage and tuning iteration.
    extra_formats : sequence of str
        Further figure formats written beside each PNG, e.g. ``("svg",)``.
    """,
)
