"""The headline paper-vs-ours tables of each experiment, as plain data.

An experiment's full tables live in its own Markdown files (``table1.md``, ``table4.md``, ``ilc.md``);
this module picks the few rows a reader compares first (the paper's printed numbers beside ours) into
:class:`Headline` tables of preformatted cells, so that the terminal (Rich, at the CLI's edge), the
``summary.md`` files and the README render the same cells. A :class:`Summary` also carries the raw
key numbers for ``--json``. Both round-trip through JSON (``summary.json``), so a finished experiment
that ``--resume`` skips is summarised from disk.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune._io import fmt

if TYPE_CHECKING:
    from armtune.experiments.ilc import ILCExperimentResult
    from armtune.experiments.montecarlo import MonteCarloResult
    from armtune.experiments.montecarlo_v2 import MonteCarloV2Result
    from armtune.experiments.table1 import Table1Result
    from armtune.experiments.table4 import Table4Result
    from armtune.experiments.table4_v2 import Table4V2Result
    from armtune.experiments.table4_v3 import Table4V3Result
    from armtune.experiments.tuners import TunersResult

#: The algorithms of the paper's Table 1, in its order (the headline shows these; table1.md has all).
PAPER_ALGORITHMS = ("idbo", "dbo", "gwo", "bka")


@dataclass(frozen=True)
class Headline:
    """One small table: a title, column names, rows of formatted cells and notes below it."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"title": self.title, "columns": list(self.columns), "rows": [list(r) for r in self.rows]} | {
            "notes": list(self.notes)
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Headline:
        return cls(
            str(d["title"]),
            tuple(d["columns"]),
            tuple(tuple(r) for r in d["rows"]),
            tuple(d.get("notes", ())),
        )

    def markdown(self, level: int = 3) -> str:
        """A pipe table under a heading, then the notes."""
        esc = [[c.replace("|", "\\|") for c in row] for row in (self.columns, *self.rows)]
        lines = [f"{'#' * level} {self.title}", "", "| " + " | ".join(esc[0]) + " |"]
        lines.append("|" + "---|" * len(self.columns))
        lines += ["| " + " | ".join(r) + " |" for r in esc[1:]]
        for note in self.notes:
            lines += ["", note]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Summary:
    """The headline of one experiment run."""

    name: str
    id: str
    title: str
    budget: str
    tables: tuple[Headline, ...]
    numbers: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "id": self.id,
            "title": self.title,
            "budget": self.budget,
            "tables": [t.to_dict() for t in self.tables],
            "numbers": self.numbers,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Summary:
        return cls(
            d["name"],
            d["id"],
            d["title"],
            d["budget"],
            tuple(Headline.from_dict(t) for t in d["tables"]),
            dict(d.get("numbers", {})),
        )

    def markdown(self, level: int = 2) -> str:
        parts = [f"{'#' * level} {self.title} ({self.id}, {self.budget} budget)", ""]
        parts += [t.markdown(level + 1) for t in self.tables]
        return "\n".join(parts)


# --- Table 1 --------------------------------------------------------------------------------
def _shown(algorithms: Sequence[str]) -> list[str]:
    shown = [a for a in PAPER_ALGORITHMS if a in algorithms]
    return shown or list(algorithms[:4])


def _table1_rows(
    res: Table1Result,
    handling: str,
    key: str,
    target: tuple[str, Callable[[str, Mapping[str, Any]], float]],
    tail: Callable[[Mapping[str, Any]], list[str]],
    algs: Sequence[str],
    ref: str,
) -> tuple[tuple[tuple[str, ...], ...], dict[str, dict[str, float]]]:
    """One row per problem under ``handling``: the problem, its ``target`` value (name, and value of
    the problem and ``ref``'s row), each algorithm's ``key`` and ``ref``'s ``tail`` cells; and the
    same numbers by problem."""
    name, value = target
    rows, nums = [], {}
    for p in res.config.problems:
        r0 = res.row(handling, p, ref)
        best = {a: res.row(handling, p, a)[key] for a in algs}
        rows.append((p, fmt(value(p, r0), 10), *(fmt(v, 10) for v in best.values()), *tail(r0)))
        nums[p] = {name: value(p, r0)} | best
    return tuple(rows), nums


def table1_summary(res: Table1Result, budget: str) -> Summary:
    """Best value per problem under the paper's penalty (beside the paper's) and under Deb's rules."""
    from armtune.problems import get_problem

    cfg = res.config
    algs = _shown(cfg.algorithms)
    ref = "idbo" if "idbo" in cfg.algorithms else algs[0]
    tables, numbers = [], {"runs": cfg.runs, "evals": cfg.evals, "seed": cfg.seed}
    budget_note = (
        f"{cfg.runs} runs x {cfg.evals} evaluations per cell, seed {cfg.seed}; all {len(cfg.algorithms)} "
        "algorithms, means, medians and tests in table1.md."
    )
    if "paper-penalty" in cfg.handling:
        rows, nums = _table1_rows(
            res,
            "paper-penalty",
            "best_fitness",
            ("paper", lambda p, r0: r0["paper_value"]),
            lambda r0: [fmt(r0["rel_error_vs_paper"], 3), "yes" if r0["feasible_at_best_fitness"] else "no"],
            algs,
            ref,
        )
        tables.append(
            Headline(
                "Table 1 under the paper's penalty f + 1000 sum max(0, g)^2 (its formulations): best value",
                ("problem", "paper (I-DBO)", *algs, f"{ref} vs paper", f"{ref} design feasible"),
                rows,
                (budget_note,),
            )
        )
        numbers["paper-penalty"] = nums
    if "deb" in cfg.handling:
        rows, nums = _table1_rows(
            res,
            "deb",
            "best",
            ("known_optimum", lambda p, r0: get_problem(p).f_opt),
            lambda r0: [fmt(r0["gap_to_optimum"], 3), f"{r0['feasible_runs']}/{r0['runs']}"],
            algs,
            ref,
        )
        tables.append(
            Headline(
                "Table 1 under the feasibility rules (standard formulations): best f over feasible runs",
                ("problem", "known optimum", *algs, f"{ref} gap", f"{ref} feasible runs"),
                rows,
                (
                    "The paper prints penalised values of its own formulations (table above); here the "
                    "standard problems are solved with Deb's rules and compared with their known optima.",
                ),
            )
        )
        numbers["deb"] = nums
    return Summary(
        "table1",
        cfg.experiment,
        "Table 1: optimisers on four engineering problems",
        budget,
        tuple(tables),
        numbers,
    )


# --- Table 4 --------------------------------------------------------------------------------
def table4_summary(res: Table4Result, budget: str) -> Summary:
    """Totals over the joints (beside the paper's on the paper's scenario), the tuned gains and the
    orderings."""
    from armtune.experiments.paper import is_paper_scenario, scenario_words
    from armtune.experiments.table4 import PAPER_GAINS, PAPER_TABLE4, ROWS, ordering, outcome, step_note

    cfg = res.config
    o = cfg.optimizer
    paper = is_paper_scenario(cfg)
    n = len(res.per_joint("PD", "IAE"))
    rows, numbers = [], {}
    for row in reversed(ROWS):
        p = PAPER_TABLE4[row]
        rob = res.robustness.get(row) if res.robustness else None
        spread = f"{fmt(rob['IAE'].mean())} +- {fmt(rob['IAE'].std(), 2)}" if rob is not None else "-"
        if rob is not None and not rob["ok"].all():
            spread += f" ({int(len(rob['ok']) - rob['ok'].sum())}/{len(rob['ok'])} stopped)"
        state = outcome(res.paper_run[row])
        label = row if state == "ok" else f"{row} ({state})"
        ours = (fmt(res.total(row, "ISE")), fmt(res.total(row, "IAE")), fmt(res.total(row, "IAE_sum")))
        if paper:
            rows.append((label, fmt(p["ISE"]), ours[0], fmt(p["IAE"]), ours[1], ours[2], spread))
        else:
            rows.append((label, *ours, spread))
        numbers[row] = {m: res.total(row, m) for m in ("ISE", "IAE", "ISE_sum", "IAE_sum")}
        if paper:
            numbers[row] |= {"paper_ISE": p["ISE"], "paper_IAE": p["IAE"]}
        if rob is not None:
            numbers[row] |= {
                "robustness_IAE_mean": float(rob["IAE"].mean()),
                "robustness_IAE_std": float(rob["IAE"].std()),
            }
    kp, kd = (float(v) for v in res.tuning.x[:2])
    ratio = res.total("PD", "IAE") / res.total("DBO-fuzzy-PD", "IAE")
    paper_ratio = PAPER_TABLE4["PD"]["IAE"] / PAPER_TABLE4["DBO-fuzzy-PD"]["IAE"]
    checks = ordering(res)
    held = [k.split(": ")[0] for k, v in checks.items() if v]
    failed = [k.split(": ")[0] for k, v in checks.items() if not v]
    notes = [
        f"ISE [rad^2 s] and IAE [rad s] are integrals over the {res.scenario.reference.duration:g} s motion; "
        f"IAE_sum [rad] is the per-sample sum at {1e-3 / cfg.simulation.dt:g} kHz that the authors' code "
        f"minimises. Robustness: {cfg.robustness.seeds} disturbance draws x "
        f"+-{100 * cfg.robustness.mass_spread:g} % link mass, same gains.",
        f"Tuned base gains ({o.name}, population {o.population}, {o.iterations} iterations): "
        + (
            f"Kp = {kp:.4g}, Kd = {kd:.4g}; paper: Kp = {PAPER_GAINS[0]}, Kd = {PAPER_GAINS[1]}. PD / "
            f"DBO-fuzzy-PD total IAE: ours {ratio:.2f}, paper {paper_ratio:.2f}."
            if paper
            else f"Kp = {kp:.4g}, Kd = {kd:.4g}. PD / DBO-fuzzy-PD total IAE: {ratio:.2f}."
        ),
        "Ordering DBO-fuzzy-PD < fuzzy-PD < PD: "
        + (f"holds for {'; '.join(held)}" if held else "holds nowhere")
        + (f"; does not hold for {'; '.join(failed)}." if failed else "."),
    ]
    note = step_note(list(res.paper_run.values()))
    if note:
        notes.insert(0, note)
    numbers |= {"tuned_gains": [kp, kd]}
    if paper:
        numbers["paper_gains"] = list(PAPER_GAINS)
    numbers["ordering"] = checks
    if paper:
        title = "Table 4: totals over the six joints under disturbance"
        columns = ("ISE paper", "ISE ours", "IAE paper", "IAE ours", "IAE_sum ours")
    else:
        title = f"Table 4: totals over the {scenario_words(cfg, n)}, under disturbance"
        columns = ("ISE", "IAE", "IAE_sum")
    table = Headline(title, ("controller", *columns, "IAE over realisations"), tuple(rows), tuple(notes))
    return Summary(
        "table4", cfg.experiment, "Table 4: PD, fuzzy-PD and DBO-fuzzy-PD", budget, (table,), numbers
    )


# --- Table 4 v2 -----------------------------------------------------------------------------
def table4_v2_summary(res: Table4V2Result, budget: str) -> Summary:
    """The rows beside the paper's, what scheduling adds on top of gain, the tuned gains against the
    box and the landscape (with the edge flag), and the paper plant beside the paper's Table 4."""
    from armtune.experiments.paper import is_paper_scenario, scenario_words
    from armtune.experiments.table4 import PAPER_TABLE4
    from armtune.experiments.table4_v2 import (
        ROWS,
        edge_flags,
        outcome,
        paper_plant_rows,
        scheduling_gains,
        stability_limits,
    )

    cfg, o = res.config, res.config.optimizer
    on_paper = is_paper_scenario(cfg)
    n = len(res.per_joint("PD", "IAE"))
    paper = {"PD": "PD", "fuzzy-PD": "fuzzy-PD", "DBO-fuzzy-PD": "DBO-fuzzy-PD"}
    rows, numbers = [], {}
    for row in ROWS:
        p = PAPER_TABLE4.get(paper.get(row, ""), {})
        state = outcome(res.runs[row])
        rob = res.robustness.get(row) if res.robustness else None
        rows.append(
            (
                row if state == "ok" else f"{row} ({state})",
                *((fmt(p.get("IAE")),) if on_paper else ()),
                fmt(res.total(row, "IAE")),
                fmt(res.total(row, "ISE")),
                fmt(res.total(row, "torque_rate_sq"), 3),
                fmt(res.cost(row)),
                f"{fmt(rob['IAE'].mean())} +- {fmt(rob['IAE'].std(), 2)}" if rob is not None else "-",
            )
        )
        numbers[row] = {
            "IAE": res.total(row, "IAE"),
            "ISE": res.total(row, "ISE"),
            "torque_rate_sq": res.total(row, "torque_rate_sq"),
            "cost": res.cost(row),
        }
    g = scheduling_gains(res)
    edges = edge_flags(res)
    lim = stability_limits(res)
    s = cfg.simulation.sensing
    flagged = [r for r, e in edges.items() if e["on_edge"]]
    notes = [
        f"Realistic loop: velocity {s.velocity} + {s.velocity_cutoff:g} Hz low-pass (order "
        f"{s.velocity_order}), "
        f"delay {s.delay} samples, actuator lag {s.actuator_tau * 1e3:g} ms. Cost {o.cost} + "
        f"{o.torque_rate_weight:g} x torque-rate integral; {o.name}, population {o.population}, "
        f"{o.iterations} iterations, box Kp [{o.kp_bounds[0]:g}, {o.kp_bounds[1]:g}] x Kd "
        f"[{o.kd_bounds[0]:g}, {o.kd_bounds[1]:g}] (stable Kp up to {fmt(lim['kp_max'])}, Kd up to "
        + (
            f"{fmt(lim['kd_max'])}: beyond the paper's [0, 200]^2 in Kp)."
            if on_paper
            else f"{fmt(lim['kd_max'])})."
        ),
        "What fuzzy scheduling adds on top of gain (IAE): fuzzy-PD vs PD "
        f"{100 * g['fuzzy_vs_PD_IAE']:+.1f} %, fuzzy-PD vs its equivalent PD "
        f"{100 * g['fuzzy_vs_equivalent_IAE']:+.1f} %; "
        f"DBO-fuzzy-PD vs the best fixed PD {100 * g['dbo_fuzzy_vs_best_fixed_IAE']:+.1f} % (cost "
        f"{100 * g['dbo_fuzzy_vs_best_fixed_cost']:+.1f} %).",
        "Tuned base gains: "
        + "; ".join(
            f"{r} Kp = {fmt(e['kp'])}, Kd = {fmt(e['kd'])} ({100 * min(e['bound_distance']):.1f} % "
            f"of the range "
            f"from the nearest bound, grid minimum ({fmt(e['grid_minimum'][0])}, "
            f"{fmt(e['grid_minimum'][1])}), "
            f"{e['grid_cells_from_tuned']} cell(s) away)"
            for r, e in edges.items()
        )
        + ". "
        + (
            f"EDGE FLAG: {', '.join(flagged)} within 1 % of a bound of the box."
            if flagged
            else "No optimum within 1 % of a bound."
        ),
    ]
    pm, gm = float(np.nanmin(res.margins.phase_margin)), float(np.nanmin(res.margins.gain_margin))
    notes.append(
        f"Margins at the DBO-fuzzy-PD base gains (linearised loop): smallest phase margin {fmt(pm, 3)} deg, "
        f"gain margin {fmt(gm, 3)}"
        + (
            ": the optimum hugs the lower-Kd stability edge (this cost does not value damping)."
            if pm < 30.0
            else "."
        )
    )
    numbers |= {"scheduling": g, "edges": edges, "stability": lim | {"phase_margin": pm, "gain_margin": gm}}
    tables = [
        Headline(
            "Table 4 v2: the realistic loop, totals over the six joints"
            if on_paper
            else f"Table 4 v2: the realistic loop, totals over the {scenario_words(cfg, n)}",
            (
                "controller",
                *(("IAE paper", "IAE ours", "ISE ours") if on_paper else ("IAE", "ISE")),
                "torque rate",
                "cost",
                "IAE over realisations",
            ),
            tuple(rows),
            tuple(notes),
        )
    ]
    if res.paper_plant:
        pp = paper_plant_rows(res)
        p = PAPER_TABLE4
        prow = [
            (
                r["row"] if r["status"] == "ok" else f"{r['row']} ({r['status']})",
                fmt(r["ISE"]),
                fmt(r["IAE"]),
                f"{100 * r['joint6_IAE_share']:.0f} %",
                fmt(r["ISE_over_IAE"], 3),
            )
            for r in pp
        ]
        prow += (
            []
            if not on_paper
            else [
                (
                    "paper: PD",
                    fmt(p["PD"]["ISE"]),
                    fmt(p["PD"]["IAE"]),
                    f"{100 * p['PD']['IAE_joint6'] / p['PD']['IAE']:.0f} %",
                    fmt(p["PD"]["ISE"] / p["PD"]["IAE"], 3),
                ),
                (
                    "paper: fuzzy-PD",
                    fmt(p["fuzzy-PD"]["ISE"]),
                    fmt(p["fuzzy-PD"]["IAE"]),
                    "-",
                    fmt(p["fuzzy-PD"]["ISE"] / p["fuzzy-PD"]["IAE"], 3),
                ),
                (
                    "paper: DBO-fuzzy-PD",
                    fmt(p["DBO-fuzzy-PD"]["ISE"]),
                    fmt(p["DBO-fuzzy-PD"]["IAE"]),
                    f"{100 * p['DBO-fuzzy-PD']['IAE_joints'][-1] / p['DBO-fuzzy-PD']['IAE']:.0f} %",
                    fmt(p["DBO-fuzzy-PD"]["ISE"] / p["DBO-fuzzy-PD"]["IAE"], 3),
                ),
            ]
        )
        c = cfg.paper_plant
        tables.append(
            Headline(
                "The paper's plant explained: no armature, no unmodelled friction, forces at a tool offset",
                ("row", "ISE", "IAE", f"joint {n} share of IAE", "ISE / IAE [rad]"),
                tuple(prow),
                (
                    f"Armature {c.armature:g}, friction {c.viscous:g}/{c.coulomb:g}, the paper's "
                    f"ideal sensing, "
                    f"the 'paper' forces applied at {c.tool_offset} m from the flange (flange frame), "
                    f"{c.dt * 1e3:g} ms; PD at Kp = {cfg.controller.kp:g}, Kd = {cfg.controller.kd:g} and at "
                    "the paper's gains (120.28, 157.92).",
                ),
            )
        )
        numbers["paper_plant"] = pp
    return Summary(
        "table4-v2",
        cfg.experiment,
        "Table 4 v2: realistic loop, fair comparisons, paper plant",
        budget,
        tuple(tables),
        numbers,
    )


# --- ILC ------------------------------------------------------------------------------------
def ilc_summary(res: ILCExperimentResult, budget: str) -> Summary:
    """Trial 1 against the last trial, for the per-joint gains and the paper's shared gain pair."""
    cfg = res.config
    trials = cfg.learning.trials
    verdicts = res.verdicts()
    rows = []
    for name, r in (("per-joint gains", res.learned), ("shared scalar pair (paper's style)", res.shared)):
        v = verdicts["per-joint gains" if r is res.learned else "shared scalar pair"]
        rel = v["final_iae_relative"]
        rows.append(
            (
                name,
                f"{v['trials_ok']}/{trials}",
                fmt(r.iae[0]),
                fmt(r.iae[-1]),
                f"{100 * rel:.3g} %" if np.isfinite(rel) else "diverged",
                fmt(v["iae_monotone"]),
                fmt(v["V_monotone"]),
            )
        )
    table = Headline(
        f"Iterative learning (eq. 17): IAE [rad s] over {trials} trials of the circle",
        (
            "gains",
            "trials ok",
            "IAE trial 1",
            f"IAE trial {trials}",
            "last / first",
            "IAE falls every trial",
            "V falls every trial",
        ),
        tuple(rows),
        (
            "The paper claims the error falls trial after trial (its Lyapunov argument, eq. 20-28) and "
            "prints no numbers; the shared pair is its tuned Kp = 120.28, Kd = 157.92 for every joint.",
        ),
    )
    numbers = {"iae": [float(x) for x in res.learned.iae], "iae_shared": [float(x) for x in res.shared.iae]}
    return Summary(
        "ilc",
        cfg.experiment,
        "Iterative learning control",
        budget,
        (table,),
        numbers | {"verdicts": verdicts},
    )


# --- Monte-Carlo ----------------------------------------------------------------------------
def _with_interval(v: Mapping[str, float]) -> str:
    """``value [ci_low, ci_high]`` of a statistic with its interval."""
    return f"{fmt(v['value'])} [{fmt(v['ci_low'])}, {fmt(v['ci_high'])}]"


def _orderings_headline(title: str, orderings: Mapping[str, Mapping[str, Any]], conf: str) -> Headline:
    """How often each ordering of the IAE holds across the draws: its count, probability and exact
    binomial interval at confidence ``conf`` (a label, ``"95 %"``)."""
    return Headline(
        f"{title}: how often each ordering of the IAE holds across the draws",
        ("event", "draws", "probability", f"{conf} interval (exact binomial)"),
        tuple(
            (
                name,
                f"{v['count']}/{v['n']}",
                f"{v['probability']:.4f}",
                f"[{v['ci_low']:.4f}, {v['ci_high']:.4f}]",
            )
            for name, v in orderings.items()
        ),
    )


def montecarlo_summary(res: MonteCarloResult, budget: str) -> Summary:
    """Per controller the IAE's mean, p95 and CVaR_95 with intervals; the ordering's probability."""
    from armtune.analysis.risk import STATISTICS
    from armtune.campaign.montecarlo import statistics_label
    from armtune.experiments.montecarlo import ORDER_EVENT, ROWS

    cfg, m = res.config, res.config.montecarlo
    labels = statistics_label(cfg)

    rows = tuple(
        (
            row,
            *(_with_interval(res.statistics[row][s]) for s in STATISTICS),
            f"{int(res.ok[row].sum())}/{m.draws}",
        )
        for row in reversed(ROWS)
    )
    conf = f"{100 * m.confidence:g} %"
    table = Headline(
        f"Monte-Carlo: IAE [rad s] over {m.draws} disturbance and +-{100 * m.mass_spread:g} % mass draws",
        ("controller", *(labels[s] for s in STATISTICS), "runs ok"),
        rows,
        (
            f"In brackets: {conf} paired bootstrap intervals ({m.bootstrap} resamples). Motion: "
            f"{cfg.motion.kind}, {res.scenario.reference.duration:g} s. The controllers are Table 4's, "
            f"tuned again from the same sections (Kp = {res.tuning.x[0]:.4g}, Kd = {res.tuning.x[1]:.4g}).",
        ),
    )
    orders = _orderings_headline("Monte-Carlo", res.orderings, conf)
    numbers = {
        "draws": m.draws,
        "statistics": res.statistics,
        "orderings": res.orderings,
        "p_order": res.orderings[ORDER_EVENT]["probability"],
        "tuned_gains": [float(v) for v in res.tuning.x[:2]],
    }
    return Summary(
        "montecarlo",
        cfg.experiment,
        "Monte-Carlo robustness of Table 4's controllers",
        budget,
        (table, orders),
        numbers,
    )


def montecarlo_v2_summary(res: MonteCarloV2Result, budget: str) -> Summary:
    """Per controller the IAE's mean, p95 and CVaR_95 with intervals and the probability of meeting
    the margins; the orderings' probabilities."""
    from armtune.analysis.risk import STATISTICS
    from armtune.campaign.montecarlo import statistics_label
    from armtune.experiments.montecarlo_v2 import ROWS

    cfg, m, rq = res.config, res.config.montecarlo, res.config.requirements
    labels = statistics_label(cfg)  # type: ignore[arg-type]
    conf = f"{100 * m.confidence:g} %"

    def prob(v: Mapping[str, float]) -> str:
        return f"{v['probability']:.3f} [{v['ci_low']:.3f}, {v['ci_high']:.3f}]"

    table = Headline(
        f"Monte-Carlo v2: IAE [rad s] and margins on the realistic loop over {m.draws} disturbance and "
        f"+-{100 * m.mass_spread:g} % mass draws",
        (
            "controller",
            *(labels[s] for s in STATISTICS),
            "runs ok",
            "worst PM median [deg]",
            f"P(PM >= {rq.phase_margin_min:g}, |GM| >= {rq.gain_margin_min:g} dB)",
        ),
        tuple(
            (
                row,
                *(_with_interval(res.statistics[row][s]) for s in STATISTICS),
                f"{int(res.draws['ok'][row].sum())}/{m.draws}",
                fmt(float(np.median(res.draws["PM"][row]))),
                prob(res.within[row]),
            )
            for row in ROWS
        ),
        (
            f"In brackets: {conf} paired bootstrap intervals ({m.bootstrap} resamples) of the IAE, {conf} "
            "Wilson intervals of the probability. The margins are each draw's worst over the joints at their "
            "smallest, median and largest inertia along the path (a fuzzy-PD at its factor corners). "
            f"Motion: {cfg.motion.kind}, {res.scenario.reference.duration:g} s; the deployable rows are "
            "tuned under the same requirements.",
        ),
    )
    orders = _orderings_headline("Monte-Carlo v2", res.orderings, conf)
    numbers = {
        "draws": m.draws,
        "statistics": res.statistics,
        "within_requirements": res.within,
        "orderings": res.orderings,
        "tuned_gains": {row: [float(v) for v in t.x[:2]] for row, t in res.tunings.items()},
    }
    return Summary(
        "montecarlo-v2",
        cfg.experiment,
        "Monte-Carlo robustness on the realistic loop",
        budget,
        (table, orders),
        numbers,
    )


# --- tuner comparison ------------------------------------------------------------------------
#: What the quick budget of the shipped tuners.toml leaves out (said under its tables).
TUNERS_QUICK_NOTE = (
    "Quick budget: a 3 s Cartesian circle, 2-D and 12-D spaces, 60 simulations, 3 seeds, I-DBO, the "
    "non-pinning I-DBO, PSO and random search. It leaves out DBO, GWO, BKA, DE, CMA-ES, TPE, GP, the "
    "rule-level space and the 330 and 3,000 budgets (the full budget has them, 10 seeds each); with 3 "
    "seeds no Wilcoxon test can reach 5 %."
)


#: The verdict table's title (the README's headline picks it by this prefix).
VERDICT_TITLE = "Tuner comparison verdict"


def tuners_v2_summary(res: TunersResult, budget: str) -> Summary:
    """The deployable comparison at its largest budget: the verdict (one sentence per space), then per
    space the median final cost with its IQR, Friedman ranks, and each reference's Wilcoxon-Holm tests."""
    from armtune.experiments.tuners import SPACE_TITLES, AblationConfig, statistics_table, vs_cell

    cfg = res.config
    what = "I-DBO ablation" if isinstance(cfg, AblationConfig) else "Tuner comparison"
    c = cfg.comparison
    b = max(c.budgets)
    refs = cfg.references()
    verdict_rows, tables = [], []
    numbers: dict[str, Any] = {"seeds": c.seeds, "budgets": list(c.budgets), "references": refs}
    for s in c.spaces:
        key = f"{s}/{b}"
        fr = res.tests["friedman"].get(key)
        table = statistics_table(res, s, b)
        dim = res.row(s, b, c.algorithms[0])["dim"]
        ranks = {r["algorithm"]: r["mean_rank"] for r in table}
        verdict_rows.append(
            (
                f"{SPACE_TITLES[s]} ({dim}-D)",
                table[0]["algorithm"],
                fmt(fr["pvalue"], 2) if fr else "-",
                *(fmt(ranks[r], 3) for r in refs),
                res.tests["verdict"][key][c.reference],
            )
        )
        rows = []
        for r in table:
            row = res.row(s, b, r["algorithm"])
            rows.append(
                (
                    r["algorithm"],
                    f"{fmt(row['median'])} [{fmt(row['q25'], 3)}, {fmt(row['q75'], 3)}]",
                    f"{row['feasible_runs']}/{row['runs']}",
                    fmt(r["mean_rank"], 3),
                    *(vs_cell(res, key, ref, r["algorithm"]) for ref in refs),
                )
            )
        tables.append(
            Headline(
                f"{what} on the deployable problem, {SPACE_TITLES[s]} ({dim}-D)",
                (
                    "algorithm",
                    "median cost [IQR]",
                    "feasible runs",
                    "mean rank",
                    *(f"{r} vs it" for r in refs),
                ),
                tuple(rows),
                tuple(res.tests["verdict"][key][r] for r in refs),
            )
        )
        numbers[s] = {
            "friedman_p": fr["pvalue"] if fr else None,
            "mean_ranks": ranks,
            "verdict": res.tests["verdict"][key],
        }
    kind = "tuners" if what == "Tuner comparison" else "variants"
    note = (
        f"{len(c.algorithms)} {kind}, {b} simulations per run, {c.seeds} seeds paired by seed, on "
        f"{cfg.requirements().describe()}, ranked by Deb's rules; Friedman over the seeds, Wilcoxon "
        "signed-rank of each reference against every other tuner, Holm-corrected, at 5 %. Costs over the "
        "runs that end feasible. Every curve and test in tuners.md."
    )
    head = Headline(
        f"{VERDICT_TITLE if what == 'Tuner comparison' else what + ' verdict'} ({budget} budget)",
        ("space", "best mean rank", "Friedman p", *(f"{r} mean rank" for r in refs), "verdict"),
        tuple(verdict_rows),
        (note,) + ((TUNERS_V2_QUICK_NOTE,) if budget == "quick" else ()),
    )
    return Summary(
        cfg.experiment.rsplit("-v", 1)[0],
        cfg.experiment,
        f"{what} on the deployable problem",
        budget,
        (head, *tables),
        numbers,
    )


#: What the quick budget of the shipped tuners-v2.toml leaves out.
TUNERS_V2_QUICK_NOTE = (
    "Quick budget: the 2-D space, 40 simulations, 3 seeds, a few algorithms: no Wilcoxon test can reach 5 %, "
    "so the verdict shows the machinery; 'armtune reproduce --budget standard' runs the verdict."
)


def tuners_summary(res: TunersResult, budget: str) -> Summary:
    """Per space, at the largest budget: the statistics table (final cost, Friedman rank, Wilcoxon-Holm)."""
    from armtune.experiments.tuners import SPACE_TITLES, statistics_table

    cfg = res.config
    if cfg.requirements() is not None:
        return tuners_v2_summary(res, budget)
    c = cfg.comparison
    b = max(c.budgets)
    ref = c.reference
    tables, numbers = [], {"seeds": c.seeds, "budgets": list(c.budgets), "reference": ref}
    for s in c.spaces:
        rows, nums = [], {}
        for r in statistics_table(res, s, b):
            row = res.row(s, b, r["algorithm"])
            vs = "-" if r["verdict"] == "reference" else f"{r['verdict']} (p = {fmt(r['pvalue_holm'], 2)})"
            rows.append(
                (
                    r["algorithm"],
                    fmt(row["median"]),
                    fmt(row["best"]),
                    fmt(row["worst"]),
                    fmt(r["mean_rank"], 3),
                    vs,
                )
            )
            nums[r["algorithm"]] = {
                "median": row["median"],
                "best": row["best"],
                "mean_rank": r["mean_rank"],
                "pvalue_holm": r["pvalue_holm"],
            }
        fr = res.tests["friedman"].get(f"{s}/{b}")
        notes = [
            f"Final cost ({c.cost} + {c.torque_rate_weight:g} x torque rate) after {b} simulations, "
            f"{c.seeds} seeds per algorithm; mean Friedman rank (1 = best)"
            + (f", Friedman p = {fmt(fr['pvalue'], 3)}" if fr else "")
            + f"; '{ref} vs it': Wilcoxon signed-rank, paired by seed, Holm-corrected ({ref} better, "
            "worse or no significant difference at 5 %). Every budget, curve and test in tuners.md."
        ]
        if budget == "quick":
            notes.append(TUNERS_QUICK_NOTE)
        tables.append(
            Headline(
                f"Tuner comparison, {SPACE_TITLES[s]} ({res.row(s, b, c.algorithms[0])['dim']}-D)",
                ("algorithm", "median cost", "best", "worst", "mean rank", f"{ref} vs it"),
                tuple(rows),
                tuple(notes),
            )
        )
        numbers[s] = nums
    return Summary(
        "tuners", cfg.experiment, "Tuner comparison on the tuning problem", budget, tuple(tables), numbers
    )


def summary_markdown(summaries: Sequence[Summary], title: str = "", preamble: str = "") -> str:
    """``summary.md``: a title, a preamble and every experiment's headline tables."""
    parts = []
    if title:
        parts += [f"# {title}", ""]
    if preamble:
        parts += [preamble, ""]
    parts += [s.markdown(2) for s in summaries]
    return "\n".join(parts)


__all__ = [
    "PAPER_ALGORITHMS",
    "Headline",
    "Summary",
    "fmt",
    "ilc_summary",
    "montecarlo_summary",
    "montecarlo_v2_summary",
    "summary_markdown",
    "table1_summary",
    "table4_summary",
    "table4_v2_summary",
    "tuners_summary",
]


def table4_v3_summary(res: Table4V3Result, budget: str) -> Summary:
    """The headline: the tuned rows on both problems with their worst margins, the price of
    deployability and the gains' distance to their boxes."""
    from armtune.experiments.table4_v3 import FILTERED, TUNED, _problems, _verdict, price

    cfg, rq = res.config, res.config.requirements.build()
    rows, numbers = [], {}
    for label, r in res.rows.items():
        w = r.worst()
        d = r.bound_distance()
        rows.append(
            (
                r.row,
                r.problem,
                fmt(r.gains[0]),
                fmt(r.gains[1]),
                fmt(r.cutoff),
                fmt(r.iae()),
                fmt(float(r.draw_iae.mean())),
                fmt(float(w["phase_margin"].min()), 3) if w["stable"].all() else "unstable",
                fmt(float(w["gain_margin_db"].min()), 3) if w["stable"].all() else "unstable",
                fmt(float(w["ms"].max()), 3),
                "yes" if r.meets(rq) else "no",
                f"{100 * float(d.min()):.1f} %",
            )
        )
        numbers[label] = {
            "kp": r.gains[0],
            "kd": r.gains[1],
            "IAE": r.iae(),
            "min_phase_margin_deg": float(w["phase_margin"].min()),
            "min_gain_margin_db": float(w["gain_margin_db"].min()),
            "max_ms": float(w["ms"].max()),
        }
    problems = _problems(res)
    numbers["price_IAE"] = {p: price(res, p) for p in problems[1:]}
    o, rb = cfg.optimizer, cfg.robust
    notes = (
        f"Realistic loop of table4-v2; {o.name}, population {o.population}, {o.iterations} iterations for "
        f"every row. Deployable: PM >= {rq.phase_margin_min:g} deg, GM >= {rq.gain_margin_min:g} dB on every "
        f"joint, inertia case, scheduler corner and robust draw ({rb.draws} draws, masses "
        f"+-{100 * rb.mass_spread:g} %), hard constraints, box from the requirements. Margins: the worst "
        "loop; bound distance: the nearer bound of the row's box, a fraction of its range.",
        "The price of deployability in IAE (over the unconstrained row's): "
        + "; ".join(
            f"{p}: " + ", ".join(f"{row} {v:.2f}x" for row, v in price(res, p).items()) for p in problems[1:]
        )
        + f" (fixed filter {cfg.simulation.sensing.velocity_cutoff:g} Hz; tuned: "
        + ", ".join(f"{row} {fmt(res.get(row, FILTERED).cutoff)} Hz" for row in TUNED if FILTERED in problems)
        + ").",
        "The unconstrained rows are the reference the price is taken against, not required to meet the "
        "margins; every deployable row must, >= 2 % inside its box: " + _verdict(res),
    )
    table = Headline(
        "Table 4 v3: the tuned rows with and without the margin requirements",
        (
            "row",
            "problem",
            "Kp",
            "Kd",
            "filter [Hz]",
            "IAE",
            "IAE on draws",
            "min PM [deg]",
            "min GM [dB]",
            "max Ms",
            "meets",
            "from bound",
        ),
        tuple(rows),
        notes,
    )
    return Summary(
        "table4-v3", cfg.experiment, "Table 4 v3: the deployable problem", budget, (table,), numbers
    )
