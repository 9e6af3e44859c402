"""GWO against the specification and the reference GWO.m."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from armtune.errors import OptimizationError
from armtune.optim import minimize
from armtune.optim.base import Evaluator, clip
from armtune.optim.gwo import GWO, gwo_a, gwo_positions, update_leaders
from armtune.optim.problem import get_handling
from armtune.optim.termination import Horizon
from armtune.problems import get_problem


def test_position_update_by_hand():
    X = np.array([[1.0, 2.0]])
    leaders = np.array([[2.0, 2.0], [0.0, 4.0], [1.0, 0.0]])
    r1 = np.array([[[0.75, 0.25]], [[1.0, 0.0]], [[0.5, 0.5]]])
    r2 = np.array([[[0.5, 1.0]], [[0.25, 0.75]], [[0.0, 0.5]]])
    # alpha: A = (0.5, -0.5), C = (1, 2), D = (1, 2), X1 = (1.5, 3)
    # beta:  A = (1, -1),    C = (0.5, 1.5), D = (1, 4), X2 = (-1, 8)
    # delta: A = (0, 0),     X3 = (1, 0)
    np.testing.assert_allclose(gwo_positions(X, leaders, 1.0, r1, r2), [[0.5, 11.0 / 3.0]], atol=1e-15)
    assert gwo_a(0.0) == 2.0 and gwo_a(0.5) == 1.0 and gwo_a(499 / 500) == pytest.approx(2 / 500)


def test_reference_leader_update_does_not_push_alpha_down():
    X = np.arange(8.0).reshape(4, 2)
    cv = np.zeros(4)
    fk = np.array([5.0, 3.0, 4.0, 1.0])
    lx, lc, lf = np.zeros((3, 2)), [np.inf] * 3, [np.inf] * 3
    update_leaders(X, cv, fk, lx, lc, lf)
    assert lf == [1.0, 4.0, np.inf]
    np.testing.assert_array_equal(lx, [X[3], X[2], [0.0, 0.0]])
    # leaders persist: a later wolf between alpha and beta becomes beta
    update_leaders(np.array([[9.0, 9.0], [8.0, 8.0]]), np.zeros(2), np.array([2.0, 0.5]), lx, lc, lf)
    assert lf == [0.5, 2.0, np.inf]
    lx, lc, lf = np.zeros((3, 2)), [np.inf] * 3, [np.inf] * 3
    update_leaders(X, cv, fk, lx, lc, lf, "ranked")
    assert lf == [1.0, 3.0, 4.0]
    np.testing.assert_array_equal(lx, [X[3], X[1], X[2]])


def test_one_iteration_replayed():
    problem = get_problem("shifted-sphere", dim=4)
    rng = np.random.default_rng(3)
    clone = copy.deepcopy(rng)
    alg = GWO(10)
    alg.setup(problem, rng, Horizon(5))
    ev = Evaluator(problem, get_handling("deb"))
    X0 = alg.ask()
    np.testing.assert_array_equal(X0, problem.lower + clone.random((10, 4)) * (problem.upper - problem.lower))
    cv, fk = ev(X0)
    alg.tell(cv, fk)
    lx, lc, lf = np.zeros((3, 4)), [np.inf] * 3, [np.inf] * 3
    update_leaders(X0, cv, fk, lx, lc, lf)
    r = clone.random((2, 3, 10, 4))
    A = 2 * 2.0 * r[0] - 2.0
    C = 2 * r[1]
    expected = np.mean([lx[k] - A[k] * np.abs(C[k] * lx[k] - X0) for k in range(3)], axis=0)
    np.testing.assert_allclose(
        alg.ask(), clip(expected, problem.lower, problem.upper), rtol=1e-13, atol=1e-12
    )


def test_every_iteration_replayed_with_a_linear_in_the_iteration():
    """Five iterations replayed: ``a = 2 - 2 l / T`` (a quadratic schedule differs at l >= 1)."""
    problem = get_problem("shifted-sphere", dim=4)
    T = 5
    rng = np.random.default_rng(8)
    clone = copy.deepcopy(rng)
    alg = GWO(10)
    alg.setup(problem, rng, Horizon(T))
    ev = Evaluator(problem, get_handling("deb"))
    X = np.clip(
        problem.lower + clone.random((10, 4)) * (problem.upper - problem.lower), problem.lower, problem.upper
    )
    lx, lc, lf = np.zeros((3, 4)), [np.inf] * 3, [np.inf] * 3
    for l in range(T):
        got = alg.ask()
        np.testing.assert_allclose(got, X, rtol=1e-13, atol=1e-12, err_msg=f"iteration {l}")
        cv, fk = ev(got)
        alg.tell(cv, fk)
        update_leaders(got, cv, fk, lx, lc, lf)
        a = 2.0 - 2.0 * l / T
        r = clone.random((2, 3, 10, 4))
        A, C = 2 * a * r[0] - a, 2 * r[1]
        X = clip(
            np.mean([lx[k] - A[k] * np.abs(C[k] * lx[k] - got) for k in range(3)], axis=0),
            problem.lower,
            problem.upper,
        )
    np.testing.assert_allclose(alg.ask(), X, rtol=1e-13, atol=1e-12)


def test_budget_is_n_times_t_and_the_last_update_is_not_evaluated():
    res = minimize(get_problem("three-bar-truss"), "gwo", rng=np.random.default_rng(0), max_evals=15000)
    assert (res.n_evals, res.n_iters) == (15000, 500)
    assert res.history.iter_evals[0] == 30 and res.history.iter_index[0] == 1
    assert res.feasible and res.f == pytest.approx(263.8958434, rel=1e-3)


def test_bad_leader_update():
    with pytest.raises(OptimizationError, match="leader_update"):
        GWO(leader_update="sorted")
