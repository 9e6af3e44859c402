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
from collections.abc import Mapping
from typing import Any

import numpy as np

from armtune.analysis.requirements import Requirements
from armtune.control import Controller
from armtune.optim import Problem, get_algorithm
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import Cost, GainSpace, tune

__all__ = ["SPACES", "SPACE_TITLES", "build_space", "smallest_budget", "tuner_run"]

#: The search spaces: one (Kp, Kd) pair for every joint; a pair per joint; the shared pair and the free
#: output levels of a fuzzy scheduler's rule tables.
SPACES = ("shared", "per-joint", "rules")
SPACE_TITLES = {
    "shared": "2-D shared gains (Kp, Kd)",
    "per-joint": "per-joint gains (Kp_j, Kd_j)",
    "rules": "shared gains and the rule levels",
}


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
