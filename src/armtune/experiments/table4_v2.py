"""Table 4, version 2: the comparisons that show what fuzzy scheduling and tuning add, on a realistic loop.

Table 4 v1 (:mod:`armtune.experiments.table4`) stays the paper's reading. Version 2 runs the same
circle, plant and disturbance through the loop a real joint controller has (``[simulation.sensing]``,
the model of :mod:`armtune.sim.sensing`): the velocity as the filtered backward difference of the encoder, a
control delay, a current-loop lag and the torque limits. Its default values and their sources:

* **control period 1 ms**: the authors' Simulink model runs at 1 kHz (``paper.md``); the xArm's own
  servo loop is not published (its report socket streams at 100-250 Hz, far above this loop's
  bandwidth);
* **encoder**: the disturbance's 1e-4 rad Gaussian position noise, about two counts of a 17-bit
  absolute encoder (4.8e-5 rad per count). UFACTORY publishes no encoder resolution (the manual
  gives a repeatability of +-0.1 mm, 1.4e-4 rad at the 0.7 m reach, which a 17-bit encoder resolves):
  an assumption;
* **velocity**: the backward difference of that reading through a critically damped second-order
  low-pass at 40 Hz (a common drive setting: it passes the 10 Hz loop and cuts the 0.14 rad/s raw
  noise of the difference tenfold): an assumption;
* **delay 2 samples**: one for the computation, one for the bus to the joint drive (EtherCAT-style
  cyclic exchange): an assumption within the 1-2 samples of such loops;
* **actuator lag 2 ms**: a first-order lag for the current loop and its torque filter (about 80 Hz
  torque bandwidth); no datasheet gives the xArm's, so an assumption of a few ms;
* **torque limits**: the URDF's effort limits (50, 50, 32, 32, 32, 20 N m), as in v1.

On this loop the integral IAE keeps falling with Kp up to the stability limit, and Kd buys little
but noise: the cost trades IAE against the torque-rate (chatter) integral, ``IAE + w sum_j
int (dtau_j/dt)^2 dt``, with ``w = 1e-7`` (1e6 N^2 m^2/s of chatter is worth 0.1 rad s of IAE).
The box comes from the physics: :func:`armtune.analysis.stability.stability_region` on the scenario puts the
Kp limit near 6,100 1/s^2 and the Kd limit near 203 1/s, so the box is widened from the paper's
[0, 200]^2 to [0, 8000] x [0, 250].

Rows, all on the same scenario: **PD** (hand-tuned, v1's Kp = 100, Kd = 20); the **best fixed PD**
(tuned by the same optimiser, budget and cost as the fuzzy row); **fuzzy-PD** (the scheduler on the
hand-tuned gains); the **equivalent PD** (a fixed PD at the fuzzy run's time-averaged per-joint
gains, filtered factor x base gain); **DBO-fuzzy-PD** (the scheduler over tuned base gains) and its
own equivalent PD. Then the cost landscape over a (Kp, Kd) grid for the fixed PD and the fuzzy
template (one batched simulation each), drawn with the tuned point, the box and the stability
boundary; the stability margins at the tuned gains; an edge flag for every optimum within 1 % of a
bound; the robustness rows of v1; and the **paper plant** rows (``[paper_plant]``): no armature, no
unmodelled friction, the paper's ideal sensing, the flange forces applied at a tool offset, the
paper's gains, beside the paper's Table 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune._io import atomic_write_json, atomic_write_text
from armtune.analysis.loop_margins import region_limits
from armtune.analysis.tables import cell, csv_text, md_table, metric_rows
from armtune.control import ComputedTorquePD, Controller
from armtune.experiments.paper import is_paper_scenario, scenario_words
from armtune.experiments.runs import Note, declare_run
from armtune.experiments.schema import ControlledExperimentConfig
from armtune.experiments.table4 import (
    METRICS,
    OptimizerSection,
    RobustnessSection,
    RowsResult,
    robustness_runs,
    step_controllers,
    table4_seeds,
)
from armtune.sections import NonNegativeFloat, PositiveFloat, Section
from armtune.sim import SimulationResult
from armtune.sim.scenario import (
    Scenario,
    ScenarioConfig,
    SimulationSection,
)
from armtune.sim.sensing import REALISTIC
from armtune.tuning.problem import Cost, TuningResult
from armtune.tuning.recipes import (
    FAIR_ROWS,
    PAPER_GAINS,
    PAPER_TABLE4,
    Table4Progress,
    fair_gains,
    fair_rows,
    fuzzy_from_pd_run,
    paper_rows,
    pd_fuzzy_runs,
    tune_noted,
)
from armtune.tuning.recipes import equivalent_pd as equivalent_pd
from armtune.tuning.rows import bound_distance, joint_shares, outcome, tuning_record
from armtune.tuning.rows import edge_flags as edge_flag
from armtune.tuning.sections import AlgorithmName, Bounds, CostMetric

EXPERIMENT_ID = "table4-v2"
ROWS = FAIR_ROWS
#: The rows whose gains are tuned, and the template of each.
TUNED = {"best fixed PD": "pd", "DBO-fuzzy-PD": "fuzzy"}
#: An optimum within this fraction of its box's range from a bound is flagged.
EDGE_FLAG = 0.01
#: Every tuned coordinate should lie at least this fraction of the range from both bounds.
INSIDE = 0.02
PAPER_PLANT_ROWS = ("PD", "fuzzy-PD", "PD (paper's gains)", "fuzzy-PD (paper's gains)")


class OptimizerV2Section(OptimizerSection):
    """The tuner of the best-fixed-PD and DBO-fuzzy-PD rows: same optimiser, budget and cost for both."""

    name: AlgorithmName = Field(
        "idbo-classical-gps", description="registered optimiser (never pins a coordinate)"
    )
    cost: CostMetric = Field(
        "IAE", description="tracking metric of the cost: IAE (integral), IAE_sum, ISE, ..."
    )
    torque_rate_weight: NonNegativeFloat = Field(
        1e-7, description="weight of the torque-rate integral [rad s per N^2 m^2/s]"
    )
    feedback_weight: NonNegativeFloat = Field(
        0.0, description="weight of the feedback-effort integral [rad s per N^2 m^2 s]"
    )
    kp_bounds: Bounds = Field([0.0, 8000.0], description="search interval of Kp [1/s^2]")
    kd_bounds: Bounds = Field([0.0, 250.0], description="search interval of Kd [1/s]")

    def build_cost(self) -> Cost:
        """The :class:`~armtune.tuning.problem.Cost` of this section."""
        return Cost(
            self.cost,
            effort_weight=self.effort_weight,
            torque_rate_weight=self.torque_rate_weight,
            feedback_weight=self.feedback_weight,
        )

    @property
    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        return (tuple(self.kp_bounds), tuple(self.kd_bounds))  # type: ignore[return-value]


class LandscapeSection(Section):
    """The cost over a (Kp, Kd) grid spanning the box, and the stability region drawn over it."""

    kp_points: Annotated[int, Field(ge=2, le=101)] = Field(17, description="grid points along Kp")
    kd_points: Annotated[int, Field(ge=2, le=101)] = Field(11, description="grid points along Kd")
    region_points: Annotated[int, Field(ge=5, le=401)] = Field(
        81, description="points per axis of the (linear, cheap) stability region"
    )


def _realistic() -> SimulationSection:
    return SimulationSection(sensing=REALISTIC)


#: A point in a frame, three finite coordinates [m].
Point = Annotated[list[Annotated[float, Field(allow_inf_nan=False)]], Field(min_length=3, max_length=3)]


class PaperPlantSection(Section):
    """The paper's plant explained: no armature, no unmodelled friction, forces at a tool offset."""

    enabled: bool = Field(True, description="run the paper-plant rows")
    armature: NonNegativeFloat = Field(0.0, description="armature of every joint [kg m^2]")
    viscous: NonNegativeFloat = Field(0.0, description="unmodelled viscous friction [N m s/rad]")
    coulomb: NonNegativeFloat = Field(0.0, description="unmodelled Coulomb friction [N m]")
    tool_offset: Point = Field(
        [0.02, 0.0, 0.0], description="tool point the flange forces act at, flange frame [m]"
    )
    dt: PositiveFloat = Field(1e-3, description="control period [s] (the finest the step check accepts)")

    def config(self, base: ScenarioConfig) -> ScenarioConfig:
        """``base``'s scenario with this plant, the paper's ideal sensing and the tool offset."""
        data = base.scenario_config().model_dump()
        data["robot"]["armature"] = self.armature
        data["plant"] = {"viscous": self.viscous, "coulomb": self.coulomb}
        data["disturbance"]["tool_offset"] = list(self.tool_offset)
        data["simulation"]["dt"] = self.dt
        data["simulation"]["sensing"] = {}
        return ScenarioConfig.model_validate(data, strict=False)


class RealisticLoopConfig(ControlledExperimentConfig):
    """An experiment of Table 4's controllers on the realistic loop (:data:`REALISTIC` by default)."""

    simulation: SimulationSection = Field(default_factory=_realistic)


class Table4V2Config(RealisticLoopConfig):
    """``table4-v2``: Table 4 on the realistic loop, with the fair comparisons, the landscape and the
    paper plant (the scenario's sections, ``[simulation.sensing]`` on, and the experiment's own)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4 on a realistic loop: best fixed PD, equivalent PD, landscape, stability, paper plant"
    OUTPUTS = "Table 4 with fair comparisons (best fixed PD, equivalent PD)"

    optimizer: OptimizerV2Section = Field(default_factory=OptimizerV2Section)
    landscape: LandscapeSection = Field(default_factory=LandscapeSection)
    robustness: RobustnessSection = Field(default_factory=RobustnessSection)
    paper_plant: PaperPlantSection = Field(default_factory=PaperPlantSection)

    def seeds(self) -> dict[str, int]:
        return table4_seeds(self)


@dataclass(frozen=True)
class Table4V2Result(RowsResult):
    """Everything the experiment computed (``config``: its :class:`Table4V2Config`)."""

    runs: dict[str, SimulationResult]
    tunings: dict[str, TuningResult]
    landscapes: dict[str, Any]
    region: Any
    margins: Any
    robustness: dict[str, dict[str, np.ndarray]]
    paper_plant: dict[str, SimulationResult]
    scenario: Scenario
    files: dict[str, Path] = field(default_factory=dict)

    def cost(self, row: str) -> float:
        return float(self.config.optimizer.build_cost()(self.runs[row])[0])

    def tuned_gains(self, row: str) -> tuple[float, float]:
        x = self.tunings[row].x
        return float(x[0]), float(x[1])

    def timing(self) -> dict[str, Any]:
        """This process's wall times and simulation counts (the manifest's ``timing``, never a table)."""
        return {f"tuning {row}": t.timing() for row, t in self.tunings.items()}


def preflight(cfg: Table4V2Config) -> Scenario:
    """The checks the run makes before simulating: scenario, paper plant, and the step against the PD
    row, the scheduler at the box's corner (its largest factors) and the paper plant's rows.

    Raises
    ------
    ConfigError
        One line naming the field.
    """
    scenario = cfg.build()
    pd, _, corner = step_controllers(cfg)
    cfg.preflight(scenario, [pd])
    cfg.check_step(scenario, [corner])
    if cfg.paper_plant.enabled:
        pcfg = cfg.paper_plant.config(cfg)
        pcfg.preflight(pcfg.build(), [ComputedTorquePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])])
    return scenario


def _run(cfg: Table4V2Config, out: Path, resume: bool, note: Note) -> Table4V2Result:
    from armtune.analysis.stability import LoopParameters, analyse, linearise, stability_region
    from armtune.tuning.cost_landscape import landscape

    note(Table4Progress("scenario (IK through the circle, realistic loop)"))
    scenario = preflight(cfg)
    pd = cfg.controller.build()
    note(Table4Progress("PD run (scales the fuzzy inputs)"))
    fuzzy, pd_run = fuzzy_from_pd_run(scenario, pd, **cfg.fuzzy.scheduler())
    o, templates = cfg.optimizer, {"pd": pd, "fuzzy": fuzzy}
    cost = o.build_cost()
    tunings = {
        row: tune_noted(
            scenario,
            templates[key],
            stage=f"tuning {row}",
            note=note,
            checkpoint=out / "checkpoint" / f"tuning_{key}.json",
            resume=resume,
            **{**o.tuning(), "cost": cost},
            requirements=None,
        )
        for row, key in TUNED.items()
    }
    note(Table4Progress("final runs"))
    tuned_fuzzy = tunings["DBO-fuzzy-PD"].controller
    best = tunings["best fixed PD"].controller
    controllers, runs = fair_rows(scenario, pd, pd_run, fuzzy, best, tuned_fuzzy)  # type: ignore[arg-type]
    lp, ((kp_lo, kp_hi), (kd_lo, kd_hi)) = cfg.landscape, o.box
    kp_axis, kd_axis = np.linspace(kp_lo, kp_hi, lp.kp_points), np.linspace(kd_lo, kd_hi, lp.kd_points)
    lands = {}
    for row, key in TUNED.items():
        note(Table4Progress(f"landscape of the {row} template ({kp_axis.size * kd_axis.size} cells)"))
        lands[row] = landscape(scenario, templates[key], kp_axis, kd_axis, cost)
    note(Table4Progress("stability region and margins"))
    loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
    lin = linearise(scenario.plants[0], scenario.reference, tuned_fuzzy, nominal=scenario.nominal)
    grid = (np.linspace(kp_lo, kp_hi, lp.region_points), np.linspace(kd_lo, kd_hi, lp.region_points))
    region, margins = stability_region(lin, loop, *grid), analyse(lin, loop)
    rb = cfg.robustness
    note(Table4Progress(f"robustness ({rb.seeds} seeds, +-{100 * rb.mass_spread:g} % mass)"))
    robustness = robustness_runs(cfg, scenario, controllers)
    paper_plant: dict[str, SimulationResult] = {}
    if cfg.paper_plant.enabled:
        note(Table4Progress("paper plant (no armature, no friction, tool offset)"))
        bases = (pd, cfg.controller.build(*PAPER_GAINS))
        first, second = pd_fuzzy_runs(cfg.paper_plant.config(cfg).build(), bases, **cfg.fuzzy.scheduler())
        paper_plant = {
            "PD": first.select(0),
            "fuzzy-PD": second.select(0),
            "PD (paper's gains)": first.select(1),
            "fuzzy-PD (paper's gains)": second.select(1),
        }
    return Table4V2Result(
        cfg, out, controllers, runs, tunings, lands, region, margins, robustness, paper_plant, scenario
    )


# --- tables -----------------------------------------------------------------------------------
def edge_flags(res: Table4V2Result) -> dict[str, dict[str, Any]]:
    """Per tuned row, :func:`~armtune.tuning.rows.edge_flags` of its gains in the box: flagged within
    1 %, strictly inside at 2 % or more."""
    box = res.config.optimizer.box
    return {
        row: edge_flag(res.tuned_gains(row), box, res.landscapes[row], EDGE_FLAG, INSIDE) for row in TUNED
    }


def stability_limits(res: Table4V2Result) -> dict[str, float]:
    """The largest stable Kp (any Kd) and Kd (any Kp) on the region grid
    (:func:`~armtune.analysis.loop_margins.region_limits`)."""
    return region_limits(res.region)


def scheduling_gains(res: Table4V2Result) -> dict[str, float]:
    """What fuzzy scheduling adds on top of gain (:func:`~armtune.tuning.recipes.fair_gains`)."""
    return fair_gains(lambda r: res.total(r, "IAE"), res.cost)


def paper_plant_rows(res: Table4V2Result) -> list[dict[str, Any]]:
    """The paper-plant rows (:func:`~armtune.tuning.rows.joint_shares`)."""
    return joint_shares(res.paper_plant)


def _gains(ctrl: Controller, n: int) -> tuple[str, str]:
    kp, kd = ctrl.gains(n)
    if np.ptp(kp) == 0 and np.ptp(kd) == 0:
        return cell(kp[0]), cell(kd[0])
    return "per joint " + ", ".join(cell(v, 3) for v in kp), ", ".join(cell(v, 3) for v in kd)


def markdown(res: Table4V2Result) -> str:
    """table4_v2.md: the rows, what scheduling adds, the tuned gains against the box and landscape,
    the stability limits and margins, robustness, and the paper plant beside the paper."""
    cfg, o, s = res.config, res.config.optimizer, res.config.simulation.sensing
    n = len(res.per_joint("PD", "IAE"))
    paper = is_paper_scenario(cfg)
    lines = [
        f"# Table 4 ({cfg.experiment}): the realistic loop and the fair comparisons"
        + ("" if paper else f", {scenario_words(cfg, n)}"),
        "",
        f"Plant: {cfg.robot.name}, armature {cfg.robot.armature:g} kg m^2, unmodelled friction (viscous "
        f"{cfg.plant.viscous:g} N m s/rad, Coulomb {cfg.plant.coulomb:g} N m); '{cfg.disturbance.preset}' "
        f"disturbance (seed {cfg.disturbance.seed}); {cfg.simulation.dt * 1e3:g} ms. Loop: velocity "
        f"'{s.velocity}' (low-pass {s.velocity_cutoff:g} Hz, order {s.velocity_order}), delay {s.delay} "
        f"samples, actuator lag {s.actuator_tau * 1e3:g} ms, torque-rate limit "
        f"{s.torque_rate_limit:g} N m/s, effort limits of the URDF.",
        f"Cost: {o.cost} + {o.torque_rate_weight:g} x torque-rate integral"
        + (f" + {o.feedback_weight:g} x feedback effort" if o.feedback_weight else "")
        + (f" + {o.effort_weight:g} x effort" if o.effort_weight else "")
        + f"; tuner {o.name}, population {o.population}, {o.iterations} iterations, box Kp in "
        f"[{o.kp_bounds[0]:g}, {o.kp_bounds[1]:g}], Kd in [{o.kd_bounds[0]:g}, {o.kd_bounds[1]:g}].",
        "",
        "## Rows (totals over the joints)" if paper else f"## Rows (totals over the {n} joints)",
        "",
        *md_table(
            ["controller", "Kp", "Kd", "IAE [rad s]", "ISE [rad^2 s]", "torque rate [N^2 m^2/s]", "cost"]
            + ["status"],
            (
                [
                    row,
                    *_gains(res.controllers[row], n),
                    cell(res.total(row, "IAE")),
                    cell(res.total(row, "ISE")),
                ]
                + [cell(res.total(row, "torque_rate_sq")), cell(res.cost(row)), outcome(res.runs[row])]
                for row in ROWS
            ),
        ),
    ]
    g = scheduling_gains(res)
    lines += [
        "",
        "Fuzzy rows: base gains (the scheduler multiplies them). Equivalent PD: the time-averaged effective "
        "gains of the scheduled run, per joint.",
        "",
        "## What fuzzy scheduling adds on top of gain",
        "",
        f"- fuzzy-PD vs PD (same base gains): IAE {100 * g['fuzzy_vs_PD_IAE']:+.1f} %",
        f"- equivalent PD vs PD (only the average gain change): IAE {100 * g['equivalent_vs_PD_IAE']:+.1f} %",
        f"- fuzzy-PD vs its equivalent PD (what the scheduling adds beyond the average gain): IAE "
        f"{100 * g['fuzzy_vs_equivalent_IAE']:+.1f} %",
        f"- DBO-fuzzy-PD vs the best fixed PD (both tuned, same budget): IAE "
        f"{100 * g['dbo_fuzzy_vs_best_fixed_IAE']:+.1f} %, cost "
        f"{100 * g['dbo_fuzzy_vs_best_fixed_cost']:+.1f} %",
        f"- DBO-fuzzy-PD vs its equivalent PD: IAE {100 * g['dbo_fuzzy_vs_equivalent_IAE']:+.1f} %",
        "",
        "## Tuned gains, box and landscape",
        "",
        *md_table(
            ["row", "Kp", "Kd", "distance to the nearer bound (Kp, Kd)", "on the edge (< 1 %)"]
            + ["strictly inside (>= 2 %)", "grid minimum", "cells from tuned"],
            (
                [row, cell(e["kp"]), cell(e["kd"]), f"{100 * d[0]:.1f} %, {100 * d[1]:.1f} %"]
                + ["**yes**" if e["on_edge"] else "no", "yes" if e["inside"] else "**no**"]
                + [
                    f"({cell(e['grid_minimum'][0])}, {cell(e['grid_minimum'][1])})",
                    e["grid_cells_from_tuned"],
                ]
                for row, e in edge_flags(res).items()
                for d in [e["bound_distance"]]
            ),
        ),
    ]
    lim, m = stability_limits(res), res.margins
    lines += [
        "",
        f"Landscape grids: {cfg.landscape.kp_points} x {cfg.landscape.kd_points} cells over the box, one "
        "batched simulation each (landscape_*.png, landscape_*.csv).",
        "",
        "## Stability (the loop linearised about the motion at the DBO-fuzzy-PD base gains)",
        "",
        f"Largest stable Kp on the region grid: {cell(lim['kp_max'])} 1/s^2; largest stable Kd: "
        f"{cell(lim['kd_max'])} 1/s"
        + (
            " - the Kp limit lies far beyond the paper's [0, 200]^2, so the box is widened to the stable "
            "region."
            if lim["kp_max"] > 200 and paper
            else "."
        ),
        f"Margins at the tuned gains: smallest phase margin {cell(float(np.nanmin(m.phase_margin)))} "
        f"deg, smallest gain margin {cell(float(np.nanmin(m.gain_margin)))} "
        f"(stable: {m.stable}); per joint in margins.csv and margins.png.",
        "",
    ]
    if res.robustness:
        rb = cfg.robustness
        lines += [
            f"## Robustness: {rb.seeds} disturbance seeds x +-{100 * rb.mass_spread:g} % mass (same gains)",
            "",
            *md_table(
                ["controller", "IAE mean", "IAE std", "runs ok"],
                (
                    [
                        row,
                        cell(r["IAE"].mean()),
                        cell(r["IAE"].std()),
                        f"{int(r['ok'].sum())}/{len(r['IAE'])}",
                    ]
                    for row in ROWS
                    for r in [res.robustness[row]]
                ),
            ),
            "",
        ]
    if res.paper_plant:
        pp = cfg.paper_plant
        theirs = [
            [f"paper: {p['row']}", p["ISE"], p["IAE"]]
            + ["-" if p["IAE_last"] is None else f"{100 * p['IAE_last'] / p['IAE']:.0f} %"]
            + [f"{p['ISE'] / p['IAE']:.3g}", "-", "-"]
            for p in paper_rows()
        ]
        lines += [
            "## The paper's plant explained",
            "",
            f"No armature ({pp.armature:g}), no unmodelled friction, the paper's ideal sensing, the flange "
            f"forces applied at a tool offset {pp.tool_offset} m (flange frame), {pp.dt * 1e3:g} ms.",
            "",
            *md_table(
                [
                    "row",
                    "ISE",
                    "IAE",
                    f"joint {n} share of IAE",
                    "ISE / IAE [rad]",
                    f"joint {n} max error [rad]",
                ]
                + ["status"],
                [
                    [r["row"], cell(r["ISE"]), cell(r["IAE"]), f"{100 * r['joint6_IAE_share']:.0f} %"]
                    + [cell(r["ISE_over_IAE"], 3), cell(r["max_error_joint6"], 3), r["status"]]
                    for r in paper_plant_rows(res)
                ]
                + (theirs if paper else []),
            ),
            "",
        ]
    t = res.tunings
    lines += ["## Tuning", ""]
    lines += [
        f"- {row}: {t[row].optimizer.n_evals} evaluations in {t[row].optimizer.n_iters} iterations "
        f"({t[row].failures} candidates stopped as failed), cost {cell(t[row].cost)}."
        for row in TUNED
    ]
    return "\n".join([*lines, ""])


def _write(res: Table4V2Result, figures: bool, extra_formats: tuple[str, ...]) -> None:
    out, files = res.out_dir, res.files
    atomic_write_json(out / "config.json", res.config.model_dump(mode="json"))
    header = ["controller", "joint", "metric", "value"]
    rows = metric_rows(res.runs, (*METRICS, "torque_rate_sq", "feedback_effort_sq"))
    text = csv_text(header, ([r[k] for k in header] for r in rows))
    files["table4_v2.csv"] = atomic_write_text(out / "table4_v2.csv", text)
    files["table4_v2.md"] = atomic_write_text(out / "table4_v2.md", markdown(res))
    for row, key in TUNED.items():
        atomic_write_text(out / f"landscape_{key}.csv", res.landscapes[row].to_frame().to_csv(index=False))
        atomic_write_json(out / f"tuning_{key}.json", tuning_record(res.tunings[row]))
    res.margins.to_frame().to_csv(out / "margins.csv", index=False)
    rows = {
        row: {m: {"total": res.total(row, m), "joints": res.per_joint(row, m)} for m in METRICS}
        | {"cost": res.cost(row), "status": outcome(res.runs[row])}
        for row in ROWS
    }
    record = {
        "experiment": res.config.experiment,
        "rows": rows,
        "scheduling": scheduling_gains(res),
        "edges": edge_flags(res),
        "stability": stability_limits(res),
        "paper_plant": paper_plant_rows(res),
        **({"paper": PAPER_TABLE4} if is_paper_scenario(res.config) else {}),
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }
    atomic_write_json(out / "metrics.json", record)
    if figures:
        _figures(res, extra_formats)


def _figures(res: Table4V2Result, extra_formats: tuple[str, ...]) -> None:
    from armtune.plotting.control import plot_bars, plot_gains
    from armtune.plotting.optim import plot_best_cost
    from armtune.plotting.stability import plot_landscape, plot_margins

    out, files, o, kw = res.out_dir, res.files, res.config.optimizer, {"extra_formats": extra_formats}
    for row, key in TUNED.items():
        files[f"landscape_{key}"] = plot_landscape(
            res.landscapes[row],
            out / f"landscape_{key}.png",
            tuned=res.tuned_gains(row),
            box=o.box,
            region=res.region,
            title=f"{o.cost} + torque-rate cost over (Kp, Kd), {row} template; star: tuned",
            **kw,
        )
        title = f"{row}: best cost per iteration"
        files[f"convergence_{key}"] = plot_best_cost(
            *res.tunings[row].convergence(),
            out / f"convergence_{key}.png",
            label=o.name,
            ylabel="best cost",
            title=title,
            **kw,
        )
    title = "Phase and gain margins per joint at the DBO-fuzzy-PD base gains"
    files["margins"] = plot_margins(res.margins, out / "margins.png", title=title, **kw)
    bars = {row: np.where(np.isfinite(v), v, np.nan) for row in ROWS for v in [res.per_joint(row, "IAE")]}
    title = "IAE per joint, realistic loop"
    files["iae_per_joint"] = plot_bars(
        bars, out / "iae_per_joint.png", ylabel="IAE [rad s]", title=title, **kw
    )
    dbo = res.runs["DBO-fuzzy-PD"]
    kp, kd = res.controllers["DBO-fuzzy-PD"].gains(res.scenario.reference.n)
    title = "DBO-fuzzy-PD effective gains, raw (thin) and filtered (thick)"
    files["gains"] = plot_gains(dbo, out / "gains.png", kp=kp, kd=kd, title=title, **kw)
    title = "DBO-fuzzy-PD on the realistic loop"
    files["tracking"] = dbo.plot(out / "dbo_fuzzy_pd_tracking.png", title=title, **kw)


run_table4_v2 = declare_run(
    "run_table4_v2",
    Table4V2Config,
    _run,
    _write,
    """Run (or resume) Table 4 v2 and write its tables and figures.

    The parameters are those of :func:`~armtune.experiments.table4.run_table4`: ``config`` defaults to
    the realistic loop, the widened box and the full budget; ``resume`` continues both tunings from
    their checkpoints (bit-identical end result).
    """,
)


__all__ = [
    "EXPERIMENT_ID",
    "ROWS",
    "LandscapeSection",
    "OptimizerV2Section",
    "PaperPlantSection",
    "Table4V2Config",
    "Table4V2Result",
    "bound_distance",
    "edge_flags",
    "equivalent_pd",
    "markdown",
    "paper_plant_rows",
    "preflight",
    "run_table4_v2",
    "scheduling_gains",
    "stability_limits",
]
