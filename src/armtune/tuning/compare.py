"""Tuners compared on one closed-loop tuning problem: the named search spaces over a controller template,
one tuner's run at a simulation budget as a JSON-ready record, and the smallest budget a tuner can spend.

Every evaluation of a run is one simulation (the tuning problem's reuse of repeated candidates is off), so
equal budgets are equal simulation counts; a tuner that works in whole iterations stops at the last one
the budget covers (``simulations`` in the record says what it spent). On your own arm::

    space = build_space(template, "per-joint", {"kp_bounds": [0, 4000], "kd_bounds": [0, 150]})
    rec = tuner_run(scenario, space, algorithm="pso", budget=300, rng=np.random.default_rng(1))
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from armtune.analysis.comparison import quartiles
from armtune.analysis.comparison_tables import spread
from armtune.analysis.requirements import Requirements
from armtune.control import Controller
from armtune.errors import ConfigError
from armtune.optim import Problem, Result, algorithm_names, get_algorithm
from armtune.sections import NonNegativeFloat, NonNegativeInt, Section, members, one_of
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import COST_METRICS, Cost, GainSpace, tune
from armtune.tuning.sections import Bounds, check_bounds

__all__ = ["DEFAULT_ALGORITHMS", "SPACES", "SPACE_TITLES", "ComparisonSection", "DeployableComparisonSection"]
__all__ += ["build_space", "cell_summary", "record_row", "smallest_budget", "tuner_run"]

#: The search spaces: one (Kp, Kd) pair for every joint; a pair per joint; the shared pair and the free
#: output levels of a fuzzy scheduler's rule tables.
SPACES = ("shared", "per-joint", "rules")
SPACE_TITLES = {
    "shared": "2-D shared gains (Kp, Kd)",
    "per-joint": "per-joint gains (Kp_j, Kd_j)",
    "rules": "shared gains and the rule levels",
}
DEFAULT_ALGORITHMS = ("idbo", "idbo-tuning", "dbo", "gwo", "bka", "pso", "de", "cmaes", "random", "tpe", "gp")


def build_space(template: Controller, space: str, box: Mapping[str, Any]) -> GainSpace:
    """The :class:`~armtune.tuning.problem.GainSpace` named ``space`` (one of :data:`SPACES`) over
    ``template``.

    Parameters
    ----------
    template : Controller
        The controller whose gains (and, for ``"rules"``, whose fuzzy rule levels) are searched.
    space : str
    box : mapping
        ``kp_bounds`` [1/s^2] and ``kd_bounds`` [1/s] (each ``[lo, hi]``, or None or absent: derived by
        the space), ``rule_bounds`` (dimensionless levels; default ``[0.5, 2.0]``).
    """
    if space not in SPACES:
        raise ValueError(f"space must be one of {', '.join(SPACES)}, got {space!r}")

    def pair(key: str) -> tuple[float, float] | None:
        value = box.get(key)
        return None if value is None else (float(value[0]), float(value[1]))

    return GainSpace(
        template,
        per_joint=space == "per-joint",
        tune_rules=space == "rules",
        kp_bounds=pair("kp_bounds"),
        kd_bounds=pair("kd_bounds"),
        rule_bounds=pair("rule_bounds") or (0.5, 2.0),
    )


def smallest_budget(lo: np.ndarray, hi: np.ndarray, algorithm: str, population: int | None = None) -> int:
    """The simulations ``algorithm`` spends on its initialisation and first iteration in the box
    ``[lo, hi]``: the least budget a run of it can be given (a smaller one is a
    :class:`~armtune.errors.BudgetError` of :meth:`~armtune.optim.termination.Termination.horizon`).

    Parameters
    ----------
    lo, hi : ndarray, shape (d,)
    algorithm : str
        A registered algorithm.
    population : int, optional
        Its population or batch (None: the algorithm's own).
    """
    alg = get_algorithm(algorithm) if population is None else get_algorithm(algorithm, pop_size=population)
    alg.prepare(Problem(lo, hi))
    return int(alg.evals_init() + alg.evals_per_iter())


def cell_summary(
    runs: Sequence[Result], records: Sequence[Mapping[str, Any]], feasible: bool
) -> dict[str, Any]:
    """Statistics of one cell's runs (one per seed) of :func:`tuner_run`.

    Parameters
    ----------
    runs : sequence of Result
        The runs' optimiser results (``record["result"]``), seed order.
    records : sequence of dict
        The runs' records.
    feasible : bool
        Under requirements: the cost's statistics over the runs that end feasible, with their count
        (``feasible_runs``) and the quartiles ``q25``, ``q75`` (NaN where none is feasible).

    Returns
    -------
    dict
        ``dim``, ``runs``, (``feasible_runs``, ``q25``, ``q75``), ``best``, ``median``, ``mean``,
        ``worst``, ``std`` of the final cost (:func:`~armtune.analysis.comparison_tables.spread`),
        ``mean_simulations``, ``max_simulations``, ``failed_candidates`` (over the runs), ``best_seed``
        and ``x_at_best`` (its tuned vector, ``name=value`` pairs).
    """
    f = np.array([r.f for r in runs])
    extra: dict[str, Any] = {}
    kept, best = f, int(np.argmin(f))
    if feasible:
        ok = np.array([r.feasible for r in runs])
        f = np.where(ok, f, np.nan) if ok.any() else np.full(len(runs), np.nan)
        q25, _, q75 = quartiles(f)
        extra = {"feasible_runs": int(ok.sum()), "q25": q25, "q75": q75}
        kept = f[np.isfinite(f)]
        best = int(np.nanargmin(f)) if kept.size else 0
    return {
        "dim": len(runs[0].x),
        "runs": len(runs),
        **extra,
        **spread(kept),
        "mean_simulations": float(np.mean([r["simulations"] for r in records])),
        "max_simulations": int(max(r["simulations"] for r in records)),
        "failed_candidates": int(sum(r["failures"] for r in records)),
        "best_seed": best,
        "x_at_best": " ".join(f"{k}={v:.6g}" for k, v in records[best]["x"].items()),
    }


def record_row(record: Mapping[str, Any]) -> dict[str, Any]:
    """The columns of one :func:`tuner_run` record in a table of runs: final ``cost``, ``simulations``,
    ``failed_candidates`` and the tuned vector ``x`` (exact, space-separated)."""
    return {
        "cost": float(record["result"]["f"]),
        "simulations": record["simulations"],
        "failed_candidates": record["failures"],
        "x": " ".join(repr(float(v)) for v in record["x"].values()),
    }


def tuner_run(
    scenario: Scenario,
    space: GainSpace,
    *,
    algorithm: str,
    budget: int,
    rng: np.random.Generator,
    population: int | None = 30,
    cost: Cost | None = None,
    requirements: Requirements | None = None,
    **params: Any,
) -> dict[str, Any]:
    """One tuning run of ``algorithm`` at ``budget`` simulations, as a JSON-ready record.

    Parameters
    ----------
    scenario : Scenario
    space : GainSpace
    algorithm : str
        A registered algorithm.
    budget : int
        Simulations the run may spend.
    rng : numpy.random.Generator
    population : int or None
        Population or batch (None: the algorithm's own, e.g. CMA-ES's 4 + 3 ln d).
    cost : Cost, optional
        Default: the tuning problem's (IAE).
    requirements : Requirements, optional
        Margin requirements as hard constraints (Deb's rules); None: the cost alone.
    **params
        The algorithm's keywords.

    Returns
    -------
    dict
        ``result`` (the optimiser's compact :class:`~armtune.optim.Result` as a dict), ``simulations``,
        ``failures`` (candidates that diverged or broke a limit), ``x`` (the tuned vector by variable
        name) and ``warnings`` (the distinct warnings the run raised, e.g. a good point set that pins
        coordinates: kept out of the terminal so that a caller can list them once).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # a box that reaches past the stability limit is searched on purpose: a failing candidate costs
        # +inf, and the step check's warning would repeat once per candidate
        warnings.filterwarnings("ignore", message=r"dt = .* unstable", category=UserWarning)
        tuned = tune(
            scenario,
            space,
            rng=rng,
            algorithm=algorithm,
            max_evals=int(budget),
            cost=cost,
            reuse=False,
            requirements=requirements,
            population=population,
            **params,
        )
    return {
        "result": tuned.optimizer.compact().to_dict(),
        "simulations": int(tuned.simulations),
        "failures": int(tuned.failures),
        "x": dict(zip(tuned.names, map(float, tuned.x), strict=True)),
        "warnings": sorted({f"{w.category.__name__}: {w.message}" for w in caught}),
    }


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

    @field_validator("algorithms", "spaces", "budgets")
    @classmethod
    def _unique(cls, value: list[Any], info: ValidationInfo) -> list[Any]:
        return members(value, algorithm_names() if info.field_name == "algorithms" else None)

    @field_validator("cost")
    @classmethod
    def _cost(cls, value: str) -> str:
        return one_of(value, COST_METRICS)

    @field_validator("kp_bounds", "kd_bounds", "rule_bounds")
    @classmethod
    def _check_bounds(cls, value: list[float]) -> list[float]:
        return check_bounds(value)

    def box(self) -> dict[str, Any]:
        """The search box: ``kp_bounds`` [1/s^2], ``kd_bounds`` [1/s] (None: derived from the
        requirements) and ``rule_bounds``, as :func:`build_space` takes it."""
        kp, kd = self.kp_bounds, self.kd_bounds
        return {
            "kp_bounds": None if kp is None else list(kp),
            "kd_bounds": None if kd is None else list(kd),
            "rule_bounds": list(self.rule_bounds),
        }

    def cost_fields(self) -> dict[str, Any]:
        """The :class:`~armtune.tuning.problem.Cost` of the comparison, as its keyword arguments."""
        return {
            "metric": self.cost,
            "effort_weight": self.effort_weight,
            "torque_rate_weight": self.torque_rate_weight,
        }

    def requirements(self) -> Requirements | None:
        """The margin requirements every run must meet (None: the cost alone)."""
        return None

    def tested(self) -> list[str]:
        """The algorithms each tested against every other (the first gets the verdict)."""
        return [self.reference]

    def describe(self) -> str:
        """What a report says of the comparison: the cost, the box (and the constraints), the seeds."""
        effort = f" + {self.effort_weight:g} x effort_sq" if self.effort_weight else ""
        seeds = f"`SeedSequence({self.seed}).spawn({self.seeds})[s]`"
        return (
            f"Cost = {self.cost} + {self.torque_rate_weight:g} x torque_rate_sq{effort}{self._box_text()}"
            f"{self.seeds} runs per cell paired by seed (run s: {seeds}), population {self.population} "
            "(CMA-ES: its own 4 + 3 ln d; TPE, GP: their batch). Every evaluation is one simulation."
        )

    def _box_text(self) -> str:
        return f"; box Kp {self.kp_bounds}, Kd {self.kd_bounds}, rule levels {self.rule_bounds}. "

    def check_budgets(self, template: Controller, n: int, population: Callable[[str], int | None]) -> None:
        """Refuse a budget that some algorithm cannot spend in some space (:func:`smallest_budget`).

        Parameters
        ----------
        template : Controller
            The controller the spaces search over.
        n : int
            Joints.
        population : callable
            ``population(algorithm)``: the population or batch it runs with.

        Raises
        ------
        ConfigError
            ``comparison.budgets = [...]: gp needs at least 58 simulations in space 'rules' (26-D, ...)``.
        """
        for space in self.spaces:
            lo, hi = build_space(template, space, self.box()).bounds(n)
            for a in self.algorithms:
                need = smallest_budget(lo, hi, a, population(a))
                if min(self.budgets) < need:
                    raise ConfigError(
                        f"comparison.budgets = {self.budgets}: {a} needs at least {need} simulations in "
                        f"space {space!r} ({len(lo)}-D, population {population(a)})"
                    )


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

    def requirements(self) -> Requirements:
        return Requirements(self.phase_margin_min, self.gain_margin_min)

    def tested(self) -> list[str]:
        return list(dict.fromkeys([self.reference, *self.references]))

    def describe(self) -> str:
        return (
            super().describe()
            + " Costs are over the runs that end feasible; ranks and tests over all runs in Deb's order."
        )

    def _box_text(self) -> str:
        kp = (
            f"Kp {self.kp_bounds}"
            if self.kp_bounds is not None
            else "Kp up to 1.5 x the largest meeting the margins"
        )
        kd = (
            f"Kd {self.kd_bounds}"
            if self.kd_bounds is not None
            else "Kd up to 1.5 x the largest meeting them"
        )
        return (
            f", subject to {self.requirements().describe()}, ranked by Deb's rules (a feasible run beats an "
            f"infeasible one, infeasible ones by violation). Box: {kp}, {kd} (per joint in space "
            f"'per-joint'), rule levels {self.rule_bounds}. "
        )
