"""The one candidate evaluator that ``tune`` and the Pareto search score through: its cost is the
simulator's metric plus the requirements' penalty, the same for a candidate whichever path asks, and its
robust cost is the CVaR of the per-draw simulations."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.requirements import Requirements
from armtune.control import ComputedTorquePD
from armtune.tuning.evaluator import UNSIMULATED, CandidateEvaluator
from armtune.tuning.problem import Cost, GainSpace, TuningProblem
from armtune.tuning.robust import Robustness, RobustScenario

#: Three candidates: one that meets PM >= 45 deg and GM >= 6 dB, two that do not.
X = np.array([[60.0, 15.0], [900.0, 20.0], [1000.0, 5.0]])


def _controllers(X):
    return [ComputedTorquePD(kp=k, kd=d) for k, d in X]


def test_penalty_mode_adds_the_squared_shortfalls_to_the_simulated_cost(scenario):
    req = Requirements(mode="penalty", penalty_weight=3.0)
    space = GainSpace(ComputedTorquePD(), kp_bounds=(1.0, 1000.0), kd_bounds=(1.0, 200.0))
    ev = CandidateEvaluator(scenario, space, Cost("IAE"), requirements=req)
    out = ev(X)
    iae = scenario.simulate(_controllers(X)).metric("IAE")
    G = ev.checks.violations(_controllers(X))
    np.testing.assert_array_equal(out.constraints, G)
    assert (G <= 0).all(axis=1).tolist() == [True, False, False]
    np.testing.assert_allclose(out.cost, iae + 3.0 * (np.maximum(G, 0.0) ** 2).sum(axis=1), rtol=1e-14)
    assert out.cost[0] == iae[0] and out.simulations == 3 and out.simulated.all()
    # the same candidates through a tuning problem (what tune minimises) cost the same
    f, _ = TuningProblem(scenario, space, Cost("IAE"), requirements=req).evaluate(X)
    np.testing.assert_array_equal(f, out.cost)


def test_two_costs_score_each_like_its_single_cost_evaluation(scenario):
    req = Requirements(mode="constraint")
    space = GainSpace(ComputedTorquePD(), kp_bounds=(1.0, 1000.0), kd_bounds=(1.0, 200.0))
    costs = (Cost("IAE"), Cost("torque_rate_sq"))
    pair = CandidateEvaluator(scenario, space, lambda r: np.stack([c(r) for c in costs], axis=-1), None, req)
    both = pair(X)
    assert both.cost.shape == (3, 2)
    for j, c in enumerate(costs):
        one = CandidateEvaluator(scenario, space, c, None, req)(X)
        np.testing.assert_array_equal(both.cost[:, j], one.cost)
        np.testing.assert_array_equal(both.constraints, one.constraints)
    assert both.cost.max() < UNSIMULATED  # constraint mode prices by the constraints, not the cost


def test_robust_cost_is_the_cvar_of_the_draws(scenario):
    rob = Robustness(draws=4, mass_spread=0.1, seed=2, risk="cvar", alpha=0.5)
    draws = RobustScenario(scenario, rob)
    space = GainSpace(ComputedTorquePD(), kp_bounds=(1.0, 1000.0), kd_bounds=(1.0, 200.0))
    out = CandidateEvaluator(scenario, space, Cost("IAE"), draws)(X[:2])
    assert out.simulations == 8 and out.constraints is None
    for i, ctrl in enumerate(_controllers(X[:2])):
        per = np.sort([draws.draw(k).simulate([ctrl]).metric("IAE")[0] for k in range(4)])
        assert out.cost[i] == pytest.approx(per[2:].mean(), rel=1e-12)  # the worst half of four
