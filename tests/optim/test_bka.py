"""BKA against the specification: attack, migration, 2N evaluations per iteration, BKA.m options."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from armtune.errors import OptimizationError, PopulationSizeError
from armtune.optim import minimize
from armtune.optim.base import Evaluator, clip
from armtune.optim.bka import BKA, attack_factor, bka_attack, bka_migrate, cauchy_from_uniform
from armtune.optim.problem import get_handling
from armtune.optim.termination import Horizon
from armtune.problems import get_problem


def test_attack_both_branches_by_hand():
    y = np.array([[1.0, 2.0], [1.0, 2.0]])
    e = np.array([[0.5, -1.0], [0.5, -1.0]])
    x = bka_attack(y, 0.05, np.array([0.95, 0.5]), 0.9, e)
    grow = 1 + 0.05 * (1 + math.sin(0.95))  # 1.0906708
    np.testing.assert_allclose(x, [[grow, 2 * grow], [1.025, 1.9]], rtol=1e-15)
    assert grow == pytest.approx(1.0906708, abs=1e-7)
    np.testing.assert_array_equal(
        bka_attack(np.zeros((1, 2)), 0.05, np.array([0.2]), 0.9, e[:1]), [[0.0, 0.0]]
    )


def test_migration_both_branches_by_hand():
    y = np.array([[1.0, 2.0], [1.0, 2.0]])
    C = np.array([[2.0, 2.0], [0.5, 0.5]])
    x = bka_migrate(y, np.array([0.0, 1.0]), np.array([True, False]), C, np.array([1.5, 1.5]))
    np.testing.assert_allclose(x, [[3.0, 4.0], [0.25, 1.0]])


def test_schedule_and_cauchy():
    np.testing.assert_allclose(cauchy_from_uniform(np.array([0.5, 0.75, 0.25])), [0.0, 1.0, -1.0], atol=1e-15)
    assert attack_factor(0.0) == 0.05
    assert attack_factor(1.0) == pytest.approx(0.05 * math.exp(-2))  # +-0.68 % at t = T


def test_bka_spends_two_n_evaluations_per_iteration():
    p = get_problem("sphere", dim=3)
    res = minimize(p, "bka", rng=np.random.default_rng(0), max_iters=10)
    assert (res.n_evals, res.n_iters) == (30 + 2 * 30 * 10, 10)
    np.testing.assert_array_equal(np.diff(res.history.iter_evals), np.full(10, 60))
    res = minimize(p, "bka", rng=np.random.default_rng(0), max_evals=15000)
    assert (res.n_evals, res.n_iters) == (14970, 249)
    res = minimize(p, "bka", rng=np.random.default_rng(0), max_iters=3, order="sequential")
    assert (res.n_evals, res.n_iters) == (30 + 180, 3)


def _start(alg, seed):
    problem = get_problem("shifted-sphere", dim=3)
    rng = np.random.default_rng(seed)
    alg.setup(problem, rng, Horizon(20))
    ev = Evaluator(problem, get_handling("deb"))
    X0 = alg.ask()
    clone = copy.deepcopy(rng)
    keys = ev(X0)
    alg.tell(*keys)
    return problem, clone, X0, keys, ev


def test_one_synchronous_iteration_replayed():
    alg = BKA(12)
    problem, clone, X0, (_, fk), ev = _start(alg, seed=5)
    r = clone.random(12)
    e = 2 * clone.random((12, 3)) - 1
    s = clone.integers(0, 12, 12)
    C = np.tan(np.pi * (clone.random((12, 3)) - 0.5))
    leader = X0[np.argmin(fk)]
    n = 0.05 * math.exp(-2 * (1 / 20) ** 2)
    expected = clip(
        np.where((0.9 < r)[:, None], X0 * (1 + n * (1 + np.sin(r)))[:, None], X0 + n * e * X0),
        problem.lower,
        problem.upper,
    )
    Xa = alg.ask()
    np.testing.assert_allclose(Xa, expected, rtol=1e-14)
    cva, fka = ev(Xa)
    alg.tell(cva, fka)
    acc = fka < fk
    Y = np.where(acc[:, None], Xa, X0)
    F = np.where(acc, fka, fk)
    m = 2 * np.sin(r + np.pi / 2)
    better = F < F[s]
    expected = np.where(better[:, None], Y + C * (Y - leader), Y + C * (leader - m[:, None] * Y))
    np.testing.assert_allclose(alg.ask(), clip(expected, problem.lower, problem.upper), rtol=1e-13)


def test_reference_code_options():
    alg = BKA(30, r_draw="once", cauchy="scalar")
    _start(alg, seed=1)
    r1 = alg._r.copy()
    assert np.all(r1 == r1[0]) and alg._C.shape == (30, 1)
    alg.ask()
    alg.tell(np.zeros(30), np.zeros(30))
    alg.ask()
    alg.tell(np.zeros(30), np.zeros(30))
    np.testing.assert_array_equal(alg._r, r1)  # the branch p < r never changes in BKA.m
    with pytest.raises(PopulationSizeError, match="pop_size >= 30"):
        BKA(20, random_individual="first-30")
    assert BKA(40, random_individual="first-30").random_individual == "first-30"
    with pytest.raises(OptimizationError, match="order"):
        BKA(order="parallel")


def test_sequential_order_reads_updated_partners():
    a = minimize(get_problem("shifted-sphere", dim=5), "bka", rng=np.random.default_rng(2), max_iters=20)
    b = minimize(
        get_problem("shifted-sphere", dim=5),
        "bka",
        rng=np.random.default_rng(2),
        max_iters=20,
        order="sequential",
    )
    assert a.n_evals == b.n_evals
    # same draws, but partners' fitness is read mid-sweep: the searches part ways
    assert np.max(np.abs(a.history_evals - b.history_evals)) > 1.0
