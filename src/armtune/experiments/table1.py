"""The paper's Table 1, redone: I-DBO against DBO, GWO, BKA, PSO, SciPy DE and CMA-ES on the four
engineering problems, under the feasibility rules (standard formulations, true objective over feasible
runs) and under the paper's penalty (the paper's formulations, penalised values beside the paper's).

A grid of :mod:`armtune.optim` runs (:func:`~armtune.campaign.grid.declare_grid_run`): every run is
``minimize(problem, algorithm, rng=..., max_evals=..., handling=...)`` with run ``i`` seeded by
``SeedSequence(seed).spawn(runs)[i]`` (the same child for every algorithm, so runs pair by seed).

Outputs in ``out_dir``: ``config.json`` (resolved configuration, algorithm and handling parameters,
versions), ``table1.csv`` (one row per handling, problem and algorithm; an empty cell where no value
applies, see :data:`NO_VALUE`), ``runs.csv`` (one row per run), ``tests.json`` (Friedman and Wilcoxon),
``table1.md`` (the tables with the paper's values and a closing note), and the figures
``fig3_initial_population.png``, ``fig4_convergence_factor.png``, ``fig5_convergence_<handling>.png``.
The wall time of each cell is :meth:`Table1Result.timing` (a results folder's manifest records it).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import Field, ValidationError, ValidationInfo, field_validator

from armtune._io import fmt
from armtune.analysis.comparison import block_tests, verdict_groups, vs_text
from armtune.analysis.comparison_tables import GridResult, grid_rows, no_nan, wall_time_note
from armtune.analysis.tables import friedman_line, md_table
from armtune.campaign import Seed, task_rng
from armtune.campaign.grid import GridExperiment, declare_grid_run
from armtune.errors import ConfigError
from armtune.optim import GoodPointSetWarning, Result, algorithm_names, get_algorithm, get_handling, minimize
from armtune.optim.problem import FEASIBILITY_TOL, HANDLING_NAMES
from armtune.optim.stats import scores, summarize
from armtune.problems import TABLE1_PROBLEMS, engineering_names, get_problem
from armtune.sections import NonNegativeInt, PositiveInt, Section, describe_error, members

EXPERIMENT_ID = "table1-v3"
#: Earlier versions this code still runs, with the algorithm keywords that define them: table1-v2's
#: CMA-ES has the ``cmaes`` package's step-size rule (v3: pycma's, see :class:`armtune.optim.cma.CMAState`).
#: table1-v1's pycma engine is the algorithm ``cmaes-pycma``.
EARLIER: Mapping[str, Mapping[str, Mapping[str, Any]]] = {"table1-v2": {"cmaes": {"step_size": "cmaes"}}}
DEFAULT_SEED = 20250331
DEFAULT_ALGORITHMS = ("idbo", "dbo", "gwo", "bka", "pso", "de", "cmaes", "idbo-gps-only", "idbo-sine-only")
DEFAULT_HANDLING = ("deb", "paper-penalty")
#: Algorithms whose population size is left to the library's default (SciPy 15 d, cma 4 + 3 ln d).
OWN_POPULATION = ("de", "cmaes", "cmaes-pycma")
ABLATION = ("dbo", "idbo-gps-only", "idbo-sine-only", "idbo")


def formulation_for(handling: str) -> str:
    """The paper's penalty runs on the paper's formulations; every other handling on the standard ones."""
    return "paper" if handling == "paper-penalty" else "standard"


class BenchmarkSection(Section):
    """Table 1: every optimiser on the engineering problems, equal evaluations, runs paired by seed."""

    runs: PositiveInt = Field(30, description="independent runs per algorithm, problem and handling")
    evals: Annotated[int, Field(ge=10)] = Field(15000, description="objective evaluations per run")
    seed: NonNegativeInt = Field(DEFAULT_SEED, description="run i uses SeedSequence(seed).spawn(runs)[i]")
    pop_size: Annotated[int, Field(ge=4)] = Field(30, description="population (DE, CMA-ES: own)")
    algorithms: list[str] = Field(list(DEFAULT_ALGORITHMS), min_length=1, description="registered algorithms")
    problems: list[str] = Field(list(TABLE1_PROBLEMS), min_length=1, description="engineering problems")
    handling: list[str] = Field(
        list(DEFAULT_HANDLING),
        min_length=1,
        description="constraint handling: deb, paper-penalty, penalty, death",
    )

    @field_validator("algorithms", "problems", "handling", mode="before")
    @classmethod
    def _as_list(cls, value: Any) -> Any:
        return list(value) if isinstance(value, tuple) else value

    @field_validator("algorithms", "problems", "handling")
    @classmethod
    def _members(cls, value: list[str], info: ValidationInfo) -> list[str]:
        allowed = {"algorithms": algorithm_names, "problems": engineering_names}
        return members(value, allowed.get(str(info.field_name), lambda: HANDLING_NAMES)())


class Table1Config(BenchmarkSection):
    """A Table 1 experiment: the ``[benchmark]`` section and the versioned id, :data:`EXPERIMENT_ID` or
    one of :data:`EARLIER` (a bad value is a one-line :class:`~armtune.errors.ConfigError`)."""

    experiment: str = EXPERIMENT_ID

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise ConfigError(
                f"table1: {describe_error(type(self), exc.errors(include_url=False)[0])}"
            ) from None

    @field_validator("experiment")
    @classmethod
    def _experiment(cls, value: str) -> str:
        if value != EXPERIMENT_ID and value not in EARLIER:
            raise ValueError(f"must be {EXPERIMENT_ID} or one of {', '.join(EARLIER)}")
        return value

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        keys = ("runs", "evals", "seed", "algorithms", "problems", "handling", "pop_size", "experiment")
        return {k: getattr(self, k) for k in keys}

    def params_for(self, algorithm: str) -> dict[str, Any]:
        """Keyword arguments for :func:`minimize` beyond the name (an earlier version's included)."""
        own = {} if algorithm in OWN_POPULATION else {"pop_size": self.pop_size}
        return own | dict(EARLIER.get(self.experiment, {}).get(algorithm, {}))


Cell = tuple[str, str, str]
AXES = ("handling", "problem", "algorithm")


# --- the runs -----------------------------------------------------------------------------
def run_task(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """One run of one cell, as a JSON-ready record: the campaign task of Table 1.

    Parameters
    ----------
    config : mapping
        ``handling``, ``problem``, ``algorithm``, ``evals`` and ``params`` (the algorithm's keywords).
    seed : tuple of int
        ``(root seed, run)``: the generator of ``SeedSequence(root).spawn(runs)[run]``.
    """
    handling = config["handling"]
    prob = get_problem(config["problem"], formulation=formulation_for(handling))
    with warnings.catch_warnings():
        # Table 1 runs the paper's I-DBO with its p = 7 good point set on purpose (its README note says
        # what that pins); the warning would repeat once per run.
        warnings.simplefilter("ignore", GoodPointSetWarning)
        res = minimize(
            prob,
            config["algorithm"],
            rng=task_rng(seed),
            max_evals=config["evals"],
            handling=handling,
            **config["params"],
        )
    return res.compact().to_dict()


def task_config(cfg: Table1Config, cell: Cell) -> dict[str, Any]:
    """The config of every run of ``cell``: its coordinates, the evaluations and the algorithm's keywords."""
    h, p, a = cell
    return {"handling": h, "problem": p, "algorithm": a, "evals": cfg.evals, "params": cfg.params_for(a)}


# --- the result -----------------------------------------------------------------------------
#: The columns of ``table1.csv`` that hold no number where none applies (an empty cell, where the in-memory
#: row holds NaN): the gap to the known optimum under the paper's penalty and the error against the paper
#: under the feasibility rules, the statistics of a cell without a feasible run (``feasible_runs`` = 0),
#: the spread of a single run.
NO_VALUE = ("gap_to_optimum", "rel_error_vs_paper", "best", "worst", "mean", "median", "std")


def _cell_scores(handling: str, runs: Sequence[Result], maximize: bool) -> np.ndarray:
    if handling == "deb":
        return scores(runs, maximize=maximize)
    v = np.array([r.fitness for r in runs], dtype=float)
    v = -v if maximize else v
    return np.where(np.isfinite(v), v, np.finfo(float).max / 4)


class Table1Result(GridResult):
    """Everything :func:`run_table1` computed (:class:`~armtune.analysis.comparison_tables.GridResult`):
    ``config`` a :class:`Table1Config`; ``results`` by ``(handling, problem, algorithm)`` (per-iteration
    histories dropped); ``rows`` those of ``table1.csv``; ``tests`` the content of ``tests.json``."""

    axes: ClassVar[tuple[str, ...]] = AXES

    def timing_row(self, cell: Cell, runs: list[Result]) -> dict[str, float]:
        """Wall time of one cell's runs, total and per run [s], and per evaluation [us]."""
        w = np.array([r.wall_time for r in runs])
        per_eval = w.sum() / sum(r.n_evals for r in runs) * 1e6
        return {"total_s": float(w.sum()), "mean_per_run_s": float(w.mean()), "us_per_eval": float(per_eval)}

    def summary_rows(self) -> list[dict[str, Any]]:
        """One row per cell: the statistics of the handled value, the best run's design, the known
        optimum and the paper's value with the gaps to them."""

        def row(cell: Cell, runs: list[Result]) -> dict[str, Any]:
            h, p, a = cell
            prob = get_problem(p, formulation=formulation_for(h))
            std_prob = get_problem(p)
            value = "f" if h == "deb" else "fitness"
            s = summarize(runs, maximize=prob.maximize, value=value)
            fits = summarize(runs, maximize=prob.maximize, value="fitness")
            top = runs[fits.best_run]
            deb = h == "deb"
            return {
                "handling": h,
                "problem": p,
                "formulation": formulation_for(h),
                "algorithm": a,
                "runs": len(runs),
                "feasible_runs": s.n_feasible,
                "value": value,
                **{k: getattr(s, k) for k in ("best", "worst", "mean", "median", "std", "best_run")},
                "best_fitness": fits.best,
                "f_at_best_fitness": top.f,
                "violation_at_best_fitness": top.violation,
                "feasible_at_best_fitness": top.feasible,
                "x_at_best_fitness": " ".join(f"{v:.10g}" for v in top.x),
                "known_optimum": std_prob.f_opt,
                "paper_value": prob.paper_value,  # type: ignore[attr-defined]
                "mean_evals": float(np.mean([r.n_evals for r in runs])),
                "gap_to_optimum": (s.best - std_prob.f_opt) / abs(std_prob.f_opt)
                if deb and s.n_feasible
                else np.nan,
                "rel_error_vs_paper": np.nan
                if deb
                else (fits.best - prob.paper_value) / abs(prob.paper_value),  # type: ignore[attr-defined]
            }

        return [row(cell, runs) for cell, runs in self.results.items()]

    def statistics(self) -> dict[str, Any]:
        """Friedman and Wilcoxon-Holm of I-DBO per handling and problem, the ablation against DBO, and
        Friedman over the problems' median scores."""
        cfg = self.config
        ref = "idbo" if "idbo" in cfg.algorithms else cfg.algorithms[0]
        blocks: dict[str, dict[str, np.ndarray]] = {}
        medians: dict[str, dict[str, list[float]]] = {
            h: {a: [] for a in cfg.algorithms} for h in cfg.handling
        }
        for h, p, a in cells(cfg):
            maximize = get_problem(p, formulation=formulation_for(h)).maximize
            blocks.setdefault(f"{h}/{p}", {})[a] = v = _cell_scores(h, self.results[(h, p, a)], maximize)
            medians[h][a].append(float(np.median(v)))
        ablation = {k: {a: t[a] for a in ABLATION if a in t} for k, t in blocks.items()}
        tests = block_tests(blocks, [ref])
        return {
            "friedman": tests["friedman"],
            "wilcoxon": tests["wilcoxon"],
            "ablation": block_tests({k: t for k, t in ablation.items() if "dbo" in t}, ["dbo"])["wilcoxon"],
            # scores differ in scale between problems; ranks within each problem make them comparable
            "friedman_over_problems": block_tests(medians, [])["friedman"],
        }

    def outputs(self) -> dict[str, tuple[str, Any]]:
        cfg = self.config

        def run_row(r: Result) -> dict[str, Any]:
            cols = ("f", "fitness", "violation", "feasible", "n_evals", "n_iters", "n_nonfinite")
            return {k: getattr(r, k) for k in cols} | {
                "seed_spawn_key": r.seed.get("spawn_key", [None])[0] if r.seed.get("spawn_key") else "",
                "x": " ".join(repr(float(v)) for v in r.x),
            }

        config = self.config_record(
            cfg.to_dict(),
            {a: get_algorithm(a, **cfg.params_for(a)).params() for a in cfg.algorithms},
            handling={h: get_handling(h).params() for h in cfg.handling},
            feasibility_tolerance=FEASIBILITY_TOL,
        )
        return {
            "config": ("config.json", config),
            "table": ("table1.csv", no_nan(self.rows, NO_VALUE)),
            "runs": ("runs.csv", grid_rows(self.results, AXES, run_row, index="run")),
            "tests": ("tests.json", self.tests),
            "markdown": ("table1.md", markdown(self)),
        }

    def figures(self, extra_formats: tuple[str, ...] = ()) -> dict[str, Path]:
        from armtune.plotting.optim import (
            plot_convergence,
            plot_convergence_factors,
            plot_initial_populations,
        )

        out, cfg = self.out_dir, self.config
        files = {"fig3": out / "fig3_initial_population.png", "fig4": out / "fig4_convergence_factor.png"}
        plot_initial_populations(files["fig3"], extra_formats=extra_formats)
        plot_convergence_factors(files["fig4"], extra_formats=extra_formats)
        for h in cfg.handling:
            files[f"fig5_{h}"] = path = out / f"fig5_convergence_{h}.png"
            plot_convergence(
                {p: {a: self.results[(h, p, a)] for a in cfg.algorithms} for p in cfg.problems},
                path,
                optima={p: get_problem(p).f_opt for p in cfg.problems} if h == "deb" else None,
                maximize={p: get_problem(p, formulation=formulation_for(h)).maximize for p in cfg.problems},
                title=f"Table 1 runs, handling = {h}",
                extra_formats=extra_formats,
            )
        return files


#: Table 1 over :func:`~armtune.campaign.grid.declare_grid_run`: one run per handling, problem,
#: algorithm and seed, its checkpoint ``checkpoint/tasks/<handling>__<problem>__<algorithm>__run<i>.json``.
TABLE1 = GridExperiment(
    name="table1",
    what="a Table 1",
    default=Table1Config,
    grid=lambda cfg: (cfg.handling, cfg.problems, cfg.algorithms),
    runs=lambda cfg: (cfg.runs, cfg.seed),
    fn=run_task,
    cell_config=task_config,
    task_id="{0}__{1}__{2}__run{s:04d}",
    identity=lambda cfg: cfg.to_dict(),
    result=Table1Result,
    decode=Result.from_dict,
    maximize=lambda cell: get_problem(cell[1], formulation=formulation_for(cell[0])).maximize,
    title="the Table 1 experiment",
)
cells, tasks = TABLE1.cells, TABLE1.tasks
run_table1 = declare_grid_run(TABLE1, "run_table1")


def closing_note(res: Table1Result) -> str:
    """Plain-language summary: where I-DBO wins and loses (feasibility rules), and the ablation."""
    cfg = res.config
    if "deb" not in cfg.handling or "idbo" not in cfg.algorithms:
        return "No closing note: it needs the feasibility-rules runs of I-DBO."
    lines = [
        f"Under the feasibility rules, {cfg.runs} runs of {cfg.evals} evaluations each, Wilcoxon signed-rank "
        "tests paired by seed, Holm-corrected at 5 %:"
    ]
    n_win = n_lose = 0
    for p in cfg.problems:
        v = verdict_groups(res.tests["wilcoxon"].get(f"deb/{p}", []))
        n_win, n_lose = n_win + len(v["wins"]), n_lose + len(v["loses"])
        parts = [
            f"wins against {', '.join(v['wins']) or 'none'}",
            f"loses against {', '.join(v['loses']) or 'none'}",
        ]
        parts += [f"no significant difference from {', '.join(v['ties'])}"] if v["ties"] else []
        lines.append(f"- {p}: I-DBO " + "; ".join(parts) + ".")
    lines.append(f"In all, {n_win} significant wins and {n_lose} significant losses.")
    abl = [(p, rs) for p in cfg.problems if (rs := res.tests["ablation"].get(f"deb/{p}", []))]
    if abl:
        lines += ["", "Ablation (each variant against DBO; mean of the true objective over feasible runs):"]
    word = {"better": "worse than DBO", "worse": "better than DBO"}
    for p, rs in abl:
        parts = [
            f"{r['other']} {fmt(res.row('deb', p, r['other'])['mean'], 8)} "
            f"({word.get(r['verdict'], 'no significant difference')}, p = {r['pvalue_holm']:.2g})"
            for r in rs
        ]
        lines.append(f"- {p}: DBO {fmt(res.row('deb', p, 'dbo')['mean'], 8)}; " + "; ".join(parts) + ".")
    return "\n".join(lines)


#: The columns of a problem's table under the feasibility rules and under the paper's penalty.
DEB_HEADER = ("algorithm", "best", "gap to optimum", "mean", "median", "worst", "std", "feasible runs")
DEB_HEADER += ("mean rank", "vs I-DBO (Holm p)")
PENALTY_HEADER = ("algorithm", "best", "rel. error vs paper", "f at best", "max viol.", "feasible", "mean")
PENALTY_HEADER += ("median", "worst", "std", "mean rank", "vs I-DBO (Holm p)")
#: The heading and paragraph of each handling's section.
SECTIONS = {
    "paper-penalty": (
        "## Under the paper's penalty f + 1000 sum max(0, g)^2 (the paper's formulations)",
        "Values are penalised fitnesses (the I-beam is maximised with the printed g2), as in the paper's "
        "Table 1; 'f' and 'max viol.' describe the design behind the best value.",
    ),
    "": (
        "## Under {} (standard formulations)",
        "Statistics of the true objective over the feasible runs. The paper's printed 'best' is a penalised "
        "value of another formulation (see the next section), shown for reference only.",
    ),
}


def _algorithm_row(res: Table1Result, h: str, p: str, a: str) -> list[str]:
    """One algorithm's cells in the table of problem ``p`` under handling ``h``."""
    r, fr = res.row(h, p, a), res.tests["friedman"].get(f"{h}/{p}")
    tail = [fmt(fr["mean_ranks"][a], 3) if fr else "-", vs_text(res.tests["wilcoxon"].get(f"{h}/{p}", []), a)]
    stats = [fmt(r[k], 10) for k in ("mean", "median", "worst")] + [fmt(r["std"], 4)]
    if h == "paper-penalty":
        ok = "yes" if r["feasible_at_best_fitness"] else "**INFEASIBLE**"
        best = [fmt(r["best_fitness"], 10), fmt(r["rel_error_vs_paper"], 3), fmt(r["f_at_best_fitness"], 10)]
        return [a, *best, fmt(r["violation_at_best_fitness"], 3), ok, *stats, *tail]
    best = [fmt(r["best"], 10), fmt(r["gap_to_optimum"], 3)]
    return [a, *best, *stats, f"{r['feasible_runs']}/{r['runs']}", *tail]


def markdown(res: Table1Result) -> str:
    """The Markdown report: tables under each handling, the paper's values, tests and the closing note."""
    cfg = res.config
    L = [
        f"# Table 1 redone ({cfg.experiment})",
        "",
        f"{cfg.runs} independent runs per cell, {cfg.evals} objective evaluations each (equal evaluations, "
        f"not equal iterations), seed {cfg.seed} (run i: `SeedSequence({cfg.seed}).spawn({cfg.runs})[i]`), "
        f"population {cfg.pop_size} (SciPy DE and CMA-ES: their defaults). Feasible means every scaled "
        f"constraint g_i/s_i <= {FEASIBILITY_TOL:g}.",
        "",
    ]
    for h in cfg.handling:
        pen = h == "paper-penalty"
        title, text = SECTIONS[h if pen else ""]
        L += [title.format("the feasibility rules (Deb)" if h == "deb" else h), "", text, ""]
        for p in cfg.problems:
            prob = get_problem(p, formulation=formulation_for(h))
            paper = prob.paper_value  # type: ignore[attr-defined]
            maximised = " (maximised)" if prob.maximize else ""
            L += [
                f"### {p}: known optimum {get_problem(p).f_opt:.10g}, paper's best {paper:.10g}{maximised}",
                "",
            ]
            L += md_table(
                PENALTY_HEADER if pen else DEB_HEADER, [_algorithm_row(res, h, p, a) for a in cfg.algorithms]
            )
            L.append("| paper (I-DBO, printed) | " + fmt(paper, 10) + " |" + " |" * (11 if pen else 9))
            if fr := res.tests["friedman"].get(f"{h}/{p}"):
                L += ["", friedman_line(fr, "{n} paired runs")]
            L.append("")
        if fo := res.tests["friedman_over_problems"].get(h):
            ranks = ", ".join(f"{a} {v:.2f}" for a, v in sorted(fo["mean_ranks"].items(), key=lambda t: t[1]))
            L += [friedman_line(fo, "the {n} problems (median scores)", end=f"; mean ranks {ranks}."), ""]
    L += ["## Closing note", "", closing_note(res), "", wall_time_note("bit for bit"), ""]
    return "\n".join(L)


__all__ = ["DEFAULT_ALGORITHMS", "DEFAULT_HANDLING", "DEFAULT_SEED", "EXPERIMENT_ID", "BenchmarkSection"]
__all__ += ["Table1Config", "Table1Result", "closing_note", "formulation_for", "markdown", "run_table1"]
