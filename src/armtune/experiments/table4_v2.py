"""Table 4, version 2: the comparisons that show what fuzzy scheduling and tuning add, on a realistic loop.

Version 1 (:mod:`armtune.experiments.table4`) stays the paper's reading. Version 2 runs the same circle,
plant and disturbance through the loop a real joint controller has (``[simulation.sensing]``,
:data:`~armtune.sim.sensing.REALISTIC`: encoder, filtered velocity, delay, current-loop lag, torque
limits), tunes for IAE plus the torque-rate integral in the box of the loop's stable region, and runs the
rows **PD**, **best fixed PD** (tuned like the fuzzy row), **fuzzy-PD**, its **equivalent PD** (the fixed
PD at the scheduled run's mean gains), **DBO-fuzzy-PD** and its equivalent PD; then the cost landscape of
both templates, the stability region and margins, the robustness rows of v1, and the **paper plant**
(``[paper_plant]``: no armature, no unmodelled friction, ideal sensing, forces at a tool offset). The
loop's values and their sources, and how to read the results: ``docs/experiment-table4-v2.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune.analysis.loop_margins import region_limits
from armtune.analysis.tables import cell, csv_text, md_blocks, md_table, metric_rows
from armtune.campaign.runs import Note, declare_run
from armtune.control import ComputedTorquePD, Controller
from armtune.experiments.outputs import files_writer
from armtune.experiments.paper import is_paper_scenario, scenario_words
from armtune.experiments.schema import RealisticLoopConfig
from armtune.experiments.table4 import METRICS, Table4Config
from armtune.sections import NonNegativeFloat, PositiveFloat, Section
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario, ScenarioConfig
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import (
    FAIR_ROWS,
    PAPER_GAINS,
    PAPER_TABLE4,
    Table4Progress,
    check_rows,
    fair_gains,
    fair_rows,
    paper_rows,
    pd_fuzzy_runs,
    pd_templates,
    robustness_runs,
    template_landscapes,
    tune_noted,
)
from armtune.tuning.row_tables import (
    box_words,
    iae_bars,
    loop_words,
    metric_record,
    robustness_section,
    tuner_words,
    tuning_lines,
)
from armtune.tuning.rows import RowsResult, bound_distance, joint_shares, outcome, tuning_record
from armtune.tuning.rows import edge_flags as edge_flag
from armtune.tuning.sections import LandscapeSection, OptimizerV2Section, RobustnessSection

EXPERIMENT_ID = "table4-v2"
ROWS = FAIR_ROWS
#: The rows whose gains are tuned, and the template of each.
TUNED = {"best fixed PD": "pd", "DBO-fuzzy-PD": "fuzzy"}
#: An optimum within this fraction of its box's range from a bound is flagged.
EDGE_FLAG = 0.01
#: Every tuned coordinate should lie at least this fraction of the range from both bounds.
INSIDE = 0.02
PAPER_PLANT_ROWS = ("PD", "fuzzy-PD", "PD (paper's gains)", "fuzzy-PD (paper's gains)")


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


class Table4V2Config(RealisticLoopConfig):
    """``table4-v2``: Table 4 on the realistic loop, with the fair comparisons, the landscape and the
    paper plant (the scenario's sections, ``[simulation.sensing]`` on, and the experiment's own)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4 on a realistic loop: best fixed PD, equivalent PD, landscape, stability, paper plant"
    OUTPUTS = "Table 4 with fair comparisons (best fixed PD, equivalent PD)"
    SEEDS = Table4Config.SEEDS

    optimizer: OptimizerV2Section
    landscape: LandscapeSection
    robustness: RobustnessSection
    paper_plant: PaperPlantSection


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
    check_rows(cfg, scenario)
    if cfg.paper_plant.enabled:
        pcfg = cfg.paper_plant.config(cfg)
        pcfg.preflight(pcfg.build(), [ComputedTorquePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])])
    return scenario


def _run(cfg: Table4V2Config, out: Path, resume: bool, note: Note) -> Table4V2Result:
    from armtune.analysis.stability import LoopParameters, analyse, linearise, stability_region

    note(Table4Progress("scenario (IK through the circle, realistic loop)"))
    scenario = preflight(cfg)
    pd_run, temps = pd_templates(cfg, scenario, note)
    o = cfg.optimizer
    tunings = {
        row: tune_noted(
            scenario,
            temps[key],
            stage=f"tuning {row}",
            note=note,
            checkpoint=out / "checkpoint" / f"tuning_{key}.json",
            resume=resume,
            **o.tuning(),
            requirements=None,
        )
        for row, key in TUNED.items()
    }
    note(Table4Progress("final runs"))
    tuned_fuzzy, best = tunings["DBO-fuzzy-PD"].controller, tunings["best fixed PD"].controller
    controllers, runs = fair_rows(scenario, temps["pd"], pd_run, temps["fuzzy"], best, tuned_fuzzy)  # type: ignore[arg-type]
    lp, ((kp_lo, kp_hi), (kd_lo, kd_hi)) = cfg.landscape, o.box
    axes = np.linspace(kp_lo, kp_hi, lp.kp_points), np.linspace(kd_lo, kd_hi, lp.kd_points)
    lands = template_landscapes(
        scenario, {row: temps[key] for row, key in TUNED.items()}, *axes, o.build_cost(), note
    )
    note(Table4Progress("stability region and margins"))
    loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
    lin = linearise(scenario.plants[0], scenario.reference, tuned_fuzzy, nominal=scenario.nominal)
    grid = (np.linspace(kp_lo, kp_hi, lp.region_points), np.linspace(kd_lo, kd_hi, lp.region_points))
    region, margins = stability_region(lin, loop, *grid), analyse(lin, loop)
    robustness = robustness_runs(cfg, scenario, controllers, METRICS, note)
    paper_plant: dict[str, SimulationResult] = {}
    if cfg.paper_plant.enabled:
        note(Table4Progress("paper plant (no armature, no friction, tool offset)"))
        bases = (temps["pd"], cfg.controller.build(*PAPER_GAINS))
        first, second = pd_fuzzy_runs(cfg.paper_plant.config(cfg).build(), bases, **cfg.fuzzy.scheduler())
        plant_runs = (first.select(0), second.select(0), first.select(1), second.select(1))
        paper_plant = dict(zip(PAPER_PLANT_ROWS, plant_runs, strict=True))
    return Table4V2Result(
        cfg, out, controllers, runs, tunings, lands, region, margins, robustness, paper_plant, scenario
    )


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
    cfg, o, s, rb, pp = (
        res.config,
        res.config.optimizer,
        res.config.simulation.sensing,
        res.config.robustness,
        res.config.paper_plant,
    )
    n = len(res.per_joint("PD", "IAE"))
    paper = is_paper_scenario(cfg)
    g = {k: f"{100 * v:+.1f} %" for k, v in scheduling_gains(res).items()}
    lim, mg, t = stability_limits(res), res.margins, res.tunings
    widened = (
        " - the Kp limit lies far beyond the paper's [0, 200]^2, so the box is widened to the stable region."
    )
    theirs = [
        [f"paper: {p['row']}", p["ISE"], p["IAE"]]
        + ["-" if p["IAE_last"] is None else f"{100 * p['IAE_last'] / p['IAE']:.0f} %"]
        + [f"{p['ISE'] / p['IAE']:.3g}", "-", "-"]
        for p in paper_rows()
    ]
    lines = md_blocks(
        f"# Table 4 ({cfg.experiment}): the realistic loop and the fair comparisons"
        + ("" if paper else f", {scenario_words(cfg, n)}"),
        [
            f"{loop_words(cfg)}, torque-rate limit {s.torque_rate_limit:g} N m/s, effort limits of the URDF.",
            f"{tuner_words(o)}, box {box_words(o.kp_bounds, o.kd_bounds)}.",
        ],
        "## Rows (totals over the joints)" if paper else f"## Rows (totals over the {n} joints)",
        md_table(
            ["controller", "Kp", "Kd", "IAE [rad s]", "ISE [rad^2 s]", "torque rate [N^2 m^2/s]"]
            + ["cost", "status"],
            (
                [row, *_gains(res.controllers[row], n)]
                + [cell(res.total(row, m)) for m in ("IAE", "ISE", "torque_rate_sq")]
                + [cell(res.cost(row)), outcome(res.runs[row])]
                for row in ROWS
            ),
        ),
        "Fuzzy rows: base gains (the scheduler multiplies them). Equivalent PD: the time-averaged effective "
        "gains of the scheduled run, per joint.",
        "## What fuzzy scheduling adds on top of gain",
        [
            f"- fuzzy-PD vs PD (same base gains): IAE {g['fuzzy_vs_PD_IAE']}",
            f"- equivalent PD vs PD (only the average gain change): IAE {g['equivalent_vs_PD_IAE']}",
            "- fuzzy-PD vs its equivalent PD (what the scheduling adds beyond the average gain): IAE "
            f"{g['fuzzy_vs_equivalent_IAE']}",
            "- DBO-fuzzy-PD vs the best fixed PD (both tuned, same budget): IAE "
            f"{g['dbo_fuzzy_vs_best_fixed_IAE']}, cost {g['dbo_fuzzy_vs_best_fixed_cost']}",
            f"- DBO-fuzzy-PD vs its equivalent PD: IAE {g['dbo_fuzzy_vs_equivalent_IAE']}",
        ],
        "## Tuned gains, box and landscape",
        md_table(
            ["row", "Kp", "Kd", "distance to the nearer bound (Kp, Kd)", "on the edge (< 1 %)"]
            + ["strictly inside (>= 2 %)", "grid minimum", "cells from tuned"],
            (
                [row, cell(e["kp"]), cell(e["kd"]), f"{100 * d[0]:.1f} %, {100 * d[1]:.1f} %"]
                + ["**yes**" if e["on_edge"] else "no", "yes" if e["inside"] else "**no**"]
                + [f"({cell(gm[0])}, {cell(gm[1])})", e["grid_cells_from_tuned"]]
                for row, e in edge_flags(res).items()
                for d, gm in [(e["bound_distance"], e["grid_minimum"])]
            ),
        ),
        f"Landscape grids: {cfg.landscape.kp_points} x {cfg.landscape.kd_points} cells over the box, one "
        "batched simulation each (landscape_*.png, landscape_*.csv).",
        "## Stability (the loop linearised about the motion at the DBO-fuzzy-PD base gains)",
        [
            f"Largest stable Kp on the region grid: {cell(lim['kp_max'])} 1/s^2; largest stable Kd: "
            f"{cell(lim['kd_max'])} 1/s" + (widened if lim["kp_max"] > 200 and paper else "."),
            f"Margins at the tuned gains: smallest phase margin {cell(float(np.nanmin(mg.phase_margin)))} "
            f"deg, smallest gain margin {cell(float(np.nanmin(mg.gain_margin)))} "
            f"(stable: {mg.stable}); per joint in margins.csv and margins.png.",
        ],
        *robustness_section(res.robustness, rb, [("IAE", "mean"), ("IAE", "std")], "mass (same gains)"),
        "## The paper's plant explained" if res.paper_plant else None,
        f"No armature ({pp.armature:g}), no unmodelled friction, the paper's ideal sensing, the flange "
        f"forces applied at a tool offset {pp.tool_offset} m (flange frame), {pp.dt * 1e3:g} ms."
        if res.paper_plant
        else None,
        md_table(
            ["row", "ISE", "IAE", f"joint {n} share of IAE", "ISE / IAE [rad]", f"joint {n} max error [rad]"]
            + ["status"],
            [
                [r["row"], cell(r["ISE"]), cell(r["IAE"]), f"{100 * r['joint6_IAE_share']:.0f} %"]
                + [cell(r["ISE_over_IAE"], 3), cell(r["max_error_joint6"], 3), r["status"]]
                for r in paper_plant_rows(res)
            ]
            + (theirs if paper else []),
        )
        if res.paper_plant
        else None,
        "## Tuning",
        tuning_lines({row: t[row] for row in TUNED}),
    )
    return "\n".join([*lines, ""])


def landscape_tables(res: Any) -> dict[str, str]:
    """``landscape_<key>.csv`` of every tuned row's template (:data:`TUNED`): the cost landscape's grid."""
    return {
        f"landscape_{key}.csv": res.landscapes[row].to_frame().to_csv(index=False)
        for row, key in TUNED.items()
    }


def tables(res: Table4V2Result) -> dict[str, Any]:
    """The files of the run by name: table4_v2.csv, table4_v2.md, the landscapes' and the tunings' files,
    margins.csv and metrics.json."""
    header = ["controller", "joint", "metric", "value"]
    rows = metric_rows(res.runs, (*METRICS, "torque_rate_sq", "feedback_effort_sq"))
    record = {
        "experiment": res.config.experiment,
        "rows": {
            row: metrics | {"cost": res.cost(row), "status": outcome(res.runs[row])}
            for row, metrics in metric_record(res.runs, METRICS).items()
        },
        "scheduling": scheduling_gains(res),
        "edges": edge_flags(res),
        "stability": stability_limits(res),
        "paper_plant": paper_plant_rows(res),
        **({"paper": PAPER_TABLE4} if is_paper_scenario(res.config) else {}),
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }
    return {
        "table4_v2.csv": csv_text(header, ([r[k] for k in header] for r in rows)),
        "table4_v2.md": markdown(res),
        **landscape_tables(res),
        **{f"tuning_{key}.json": tuning_record(res.tunings[row]) for row, key in TUNED.items()},
        "margins.csv": res.margins.to_frame().to_csv(index=False),
        "metrics.json": record,
    }


def figures(res: Table4V2Result, extra_formats: tuple[str, ...]) -> dict[str, Path]:
    """Per tuned row its landscape (with the tuned point, the box and the stability region) and its
    convergence; the margins per joint, the IAE per joint, and the DBO-fuzzy-PD row's gains and tracking."""
    from armtune.plotting.control import plot_bars, plot_gains
    from armtune.plotting.optim import plot_best_cost
    from armtune.plotting.stability import plot_landscape, plot_margins

    out, o, kw, files = res.out_dir, res.config.optimizer, {"extra_formats": extra_formats}, {}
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
        files[f"convergence_{key}"] = plot_best_cost(
            *res.tunings[row].convergence(),
            out / f"convergence_{key}.png",
            label=o.name,
            ylabel="best cost",
            title=f"{row}: best cost per iteration",
            **kw,
        )
    title = "Phase and gain margins per joint at the DBO-fuzzy-PD base gains"
    files["margins"] = plot_margins(res.margins, out / "margins.png", title=title, **kw)
    bars, title = iae_bars(res.runs), "IAE per joint, realistic loop"
    files["iae_per_joint"] = plot_bars(
        bars, out / "iae_per_joint.png", ylabel="IAE [rad s]", title=title, **kw
    )
    dbo = res.runs["DBO-fuzzy-PD"]
    kp, kd = res.controllers["DBO-fuzzy-PD"].gains(res.scenario.reference.n)
    title = "DBO-fuzzy-PD effective gains, raw (thin) and filtered (thick)"
    files["gains"] = plot_gains(dbo, out / "gains.png", kp=kp, kd=kd, title=title, **kw)
    title = "DBO-fuzzy-PD on the realistic loop"
    files["tracking"] = dbo.plot(out / "dbo_fuzzy_pd_tracking.png", title=title, **kw)
    return files


run_table4_v2 = declare_run(
    "run_table4_v2",
    Table4V2Config,
    _run,
    files_writer(tables, figures),
    summary="Run (or resume) Table 4 v2 and write its tables and figures.",
    defaults="the realistic loop, the widened box and the full budget",
    resume="both tunings from their checkpoints in ``out_dir/checkpoint``",
)


__all__ = ["EXPERIMENT_ID", "ROWS", "PaperPlantSection", "Table4V2Config", "Table4V2Result", "run_table4_v2"]
__all__ += ["bound_distance", "edge_flags", "markdown", "paper_plant_rows", "preflight"]
__all__ += ["LandscapeSection", "OptimizerV2Section", "scheduling_gains", "stability_limits"]
