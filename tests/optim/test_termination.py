"""Termination criteria, the binding horizon and the schedules that follow it."""

from __future__ import annotations

import time

import numpy as np
import pytest

from armtune.errors import BudgetError
from armtune.optim import Termination, get_algorithm, minimize
from armtune.optim.base import Evaluator, RunContext
from armtune.optim.problem import get_handling
from armtune.problems import get_problem


def test_horizon_is_the_binding_budget():
    assert Termination(max_evals=15000).horizon(30, 30) == 499  # DBO: 30 + 499 * 30
    assert Termination(max_evals=15000).horizon(0, 30) == 500  # GWO
    assert Termination(max_evals=15000).horizon(30, 60) == 249  # BKA: 2N per iteration
    assert Termination(max_evals=15000, max_iters=100).horizon(30, 30) == 100
    assert Termination(max_evals=3030, max_iters=500).horizon(30, 30) == 100
    assert Termination(max_time=1.0).horizon(30, 30) is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "give a budget"),
        ({"target": 0.0}, "give a budget"),
        ({"max_evals": 0}, "positive integer"),
        ({"max_iters": 2.5}, "positive integer"),
        ({"max_time": -1.0}, "positive number"),
    ],
)
def test_bad_budgets(kwargs, match):
    with pytest.raises(BudgetError, match=match):
        Termination(**kwargs)


def test_budget_too_small_for_one_iteration():
    with pytest.raises(BudgetError, match="give at least 60"):
        minimize(get_problem("sphere", dim=2), "dbo", rng=np.random.default_rng(0), max_evals=45)


def _drive(name, termination, **params):
    """Run an algorithm through its own loop and return it (minimize copies it)."""
    problem = get_problem("sphere", dim=3)
    alg = get_algorithm(name, **params)
    ev = Evaluator(problem, get_handling("deb"))
    n_iters, reason = alg.run(
        RunContext(problem, ev, termination, np.random.default_rng(1), None, time.perf_counter())
    )
    return alg, ev, n_iters, reason


@pytest.mark.parametrize("termination", [Termination(max_evals=30 + 30 * 40), Termination(max_iters=40)])
def test_dbo_factor_reaches_zero_at_the_binding_end(termination):
    alg, _, n_iters, _ = _drive("dbo", termination)
    assert n_iters == 40 and alg._t == 40
    assert alg.factor(40) == 0.0 and alg.factor(20) == pytest.approx(0.5)
    alg, *_ = _drive("idbo", termination)
    assert alg.factor(40) == pytest.approx(0.0, abs=1e-15) and alg.factor(1) > 1 - 1 / 40


def test_iterations_bind_before_evaluations():
    alg, ev, n_iters, reason = _drive("gwo", Termination(max_evals=15000, max_iters=25))
    assert (n_iters, ev.n_evals, reason) == (25, 750, "max_iters")
    assert alg._horizon.iterations == 25


def test_evaluations_bind_and_are_not_exceeded():
    for name, evals in (("dbo", 1000), ("gwo", 1000), ("bka", 1000), ("pso", 1000), ("cmaes", 1000)):
        res = minimize(get_problem("sphere", dim=3), name, rng=np.random.default_rng(0), max_evals=evals)
        assert res.n_evals <= evals
        assert res.stop_reason == "max_evals"
    res = minimize(get_problem("sphere", dim=3), "gwo", rng=np.random.default_rng(0), max_evals=1000)
    assert res.n_evals == 990 and res.n_iters == 33


def test_target_and_time_criteria():
    p = get_problem("sphere", dim=2)
    res = minimize(p, "pso", rng=np.random.default_rng(0), max_evals=100000, target=1e-3)
    assert res.stop_reason == "target" and res.f <= 1e-3 and res.n_evals < 100000
    t = time.perf_counter()
    res = minimize(p, "gwo", rng=np.random.default_rng(0), max_time=0.2)
    assert res.stop_reason == "max_time" and 0.19 < time.perf_counter() - t < 2.0
