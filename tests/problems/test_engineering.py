"""The four engineering problems: known optima, paper formulations, and the paper's Table 1 values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from armtune.errors import OptimizationError
from armtune.optim import minimize
from armtune.optim.problem import FEASIBILITY_TOL, assess, paper_penalty
from armtune.problems import TABLE1_PROBLEMS, get_problem

KNOWN = {
    "three-bar-truss": 263.8958434,
    "i-beam": 0.0130741,
    "speed-reducer": 2994.4710661,
    "pressure-vessel": 5885.3327736,
    "pressure-vessel-discrete": 6059.714335,
}


@pytest.mark.parametrize("name", list(KNOWN))
def test_known_optimum_at_the_published_design(name):
    p = get_problem(name)
    assert p.f_opt == KNOWN[name]
    f, g = p.evaluate_one(p.x_opt)
    assert f == pytest.approx(KNOWN[name], rel=2e-6)  # the published x is rounded to 7 digits
    assert p.violation(g[None])[0] <= FEASIBILITY_TOL
    # and it is (close to) active: a slightly cheaper neighbour along the objective is infeasible
    assert np.max(g / p.constraint_scale) > -1e-4


def test_pressure_vessel_continuous_optimum_by_closed_form():
    # Ts = 0.0193 R, Th = 0.00954 R, L = 200, and R from g3 = 0
    p = get_problem("pressure-vessel")
    from scipy.optimize import brentq

    R = brentq(lambda r: -np.pi * r**2 * 200 - 4 / 3 * np.pi * r**3 + 1_296_000, 10, 200)
    f, g = p.evaluate_one([0.0193 * R, 0.00954 * R, R, 200.0])
    assert R == pytest.approx(40.3196187, rel=1e-8)
    assert f == pytest.approx(5885.3327736, rel=1e-9)
    np.testing.assert_allclose(g[:3], 0.0, atol=1e-6)


def test_discrete_thicknesses_are_multiples_of_a_sixteenth():
    p = get_problem("pressure-vessel-discrete")
    X = p.repair(np.array([[0.80, 0.44, 42.1, 176.6]]))
    np.testing.assert_array_equal(X[0, :2], [0.8125, 0.4375])
    res = minimize(p, "de", rng=np.random.default_rng(0), max_evals=3000)
    assert np.all(np.mod(res.x[:2], 0.0625) == 0)


def test_speed_reducer_teeth_are_integer():
    p = get_problem("speed-reducer")
    assert p.repair(np.array([[3.0, 0.75, 17.6, 8, 8, 3, 5]]))[0, 2] == 18.0


def test_formulations_and_names():
    assert get_problem("i-beam-paper").maximize and not get_problem("i-beam").maximize
    assert get_problem("i-beam", formulation="paper").name == "i-beam-paper"
    for name in ("three-bar-truss", "speed-reducer", "pressure-vessel"):  # printed = standard
        a, b = get_problem(name), get_problem(name, formulation="paper")
        X = np.random.default_rng(0).uniform(a.lower, a.upper, (5, a.dim))
        np.testing.assert_array_equal(a.evaluate(X)[0], b.evaluate(X)[0])
    with pytest.raises(OptimizationError, match="unknown problem"):
        get_problem("welded-beam")
    with pytest.raises(OptimizationError, match="formulation"):
        get_problem("i-beam", formulation="typo")


def test_printed_i_beam_g2_violates_the_standard_optimum():
    x = get_problem("i-beam").x_opt
    _, g_std = get_problem("i-beam").evaluate_one(x)
    _, g_paper = get_problem("i-beam-paper").evaluate_one(x)
    assert g_std[1] < 0 and g_paper[1] < 0  # the printed bound 56 is loose at the standard optimum
    # with t_w in the flange terms and the bound 6, the standard optimum would violate g2 by about 4.5
    h, b, tw, tf = x
    web = h - 2 * tf
    g2_typo6 = (
        18 * h * 1e4 / (tw * web**3 + 2 * b * tw * (4 * tf**2 + 3 * h * web))
        + 15 * b * 1e3 / (web * tw**3 + 2 * tw * b**3)
        - 6
    )
    assert g2_typo6 == pytest.approx(4.5, abs=0.1)


def _penalised_minimum(problem):
    """Test helper: global minimum of the paper's penalty by SciPy DE with polishing."""
    h = paper_penalty()

    def F(x):
        X = x.T if x.ndim == 2 else x[None]
        f, G = problem.evaluate(X)
        _, fk = h.keys(problem, assess(problem, f, G))
        return fk if x.ndim == 2 else fk[0]

    r = differential_evolution(
        F,
        list(zip(problem.lower, problem.upper, strict=True)),
        rng=0,
        popsize=15,
        maxiter=400,
        tol=1e-10,
        polish=True,
        vectorized=True,
        updating="deferred",
    )
    x = problem.repair(r.x[None])[0]
    f, g = problem.evaluate_one(x)
    return problem.sign * r.fun, x, f, problem.violation(g[None])[0]


PAPER = {
    "three-bar-truss": (259.8050467, 1e-6, True),
    "pressure-vessel": (753.5014127, 1e-6, True),
    "i-beam": (6.703047608, 1e-6, False),
    "speed-reducer": (2638.819832, 1e-4, True),
}


@pytest.mark.parametrize("name", TABLE1_PROBLEMS)
def test_paper_table1_best_values_are_minima_of_the_paper_penalty(name):
    p = get_problem(name, formulation="paper")
    value, x, f, violation = _penalised_minimum(p)
    paper, rel, infeasible = PAPER[name]
    assert p.paper_value == paper
    assert value == pytest.approx(paper, rel=rel)
    assert value == pytest.approx(p.penalty_value, rel=1e-7)
    np.testing.assert_allclose(x, p.penalty_x, rtol=2e-4, atol=1e-6)
    assert (
        violation > FEASIBILITY_TOL
    ) == infeasible  # three designs are infeasible; the I-beam's is marginal
    if name == "pressure-vessel":
        assert f == pytest.approx(0.0, abs=1e-6)  # zero wall thickness
    if name == "i-beam":
        assert p.maximize and f == pytest.approx(6.703049, rel=1e-6)
        assert p.evaluate_one(x)[1][1] == pytest.approx(3.9e-5, rel=0.05)  # g2 violated, raw


def test_paper_penalty_ranking_by_the_library_matches():
    """An algorithm of the library under handling="paper-penalty" lands on the same penalised value."""
    p = get_problem("three-bar-truss-paper")
    res = minimize(p, "cmaes", rng=np.random.default_rng(0), max_evals=4000, handling="paper-penalty")
    assert res.fitness == pytest.approx(259.8050467, rel=1e-6)
    assert not res.feasible and res.f == pytest.approx(255.953, rel=1e-4)
