"""The tuner comparison: the same closed-loop tuning problem solved by every optimiser at equal simulation
budgets, paired by seed, with convergence curves, final costs and rank tests.

The problem is Table 4's DBO-fuzzy-PD tuning (the scenario's sections, the fuzzy scheduler scaled from
the PD run) on the realistic loop of ``[simulation.sensing]`` (velocity from the encoder's backward
difference through a low-pass filter, a control delay, an actuator lag), with a cost that adds the
torque rate to the tracking error. On that loop the delay and the lag bound the gains from above, so
the optimum lies inside the box instead of at its upper corner (where every optimiser ties). Three
search spaces (:class:`~armtune.tuning.problem.GainSpace`):

* ``shared``: one (Kp, Kd) pair for every joint (2-D, the paper's search);
* ``per-joint``: a pair per joint (12-D on the xArm6);
* ``rules``: the shared pair and the 24 free output levels of the scheduler's two rule tables (26-D).

Every (space, budget, algorithm, seed) run is one task of an :mod:`armtune.campaign` (local process pool
or Ray), a pure function of its config and seed that checkpoints on its own
(``checkpoint/tasks/<id>.json``). Seed ``s`` is ``SeedSequence(seed).spawn(seeds)[s]`` for every
algorithm, space and budget, so the runs pair by seed. Every evaluation is a simulation (the tuning
problem's reuse of repeated candidates is off), so an equal evaluation budget is an equal simulation
budget (an algorithm that works in whole iterations stops at the last one the budget covers: BKA, which
spends two per candidate and iteration, or CMA-ES; ``mean simulations`` says what each spent). The
tables are computed from the checkpointed records in task order: a resumed or Ray run
writes byte-identical tables; wall times go to :meth:`TunersResult.timing` (the manifest) only.

Outputs in ``out_dir``: ``config.json``, ``results.csv`` (one row per space, budget and algorithm),
``runs.csv`` (one row per run), ``curves.csv`` (median best-so-far cost at a grid of simulation counts),
``tests.json`` (Friedman and Wilcoxon-Holm per space and budget), ``tuners.md`` (the tables and
statistics) and ``convergence_<space>.png`` (median best-so-far against simulations, a panel per
budget).
"""

from __future__ import annotations

import functools
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator

from armtune._io import atomic_write_csv as _write_csv
from armtune._io import atomic_write_text as _atomic_write
from armtune._io import fmt, json_default, runtime_versions
from armtune.analysis.comparison import compare, quartiles, verdict_sentence, verdict_word
from armtune.campaign import (
    Executor,
    ExecutorSpec,
    Seed,
    Task,
    TaskProgress,
    resolve_executor,
    task_rng,
)
from armtune.campaign.checkpoint import claim_folder
from armtune.errors import ConfigError
from armtune.experiments.schema import ExecutionSection, ExperimentConfigFile
from armtune.experiments.table4 import Bounds, ControllerSection, FuzzySection, check_bounds
from armtune.optim import Result, algorithm_names, get_algorithm
from armtune.sections import NonNegativeFloat, NonNegativeInt, Section, one_of
from armtune.sim.scenario import ScenarioConfig, SimulationSection
from armtune.sim.sensing import Sensing
from armtune.tuning.recipes import fuzzy_from_pd_run, unit_fuzzy

EXPERIMENT_ID = "tuners-v1"
#: The comparison on the deployable problem: the margin requirements as hard constraints (Deb's rules)
#: and the box derived from them (:func:`~armtune.tuning.default_box.requirement_box`).
EXPERIMENT_V2 = "tuners-v2"
#: I-DBO's two improvements taken apart on the same deployable problem, budgets, seeds and statistics.
EXPERIMENT_ABLATION = "ablation-v1"
#: DBO, DBO + the good point set, DBO + the sine learning factor, I-DBO and the non-pinning I-DBO.
ABLATION_ALGORITHMS = ("dbo", "idbo-gps-only", "idbo-sine-only", "idbo", "idbo-tuning")
SPACES = ("shared", "per-joint", "rules")
SPACE_TITLES = {
    "shared": "2-D shared gains (Kp, Kd)",
    "per-joint": "per-joint gains (Kp_j, Kd_j)",
    "rules": "shared gains and the rule levels",
}
DEFAULT_ALGORITHMS = ("idbo", "idbo-tuning", "dbo", "gwo", "bka", "pso", "de", "cmaes", "random", "tpe", "gp")
#: Algorithms that size their own population or batch (CMA-ES: 4 + 3 ln d; TPE, GP: their batch). DE runs
#: with the comparison's population: SciPy's 15 d would spend 390 simulations per generation in 26-D.
OWN_POPULATION = ("cmaes", "cmaes-pycma", "tpe", "gp")
#: Algorithm keywords that tuners-v1 pins: its CMA-ES keeps the ``cmaes`` package's step-size rule, the
#: default when tuners-v1 was defined (the default is now pycma's, from table1-v3 on), so its numbers stay.
PINNED: Mapping[str, Mapping[str, Any]] = {"cmaes": {"step_size": "cmaes"}}
#: Algorithm keywords of tuners-v2, so that the model-based tuners' own time stays near a simulation's
#: (benchmarks/bench_tuning.py --overhead measures it): TPE without the constant liar; the GP fitted to
#: its 100 best designs, 500 EI candidates per pick, its hyperparameters estimated on the 50 best each
#: time the designs have grown by half.
DEPLOYABLE_PARAMS: Mapping[str, Mapping[str, Any]] = {
    "tpe": {"constant_liar": False},
    "gp": {"n_candidates": 300, "max_points": 100, "hyper_growth": 1.5, "hyper_points": 50},
}
#: The sections of the file that define the tuning problem (a task rebuilds it from them).
PROBLEM_SECTIONS = ("robot", "plant", "motion", "disturbance", "simulation", "controller", "fuzzy")


#: The realistic loop of the comparison, Table 4 v2's (values and sources in ``configs/table4-v2.toml``):
#: velocity from the encoder's backward difference through a 40 Hz second-order low-pass, 2 samples from
#: measurement to torque, a 2 ms actuator lag.
REALISTIC_LOOP = Sensing(
    velocity="difference", velocity_cutoff=40.0, velocity_order=2, delay=2, actuator_tau=0.002
)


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


class ComparisonSection(Section):
    """The comparison: algorithms, spaces, simulation budgets, seeds, the cost and the search box."""

    algorithms: list[str] = Field(list(DEFAULT_ALGORITHMS), min_length=2, description="registered algorithms")
    spaces: list[Literal["shared", "per-joint", "rules"]] = Field(
        list(SPACES), min_length=1, description="search spaces: 'shared' (2-D), 'per-joint', 'rules'"
    )
    budgets: list[Annotated[int, Field(ge=10)]] = Field(
        [330, 3000], min_length=1, description="simulations per run (each budget is its own set of runs)"
    )
    seeds: Annotated[int, Field(ge=2)] = Field(10, description="runs per algorithm, paired by seed")
    seed: NonNegativeInt = Field(20251215, description="run s uses SeedSequence(seed).spawn(seeds)[s]")
    population: Annotated[int, Field(ge=4)] = Field(30, description="population (CMA-ES, TPE, GP: own)")
    reference: str = Field("idbo", description="the algorithm the Wilcoxon tests compare with the others")
    cost: str = Field("IAE", description="tracking metric of the cost (IAE, IAE_sum, ISE, ...)")
    torque_rate_weight: NonNegativeFloat = Field(
        1e-7, description="weight of the torque rate integral sum ||dtau/dt||^2 dt in the cost"
    )
    effort_weight: NonNegativeFloat = Field(0.0, description="weight of the control effort")
    kp_bounds: Bounds = Field([0.0, 8000.0], description="search interval of Kp [1/s^2]")
    kd_bounds: Bounds = Field([0.0, 250.0], description="search interval of Kd [1/s]")
    rule_bounds: Bounds = Field([0.5, 2.0], description="search interval of the rule levels (space 'rules')")

    @field_validator("algorithms")
    @classmethod
    def _algorithms(cls, value: list[str]) -> list[str]:
        from armtune.experiments.schema import _unique_members

        return _unique_members(value, algorithm_names())

    @field_validator("spaces", "budgets")
    @classmethod
    def _unique(cls, value: list[Any]) -> list[Any]:
        if len(set(value)) != len(value):
            raise ValueError("has duplicates")
        return value

    @field_validator("cost")
    @classmethod
    def _cost(cls, value: str) -> str:
        from armtune.tuning.problem import COST_METRICS

        return one_of(value, COST_METRICS)

    @field_validator("kp_bounds", "kd_bounds", "rule_bounds")
    @classmethod
    def _check_bounds(cls, value: list[float]) -> list[float]:
        return check_bounds(value)


class DeployableComparisonSection(ComparisonSection):
    """The comparison on the deployable problem: the margins every joint loop must meet (hard
    constraints, ranked by Deb's rules), the box derived from them, and the references tested."""

    kp_bounds: Bounds | None = Field(
        None, description="search interval of Kp [1/s^2] (default: 1.5 x the largest Kp meeting the margins)"
    )
    kd_bounds: Bounds | None = Field(
        None, description="search interval of Kd [1/s] (default: 1.5 x the largest Kd meeting the margins)"
    )
    references: list[str] = Field(
        ["idbo", "idbo-tuning"],
        min_length=1,
        description="algorithms each tested (Wilcoxon, Holm) against every other; the first gets the verdict",
    )
    phase_margin_min: Annotated[float, Field(ge=0.0, lt=180.0)] = Field(
        45.0, description="smallest phase margin of every joint loop and inertia case [deg]"
    )
    gain_margin_min: NonNegativeFloat = Field(
        6.0, description="smallest gain margin of every joint loop and inertia case [dB]"
    )

    @field_validator("kp_bounds", "kd_bounds", "rule_bounds")
    @classmethod
    def _check_bounds(cls, value: list[float] | None) -> list[float] | None:
        return None if value is None else check_bounds(value)


class TunersConfig(ScenarioConfig, ExperimentConfigFile):
    """``tuners``: every optimiser on Table 4's tuning problem (the scenario's sections, Table 4's
    ``[controller]`` and ``[fuzzy]``, and ``[comparison]``)."""

    experiment: str = Field(EXPERIMENT_ID, description="versioned experiment id")
    simulation: RealisticSimulationSection = Field(default_factory=RealisticSimulationSection)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    fuzzy: FuzzySection = Field(default_factory=FuzzySection)
    comparison: ComparisonSection = Field(default_factory=ComparisonSection)
    execution: ExecutionSection = Field(default_factory=ExecutionSection)

    def check(self) -> None:
        c = self.comparison
        for name, refs in (("reference", [c.reference]), ("references", self.references())):
            bad = [r for r in refs if r not in c.algorithms]
            if bad:
                value = repr(c.reference) if name == "reference" else str(refs)
                raise ConfigError(
                    f"comparison.{name} = {value}: must be one of comparison.algorithms "
                    f"({', '.join(c.algorithms)})"
                )

    def references(self) -> list[str]:
        """The algorithms tested against every other (the first gets the verdict sentence)."""
        return [self.comparison.reference]

    def requirements(self) -> Any:
        """The margin requirements of the tuning problem (None: the cost alone)."""
        return None

    def seeds(self) -> dict[str, int]:
        return {"disturbance": self.disturbance.seed, "comparison": self.comparison.seed}

    def problem(self) -> dict[str, Any]:
        """The JSON-ready sections that define the tuning problem (every task's ``problem``)."""
        return json.loads(
            json.dumps(self.model_dump(mode="json", include=set(PROBLEM_SECTIONS)), allow_nan=True)
        )

    def params_for(self, algorithm: str) -> dict[str, Any]:
        """The keywords :data:`PINNED` gives ``algorithm`` (passed to the optimiser; usually none)."""
        return dict(PINNED.get(algorithm, {}))

    def population_for(self, algorithm: str) -> int | None:
        """The population (or batch) ``algorithm`` runs with."""
        if algorithm in OWN_POPULATION:
            return get_algorithm(algorithm).params()["pop_size"]
        return self.comparison.population


class TunersV2Config(TunersConfig):
    """``tuners-v2``: every optimiser on the deployable tuning problem (PM and GM of every joint loop as
    hard constraints, the box derived from them), I-DBO and the default tuner each tested against all."""

    experiment: str = Field(EXPERIMENT_V2, description="versioned experiment id")
    comparison: DeployableComparisonSection = Field(default_factory=DeployableComparisonSection)

    def references(self) -> list[str]:
        c = self.comparison
        return list(dict.fromkeys([c.reference, *c.references]))

    def params_for(self, algorithm: str) -> dict[str, Any]:
        """The keywords :data:`DEPLOYABLE_PARAMS` gives ``algorithm`` (passed to the optimiser)."""
        return dict(DEPLOYABLE_PARAMS.get(algorithm, {}))

    def requirements(self) -> Any:
        from armtune.analysis.requirements import Requirements

        c = self.comparison
        return Requirements(c.phase_margin_min, c.gain_margin_min)


class AblationSection(DeployableComparisonSection):
    """The ablation: I-DBO, DBO and DBO with each of I-DBO's improvements alone, on the deployable problem."""

    algorithms: list[str] = Field(
        list(ABLATION_ALGORITHMS), min_length=2, description="registered algorithms"
    )


class AblationConfig(TunersV2Config):
    """``ablation``: the I-DBO ablation on the deployable tuning problem (``tuners-v2``'s problem,
    budgets and statistics; DBO, DBO + good point set, DBO + sine factor, I-DBO, the non-pinning I-DBO)."""

    experiment: str = Field(EXPERIMENT_ABLATION, description="versioned experiment id")
    comparison: AblationSection = Field(default_factory=AblationSection)


Cell = tuple[str, int, str]


def preflight(cfg: TunersConfig) -> Any:
    """What the run checks before simulating: robot, motion, disturbance, the step against the PD law and,
    under ``step_check = "error"``, the scheduler at the box's upper corner (the fastest candidate of
    every space; the shipped ``"warn"`` lets a box that reaches past the stability limit run), and
    that every algorithm can spend the smallest budget.

    Raises
    ------
    ConfigError
        One line naming the field.
    """

    cfg.check()
    scenario = cfg.build()
    pd = cfg.controller.build()
    c = cfg.comparison
    fuzzy = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    cfg.preflight(scenario, [pd])
    if cfg.simulation.step_check == "error" and c.kp_bounds is not None and c.kd_bounds is not None:
        cfg.preflight(scenario, [fuzzy.with_gains(float(c.kp_bounds[1]), float(c.kd_bounds[1]))])
    check_budgets(cfg, fuzzy, scenario.nominal.n)
    return scenario


def check_budgets(cfg: TunersConfig, template: Any, n: int) -> None:
    """Refuse a budget that some algorithm cannot spend on some space (initialisation plus one iteration).

    Raises
    ------
    ConfigError
        ``comparison.budgets = [...]: gp needs at least 58 simulations in space 'rules' (26-D)``.
    """
    from armtune.errors import BudgetError
    from armtune.optim import Problem
    from armtune.optim.termination import Termination

    c = cfg.comparison
    for space in c.spaces:
        lo, hi = build_space(template, space, task_config_bounds(cfg)).bounds(n)
        for a in c.algorithms:
            pop = cfg.population_for(a)
            alg = get_algorithm(a) if pop is None else get_algorithm(a, pop_size=pop)
            alg.prepare(Problem(lo, hi))
            try:
                Termination(max_evals=min(c.budgets)).horizon(alg.evals_init(), alg.evals_per_iter())
            except BudgetError:
                need = alg.evals_init() + alg.evals_per_iter()
                raise ConfigError(
                    f"comparison.budgets = {c.budgets}: {a} needs at least {need} simulations in space "
                    f"{space!r} ({len(lo)}-D, population {pop})"
                ) from None


def task_config_bounds(cfg: TunersConfig) -> dict[str, Any]:
    """The search box of the config (``kp_bounds``, ``kd_bounds``, ``rule_bounds``)."""
    c = cfg.comparison
    return {
        "kp_bounds": None if c.kp_bounds is None else list(c.kp_bounds),
        "kd_bounds": None if c.kd_bounds is None else list(c.kd_bounds),
        "rule_bounds": list(c.rule_bounds),
    }


# --- the task -------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _problem(key: str) -> tuple[Any, Any]:
    """Scenario and fuzzy template of a problem (cached per process: every task of a worker shares it)."""

    cfg = TunersConfig.model_validate({"experiment": EXPERIMENT_ID, **json.loads(key)})
    scenario = cfg.build()
    return scenario, fuzzy_from_pd_run(scenario, cfg.controller.build(), **cfg.fuzzy.scheduler())[0]


def build_space(template: Any, space: str, config: Mapping[str, Any]) -> Any:
    """The :class:`~armtune.tuning.GainSpace` named ``space`` over ``template`` with the config's box."""
    from armtune.tuning.problem import GainSpace

    return GainSpace(
        template,
        per_joint=space == "per-joint",
        tune_rules=space == "rules",
        kp_bounds=None if config.get("kp_bounds") is None else tuple(config["kp_bounds"]),
        kd_bounds=None if config.get("kd_bounds") is None else tuple(config["kd_bounds"]),
        rule_bounds=tuple(config["rule_bounds"]),
    )


@functools.lru_cache(maxsize=8)
def _deployable_space(key: str, space: str, bounds: str, requirements: str) -> Any:
    """The space of a task with requirements, its box not given derived from them once per process
    (:meth:`~armtune.tuning.problem.GainSpace.for_requirements`: the same box for every task)."""
    from armtune.analysis.requirements import Requirements

    scenario, template = _problem(key)
    return build_space(template, space, json.loads(bounds)).for_requirements(
        scenario, Requirements(**json.loads(requirements))
    )


def run_task(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """One tuning run at a simulation budget, as a JSON-ready record: the campaign task.

    Parameters
    ----------
    config : mapping
        ``problem`` (:meth:`TunersConfig.problem`), ``space``, ``algorithm``, ``budget`` (simulations),
        ``population``, ``params`` (only where :data:`PINNED` names the algorithm: its keywords),
        ``cost`` (:class:`~armtune.tuning.problem.Cost` fields) and the bounds.
    seed : tuple of int
        ``(root seed, s)``: the generator of ``SeedSequence(root).spawn(seeds)[s]``.

    Returns
    -------
    dict
        ``result`` (the optimiser's compact :class:`~armtune.optim.Result`), ``simulations``,
        ``failures`` (candidates that diverged or broke a limit), ``x`` by variable name and
        ``warnings`` (what the optimiser warned, e.g. a good point set that pins coordinates; kept out
        of the terminal and listed in the report).
    """

    from armtune.analysis.requirements import Requirements
    from armtune.tuning.problem import Cost, tune

    key = json.dumps(config["problem"], sort_keys=True, allow_nan=True)
    scenario, template = _problem(key)
    req = config.get("requirements")
    if req is None:
        space = build_space(template, config["space"], config)
    else:
        box = {k: config[k] for k in ("kp_bounds", "kd_bounds", "rule_bounds")}
        space = _deployable_space(key, config["space"], json.dumps(box), json.dumps(req, sort_keys=True))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # the box reaches past the stability limit on purpose (step_check = "warn"): not news per run
        warnings.filterwarnings("ignore", message=r"dt = .* unstable", category=UserWarning)
        tuned = tune(
            scenario,
            space,
            rng=task_rng(seed),
            algorithm=config["algorithm"],
            population=config["population"],
            max_evals=int(config["budget"]),
            cost=Cost(**config["cost"]),
            reuse=False,
            requirements=None if req is None else Requirements(**req),
            **config.get("params", {}),
        )
    return {
        "result": tuned.optimizer.compact().to_dict(),
        "simulations": int(tuned.simulations),
        "failures": int(tuned.failures),
        "x": dict(zip(tuned.names, map(float, tuned.x), strict=True)),
        "warnings": sorted({f"{w.category.__name__}: {w.message}" for w in caught}),
    }


def task_id(cell: Cell, s: int) -> str:
    """The stable id of run ``s`` of a cell (its checkpoint is ``checkpoint/tasks/<id>.json``)."""
    space, budget, algorithm = cell
    return f"{space}__b{budget}__{algorithm}__seed{s:03d}"


def cells(cfg: TunersConfig) -> list[Cell]:
    """Every (space, budget, algorithm), in table order."""
    c = cfg.comparison
    return [(s, b, a) for s in c.spaces for b in c.budgets for a in c.algorithms]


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
        "cost": {
            "metric": c.cost,
            "effort_weight": c.effort_weight,
            "torque_rate_weight": c.torque_rate_weight,
        },
        **task_config_bounds(cfg),
        **({} if req is None else {"requirements": req.identity()}),
    }


def tasks(cfg: TunersConfig) -> list[Task]:
    """The campaign: one task per space, budget, algorithm and seed."""
    c = cfg.comparison
    return [
        Task(task_id(cell, s), run_task, task_config(cfg, cell), (c.seed, s))
        for cell in cells(cfg)
        for s in range(c.seeds)
    ]


# --- the experiment -------------------------------------------------------------------------
@dataclass(frozen=True)
class TunersProgress:
    """What the ``progress`` callback sees after each run (resumed ones first)."""

    done: int
    total: int
    space: str
    budget: int
    algorithm: str
    seed: int
    cost: float
    resumed: bool


@dataclass
class TunersResult:
    """Everything :func:`run_tuners` computed.

    Attributes
    ----------
    config : TunersConfig
    out_dir : Path
    records : dict
        ``(space, budget, algorithm) -> list`` of task records (seed order).
    results : dict
        The same cells -> list of :class:`~armtune.optim.Result`.
    rows : list of dict
        One summary row per cell (``results.csv``).
    tests : dict
        Friedman and Wilcoxon-Holm per ``"space/budget"`` (``tests.json``).
    files : dict
        Name -> path of every file written.
    """

    config: TunersConfig
    out_dir: Path
    records: dict[Cell, list[dict[str, Any]]]
    results: dict[Cell, list[Result]]
    rows: list[dict[str, Any]]
    tests: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)

    def row(self, space: str, budget: int, algorithm: str) -> dict[str, Any]:
        """The summary row of one cell."""
        for r in self.rows:
            if (r["space"], r["budget"], r["algorithm"]) == (space, budget, algorithm):
                return r
        raise KeyError((space, budget, algorithm))

    def finals(self, space: str, budget: int) -> dict[str, np.ndarray]:
        """Final score of every run, by algorithm, shape (seeds,) each: the cost, or with requirements
        the feasibility rules' order over all the space's runs (:func:`armtune.optim.stats.scores`:
        feasible by cost, then infeasible by violation)."""
        algs = self.config.comparison.algorithms
        if self.config.requirements() is None:
            return {a: np.array([r.f for r in self.results[(space, budget, a)]]) for a in algs}
        from armtune.optim.stats import scores

        n = self.config.comparison.seeds
        flat = scores([r for a in algs for r in self.results[(space, budget, a)]])
        return {a: flat[k * n : (k + 1) * n] for k, a in enumerate(algs)}

    def timing(self) -> dict[str, Any]:
        """Wall time of each cell's runs [s] (the manifest's ``timing``; the tables hold none)."""
        out = []
        for (s, b, a), runs in self.results.items():
            w = np.array([r.wall_time for r in runs])
            out.append(
                {
                    "space": s,
                    "budget": b,
                    "algorithm": a,
                    "total_s": float(w.sum()),
                    "mean_s": float(w.mean()),
                }
            )
        return {"cells": out}


def run_tuners(
    out_dir: str | Path,
    config: TunersConfig | None = None,
    *,
    resume: bool = False,
    overwrite: bool = False,
    workers: int | None = None,
    figures: bool = True,
    progress: Callable[[TunersProgress], None] | None = None,
    extra_formats: Sequence[str] = (),
    executor: Executor | ExecutorSpec | str | None = None,
) -> TunersResult:
    """Run (or resume) the tuner comparison and write its tables and figures.

    Parameters
    ----------
    out_dir : str or Path
        Results folder (created).
    config : TunersConfig, optional
        Default: the full budget of the shipped file's keys.
    resume : bool
        Continue from the task checkpoints in ``out_dir`` (the configuration must match).
    overwrite : bool
        Discard an existing checkpoint instead of refusing to start.
    workers : int, optional
        Processes for the runs (default the config's ``[execution] workers``); results do not depend
        on it.
    figures : bool
        Write the convergence figures.
    progress : callable, optional
        Called with a :class:`TunersProgress` after each run.
    extra_formats : sequence of str
        Further figure formats beside each PNG.
    executor : Executor, ExecutorSpec or str, optional
        Where the runs go (:mod:`armtune.campaign`); results do not depend on it.

    Raises
    ------
    ConfigError
        A checkpoint of another configuration, or one without ``resume`` or ``overwrite``.
    ResultsError
        An unreadable checkpoint.
    """
    cfg = config or TunersConfig()
    n_workers = cfg.execution.workers if workers is None else workers
    if isinstance(n_workers, bool) or int(n_workers) != n_workers or n_workers < 1:
        raise ConfigError(f"tuners: workers must be a positive integer, got {n_workers!r}")
    preflight(cfg)
    out = Path(out_dir)
    ckpt = out / "checkpoint"
    identity = json.loads(json.dumps(cfg.identity(), default=json_default, allow_nan=True))
    claim_folder(ckpt, identity, resume=resume, overwrite=overwrite, what="a tuner-comparison")

    campaign = tasks(cfg)

    def note(p: TaskProgress) -> None:
        if progress is None:
            return
        c = p.task.config
        progress(
            TunersProgress(
                p.done,
                p.total,
                c["space"],
                int(c["budget"]),
                c["algorithm"],
                int(p.task.seed[1]),  # type: ignore[index]
                float(p.result["result"]["f"]),
                p.resumed,
            )
        )

    runner, owned = resolve_executor(executor, int(n_workers))
    try:
        flat = runner.map(campaign, checkpoint_dir=ckpt / "tasks", resume=resume, progress=note)
    finally:
        if owned:
            runner.close()
    n = cfg.comparison.seeds
    records = {cell: list(flat[k * n : (k + 1) * n]) for k, cell in enumerate(cells(cfg))}
    results = {cell: [Result.from_dict(r["result"]) for r in recs] for cell, recs in records.items()}
    res = TunersResult(cfg, out, records, results, [], {})
    res.rows = summary_rows(res)
    res.tests = statistics(res)
    _write_outputs(res, figures, tuple(extra_formats))
    return res


# --- analysis -------------------------------------------------------------------------------
def summary_rows(res: TunersResult) -> list[dict[str, Any]]:
    """One row per (space, budget, algorithm): statistics of the final cost over the seeds (with
    requirements: over the runs that end feasible, their count and the cost's quartiles beside)."""
    rows = []
    deb = res.config.requirements() is not None
    for (s, b, a), runs in res.results.items():
        f = np.array([r.f for r in runs])
        recs = res.records[(s, b, a)]
        if deb:
            ok = np.array([r.feasible for r in runs])
            f = np.where(ok, f, np.nan) if ok.any() else np.full(len(runs), np.nan)
            q25, _, q75 = quartiles(f)
            extra = {"feasible_runs": int(ok.sum()), "q25": q25, "q75": q75}
            f_ok = f[np.isfinite(f)] if np.isfinite(f).any() else np.array([np.nan])
            best = int(np.nanargmin(f)) if np.isfinite(f).any() else 0
            rows.append(
                {
                    "space": s,
                    "budget": b,
                    "algorithm": a,
                    "dim": len(runs[0].x),
                    "runs": len(runs),
                    **extra,
                    "best": float(f_ok.min()),
                    "median": float(np.median(f_ok)),
                    "mean": float(f_ok.mean()),
                    "worst": float(f_ok.max()),
                    "std": float(f_ok.std(ddof=1)) if len(f_ok) > 1 else float("nan"),
                    "mean_simulations": float(np.mean([r["simulations"] for r in recs])),
                    "max_simulations": int(max(r["simulations"] for r in recs)),
                    "failed_candidates": int(sum(r["failures"] for r in recs)),
                    "best_seed": best,
                    "x_at_best": " ".join(f"{k}={v:.6g}" for k, v in recs[best]["x"].items()),
                }
            )
            continue
        best = int(np.argmin(f))
        rows.append(
            {
                "space": s,
                "budget": b,
                "algorithm": a,
                "dim": len(runs[0].x),
                "runs": len(runs),
                "best": float(f.min()),
                "median": float(np.median(f)),
                "mean": float(f.mean()),
                "worst": float(f.max()),
                "std": float(f.std(ddof=1)) if len(f) > 1 else float("nan"),
                "mean_simulations": float(np.mean([r["simulations"] for r in recs])),
                "max_simulations": int(max(r["simulations"] for r in recs)),
                "failed_candidates": int(sum(r["failures"] for r in recs)),
                "best_seed": best,
                "x_at_best": " ".join(f"{k}={v:.6g}" for k, v in recs[best]["x"].items()),
            }
        )
    return rows


#: How the verdict sentences name an algorithm.
LABELS = {"idbo": "I-DBO"}


def statistics(res: TunersResult) -> dict[str, Any]:
    """Friedman over the algorithms (blocks: seeds) and Wilcoxon-Holm of the reference against each;
    with several references (tuners-v2) each one's tests and its verdict sentence as well."""
    c = res.config.comparison
    refs = res.config.references()
    out: dict[str, Any] = {"reference": c.reference, "friedman": {}, "wilcoxon": {}}
    deployable = res.config.requirements() is not None
    if deployable:
        out |= {"references": refs, "pairwise": {}, "verdict": {}}
    for s in c.spaces:
        for b in c.budgets:
            key = f"{s}/{b}"
            comparison = compare(res.finals(s, b), refs)
            cmp = comparison.to_dict()
            if cmp["friedman"] is not None:
                out["friedman"][key] = cmp["friedman"]
            out["wilcoxon"][key] = cmp["pairwise"][c.reference]
            if deployable:
                out["pairwise"][key] = cmp["pairwise"]
                out["verdict"][key] = {r: verdict_sentence(comparison, r, LABELS.get(r, r)) for r in refs}
    return out


def statistics_table(res: TunersResult, space: str, budget: int) -> list[dict[str, Any]]:
    """The statistics table of one space and budget: a row per algorithm, best mean rank first.

    Columns: ``algorithm``, ``median`` (final cost), ``mean_rank`` (Friedman, 1 = best), ``pvalue_holm``
    and ``verdict`` (of the reference against it; None and ``"reference"`` for the reference itself);
    ``mean_rank`` is None where the Friedman test was not run.
    """
    c = res.config.comparison
    key = f"{space}/{budget}"
    fr = res.tests["friedman"].get(key)
    wil = {r["other"]: r for r in res.tests["wilcoxon"][key]}
    rows = []
    for a in c.algorithms:
        w = wil.get(a)
        rows.append(
            {
                "algorithm": a,
                "median": res.row(space, budget, a)["median"],
                "mean_rank": fr["mean_ranks"][a] if fr else None,
                "pvalue_holm": w["pvalue_holm"] if w else None,
                "verdict": "reference" if w is None else w["verdict"],
            }
        )
    return sorted(rows, key=lambda r: (r["mean_rank"], r["median"]) if fr else (r["median"], 0.0))


def curve_grid(budget: int, points: int = 25) -> np.ndarray:
    """Simulation counts the convergence curves are tabulated at (1 to ``budget``)."""
    return np.unique(np.round(np.geomspace(1, budget, points)).astype(int))


def best_so_far(run: Result, grid: np.ndarray, feasible: bool) -> np.ndarray:
    """A run's best-so-far cost at ``grid`` (with ``feasible``: NaN where that best is infeasible)."""
    f = run.best_at(grid, "f")
    if not feasible:
        return f
    from armtune.optim.problem import FEASIBILITY_TOL

    return np.where(run.best_at(grid, "violation") <= FEASIBILITY_TOL, f, np.nan)


def curve_rows(res: TunersResult) -> list[dict[str, Any]]:
    """Median, lower and upper quartile of the best-so-far cost over the seeds at :func:`curve_grid`
    (with requirements: of the best feasible so far, NaN in a run until it finds one; the quartiles are
    NaN where no run is feasible yet, written as empty cells)."""
    rows = []
    deb = res.config.requirements() is not None
    for (s, b, a), runs in res.results.items():
        grid = curve_grid(b)
        vals = np.array([best_so_far(r, grid, deb) for r in runs])
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a grid point where no run is feasible yet
            q = np.nanquantile(np.where(np.isfinite(vals), vals, np.nan), [0.25, 0.5, 0.75], axis=0)
        for k, e in enumerate(grid):
            rows.append(
                {
                    "space": s,
                    "budget": b,
                    "algorithm": a,
                    "simulations": int(e),
                    "q25": float(q[0, k]),
                    "median": float(q[1, k]),
                    "q75": float(q[2, k]),
                }
            )
    return rows


# --- output ---------------------------------------------------------------------------------
def run_rows(res: TunersResult) -> list[dict[str, Any]]:
    """One row per run: final cost, simulations, failures and the tuned vector."""
    out = []
    for (s, b, a), recs in res.records.items():
        for i, rec in enumerate(recs):
            out.append(
                {
                    "space": s,
                    "budget": b,
                    "algorithm": a,
                    "seed": i,
                    "cost": float(rec["result"]["f"]),
                    "simulations": rec["simulations"],
                    "failed_candidates": rec["failures"],
                    "x": " ".join(repr(float(v)) for v in rec["x"].values()),
                }
            )
    return out


def _no_nan(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``rows`` with every NaN an empty cell: a statistic over no feasible run (a quartile before any
    run is feasible, the spread of one feasible run) has no value, and says so without a NaN."""
    return [{k: "" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()} for r in rows]


def _write_outputs(res: TunersResult, figures: bool, extra_formats: tuple[str, ...]) -> None:
    out, cfg = res.out_dir, res.config
    c = cfg.comparison
    config = {
        "experiment": cfg.experiment,
        "config": json.loads(json.dumps(cfg.identity(), default=json_default, allow_nan=True)),
        "algorithms": {
            a: get_algorithm(a, **cfg.params_for(a)).params() | {"pop_size": cfg.population_for(a)}
            for a in c.algorithms
        },
        "versions": runtime_versions(),
    }
    files = {
        "config": out / "config.json",
        "table": out / "results.csv",
        "runs": out / "runs.csv",
        "curves": out / "curves.csv",
        "tests": out / "tests.json",
        "markdown": out / "tuners.md",
    }
    _atomic_write(files["config"], json.dumps(config, indent=1, default=json_default))
    _write_csv(files["table"], _no_nan(res.rows))
    _write_csv(files["runs"], run_rows(res))
    _write_csv(files["curves"], _no_nan(curve_rows(res)))
    _atomic_write(files["tests"], json.dumps(res.tests, indent=1, default=json_default))
    _atomic_write(files["markdown"], markdown(res))
    if figures:
        from armtune.plotting.optim import plot_simulation_curves

        for s in c.spaces:
            path = out / f"convergence_{s}.png"
            dim = res.row(s, c.budgets[0], c.algorithms[0])["dim"]
            curves = {
                f"budget {b} simulations": {a: res.results[(s, b, a)] for a in c.algorithms}
                for b in c.budgets
            }
            plot_simulation_curves(
                curves,
                path,
                title=f"Tuner comparison: {SPACE_TITLES[s]} ({dim}-D), {c.seeds} seeds",
                ylabel=f"cost ({c.cost} + torque rate)"
                + (", best feasible" if cfg.requirements() is not None else ""),
                extra_formats=extra_formats,
                feasible_only=cfg.requirements() is not None,
            )
            files[f"convergence_{s}"] = path
    res.files = files


def warnings_by_cell(res: TunersResult) -> dict[Cell, list[str]]:
    """The distinct warnings of each cell's runs (cells without any left out)."""
    out = {}
    for cell, recs in res.records.items():
        ws = sorted({w for r in recs for w in r.get("warnings", ())})
        if ws:
            out[cell] = ws
    return out


def vs_cell(res: TunersResult, key: str, reference: str, other: str) -> str:
    """``"wins (0.004)"``: ``reference``'s Wilcoxon-Holm verdict against ``other`` ("-" for itself)."""
    if other == reference:
        return "-"
    for r in res.tests["pairwise"][key][reference]:
        if r["other"] == other:
            return f"{verdict_word(r['verdict'])} ({r['pvalue_holm']:.2g})"
    raise KeyError((key, reference, other))


def _markdown_deployable(res: TunersResult) -> str:
    """The report of a comparison with requirements: per space and budget the final costs of the
    feasible runs (median and quartiles), the ranks, every reference's tests and its verdict."""
    cfg = res.config
    what = "I-DBO ablation" if isinstance(cfg, AblationConfig) else "Tuner comparison"
    c = cfg.comparison
    refs = cfg.references()
    sens = cfg.simulation.sensing
    duration = getattr(cfg.motion, "duration", None)
    L = [
        f"# {what} ({cfg.experiment})",
        "",
        f"The deployable tuning problem on {cfg.robot.name} ({cfg.motion.kind} motion"
        + (f", {duration:g} s" if duration is not None else "")
        + f"), realistic loop: velocity {sens.velocity} (cutoff {sens.velocity_cutoff:g} Hz, order "
        f"{sens.velocity_order}), delay {sens.delay} samples, actuator lag {sens.actuator_tau:g} s. "
        f"Cost = {c.cost} + {c.torque_rate_weight:g} x torque_rate_sq"
        + (f" + {c.effort_weight:g} x effort_sq" if c.effort_weight else "")
        + f", subject to {cfg.requirements().describe()}, ranked by Deb's rules (a feasible run beats "
        "an infeasible one, infeasible ones by violation). Box: "
        + (
            "Kp " + str(c.kp_bounds)
            if c.kp_bounds is not None
            else "Kp up to 1.5 x the largest meeting the margins"
        )
        + ", "
        + ("Kd " + str(c.kd_bounds) if c.kd_bounds is not None else "Kd up to 1.5 x the largest meeting them")
        + f" (per joint in space 'per-joint'), rule levels {c.rule_bounds}. {c.seeds} runs per cell "
        f"paired by seed (run s: `SeedSequence({c.seed}).spawn({c.seeds})[s]`), population {c.population} "
        "(CMA-ES: its own 4 + 3 ln d; TPE, GP: their batch). Every evaluation is one simulation. Costs "
        "are over the runs that end feasible; ranks and tests over all runs in Deb's order.",
        "",
    ]
    for s in c.spaces:
        for b in c.budgets:
            key = f"{s}/{b}"
            dim = res.row(s, b, c.algorithms[0])["dim"]
            L += [f"## {SPACE_TITLES[s]} ({dim}-D), {b} simulations", ""]
            L += [
                "| algorithm | best | median [IQR] | worst | feasible runs | mean simulations | "
                "failed candidates | mean rank | " + " | ".join(f"{r} vs it (Holm p)" for r in refs) + " |",
                "|---|---|---|---|---|---|---|---|" + "---|" * len(refs),
            ]
            for r in statistics_table(res, s, b):
                row = res.row(s, b, r["algorithm"])
                L.append(
                    f"| {r['algorithm']} | {fmt(row['best'], 6)} | {fmt(row['median'], 6)} "
                    f"[{fmt(row['q25'], 4)}, {fmt(row['q75'], 4)}] | {fmt(row['worst'], 6)} | "
                    f"{row['feasible_runs']}/{row['runs']} | {fmt(row['mean_simulations'], 6)} | "
                    f"{row['failed_candidates']} | {fmt(r['mean_rank'], 3)} | "
                    + " | ".join(vs_cell(res, key, ref, r["algorithm"]) for ref in refs)
                    + " |"
                )
            fr = res.tests["friedman"].get(key)
            if fr:
                L += [
                    "",
                    f"Friedman test over {fr['n_blocks']} seeds: chi2 = {fr['statistic']:.4g}, "
                    f"p = {fr['pvalue']:.3g}.",
                ]
            for ref in refs:
                L += ["", f"**Verdict.** {res.tests['verdict'][key][ref]}"]
            L.append("")
    warned = warnings_by_cell(res)
    if warned:
        L += ["## Optimiser warnings", ""]
        L += [f"- {s}, {b} simulations, {a}: {w}" for (s, b, a), ws in warned.items() for w in ws]
        L.append("")
    L += [
        "Wall times are in the run's manifest.json (`timing`), kept out of the tables so that a resumed run "
        "writes them byte for byte.",
        "",
    ]
    return "\n".join(L)


def markdown(res: TunersResult) -> str:
    """The report: per space and budget, the final costs and the statistics table, then a closing note."""
    if res.config.requirements() is not None:
        return _markdown_deployable(res)
    cfg = res.config
    c = cfg.comparison
    s_dt = cfg.simulation.sensing
    duration = getattr(cfg.motion, "duration", None)
    L = [
        f"# Tuner comparison ({cfg.experiment})",
        "",
        f"Table 4's DBO-fuzzy-PD tuning problem on {cfg.robot.name} ({cfg.motion.kind} motion"
        + (f", {duration:g} s" if duration is not None else "")
        + "), realistic "
        f"loop: velocity {s_dt.velocity} (cutoff {s_dt.velocity_cutoff:g} Hz, order {s_dt.velocity_order}), "
        f"delay {s_dt.delay} samples, "
        f"actuator lag {s_dt.actuator_tau:g} s. Cost = {c.cost} + {c.torque_rate_weight:g} x torque_rate_sq"
        + (f" + {c.effort_weight:g} x effort_sq" if c.effort_weight else "")
        + f"; box Kp {c.kp_bounds}, Kd {c.kd_bounds}, rule levels {c.rule_bounds}. {c.seeds} runs per "
        f"cell paired by seed (run s: `SeedSequence({c.seed}).spawn({c.seeds})[s]`), population "
        f"{c.population} (CMA-ES: its own 4 + 3 ln d; TPE, GP: their batch). Every evaluation is one "
        "simulation.",
        "",
    ]
    for s in c.spaces:
        for b in c.budgets:
            key = f"{s}/{b}"
            dim = res.row(s, b, c.algorithms[0])["dim"]
            L += [f"## {SPACE_TITLES[s]} ({dim}-D), {b} simulations", ""]
            L += [
                "| algorithm | best | median | mean | worst | std | mean simulations | failed candidates | "
                f"mean rank | {c.reference} vs it (Holm p) |",
                "|---|---|---|---|---|---|---|---|---|---|",
            ]
            for r in statistics_table(res, s, b):
                row = res.row(s, b, r["algorithm"])
                vs = (
                    "-"
                    if r["verdict"] == "reference"
                    else f"{verdict_word(r['verdict'])} ({r['pvalue_holm']:.2g})"
                )
                L.append(
                    f"| {r['algorithm']} | {fmt(row['best'], 6)} | {fmt(row['median'], 6)} | "
                    f"{fmt(row['mean'], 6)} | {fmt(row['worst'], 6)} | {fmt(row['std'], 3)} | "
                    f"{fmt(row['mean_simulations'], 6)} | "
                    f"{row['failed_candidates']} | {fmt(r['mean_rank'], 3)} | {vs} |"
                )
            fr = res.tests["friedman"].get(key)
            if fr:
                L += [
                    "",
                    f"Friedman test over {fr['n_blocks']} seeds: chi2 = {fr['statistic']:.4g}, "
                    f"p = {fr['pvalue']:.3g}.",
                ]
            L.append("")
    warned = warnings_by_cell(res)
    if warned:
        L += ["## Optimiser warnings", ""]
        L += [f"- {s}, {b} simulations, {a}: {w}" for (s, b, a), ws in warned.items() for w in ws]
        L.append("")
    L += [
        "## Closing note",
        "",
        closing_note(res),
        "",
        "Wall times are in the run's manifest.json (`timing`), kept out of the tables so that a resumed run "
        "writes them byte for byte.",
        "",
    ]
    return "\n".join(L)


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


__all__ = [
    "DEFAULT_ALGORITHMS",
    "EXPERIMENT_ID",
    "REALISTIC_LOOP",
    "SPACES",
    "ComparisonSection",
    "RealisticSimulationSection",
    "TunersConfig",
    "TunersProgress",
    "TunersResult",
    "build_space",
    "closing_note",
    "curve_rows",
    "markdown",
    "preflight",
    "run_task",
    "run_tuners",
    "statistics",
    "statistics_table",
    "tasks",
]
