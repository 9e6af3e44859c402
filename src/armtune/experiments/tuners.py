"""The tuner comparison: the same closed-loop tuning problem solved by every optimiser at equal simulation
budgets, paired by seed, with convergence curves, final costs and rank tests.

The problem is Table 4's DBO-fuzzy-PD tuning (the scenario's sections, the fuzzy scheduler scaled from
the PD run) on the realistic loop of ``[simulation.sensing]`` (filtered encoder velocity, a control
delay, an actuator lag), with a cost that adds the torque rate to the tracking error: the delay and the
lag bound the gains from above, so the optimum lies inside the box instead of at its upper corner (where
every optimiser ties). Its spaces, runs and ``[comparison]`` section are :mod:`armtune.tuning.compare`'s;
each (space, budget, algorithm, seed) run is one :func:`~armtune.tuning.compare.tuner_run` task, seed
``s`` drawn from ``SeedSequence(seed).spawn(seeds)[s]`` for every cell. Every evaluation is a
simulation (BKA, which spends two per candidate and iteration, and CMA-ES stop at the last whole
iteration a budget covers; ``mean simulations`` says what each spent).

Outputs in ``out_dir``: ``config.json``, ``results.csv`` (one row per space, budget and algorithm),
``runs.csv`` (one row per run), ``curves.csv`` (median best-so-far cost at a grid of simulation counts),
``tests.json`` (Friedman and Wilcoxon-Holm per space and budget), ``tuners.md`` (the tables and
statistics) and ``convergence_<space>.png`` (a panel per budget).
"""

from __future__ import annotations

import functools
import itertools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from armtune._io import fmt, json_default
from armtune.analysis.comparison import block_tests, rank_table, vs_text
from armtune.analysis.comparison_tables import GridResult, curve_rows, grid_rows, no_nan, wall_time_note
from armtune.analysis.requirements import Requirements
from armtune.analysis.tables import friedman_line, md_table
from armtune.campaign import Seed, task_rng
from armtune.campaign.grid import GridExperiment, declare_grid_run
from armtune.errors import ConfigError
from armtune.experiments.schema import ControlledExperimentConfig, ExecutionSection
from armtune.optim import Result, get_algorithm
from armtune.optim.stats import scores
from armtune.sim.scenario import SimulationSection
from armtune.sim.sensing import REALISTIC, Sensing
from armtune.tuning.compare import (
    DEFAULT_ALGORITHMS,
    SPACE_TITLES,
    SPACES,
    ComparisonSection,
    DeployableComparisonSection,
    build_space,
    cell_summary,
    record_row,
    tuner_run,
)
from armtune.tuning.problem import Cost
from armtune.tuning.recipes import fuzzy_from_pd_run, unit_fuzzy

EXPERIMENT_ID = "tuners-v1"
#: The comparison on the deployable problem: the margin requirements as hard constraints (Deb's rules)
#: and the box derived from them (:func:`~armtune.tuning.default_box.requirement_box`).
EXPERIMENT_V2 = "tuners-v2"
#: I-DBO's two improvements taken apart on the same deployable problem, budgets, seeds and statistics.
EXPERIMENT_ABLATION = "ablation-v1"
#: DBO, DBO + the good point set, DBO + the sine learning factor, I-DBO and the non-pinning I-DBO.
ABLATION_ALGORITHMS = ("dbo", "idbo-gps-only", "idbo-sine-only", "idbo", "idbo-tuning")
#: Algorithms that size their own population or batch (CMA-ES: 4 + 3 ln d; TPE, GP: their batch). DE runs
#: with the comparison's population: SciPy's 15 d would spend 390 simulations per generation in 26-D.
OWN_POPULATION = ("cmaes", "cmaes-pycma", "tpe", "gp")
#: Algorithm keywords that tuners-v1 pins: its CMA-ES keeps the ``cmaes`` package's step-size rule, the
#: default when tuners-v1 was defined (the default is now pycma's, from table1-v3 on), so its numbers stay.
PINNED: Mapping[str, Mapping[str, Any]] = {"cmaes": {"step_size": "cmaes"}}
#: Algorithm keywords of tuners-v2, so that the model-based tuners' own time stays near a simulation's
#: (benchmarks/bench_tuning.py --overhead measures it): TPE without the constant liar; the GP fitted to
#: its 100 best designs, 300 EI candidates per batch (shared by its liar steps), its hyperparameters
#: estimated on the 50 best each time the designs have grown by half.
DEPLOYABLE_PARAMS: Mapping[str, Mapping[str, Any]] = {
    "tpe": {"constant_liar": False},
    "gp": {"n_candidates": 300, "max_points": 100, "hyper_growth": 1.5, "hyper_points": 50},
}
#: The sections of the file that define the tuning problem (a task rebuilds it from them).
PROBLEM_SECTIONS = ("robot", "plant", "motion", "disturbance", "simulation", "controller", "fuzzy")


#: The realistic loop of the comparison, Table 4 v2's.
REALISTIC_LOOP = REALISTIC


class RealisticSimulationSection(SimulationSection):
    """The fixed-step closed loop, on the realistic loop unless [simulation.sensing] gives another."""

    step_check: Literal["error", "warn", "off"] = Field(
        "warn",
        description="'warn' here: the box reaches past the loop's stability limit, candidates beyond it "
        "run and fail (cost +inf); 'error' refuses the box",
    )
    sensing: Sensing = Field(
        REALISTIC_LOOP,
        description="the loop's velocity estimate, delay, actuator lag, torque-rate limit (default here: "
        "Table 4 v2's: filtered difference at 40 Hz, 2 samples, 2 ms; a table given replaces it whole)",
    )


class TunersConfig(ControlledExperimentConfig):
    """``tuners``: every optimiser on Table 4's tuning problem (the scenario's sections, Table 4's
    ``[controller]`` and ``[fuzzy]``, and ``[comparison]``)."""

    EXPERIMENT = EXPERIMENT_ID
    #: The algorithms' keywords the experiment pins (:data:`PINNED`, :data:`DEPLOYABLE_PARAMS`).
    PARAMS: ClassVar[Mapping[str, Mapping[str, Any]]] = PINNED
    TITLE = "Tuner comparison: every optimiser on Table 4's tuning problem at equal simulation budgets"
    OUTPUTS = "a tuner comparison (convergence curves, final costs, Friedman and Wilcoxon-Holm)"
    SEEDS: ClassVar[Mapping[str, str]] = {"disturbance": "disturbance.seed", "comparison": "comparison.seed"}

    simulation: RealisticSimulationSection
    comparison: ComparisonSection
    execution: ExecutionSection

    def check(self) -> None:
        c = self.comparison
        for name, refs in (("reference", [c.reference]), ("references", c.tested())):
            bad = [r for r in refs if r not in c.algorithms]
            if bad:
                value = repr(c.reference) if name == "reference" else str(refs)
                raise ConfigError(
                    f"comparison.{name} = {value}: must be one of comparison.algorithms "
                    f"({', '.join(c.algorithms)})"
                )

    def references(self) -> list[str]:
        """The algorithms tested against every other (the first gets the verdict sentence)."""
        return self.comparison.tested()

    def requirements(self) -> Any:
        """The margin requirements of the tuning problem (None: the cost alone)."""
        return self.comparison.requirements()

    def problem(self) -> dict[str, Any]:
        """The JSON-ready sections that define the tuning problem (every task's ``problem``)."""
        return json.loads(
            json.dumps(self.model_dump(mode="json", include=set(PROBLEM_SECTIONS)), allow_nan=True)
        )

    def params_for(self, algorithm: str) -> dict[str, Any]:
        """The keywords :attr:`PARAMS` gives ``algorithm`` (passed to the optimiser; usually none)."""
        return dict(self.PARAMS.get(algorithm, {}))

    def population_for(self, algorithm: str) -> int | None:
        """The population (or batch) ``algorithm`` runs with."""
        if algorithm in OWN_POPULATION:
            return get_algorithm(algorithm).params()["pop_size"]
        return self.comparison.population


class TunersV2Config(TunersConfig):
    """``tuners-v2``: every optimiser on the deployable tuning problem (PM and GM of every joint loop as
    hard constraints, the box derived from them), I-DBO and the default tuner each tested against all."""

    EXPERIMENT = EXPERIMENT_V2
    PARAMS = DEPLOYABLE_PARAMS
    TITLE = "Tuner comparison on the deployable problem: margins as constraints, the box derived from them"
    OUTPUTS = (
        "a tuner comparison with a verdict: Friedman ranks, Wilcoxon-Holm of I-DBO and of the default "
        "tuner against each, median costs with IQR, convergence curves"
    )

    comparison: DeployableComparisonSection


class AblationSection(DeployableComparisonSection):
    """The ablation: I-DBO, DBO and DBO with each of I-DBO's improvements alone, on the deployable problem."""

    algorithms: list[str] = Field(
        list(ABLATION_ALGORITHMS), min_length=2, description="registered algorithms"
    )


class AblationConfig(TunersV2Config):
    """``ablation``: the I-DBO ablation on the deployable tuning problem (``tuners-v2``'s problem,
    budgets and statistics; DBO, DBO + good point set, DBO + sine factor, I-DBO, the non-pinning I-DBO)."""

    EXPERIMENT = EXPERIMENT_ABLATION
    TITLE = "I-DBO ablation on the deployable problem: DBO, + good point set, + sine factor, I-DBO"
    OUTPUTS = "the I-DBO ablation on tuning (tuners-v2's problem, budgets and statistics)"

    comparison: AblationSection


Cell = tuple[str, int, str]
AXES = ("space", "budget", "algorithm")


def preflight(cfg: TunersConfig) -> Any:
    """What the run checks before simulating: robot, motion, disturbance, the step against the PD law and,
    under ``step_check = "error"``, the scheduler at the box's upper corner (the fastest candidate of
    every space; the shipped ``"warn"`` lets a box that reaches past the stability limit run), and
    that every algorithm can spend the smallest budget in every space.

    Raises
    ------
    ConfigError
        One line naming the field (``comparison.budgets = [...]: gp needs at least 58 simulations in
        space 'rules' (26-D, population 6)``).
    """
    cfg.check()
    scenario = cfg.build()
    pd = cfg.controller.build()
    c = cfg.comparison
    fuzzy = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    cfg.preflight(scenario, [pd])
    if cfg.simulation.step_check == "error" and c.kp_bounds is not None and c.kd_bounds is not None:
        cfg.preflight(scenario, [fuzzy.with_gains(float(c.kp_bounds[1]), float(c.kd_bounds[1]))])
    c.check_budgets(fuzzy, scenario.nominal.n, cfg.population_for)
    return scenario


# --- the task -------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _problem(key: str) -> tuple[Any, Any]:
    """Scenario and fuzzy template of a problem (cached per process: every task of a worker shares it)."""
    cfg = TunersConfig.model_validate({"experiment": EXPERIMENT_ID, **json.loads(key)})
    scenario = cfg.build()
    return scenario, fuzzy_from_pd_run(scenario, cfg.controller.build(), **cfg.fuzzy.scheduler())[0]


@functools.lru_cache(maxsize=8)
def _deployable_space(key: str, space: str, bounds: str, requirements: str) -> Any:
    """The space of a task with requirements, its box not given derived from them once per process
    (:meth:`~armtune.tuning.problem.GainSpace.for_requirements`: the same box for every task)."""
    scenario, template = _problem(key)
    return build_space(template, space, json.loads(bounds)).for_requirements(
        scenario, Requirements(**json.loads(requirements))
    )


def run_task(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """One tuning run at a simulation budget: the campaign task, :func:`~armtune.tuning.compare.tuner_run`
    on the problem the config's sections define.

    Parameters
    ----------
    config : mapping
        :func:`task_config`'s: ``problem`` (:meth:`TunersConfig.problem`), ``space``, ``algorithm``,
        ``budget`` (simulations), ``population``, ``params`` (where the experiment pins the algorithm's
        keywords), ``cost`` (:class:`~armtune.tuning.problem.Cost` fields), the box and, on the
        deployable problem, ``requirements``.
    seed : tuple of int
        ``(root seed, s)``: the generator of ``SeedSequence(root).spawn(seeds)[s]``.
    """
    key = json.dumps(config["problem"], sort_keys=True, allow_nan=True)
    scenario, template = _problem(key)
    req = config.get("requirements")
    if req is None:
        space = build_space(template, config["space"], config)
    else:
        bounds = json.dumps({k: config[k] for k in ("kp_bounds", "kd_bounds", "rule_bounds")})
        space = _deployable_space(key, config["space"], bounds, json.dumps(req, sort_keys=True))
    return tuner_run(
        scenario,
        space,
        algorithm=config["algorithm"],
        budget=int(config["budget"]),
        rng=task_rng(seed),
        population=config["population"],
        cost=Cost(**config["cost"]),
        requirements=None if req is None else Requirements(**req),
        **config.get("params", {}),
    )


def task_config(cfg: TunersConfig, cell: Cell) -> dict[str, Any]:
    """The config of every task of ``cell``."""
    c = cfg.comparison
    space, budget, algorithm = cell
    req = cfg.requirements()
    return {
        "problem": cfg.problem(),
        "space": space,
        "algorithm": algorithm,
        "budget": budget,
        "population": cfg.population_for(algorithm),
        **({"params": cfg.params_for(algorithm)} if cfg.params_for(algorithm) else {}),
        "cost": c.cost_fields(),
        **c.box(),
        **({} if req is None else {"requirements": req.identity()}),
    }


# --- the result -----------------------------------------------------------------------------
#: How the verdict sentences name an algorithm.
LABELS = {"idbo": "I-DBO"}


class TunersResult(GridResult):
    """Everything :func:`run_tuners` computed (:class:`~armtune.analysis.comparison_tables.GridResult`):
    ``config`` a :class:`TunersConfig`; ``records`` (the task records) and ``results`` by ``(space,
    budget, algorithm)``; ``rows`` those of ``results.csv``; ``tests`` Friedman and Wilcoxon-Holm per
    ``"space/budget"`` (``tests.json``)."""

    axes: ClassVar[tuple[str, ...]] = AXES

    def finals(self, space: str, budget: int) -> dict[str, np.ndarray]:
        """Final score of every run, by algorithm, shape (seeds,) each: the cost, or with requirements
        the feasibility rules' order over all the space's runs (:func:`armtune.optim.stats.scores`:
        feasible by cost, then infeasible by violation)."""
        algs = self.config.comparison.algorithms
        if self.config.requirements() is None:
            return {a: np.array([r.f for r in self.results[(space, budget, a)]]) for a in algs}
        n = self.config.comparison.seeds
        flat = scores([r for a in algs for r in self.results[(space, budget, a)]])
        return {a: flat[k * n : (k + 1) * n] for k, a in enumerate(algs)}

    def dim(self, space: str) -> int:
        """The dimension of ``space``."""
        c = self.config.comparison
        return int(self.row(space, c.budgets[0], c.algorithms[0])["dim"])

    def summary_rows(self) -> list[dict[str, Any]]:
        """One row per (space, budget, algorithm): :func:`~armtune.tuning.compare.cell_summary`."""
        feasible = self.config.requirements() is not None
        return grid_rows(
            self.results, AXES, lambda cell, runs: cell_summary(runs, self.records[cell], feasible)
        )

    def statistics(self) -> dict[str, Any]:
        """Friedman over the algorithms (blocks: seeds) and Wilcoxon-Holm of the reference against each;
        with several references (tuners-v2) each one's tests and its verdict sentence as well."""
        c = self.config.comparison
        refs = self.config.references()
        deployable = self.config.requirements() is not None
        finals = {f"{s}/{b}": self.finals(s, b) for s in c.spaces for b in c.budgets}
        t = block_tests(finals, refs, labels=LABELS, verdicts=deployable)
        out: dict[str, Any] = {"reference": c.reference, "friedman": t["friedman"], "wilcoxon": t["wilcoxon"]}
        if deployable:
            out |= {"references": refs, "pairwise": t["pairwise"], "verdict": t["verdict"]}
        return out

    def outputs(self) -> dict[str, tuple[str, Any]]:
        cfg = self.config
        deb = cfg.requirements() is not None

        algorithms = {
            a: get_algorithm(a, **cfg.params_for(a)).params() | {"pop_size": cfg.population_for(a)}
            for a in cfg.comparison.algorithms
        }
        config = self.config_record(_identity(cfg), algorithms)
        return {
            "config": ("config.json", config),
            "table": ("results.csv", no_nan(self.rows)),
            "runs": ("runs.csv", grid_rows(self.records, AXES, record_row, index="seed")),
            "curves": ("curves.csv", no_nan(curve_rows(self.results, AXES, lambda cell: cell[1], deb))),
            "tests": ("tests.json", self.tests),
            "markdown": ("tuners.md", markdown(self)),
        }

    def figures(self, extra_formats: tuple[str, ...] = ()) -> dict[str, Path]:
        from armtune.plotting.optim import plot_simulation_curves

        c, files = self.config.comparison, {}
        deb = self.config.requirements() is not None
        for s in c.spaces:
            files[f"convergence_{s}"] = path = self.out_dir / f"convergence_{s}.png"
            plot_simulation_curves(
                {
                    f"budget {b} simulations": {a: self.results[(s, b, a)] for a in c.algorithms}
                    for b in c.budgets
                },
                path,
                title=f"Tuner comparison: {SPACE_TITLES[s]} ({self.dim(s)}-D), {c.seeds} seeds",
                ylabel=f"cost ({c.cost} + torque rate)" + (", best feasible" if deb else ""),
                extra_formats=extra_formats,
                feasible_only=deb,
            )
        return files


def _identity(cfg: TunersConfig) -> dict[str, Any]:
    return json.loads(json.dumps(cfg.identity(), default=json_default, allow_nan=True))


#: The tuner comparison over :func:`~armtune.campaign.grid.declare_grid_run`: one run per space, budget,
#: algorithm and seed, checkpointed as ``checkpoint/tasks/<space>__b<budget>__<algorithm>__seed<s>.json``.
TUNERS = GridExperiment(
    name="tuners",
    what="a tuner-comparison",
    default=TunersConfig,
    preflight=preflight,
    workers=lambda cfg: cfg.execution.workers,
    identity=_identity,
    result=TunersResult,
    decode=lambda record: Result.from_dict(record["result"]),
    value="f",
    grid=lambda cfg: (cfg.comparison.spaces, cfg.comparison.budgets, cfg.comparison.algorithms),
    runs=lambda cfg: (cfg.comparison.seeds, cfg.comparison.seed),
    fn=run_task,
    cell_config=task_config,
    task_id="{0}__b{1}__{2}__seed{s:03d}",
    title="the tuner comparison (tuners-v1, tuners-v2 or the ablation, by the type of config)",
)
cells, tasks = TUNERS.cells, TUNERS.tasks
run_tuners = declare_grid_run(TUNERS, "run_tuners")


def statistics_table(res: TunersResult, space: str, budget: int) -> list[dict[str, Any]]:
    """The statistics table of one space and budget (:func:`~armtune.analysis.comparison.rank_table`):
    a row per algorithm, best mean rank first, with the reference's verdict against it."""
    key = f"{space}/{budget}"
    medians = {a: res.row(space, budget, a)["median"] for a in res.config.comparison.algorithms}
    return rank_table(medians, res.tests["friedman"].get(key), res.tests["wilcoxon"][key])


def warnings_by_cell(res: TunersResult) -> dict[Cell, list[str]]:
    """The distinct warnings of each cell's runs (cells without any left out)."""
    found = {
        cell: sorted({w for r in recs for w in r.get("warnings", ())}) for cell, recs in res.records.items()
    }
    return {cell: ws for cell, ws in found.items() if ws}


def vs_cell(res: TunersResult, key: str, reference: str, other: str) -> str:
    """``"wins (0.004)"``: ``reference``'s Wilcoxon-Holm verdict against ``other`` ("-" for itself)."""
    tests = res.tests["pairwise"][key][reference] if "pairwise" in res.tests else res.tests["wilcoxon"][key]
    return "-" if other == reference else vs_text(tests, other)


def _preamble(res: TunersResult) -> str:
    """The paragraph that says what was compared: problem, loop, then the comparison's cost, box, seeds."""
    cfg = res.config
    sens, duration = cfg.simulation.sensing, getattr(cfg.motion, "duration", None)
    deb = cfg.requirements() is not None
    return (
        ("The deployable tuning problem" if deb else "Table 4's DBO-fuzzy-PD tuning problem")
        + f" on {cfg.robot.name} ({cfg.motion.kind} motion"
        + (f", {duration:g} s" if duration is not None else "")
        + f"), realistic loop: velocity {sens.velocity} (cutoff {sens.velocity_cutoff:g} Hz, order "
        f"{sens.velocity_order}), delay {sens.delay} samples, actuator lag {sens.actuator_tau:g} s. "
        + cfg.comparison.describe()
    )


def markdown(res: TunersResult) -> str:
    """The report: per space and budget the final costs (with requirements: of the feasible runs, median
    and quartiles), the ranks, every reference's tests and verdict; without, a closing note."""
    cfg, c = res.config, res.config.comparison
    deb, refs = cfg.requirements() is not None, cfg.references()
    what = "I-DBO ablation" if isinstance(cfg, AblationConfig) else "Tuner comparison"
    spread_cols = ("median [IQR]", "worst", "feasible runs") if deb else ("median", "mean", "worst", "std")
    header = ("algorithm", "best", *spread_cols, "mean simulations", "failed candidates", "mean rank")
    header += tuple(f"{r} vs it (Holm p)" for r in refs)
    L = [f"# {what} ({cfg.experiment})", "", _preamble(res), ""]
    for s, b in itertools.product(c.spaces, c.budgets):
        key, lines = f"{s}/{b}", []
        for r in statistics_table(res, s, b):
            row = res.row(s, b, r["algorithm"])
            if deb:
                med = f"{fmt(row['median'], 6)} [{fmt(row['q25'], 4)}, {fmt(row['q75'], 4)}]"
                cols = [
                    fmt(row["best"], 6),
                    med,
                    fmt(row["worst"], 6),
                    f"{row['feasible_runs']}/{row['runs']}",
                ]
            else:
                cols = [*(fmt(row[k], 6) for k in ("best", "median", "mean", "worst")), fmt(row["std"], 3)]
            cols += [fmt(row["mean_simulations"], 6), str(row["failed_candidates"]), fmt(r["mean_rank"], 3)]
            lines.append([r["algorithm"], *cols, *(vs_cell(res, key, ref, r["algorithm"]) for ref in refs)])
        L += [f"## {SPACE_TITLES[s]} ({res.dim(s)}-D), {b} simulations", "", *md_table(header, lines)]
        if fr := res.tests["friedman"].get(key):
            L += ["", friedman_line(fr, "{n} seeds", statistic=True)]
        L += [
            x for ref in (refs if deb else []) for x in ("", f"**Verdict.** {res.tests['verdict'][key][ref]}")
        ]
        L.append("")
    if warned := warnings_by_cell(res):
        L += ["## Optimiser warnings", ""]
        L += [f"- {s}, {b} simulations, {a}: {w}" for (s, b, a), ws in warned.items() for w in ws] + [""]
    if not deb:
        L += ["## Closing note", "", closing_note(res), ""]
    return "\n".join([*L, wall_time_note("byte for byte"), ""])


def closing_note(res: TunersResult) -> str:
    """Which algorithm ranks best per space at the largest budget, and how the reference fares."""
    c = res.config.comparison
    b = max(c.budgets)
    lines = []
    for s in c.spaces:
        table = statistics_table(res, s, b)
        top = table[0]
        wins = [r["algorithm"] for r in table if r["verdict"] == "better"]
        losses = [r["algorithm"] for r in table if r["verdict"] == "worse"]
        fr = res.tests["friedman"].get(f"{s}/{b}")
        lines.append(
            f"- {SPACE_TITLES[s]}, {b} simulations: best mean rank {top['algorithm']} (median cost "
            f"{fmt(top['median'], 6)})"
            + (f", Friedman p = {fr['pvalue']:.2g}" if fr else "")
            + f"; {c.reference} is significantly better than {', '.join(wins) or 'none'} and worse than "
            f"{', '.join(losses) or 'none'} (Wilcoxon, Holm, 5 %)."
        )
    return "\n".join(lines)


__all__ = ["DEFAULT_ALGORITHMS", "EXPERIMENT_ID", "REALISTIC_LOOP", "SPACES", "ComparisonSection"]
__all__ += ["RealisticSimulationSection", "TunersConfig", "TunersResult", "closing_note", "markdown"]
__all__ += ["preflight", "run_task", "run_tuners", "statistics_table", "tasks"]
