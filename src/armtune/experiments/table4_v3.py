"""Table 4, version 3: the tuned rows on the deployable problem, beside the unconstrained ones.

On version 2's realistic loop (:mod:`armtune.experiments.table4_v2`) the IAE-plus-torque-rate optimum
hugs the stability edge. Version 3 tunes each of its rows (best fixed PD, DBO-fuzzy-PD) with the same
cost, optimiser and budget on three problems: **unconstrained** (v2's, in v2's box), **deployable**
(every joint loop meets ``[requirements]`` at the path's inertia cases, the scheduler's factor corners
and every ``[robust]`` draw, as hard constraints on the mean cost over the draws, in
:func:`~armtune.tuning.default_box.requirement_box`'s box) and **deployable, filter tuned** (the
velocity filter's cutoff a third variable, ``[filter]``, its first population seeded with the deployable
optimum). It reports the price of deployability (IAE over the unconstrained twin), every tuned row's
margins per joint and inertia case, the gains against their boxes, and the landscapes with the
phase-margin contours. How to read them: ``docs/experiment-table4-v3.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import Field

from armtune.analysis.loop_margins import MarginMap, loop_margins, margin_map
from armtune.analysis.requirements import LoopRequirements
from armtune.analysis.stability import CASES
from armtune.analysis.tables import cell, csv_text, md_blocks, md_table
from armtune.campaign.runs import Note, declare_run
from armtune.errors import ConfigError
from armtune.experiments.outputs import files_writer
from armtune.experiments.paper import scenario_words
from armtune.experiments.schema import RealisticLoopConfig
from armtune.experiments.table4_v2 import INSIDE, TUNED, landscape_tables
from armtune.sim.scenario import Scenario
from armtune.tuning.recipes import (
    DEPLOYABLE,
    FILTERED,
    PROBLEMS,
    UNCONSTRAINED,
    Table4Progress,
    check_rows,
    pd_templates,
    template_landscapes,
    tune_problems,
)
from armtune.tuning.robust import RobustScenario
from armtune.tuning.row_tables import box_words, loop_words, tuner_words, tuning_lines
from armtune.tuning.rows import TunedRow, outcome, tuned_rows, tuning_record
from armtune.tuning.sections import (
    FilterSection,
    LandscapeSection,
    OptimizerV2Section,
    RequirementsSection,
    RobustSection,
)

EXPERIMENT_ID = "table4-v3"
#: The problems' names in the files written (``tuning_<row>_<key>.json``).
FILE_KEYS = {UNCONSTRAINED: "unconstrained", DEPLOYABLE: "deployable", FILTERED: "filter"}
#: The names of a tuned point's coordinates, in order.
NAMES = ("Kp", "Kd", "f_c")
#: The phase-margin contours of the landscape figures [deg].
PM_CONTOURS = (30.0, 45.0, 60.0)

__all__ = ["EXPERIMENT_ID", "PM_CONTOURS", "PROBLEMS", "FilterSection", "MarginMap", "OptimizerV3Section"]
__all__ += ["RequirementsSection", "RobustSection", "Table4V3Config", "Table4V3Result", "TunedRow"]
__all__ += ["deployable_rows", "loop_margins", "margin_map", "markdown", "preflight", "price", "row_passes"]
__all__ += ["run_table4_v3"]


class OptimizerV3Section(OptimizerV2Section):
    """The tuner of every tuned row: one optimiser, budget and cost; the box of the unconstrained rows."""

    name: str = Field("idbo-tuning", description="registered optimiser (never pins a coordinate)")
    kp_bounds: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(
        [0.0, 8000.0], description="search interval of Kp of the unconstrained rows [1/s^2]"
    )
    kd_bounds: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(
        [0.0, 250.0], description="search interval of Kd of the unconstrained rows [1/s]"
    )


class MarginLandscapeSection(LandscapeSection):
    """The cost over a (Kp, Kd) grid spanning both boxes, and the margins over a finer one."""

    region_points: Annotated[int, Field(ge=5, le=201)] = Field(
        61, description="points per axis of the (cheap, linear) margin grid of the contours"
    )


class Table4V3Config(RealisticLoopConfig):
    """``table4-v3``: Table 4's tuned rows on the realistic loop with and without the margin
    requirements (the scenario's sections, ``[simulation.sensing]`` on, and the experiment's own)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4 on the deployable problem: tuned rows meeting PM and GM on every joint, case and draw"
    OUTPUTS = "Table 4's tuned rows with and without margin requirements (the price of deployability)"
    SEEDS: ClassVar[Mapping[str, str]] = {
        "disturbance": "disturbance.seed",
        "tuning": "optimizer.seed",
        "robust": "robust.seed",
    }

    optimizer: OptimizerV3Section
    requirements: RequirementsSection
    robust: RobustSection
    filter: FilterSection
    landscape: MarginLandscapeSection


@dataclass(frozen=True)
class Table4V3Result:
    """Everything the experiment computed."""

    config: Table4V3Config
    out_dir: Path
    scenario: Scenario
    rows: dict[str, TunedRow]
    landscapes: dict[str, Any]
    margin_maps: dict[str, MarginMap]
    files: dict[str, Path] = field(default_factory=dict)

    def get(self, row: str, problem: str) -> TunedRow:
        return self.rows[f"{row}, {problem}"]

    def cost(self, r: TunedRow) -> float:
        return float(self.config.optimizer.build_cost()(r.run)[0])

    def timing(self) -> dict[str, Any]:
        """This process's wall times and simulation counts (the manifest's ``timing``, never a table)."""
        return {f"tuning {label}": r.tuning.timing() for label, r in self.rows.items()}


def preflight(cfg: Table4V3Config) -> Scenario:
    """The checks the run makes before simulating: the scenario, the step against the PD row and the
    scheduler at the unconstrained box's corner, and that the cutoff box holds the scenario's cutoff.

    Raises
    ------
    ConfigError
        One line naming the field (``filter.cutoff_bounds = [lo, hi]: must contain ...``).
    """
    scenario = cfg.build()
    check_rows(cfg, scenario)
    lo, hi = cfg.filter.cutoff_bounds
    cutoff = scenario.options.sensing.velocity_cutoff
    if cfg.filter.enabled and not lo <= cutoff <= hi:
        raise ConfigError(
            f"filter.cutoff_bounds = [{lo:g}, {hi:g}]: must contain simulation.sensing.velocity_cutoff = "
            f"{cutoff:g} Hz (the filter-tuned search starts from the fixed filter's deployable optimum)"
        )
    return scenario


def price(res: Table4V3Result, problem: str = DEPLOYABLE) -> dict[str, float]:
    """Per tuned row: the IAE on ``problem`` over the unconstrained one's, on the scenario's own plant."""
    return {row: res.get(row, problem).iae() / res.get(row, UNCONSTRAINED).iae() for row in TUNED}


def _run(cfg: Table4V3Config, out: Path, resume: bool, note: Note) -> Table4V3Result:
    note(Table4Progress("scenario (IK through the circle, realistic loop)"))
    scenario = preflight(cfg)
    _, temps = pd_templates(cfg, scenario, note)
    o = cfg.optimizer
    cost, rq = o.build_cost(), cfg.requirements.build()
    draws = RobustScenario(scenario, cfg.robust.build(cfg.disturbance.preset))
    problems = PROBLEMS if cfg.filter.enabled else PROBLEMS[:2]
    design = cfg.filter.build(scenario.options.sensing.velocity_order) if cfg.filter.enabled else None
    found = {
        row: tune_problems(
            scenario,
            temps[key],
            row=row,
            problems=problems,
            box=o.box,
            requirements=rq,
            draws=draws,
            design=design,
            note=note,
            checkpoint=lambda p, key=key: out / "checkpoint" / f"tuning_{key}_{FILE_KEYS[p]}.json",
            resume=resume,
            **o.tuning(),
        )
        for row, key in TUNED.items()
    }
    note(Table4Progress("final runs and margins"))
    rows: dict[str, TunedRow] = {}
    for row, key in TUNED.items():  # one batch per control structure: every problem of a row
        rows |= tuned_rows(scenario, draws, rq, temps[key], row, found[row])
    lp = cfg.landscape
    kp_hi = max(r.box[0][1] for r in rows.values())
    kd_hi = max(r.box[1][1] for r in rows.values())
    kp_axis, kd_axis = np.linspace(0.0, kp_hi, lp.kp_points), np.linspace(0.0, kd_hi, lp.kd_points)
    lands = template_landscapes(
        scenario, {row: temps[key] for row, key in TUNED.items()}, kp_axis, kd_axis, cost, note
    )
    maps = {
        row: margin_map(
            LoopRequirements(rq, scenario, temps[key]),
            temps[key],
            _margin_axis(rows[f"{row}, deployable"].box[0][1], kp_hi, lp.region_points),
            _margin_axis(rows[f"{row}, deployable"].box[1][1], kd_hi, lp.region_points),
        )
        for row, key in TUNED.items()
    }
    return Table4V3Result(cfg, out, scenario, rows, lands, maps)


def _margin_axis(near: float, far: float, points: int) -> np.ndarray:
    """``points - 1`` steps over (0, near] joined with as many over (0, far]: the contours of the
    deployable box resolved as finely as the whole map's."""
    return np.unique(np.r_[np.linspace(0.0, near, points)[1:], np.linspace(0.0, far, points)[1:]])


# --- tables -----------------------------------------------------------------------------------
def _problems(res: Table4V3Result) -> tuple[str, ...]:
    """The problems the run solved, in :data:`PROBLEMS`' order."""
    return tuple(p for p in PROBLEMS if f"{next(iter(TUNED))}, {p}" in res.rows)


def _worst(w: dict[str, np.ndarray], key: str) -> str:
    """The smallest margin of a row's loops, or "unstable" where some closed loop is."""
    return cell(float(w[key].min()), 3) if w["stable"].all() else "unstable"


def deployable_rows(res: Table4V3Result) -> list[TunedRow]:
    """The rows of the problems with requirements (every one but the unconstrained reference)."""
    return [r for r in res.rows.values() if r.problem != UNCONSTRAINED]


def row_passes(res: Table4V3Result, r: TunedRow) -> bool:
    """A deployable row meets the requirements and every tuned variable is >= 2 % inside its box."""
    return r.meets(res.config.requirements.build()) and bool(np.all(r.bound_distance() >= INSIDE))


def _verdict(res: Table4V3Result) -> str:
    rows = deployable_rows(res)
    bad = [r.label for r in rows if not row_passes(res, r)]
    done = f"{len(rows) - len(bad)} of {len(rows)} deployable rows do"
    return f"{done}." if not bad else f"{done}; **not**: {'; '.join(bad)}."


def markdown(res: Table4V3Result) -> str:
    """table4_v3.md: the tuned rows on both problems, the price of deployability, the gains against
    their boxes, and the margins per joint and inertia case."""
    cfg, o, s, rq = res.config, res.config.optimizer, res.config.simulation.sensing, res.config.requirements
    n, rb, lp, problems = res.scenario.nominal.n, cfg.robust, cfg.landscape, _problems(res)
    filtered = (
        f" Deployable, filter tuned: the same with the velocity filter's cutoff in "
        f"[{cfg.filter.cutoff_bounds[0]:g}, {cfg.filter.cutoff_bounds[1]:g}] Hz (order "
        f"{s.velocity_order}) a third variable, its noise priced with weight "
        f"{cfg.filter.noise_weight:g}, the box derived at the highest cutoff and joined with the "
        f"deployable row's, the first population seeded with the deployable optimum at "
        f"{s.velocity_cutoff:g} Hz."
    )
    lines = md_blocks(
        f"# Table 4 ({cfg.experiment}): the tuned rows on the deployable problem, {scenario_words(cfg, n)}",
        [
            f"{loop_words(cfg)}.",
            f"{tuner_words(o)}, seed {o.seed}, for every row.",
            f"Unconstrained: the cost alone, box {box_words(o.kp_bounds, o.kd_bounds)}. Deployable: PM >= "
            f"{rq.phase_margin_min:g} deg and GM >= {rq.gain_margin_min:g} dB on every joint, inertia case "
            f"(min, median, max along the path), scheduler corner and robust draw ({rb.draws} draws, link "
            f"masses +-{100 * rb.mass_spread:g} %, seed {rb.seed}) as hard constraints, the cost the mean "
            "over the draws, the box requirement_box's (1.5 x the largest gains meeting the requirements)."
            + (filtered if cfg.filter.enabled else ""),
        ],
        "The unconstrained rows are the reference the price of deployability is taken against; they are "
        "not required to meet the margins. Every deployable row must meet them on every joint, case, "
        "corner and draw, with each tuned variable at least 2 % of its range from its box's bounds: "
        + _verdict(res),
        "## Tuned rows",
        "IAE, torque rate and cost on the scenario's own plant and disturbance; draws: the IAE mean over "
        "the robust draws; margins: the worst over joints, cases, corners and draws.",
        md_table(
            ["row", "problem", "Kp", "Kd", "filter [Hz]", "IAE [rad s]", "torque rate [N^2 m^2/s]", "cost"]
            + ["IAE on draws", "min PM [deg]", "min GM [dB]", "max Ms", "meets", "status"],
            (
                [r.row, r.problem, cell(r.gains[0]), cell(r.gains[1]), cell(r.cutoff), cell(r.iae())]
                + [cell(float(r.run.metric("torque_rate_sq")[0])), cell(res.cost(r)), cell(r.draw_iae.mean())]
                + [_worst(w, "phase_margin"), _worst(w, "gain_margin_db"), cell(float(w["ms"].max()), 3)]
                + ["yes" if r.meets(rq.build()) else "**no**", outcome(r.run)]
                for r in res.rows.values()
                for w in [r.worst()]
            ),
        ),
        "## The price of deployability in IAE",
        f"Each problem's IAE over the unconstrained row's (the fixed filter: {s.velocity_cutoff:g} Hz, "
        f"order {s.velocity_order}).",
        md_table(
            ["row", "IAE unconstrained", *(h for p in problems[1:] for h in (f"IAE {p}", "ratio"))],
            (
                [row, cell(res.get(row, UNCONSTRAINED).iae())]
                + [
                    v
                    for p in problems[1:]
                    for v in (cell(res.get(row, p).iae()), f"{price(res, p)[row]:.3f}")
                ]
                for row in TUNED
            ),
        ),
        "## Tuned gains against their boxes",
        md_table(
            ["row", "problem", "box", "distance to the nearer bound", "inside (>= 2 %)"],
            (
                [
                    r.row,
                    r.problem,
                    ", ".join(f"{NAMES[i]} [{cell(lo)}, {cell(hi)}]" for i, (lo, hi) in enumerate(r.box)),
                ]
                + [", ".join(f"{NAMES[i]} {100 * v:.1f} %" for i, v in enumerate(d))]
                + ["yes" if np.all(d >= INSIDE) else "**no**"]
                for r in res.rows.values()
                for d in [r.bound_distance()]
            ),
        ),
        "## Margins per joint and inertia case",
        "The worst over the scheduler's factor corners and the robust draws: phase margin [deg], gain "
        "margin [dB] (its magnitude), sensitivity peak Ms, at the min / median / max inertia.",
        md_table(
            ["row", "problem", "joint", "PM min/med/max", "GM min/med/max", "Ms min/med/max"],
            (
                [r.row, r.problem, j + 1]
                + [
                    " / ".join(
                        cell(float(w[k][j, c]), 3) if w["stable"][j, c] or k == "ms" else "unstable"
                        for c in range(len(CASES))
                    )
                    for k in ("phase_margin", "gain_margin_db", "ms")
                ]
                for r in res.rows.values()
                for w in [r.worst()]
                for j in range(n)
            ),
        ),
        f"Landscapes: {lp.kp_points} x {lp.kd_points} cells of the cost over both boxes, one batched "
        f"simulation per template; the phase-margin contours ({', '.join(f'{v:g}' for v in PM_CONTOURS)} "
        f"deg) and the stability boundary from the nominal plant's margins on a grid of "
        f"{lp.region_points - 1} steps over the deployable box and as many over both "
        "(landscape_*.png, landscape_*.csv).",
        "## Tuning",
        tuning_lines(
            {label: r.tuning for label, r in res.rows.items()}, [r.label for r in deployable_rows(res)]
        ),
    )
    return "\n".join([*lines, ""])


def tables(res: Table4V3Result) -> dict[str, Any]:
    """The files of the run by name: table4_v3.md, margins.csv (per row, joint and inertia case, the
    worst margins), the landscapes', every tuning's record and metrics.json."""
    rq, margins = res.config.requirements.build(), []
    for r in res.rows.values():
        m = r.worst()
        margins += [
            [r.row, r.problem, j + 1, case]
            + [repr(float(m[k][j, c])) for k in ("phase_margin", "gain_margin_db", "ms")]
            + [bool(m["stable"][j, c])]
            for j in range(m["stable"].shape[0])
            for c, case in enumerate(CASES)
        ]
    header = ["row", "problem", "joint", "case", "phase_margin_deg", "gain_margin_db", "ms", "stable"]
    rows = {
        label: {
            "kp": r.gains[0],
            "kd": r.gains[1],
            "velocity_cutoff_hz": r.cutoff,
            "IAE": r.iae(),
            "cost": res.cost(r),
            "IAE_draws": r.draw_iae,
            "bound_distance": r.bound_distance(),
            "meets_requirements": r.meets(rq),
            "deployable_and_inside": None if r.problem == UNCONSTRAINED else row_passes(res, r),
            "min_phase_margin_deg": float(r.worst()["phase_margin"].min()),
            "min_gain_margin_db": float(r.worst()["gain_margin_db"].min()),
            "max_ms": float(r.worst()["ms"].max()),
            "status": outcome(r.run),
        }
        for label, r in res.rows.items()
    }
    price_iae = {p: price(res, p) for p in _problems(res)[1:]}
    record = {"experiment": res.config.experiment, "rows": rows, "price_IAE": price_iae}
    return {
        "table4_v3.md": markdown(res),
        "margins.csv": csv_text(header, margins, lineterminator="\n"),
        **landscape_tables(res),
        **{
            f"tuning_{TUNED[r.row]}_{FILE_KEYS[r.problem]}.json": tuning_record(
                r.tuning, box=[list(b) for b in r.box]
            )
            for r in res.rows.values()
        },
        "metrics.json": record | {"requirements": rq.identity()},
    }


def figures(res: Table4V3Result, extra_formats: tuple[str, ...]) -> dict[str, Path]:
    """Per template, the cost landscape over both boxes with the phase-margin contours, the stability
    boundary, every problem's box and tuned point."""
    from armtune.plotting.requirements import plot_margin_landscape

    files = {}
    for row, key in TUNED.items():
        m = res.margin_maps[row]
        files[f"landscape_{key}"] = plot_margin_landscape(
            res.landscapes[row],
            res.out_dir / f"landscape_{key}.png",
            kp=m.kp,
            kd=m.kd,
            phase_margin=m.phase_margin,
            stable=m.stable,
            levels=PM_CONTOURS,
            tuned={p: res.get(row, p).gains for p in _problems(res)},
            boxes={p: res.get(row, p).box[:2] for p in _problems(res)},
            title=f"{res.config.optimizer.cost} + torque-rate cost, {row} template; phase margin and "
            "stability: the worst joint, inertia case and scheduler corner",
            extra_formats=extra_formats,
        )
    return files


run_table4_v3 = declare_run(
    "run_table4_v3",
    Table4V3Config,
    _run,
    files_writer(tables, figures),
    summary="Run (or resume) Table 4 v3 and write its tables and figures.",
    defaults="the realistic loop, the default requirements, 4 robust draws and the full budget",
    resume="every tuning from its checkpoint in ``out_dir/checkpoint``",
)
