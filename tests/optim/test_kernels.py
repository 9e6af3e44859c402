"""The compiled update rules are bit-identical to their NumPy formulation (the implementation they replaced).

The references below are the former NumPy expressions, operation for operation. Equality is bitwise
(signed zeros and NaN included), so a kernel that reassociates, fuses a multiply-add or picks the other
operand of ``maximum`` / ``minimum`` on a tie fails here, and seeded runs stay reproducible across the
change.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from armtune.optim import _kernels as K
from armtune.optim.base import Evaluator
from armtune.optim.dbo import DBO, area, ball_rolling, breeding, dance, foraging, stealing
from armtune.optim.gwo import GWO, gwo_positions
from armtune.optim.problem import argbest, argworst, get_handling
from armtune.optim.termination import Horizon
from armtune.problems import get_problem


def _clip(X, lo, hi):
    return np.minimum(np.maximum(X, lo), hi)


def _ref_ball_rolling(p, q, worst, alpha, k, b):
    x = p - worst
    np.abs(x, out=x)
    x *= b
    x += p
    x += (alpha * k)[:, None] * q
    return x


def _ref_dance(p, q, theta, skip):
    x = p - q
    np.abs(x, out=x)
    x *= np.tan(theta)[:, None]
    x += p
    if skip:
        still = [i for i, t in enumerate(theta.tolist()) if t in (0.0, 0.5 * np.pi, np.pi)]
        x[still] = p[still]
    return x


def _ref_area(c, R, lo, hi):
    return _clip(c * (1.0 - R), lo, hi), _clip(c * (1.0 + R), lo, hi)


def _ref_breeding(xs, p, lb, ub, b1, b2):
    x = p - lb
    x *= b1
    y = p - ub
    y *= b2
    x += y
    x += xs
    return _clip(x, lb, ub)


def _ref_foraging(p, lb, ub, c1, c2):
    x = p - lb
    x *= c1[:, None]
    y = p - ub
    y *= c2
    x += y
    x += p
    return x


def _ref_stealing(p, xs, xb, g, S):
    x = p - xs
    np.abs(x, out=x)
    y = p - xb
    np.abs(y, out=y)
    x += y
    x *= g
    x *= S
    x += xb
    return x


def _ref_gwo(X, L, a, r1, r2):
    A = r1 * (2.0 * a)
    A -= a
    D = r2 * 2.0
    D *= L[:, None, :]
    D -= X
    np.abs(D, out=D)
    D *= A
    np.subtract(L[:, None, :], D, out=D)
    return D.sum(axis=0) / 3.0


def assert_bitwise(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))


@pytest.fixture
def draws():
    r = np.random.default_rng(2024)
    n, d = 9, 6
    p = np.round(r.normal(size=(n, d)) * 4, 1)  # coarse values: ties with the bounds happen
    p[0, 0], p[1, 1], p[2, 2] = -0.0, 0.0, np.nan
    q = np.round(r.normal(size=(n, d)) * 4, 1)
    lo = np.array([-0.0, -3.0, 0.0, -1.0, -10.0, 0.0])
    hi = np.array([4.0, 0.0, 0.0, -0.0, 10.0, 1.0])
    return r, n, d, p, q, lo, hi


def test_ball_rolling_dance_and_clip(draws):
    r, n, d, p, q, lo, hi = draws
    w, alpha = r.normal(size=d), np.where(r.random(n) > 0.1, 1.0, -1.0)
    assert_bitwise(ball_rolling(p, q, w, alpha, 0.1, 0.3), _ref_ball_rolling(p, q, w, alpha, 0.1, 0.3))
    theta = np.pi * r.random(n)
    theta[:3] = 0.0, 0.5 * np.pi, np.pi
    for skip in (True, False):
        assert_bitwise(dance(p, q, theta, skip), _ref_dance(p, q, theta, skip))
    x = _ref_ball_rolling(p, q, w, alpha, 0.1, 0.3)
    x[3] = [-0.0, 0.0, -0.0, 0.0, 10.0, -0.0]  # ties with the bounds, both zero signs
    y = x.copy()
    for i in range(n):
        K.clip_row(y[i], lo, hi)
    assert_bitwise(y, _clip(x, lo, hi))
    assert not np.signbit(y[3, 5]) and np.signbit(y[3, 3])  # on a tie the bound wins, with its sign


def test_maximum_minimum_are_numpys_on_ties_nan_and_inf():
    v = [-0.0, 0.0, 1.0, -1.0, np.inf, -np.inf, np.nan]
    for a in v:
        for b in v:
            assert_bitwise(K.maximum(a, b), np.maximum(a, b))
            assert_bitwise(K.minimum(a, b), np.minimum(a, b))


def test_areas_and_the_three_other_roles(draws):
    r, n, d, p, _, lo, hi = draws
    c = np.round(r.normal(size=(2, d)) * 3, 1)
    c[0, :2] = -0.0, 0.0
    for R in (0.0, 0.37, 1.0):
        L, H = area(c, R, lo, hi)
        Lr, Hr = _ref_area(c, R, lo, hi)
        assert_bitwise(L, Lr)
        assert_bitwise(H, Hr)
        L1, H1 = area(c[1], R, lo, hi)
        assert_bitwise(L1, Lr[1])
        assert_bitwise(H1, Hr[1])
    L, H = _ref_area(c, 0.37, lo, hi)
    b1, b2, g = r.random((n, d)), r.random((n, d)), r.normal(size=(n, d))
    c1 = r.normal(size=n)
    assert_bitwise(breeding(c[0], p, L[0], H[0], b1, b2), _ref_breeding(c[0], p, L[0], H[0], b1, b2))
    assert_bitwise(foraging(p, L[1], H[1], c1, b2), _ref_foraging(p, L[1], H[1], c1, b2))
    assert_bitwise(stealing(p, c[0], c[1], g, 0.5), _ref_stealing(p, c[0], c[1], g, 0.5))


def test_gwo_positions():
    r = np.random.default_rng(5)
    X, L = r.normal(size=(7, 4)), r.normal(size=(3, 4))
    L[0, 0] = -0.0
    r1, r2 = r.random((3, 7, 4)), r.random((3, 7, 4))
    for a in (2.0, 1.3, 0.0):
        assert_bitwise(gwo_positions(X, L, a, r1, r2), _ref_gwo(X, L, a, r1, r2))


@pytest.mark.parametrize(
    "problem_name, seeds",
    [("shifted-sphere", range(6)), ("pressure-vessel", (1, 2, 4))],
    ids=["unconstrained", "constrained"],
)
@pytest.mark.parametrize("variant", ["paper", "reference"])
def test_dbo_iteration_is_bitwise_the_numpy_formulation(variant, problem_name, seeds):
    """One DBO iteration against the NumPy orchestration; on the constrained problem the keys put
    infeasible designs with low objectives in the population, so the compiled worst/best choices must
    follow Deb's rules (checked: the objective alone would choose other designs)."""
    problem = get_problem(problem_name, **({"dim": 3} if problem_name == "shifted-sphere" else {}))
    lo, hi, d = problem.lower, problem.upper, problem.dim
    for seed in seeds:
        alg = DBO(variant=variant)
        rng = np.random.default_rng(seed)
        alg.setup(problem, rng, Horizon(10))
        ev = Evaluator(problem, get_handling("deb"))
        X0 = alg.ask()
        keys0 = ev(X0)
        if problem.n_constraints:
            assert argbest(*keys0) != np.argmin(keys0[1]) or argworst(*keys0) != np.argmax(keys0[1])
        alg.tell(*keys0)
        clone = copy.deepcopy(rng)
        X_roll = alg.ask()
        keys1 = ev(X_roll)
        alg.tell(*keys1)
        X_rest = alg.ask()
        # the former NumPy orchestration, draw for draw
        p = q = X0
        worst = X0[argworst(*keys0)]
        if variant == "paper":
            u = clone.random((3, 6))
            dancing = u[0] >= 0.9
        else:
            u = clone.random((2, 6))
            dancing = np.full(6, u[0, 0] >= 0.9)
        x = _ref_ball_rolling(p[:6], q[:6], worst, np.where(u[1] > 0.1, 1.0, -1.0), 0.1, 0.3)
        if dancing.any():
            theta = np.pi * u[2] if variant == "paper" else clone.integers(1, 181, 6) * (np.pi / 180.0)
            x[dancing] = _ref_dance(p[:6], q[:6], theta, variant == "paper")[dancing]
        assert_bitwise(X_roll, _clip(x, lo, hi))
        cv, fk = keys0[0].copy(), keys0[1].copy()
        xt = X0.copy()
        xt[:6], cv[:6], fk[:6] = X_roll, keys1[0], keys1[1]
        xs, xb = xt[argbest(cv, fk)], X0[argbest(*keys0)]
        if problem.n_constraints:
            assert argbest(cv, fk) != np.argmin(fk) or argbest(*keys0) != np.argmin(keys0[1])
        u = clone.random((19, d))
        z = clone.standard_normal(7 + 11 * d)
        L, H = _ref_area(np.stack((xs, xb)), 0.9, np.stack((lo, lo)), np.stack((hi, hi)))
        rest = np.concatenate(
            (
                _ref_breeding(xs, p[6:12], L[0], H[0], u[:6], u[6:12]),
                _ref_foraging(p[12:19], L[1], H[1], z[:7], u[12:]),
                _ref_stealing(p[19:], xs, xb, z[7:].reshape(11, d), 0.5),
            )
        )
        assert_bitwise(X_rest, _clip(rest, lo, hi))


def test_gwo_iteration_is_bitwise_the_numpy_formulation():
    problem = get_problem("shifted-sphere", dim=4)
    rng = np.random.default_rng(3)
    alg = GWO(10)
    alg.setup(problem, rng, Horizon(5))
    ev = Evaluator(problem, get_handling("deb"))
    X0 = alg.ask()
    clone = copy.deepcopy(rng)  # tell draws the move
    alg.tell(*ev(X0))
    X1 = alg.ask()
    r = clone.random((2, 3, 10, 4))
    expected = _clip(_ref_gwo(X0, alg.leaders, 2.0, r[0], r[1]), problem.lower, problem.upper)
    assert_bitwise(X1, expected)


# --- Deb's rules inside the kernels: an infeasible design never wins on its objective -----------
# cv: 0 feasible, > 0 the sum of scaled violations; the infeasible designs have the lowest objectives.
CV = np.array([0.5, 0.0, 0.0, 2.0, 0.0, 0.1])
FK = np.array([-10.0, 3.0, 1.0, -20.0, 1.0, -30.0])


def test_key_argbest_and_argworst_put_feasibility_first():
    assert K.key_argbest(CV, FK) == argbest(CV, FK) == 2  # feasible, lowest f; first of the tie
    assert K.key_argworst(CV, FK) == argworst(CV, FK) == 3  # largest violation, whatever its f
    feasible = np.zeros(6)
    assert K.key_argbest(feasible, FK) == 5 and K.key_argworst(feasible, FK) == 1


def test_select_and_store_select_keep_a_feasible_best_against_an_infeasible_trial():
    d = 2
    p = np.arange(12.0).reshape(6, d)
    keys_p = np.array([CV[[1, 2, 4, 1, 2, 4]], [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]])  # all feasible, f = 5
    x = -p
    keys_x = np.stack((CV, FK))  # trials: infeasible ones with f < 5, feasible ones with f < 5 too
    p_new, kp = np.empty_like(p), keys_p.copy()
    K.select(x, keys_x, p, kp, True, p_new)
    wins = (CV == 0.0) & (FK < 5.0)
    np.testing.assert_array_equal(p_new, np.where(wins[:, None], x, p))
    np.testing.assert_array_equal(kp[0], np.where(wins, CV, keys_p[0]))
    # the global best (feasible, f = 1.5) is beaten only by a feasible trial with f < 1.5
    xx, kx, p_new, kp = np.empty_like(p), np.empty((2, 6)), np.empty_like(p), keys_p.copy()
    assert K.store_select(xx, kx, 0, x, CV, FK, p, kp, True, 0.0, 1.5, p_new) == 2
    xx, kx, kp = np.empty_like(p), np.empty((2, 6)), keys_p.copy()
    assert K.store_select(xx, kx, 0, x, CV, FK, p, kp, True, 0.0, 0.5, p_new) == -1
    xx, kx, kp = np.empty_like(p), np.empty((2, 6)), keys_p.copy()
    only_bad = np.where(CV > 0, CV, 3.0)  # every trial infeasible, the best violation 0.1
    assert K.store_select(xx, kx, 0, x, only_bad, FK, p, kp, True, 0.2, -1e9, p_new) == 5
    assert K.store_select(xx, kx, 0, x, only_bad, FK, p, kp, True, 0.05, 1e9, p_new) == -1


def test_gwo_leaders_follow_debs_rules():
    from armtune.optim.gwo import update_leaders

    X = np.arange(12.0).reshape(6, 2)
    leaders, lc, lf = np.zeros((3, 2)), np.full(3, np.inf), np.full(3, np.inf)
    K.gwo_leaders_reference(X, CV, FK, leaders, lc, lf)
    rx, rc, rf = np.zeros((3, 2)), [np.inf] * 3, [np.inf] * 3
    update_leaders(X, CV, FK, rx, rc, rf)
    np.testing.assert_array_equal(leaders, rx)
    np.testing.assert_array_equal(lc, rc)
    np.testing.assert_array_equal(lf, rf)
    assert lc[0] == 0.0 and lf[0] == 1.0  # alpha is feasible: the f = -30 and -20 designs violate
