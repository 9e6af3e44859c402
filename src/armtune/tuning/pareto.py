"""Pareto tuning: the front of tracking error against torque rate or feedback effort, by NSGA-II.

:func:`tune_pareto` searches a :class:`~armtune.tuning.problem.GainSpace` for the candidates that no other
candidate beats on both of two objectives (``("IAE", "torque_rate_sq")`` or ``("IAE",
"feedback_effort_sq")``, or any pair of :class:`~armtune.tuning.problem.Cost`), with pymoo's NSGA-II (Deb et
al. 2002: SBX crossover, polynomial mutation, rank and crowding survival, binary tournaments). Each
generation's offspring are simulated as one batch on the scenario (or, with ``robust=``, as one batch
of ``offspring x K`` draws, each objective reduced by the mean or CVaR over the draws). A candidate
that fails (diverges, leaves its limits, breaks the error bound) gets +inf objectives and a violated
constraint, so NSGA-II ranks it below every feasible one and the front never holds it.

The budget is counted as :func:`armtune.tuning.problem.tune` counts it: ``pop_size`` evaluations for the
initial population, then ``pop_size`` per generation, whole generations only, so ``n_gen = 10`` with
``pop_size = 30`` spends the paper's 330 evaluations, as does ``max_evals = 330``. Every draw comes
from the caller's generator (pymoo's operators are handed it), so the same seed gives the same front;
an evaluation log (``checkpoint=``) lets an interrupted run resume bit-identical to an uninterrupted
one, as :func:`~armtune.tuning.problem.tune` does.

The front returned is the non-dominated set of every feasible candidate evaluated, sorted by the
first objective. Its **knee** is the point farthest from the line through the front's two extremes
once each objective is normalised to [0, 1] over the front (``f' = (f - min) / (max - min)``): the
extremes become (0, 1) and (1, 0), and the knee maximises ``(1 - f1' - f2') / sqrt(2)``, the point
where a unit of one objective costs most of the other (Das 1999; Branke et al. 2004). Ties go to
the lower first objective.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.analysis.requirements import Requirements
from armtune.control.base import Controller
from armtune.errors import BudgetError, OptimizationError
from armtune.sim.scenario import Scenario
from armtune.tuning.evaluator import CandidateEvaluator
from armtune.tuning.problem import DEFAULT_REQUIREMENTS, Cost, EvaluationLog, GainSpace, checkpoint_meta
from armtune.tuning.robust import Robustness, RobustScenario

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

#: Units of the objectives that are one metric summed over the joints.
UNITS = {
    "IAE": "rad s",
    "IAE_sum": "rad",
    "ISE": "rad^2 s",
    "ISE_sum": "rad^2",
    "ITAE": "rad s^2",
    "ITAE_sum": "rad s",
    "ITSE": "rad^2 s^2",
    "ITSE_sum": "rad^2 s",
    "torque_rate_sq": "N^2 m^2 / s",
    "feedback_effort_sq": "N^2 m^2 s",
}


def objective_label(cost: Cost) -> tuple[str, str]:
    """(name, unit) of an objective: the metric and its unit, or the weighted sum (unit '')."""
    weights = {
        "effort_sq": cost.effort_weight,
        "saturation_time": cost.saturation_weight,
        "torque_rate_sq": cost.torque_rate_weight,
        "feedback_effort_sq": cost.feedback_weight,
    }
    extra = [f"{w:g} {name}" for name, w in weights.items() if w]
    if not extra:
        return cost.metric, UNITS[cost.metric]
    return " + ".join([cost.metric, *extra]), ""


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``F`` (N, m) that no other row dominates (all <=, one <), ascending."""
    F = np.asarray(F, dtype=float)
    keep = []
    for i in range(len(F)):
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        if not dominated.any():
            keep.append(i)
    return np.asarray(keep, dtype=int)


def knee_index(F: np.ndarray) -> int:
    """The knee of a two-objective front ``F`` (k, 2): the point of maximum distance to the line
    through the normalised extremes (see the module docstring); 0 for a single point."""
    F = np.asarray(F, dtype=float)
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    G = (F - lo) / span
    distance = (1.0 - G.sum(axis=1)) / math.sqrt(2.0)
    best = np.flatnonzero(distance == distance.max())
    return int(best[np.argmin(F[best, 0])])


@dataclass(frozen=True)
class ParetoProgress:
    """What a Pareto run reports after every generation (the initial population is generation 0)."""

    generation: int
    n_evals: int
    front_size: int
    front: np.ndarray


@dataclass(frozen=True)
class ParetoResult:
    """Outcome of :func:`tune_pareto` or :func:`pareto_search`.

    Attributes
    ----------
    x : ndarray, shape (k, dim)
        The non-dominated search vectors, by ascending first objective.
    F : ndarray, shape (k, 2)
        Their objectives.
    knee : int
        Row of the knee point in ``x`` and ``F``.
    objectives : tuple of str
        Objective names.
    units : tuple of str
        Their units.
    names : tuple of str
        Variable names.
    controllers : tuple of Controller
        The front's controllers (empty for a problem that is not a tuning problem).
    evaluations : int
        Candidates evaluated (the budget; replayed ones from a checkpoint included).
    generations : int
        Generations after the initial population.
    simulations : int
        Closed-loop simulations of the whole run, over every process that worked on it (``K`` per
        candidate with robust draws; a resumed run adds those its checkpoint records).
    simulation_time, wall_time : float
        [s].
    failures : int
        Evaluated candidates that failed, over the whole run.
    simulations_here : int
        Simulations run in this process (those answered from a checkpoint excluded).
    seed : int or None
        The seed recorded in the checkpoint's identity (None: none given).
    X_evaluated, F_evaluated : ndarray, shape (N, dim) and (N, 2)
        Every distinct candidate evaluated and its objectives (+inf where it failed).
    robustness : Robustness or None
        The draws and risk measure each objective was reduced over (None: the nominal scenario).
    """

    x: np.ndarray
    F: np.ndarray
    knee: int
    objectives: tuple[str, ...]
    units: tuple[str, ...]
    names: tuple[str, ...]
    controllers: tuple[Controller, ...] = ()
    evaluations: int = 0
    generations: int = 0
    simulations: int = 0
    simulation_time: float = 0.0
    wall_time: float = 0.0
    failures: int = 0
    simulations_here: int = 0
    seed: int | None = None
    X_evaluated: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    F_evaluated: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    robustness: Robustness | None = None

    @property
    def knee_x(self) -> np.ndarray:
        """The knee's search vector, shape (dim,)."""
        return self.x[self.knee]

    @property
    def knee_controller(self) -> Controller | None:
        """The knee's controller (None without controllers)."""
        return self.controllers[self.knee] if self.controllers else None

    def to_frame(self) -> pd.DataFrame:
        """The front as a DataFrame: one row per point, the variables, the objectives, ``knee`` (bool),
        and ``controller`` (its description) when there are controllers."""
        import pandas as pd

        data: dict[str, Any] = {name: self.x[:, i] for i, name in enumerate(self.names)}
        for i, name in enumerate(self.objectives):
            data[name] = self.F[:, i]
        data["knee"] = np.arange(len(self.F)) == self.knee
        if self.controllers:
            data["controller"] = [c.describe() for c in self.controllers]
        frame = pd.DataFrame(data)
        frame.attrs.update(units=dict(zip(self.objectives, self.units, strict=True)))
        return frame

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the front, the knee, the budget)."""
        return {
            "objectives": list(self.objectives),
            "units": list(self.units),
            "front": [
                {
                    "x": dict(zip(self.names, map(float, x), strict=True)),
                    "objectives": dict(zip(self.objectives, map(float, f), strict=True)),
                }
                for x, f in zip(self.x, self.F, strict=True)
            ],
            "knee": int(self.knee),
            "knee_controller": None if not self.controllers else self.controllers[self.knee].describe(),
            "evaluations": self.evaluations,
            "generations": self.generations,
            "simulations": self.simulations,
            "simulation_time_s": self.simulation_time,
            "wall_time_s": self.wall_time,
            "failures": self.failures,
            "simulations_this_process": self.simulations_here,
            "seed": self.seed,
            "robust": None if self.robustness is None else self.robustness.to_dict(),
        }

    def plot(self, path: str | Path | None = None, **kwargs: Any) -> Figure:
        """Draw the front, the other candidates and the knee (:func:`armtune.plotting.pareto.plot_pareto`)."""
        from armtune.plotting.pareto import plot_pareto

        return plot_pareto(self, path, **kwargs)


class VectorLog(EvaluationLog):
    """An :class:`~armtune.tuning.problem.EvaluationLog` whose values are objective vectors."""

    @staticmethod
    def decode(value: Any) -> Any:
        return tuple(float(v) for v in value)

    @staticmethod
    def encode(value: Any) -> Any:
        return [repr(float(v)) for v in value]


def _budget(pop_size: int, n_gen: int | None, max_evals: int | None) -> int:
    if isinstance(pop_size, bool) or int(pop_size) != pop_size or pop_size < 4:
        raise BudgetError(
            f"pop_size must be an integer of at least 4 (NSGA-II mates pairs), got {pop_size!r}"
        )
    if max_evals is not None:
        if isinstance(max_evals, bool) or int(max_evals) != max_evals or max_evals < pop_size:
            raise BudgetError(
                f"max_evals must be an integer of at least pop_size = {pop_size}, got {max_evals!r}"
            )
        return (int(max_evals) - int(pop_size)) // int(pop_size)
    if n_gen is None:
        raise BudgetError("give a budget: n_gen or max_evals")
    if isinstance(n_gen, bool) or int(n_gen) != n_gen or n_gen < 0:
        raise BudgetError(f"n_gen must be a non-negative integer, got {n_gen!r}")
    return int(n_gen)


def pareto_search(
    evaluate: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    rng: np.random.Generator,
    pop_size: int = 40,
    n_gen: int | None = 10,
    max_evals: int | None = None,
    objectives: Sequence[str] = ("f1", "f2"),
    units: Sequence[str] = ("", ""),
    names: Sequence[str] | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    meta: dict[str, Any] | None = None,
    callback: Callable[[ParetoProgress], bool | None] | None = None,
    seed: int | None = None,
    simulations_per_evaluation: int = 1,
    n_constraints: int = 0,
) -> ParetoResult:
    """NSGA-II on a batched two-objective function; the engine of :func:`tune_pareto`.

    Parameters
    ----------
    evaluate : callable
        ``X`` (P, dim) to objectives (P, 2), +inf in a row whose candidate failed, followed by
        ``n_constraints`` constraint values ``g <= 0`` (P, 2 + m). Called once per generation with
        the rows the log does not know.
    lower, upper : ndarray, shape (dim,)
        Search box.
    rng : numpy.random.Generator
        Every draw of NSGA-II's sampling, selection, crossover and mutation.
    pop_size : int
        Population (and offspring per generation).
    n_gen : int, optional
        Generations after the initial population (``pop_size (1 + n_gen)`` evaluations).
    max_evals : int, optional
        Budget in evaluations, whole generations only (overrides ``n_gen``).
    objectives, units, names : sequence of str
        Objective names and units, variable names (default ``x1..``).
    checkpoint : path, optional
        JSON evaluation log written after every generation; ``resume`` continues from it.
    meta : dict, optional
        The identity the log records and a resume must match.
    callback : callable, optional
        Called after every generation with a :class:`ParetoProgress`; True stops.
    seed : int, optional
        Recorded in the result.
    simulations_per_evaluation : int
        What one evaluation costs in simulations (K with robust draws), for the log's counts and
        :attr:`ParetoResult.simulations`.
    n_constraints : int
        Constraint columns after the objectives; the front holds only candidates meeting them all
        (NSGA-II's constrained domination ranks the others by their total violation).
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    if not isinstance(rng, np.random.Generator):
        raise OptimizationError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lower.ndim != 1 or lower.shape != upper.shape or not np.all(lower < upper):
        raise OptimizationError(
            f"the search box needs lower < upper in every coordinate, got {lower}, {upper}"
        )
    if len(objectives) != 2 or len(units) != 2:
        raise OptimizationError(f"a Pareto search takes two objectives, got {list(objectives)}")
    generations = _budget(pop_size, n_gen, max_evals)
    dim = len(lower)
    names = tuple(names) if names is not None else tuple(f"x{i + 1}" for i in range(dim))
    log = VectorLog(Path(checkpoint) if checkpoint is not None else None, meta or {})
    if resume:
        log.load()
    seen: dict[str, int] = {}
    order: list[np.ndarray] = []
    counts = {"evaluations": 0, "here": 0}
    width = 2 + int(n_constraints)

    def usable(F: np.ndarray) -> np.ndarray:
        return np.all(np.isfinite(F[:, :2]), axis=1) & np.all(F[:, 2:] <= 0.0, axis=1)

    def batch(X: np.ndarray) -> np.ndarray:
        keys = [EvaluationLog.key(x) for x in X]
        todo = [i for i, k in enumerate(keys) if k not in log.costs]
        if todo:
            F = np.asarray(evaluate(X[todo]), dtype=float)
            if F.shape != (len(todo), width):
                raise OptimizationError(f"evaluate returned shape {F.shape}, expected ({len(todo)}, {width})")
            for i, f in zip(todo, F, strict=True):
                log.costs[keys[i]] = tuple(float(v) for v in f)
            log.simulations += len(todo) * int(simulations_per_evaluation)
            counts["here"] += len(todo) * int(simulations_per_evaluation)
            log.failures += int(np.sum(~np.all(np.isfinite(F[:, :2]), axis=1)))
            log.save()
        out = np.array([log.costs[k] for k in keys], dtype=float).reshape(len(X), width)
        for x, k in zip(X, keys, strict=True):
            counts["evaluations"] += 1
            if k not in seen:
                seen[k] = len(order)
                order.append(np.array(x, dtype=float))
        return out

    class _Problem(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=dim, n_obj=2, n_ieq_constr=width - 1, xl=lower, xu=upper)

        def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            V = batch(np.asarray(X, dtype=float))
            F = V[:, :2]
            failed = ~np.all(np.isfinite(F), axis=1)
            out["F"] = np.where(failed[:, None], np.finfo(float).max, F)
            G = np.where(failed[:, None] | ~np.isfinite(V[:, 2:]), 1.0, V[:, 2:])
            out["G"] = np.column_stack([np.where(failed, 1.0, -1.0), G])

    algorithm = NSGA2(
        pop_size=int(pop_size),
        sampling=FloatRandomSampling(),
        crossover=SBX(eta=15, prob=0.9),
        mutation=PM(eta=20),
        eliminate_duplicates=True,
    )
    algorithm.setup(_Problem(), termination=("n_gen", generations + 1), verbose=False)
    algorithm.random_state = rng
    t0 = time.perf_counter()
    done = -1
    for gen in range(generations + 1):
        algorithm.next()
        done = gen
        if callback is not None:
            X_all = np.array(order)
            V_all = np.array([log.costs[EvaluationLog.key(x)] for x in X_all]).reshape(-1, width)
            ok = usable(V_all)
            F_ok = V_all[ok, :2]
            front = F_ok[non_dominated(F_ok)] if ok.any() else np.zeros((0, 2))
            if callback(ParetoProgress(gen, counts["evaluations"], len(front), front)):
                break
    wall = time.perf_counter() - t0
    X_all = np.array(order, dtype=float).reshape(-1, dim)
    V_all = np.array([log.costs[EvaluationLog.key(x)] for x in X_all], dtype=float).reshape(-1, width)
    F_all = V_all[:, :2]
    ok = np.flatnonzero(usable(V_all))
    if len(ok) == 0:
        why = "failed or missed the requirements" if n_constraints else "failed"
        raise OptimizationError(
            f"no feasible candidate in {counts['evaluations']} evaluations: every one {why}; "
            "narrow the search box, relax the requirements or check the scenario"
        )
    idx = ok[non_dominated(F_all[ok])]
    idx = idx[np.lexsort((F_all[idx, 1], F_all[idx, 0]))]
    F = F_all[idx]
    return ParetoResult(
        x=X_all[idx],
        F=F,
        knee=knee_index(F),
        objectives=tuple(objectives),
        units=tuple(units),
        names=names,
        evaluations=counts["evaluations"],
        generations=max(done, 0),
        wall_time=wall,
        simulations=log.simulations,
        failures=log.failures,
        simulations_here=counts["here"],
        seed=seed,
        X_evaluated=X_all,
        F_evaluated=F_all,
    )


def tune_pareto(
    scenario: Scenario,
    space: GainSpace,
    objectives: Sequence[str | Cost] = ("IAE", "torque_rate_sq"),
    *,
    rng: np.random.Generator,
    pop_size: int = 30,
    n_gen: int | None = 10,
    max_evals: int | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    callback: Callable[[ParetoProgress], bool | None] | None = None,
    seed: int | None = None,
    robust: Robustness | None = None,
    requirements: Requirements | None = DEFAULT_REQUIREMENTS,
) -> ParetoResult:
    """The Pareto front of two costs over a gain space, by NSGA-II at a counted budget.

    Parameters
    ----------
    scenario, space :
        As in :func:`armtune.tuning.problem.tune`.
    objectives : pair of str or Cost
        Metric names (``"IAE"``, ``"torque_rate_sq"``, ``"feedback_effort_sq"``, any of
        :data:`armtune.tuning.COST_METRICS`) or weighted :class:`~armtune.tuning.Cost` objects.
    rng : numpy.random.Generator
        Drives NSGA-II (required).
    pop_size : int
        Population (the paper's 30).
    n_gen : int, optional
        Generations after the initial population (10: 330 evaluations, the paper's budget).
    max_evals : int, optional
        Budget in evaluations (overrides ``n_gen``; whole generations only, as :func:`tune` counts).
    checkpoint, resume :
        As in :func:`armtune.tuning.problem.tune`; the log records the scenario, the space, the objectives,
        the robust draws and the optimiser.
    callback : callable, optional
        After every generation, with a :class:`ParetoProgress`; True stops.
    seed : int, optional
        Recorded in the checkpoint's identity (use the seed ``rng`` came from).
    robust : Robustness, optional
        Each objective as the mean or CVaR over K draws (:mod:`armtune.tuning.robust`), simulated in one
        batch of ``offspring x K``.
    requirements : Requirements, optional
        Margins every joint loop must meet (as in :func:`armtune.tuning.tune`; default PM >= 45 deg,
        GM >= 6 dB as constraints): the front holds only candidates that meet them. None: none.

    Returns
    -------
    ParetoResult
    """
    costs = tuple(c if isinstance(c, Cost) else Cost(c) for c in objectives)
    if len(costs) != 2:
        raise OptimizationError(f"--objectives takes two costs, got {len(costs)}: {list(objectives)}")
    labels = [objective_label(c) for c in costs]
    if labels[0][0] == labels[1][0]:
        raise OptimizationError(f"the two objectives are the same ({labels[0][0]}); give two different ones")
    n = scenario.nominal.n
    if space.velocity_filter is not None:
        raise OptimizationError("a Pareto search does not tune the velocity filter: give a space without one")
    draws = None if robust is None else RobustScenario(scenario, robust)
    space = space.for_requirements(scenario, requirements, None if draws is None else draws.plants)
    lo, hi = space.bounds(n)
    # the box's upper corner is the fastest candidate: a step too coarse for it stops here, as in tune
    scenario.check_step([space.decode(hi, n)])
    optimizer = {
        "algorithm": "nsga2",
        "population": pop_size,
        "iterations": n_gen,
        "max_evals": max_evals,
        "seed": seed,
        "params": repr([("crossover", "sbx(eta=15, prob=0.9)"), ("mutation", "pm(eta=20)")]),
    }
    meta = (
        checkpoint_meta(scenario, space, costs, optimizer, draws, requirements)
        if checkpoint is not None
        else {}
    )
    evaluator = CandidateEvaluator(
        scenario, space, lambda res: np.stack([c(res) for c in costs], axis=-1), draws, requirements
    )

    def evaluate(X: np.ndarray) -> np.ndarray:
        ev = evaluator(X)
        return ev.cost if not evaluator.hard else np.column_stack([ev.cost, ev.constraints])

    t0 = time.perf_counter()
    res = pareto_search(
        evaluate,
        lo,
        hi,
        rng=rng,
        pop_size=pop_size,
        n_gen=n_gen,
        max_evals=max_evals,
        objectives=[name for name, _ in labels],
        units=[unit for _, unit in labels],
        names=space.names(n),
        checkpoint=checkpoint,
        resume=resume,
        meta=meta,
        callback=callback,
        seed=seed,
        simulations_per_evaluation=1 if draws is None else draws.draws,
        n_constraints=len(evaluator.constraint_names) if evaluator.hard else 0,
    )
    return dataclasses.replace(
        res,
        controllers=tuple(space.decode(x, n) for x in res.x),
        simulation_time=evaluator.simulation_time,
        wall_time=time.perf_counter() - t0,
        robustness=robust,
    )


__all__ = [
    "UNITS",
    "ParetoProgress",
    "ParetoResult",
    "VectorLog",
    "knee_index",
    "non_dominated",
    "objective_label",
    "pareto_search",
    "tune_pareto",
]
