"""The one candidate evaluator: a batch of points of a gain space becomes controllers, closed-loop
simulations (on the scenario, or on every robust draw), costs and the margin requirements' constraint
values.

:class:`~armtune.tuning.problem.TuningProblem` (``tune``, robust tuning, the experiments' tuners) and
:func:`~armtune.tuning.pareto.tune_pareto` score candidates only through :class:`CandidateEvaluator`, so
the check policy lives here once:

* every simulation goes through :meth:`armtune.sim.scenario.Scenario.simulate`, whose step check refuses
  (or warns of) a step that does not resolve a candidate's fastest mode;
* with requirements, every candidate's margins are computed (on the scenario's plant or every draw's)
  before its simulation: in ``"penalty"`` mode their penalty is added to each cost, in
  ``"constraint"`` mode they are returned as constraint values;
* with ``step_constraint`` on a scenario whose ``step_check`` is ``"error"`` and a box reaching past
  what the step resolves, the step resolution is one more constraint, and a candidate beyond it is not
  simulated (its cost is :data:`UNSIMULATED` in constraint mode, +inf in penalty mode).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from armtune.analysis.requirements import STEP, LoopRequirements, Requirements
from armtune.control.base import Controller
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.tuning.robust import RobustScenario
from armtune.tuning.velocity_filter import encoder_noise_variance

if TYPE_CHECKING:
    from armtune.tuning.problem import GainSpace

#: The cost of a candidate the step does not resolve, in constraint mode: finite, so that the feasibility
#: rules rank it by its violations, and above every simulated cost.
UNSIMULATED = float(np.finfo(float).max)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The scores of a batch of ``B`` candidates.

    Attributes
    ----------
    cost : ndarray, shape (B,) or (B, m)
        The cost (or the ``m`` costs) of each candidate, the requirements' penalty added in penalty
        mode; non-finite for a failed simulation; :data:`UNSIMULATED` (constraint mode) or +inf
        (penalty mode) for a candidate not simulated.
    constraints : ndarray, shape (B, c), or None
        Constraint values (> 0 violated), in the order of
        :attr:`CandidateEvaluator.constraint_names`; None without requirements.
    simulated : ndarray of bool, shape (B,)
        Which candidates were simulated.
    simulations : int
        Closed-loop simulations run (``K`` per simulated candidate on ``K`` robust draws).
    """

    cost: np.ndarray
    constraints: np.ndarray | None
    simulated: np.ndarray
    simulations: int


class CandidateEvaluator:
    """Score batches of points of ``space`` on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    space : GainSpace
        Decodes a point into a controller (and its velocity filter, where the space tunes one).
    score : callable
        ``SimulationResult -> ndarray`` of shape (B,) (a :class:`~armtune.tuning.problem.Cost`) or
        (B, m) (``m`` costs of a Pareto search).
    robust : RobustScenario, optional
        Score each candidate by the robustness measure (mean or CVaR) of its scores over the draws.
    requirements : Requirements, optional
        Margins every joint loop must meet, on the scenario's plant or on every draw's.
    step_constraint : bool
        Make the step resolution a constraint where the box reaches past it (module docstring).
    """

    def __init__(
        self,
        scenario: Scenario,
        space: GainSpace,
        score: Callable[[SimulationResult], np.ndarray],
        robust: RobustScenario | None = None,
        requirements: Requirements | None = None,
        *,
        step_constraint: bool = False,
    ) -> None:
        self.scenario, self.space, self.score, self.robust = scenario, space, score, robust
        self.n = n = scenario.nominal.n
        self.requirements = requirements
        #: The requirements' margins of candidates (None without requirements).
        self.checks: LoopRequirements | None = None
        if requirements is not None:
            plants = None if robust is None else robust.plants
            loops = None if robust is None else robust.loops
            self.checks = LoopRequirements(requirements, scenario, space.template, plants, loops)
        #: Whether the step resolution is a constraint (the box reaches past what the step resolves).
        self.step_limited = (
            step_constraint
            and self.checks is not None
            and scenario.options.step_check == "error"
            and bool(np.any(self.checks.step_violations(space.fastest(n)) > 0.0))
        )
        names: tuple[str, ...] = ()
        if requirements is not None:
            names = requirements.names + ((STEP,) if self.step_limited else ())
        #: The constraints' names, in the order of their columns.
        self.constraint_names = names
        #: Whether the requirements are constraints (``mode="constraint"``) rather than a penalty.
        self.hard = requirements is not None and requirements.mode == "constraint"
        #: Encoder noise variance per joint [rad^2] the tuned velocity filter is priced on (None without one).
        self.encoder_variance: np.ndarray | None = None
        if space.velocity_filter is not None:
            # refuses a loop without the differenced velocity
            space.sensing(space.bounds(n)[0], scenario.options.sensing)
            dist = scenario.disturbance if robust is None else robust.disturbance
            self.encoder_variance = encoder_noise_variance(dist, n)
        #: Seconds spent in simulations and in the requirements' margins.
        self.simulation_time = 0.0
        self.requirement_time = 0.0

    def controllers(self, X: np.ndarray) -> list[Controller]:
        """The controllers of the rows of ``X`` (B, dim)."""
        return [self.space.decode(x, self.n) for x in np.atleast_2d(X)]

    def noise(self, X: np.ndarray) -> np.ndarray:
        """The velocity filter's noise term of the rows of ``X`` (B, dim), shape (B,)
        (:meth:`armtune.tuning.velocity_filter.FilterDesign.noise`; zeros without a tuned filter)."""
        X = np.atleast_2d(X)
        design = self.space.velocity_filter
        if design is None or self.encoder_variance is None:
            return np.zeros(len(X))
        kd = np.array([c.gains(self.n)[1] for c in self.controllers(X)])
        return design.noise(kd, X[:, -1], self.encoder_variance, self.scenario.dt)

    def __call__(self, X: np.ndarray) -> Evaluation:
        """Score the rows of ``X`` (B, dim) as one batch of simulations."""
        X = np.atleast_2d(X)
        ctrls = self.controllers(X)
        sensing = self.space.sensing(X, self.scenario.options.sensing)
        G = None
        if self.checks is not None:
            t1 = time.perf_counter()
            filters = None if sensing is None else [(s.velocity_cutoff, s.velocity_order) for s in sensing]
            G = self.checks.violations(ctrls, filters)
            if self.step_limited:
                G = np.concatenate([G, self.checks.step_violations(ctrls)], axis=1)
            self.requirement_time += time.perf_counter() - t1
        run = np.ones(len(X), dtype=bool) if G is None or not self.step_limited else G[:, -1] <= 0.0
        unsimulated = UNSIMULATED if self.hard else np.inf
        simulations = 0
        if run.any():
            t0 = time.perf_counter()
            idx = np.flatnonzero(run)
            sub = [ctrls[i] for i in idx]
            sub_sensing = None if sensing is None else [sensing[i] for i in idx]
            if self.robust is None:
                values = np.asarray(self.score(self.scenario.simulate(sub, sensing=sub_sensing)), dtype=float)
                simulations = len(sub)
            else:
                draws = self.robust.draw_values(sub, self.score, sub_sensing)
                values = self.robust.robustness.reduce(np.moveaxis(draws, 1, -1))
                simulations = len(sub) * self.robust.draws
            if sensing is not None:
                values = values + self.noise(X[idx])
            cost = np.full((len(X), *values.shape[1:]), unsimulated)
            cost[idx] = values
            self.simulation_time += time.perf_counter() - t0
        else:
            cost = np.full(len(X), unsimulated)
        if G is not None and not self.hard:
            penalty = self.checks.requirements.penalty(G)  # type: ignore[union-attr]
            cost = cost + (penalty if cost.ndim == 1 else penalty[:, None])
        return Evaluation(cost, G, run, simulations)
