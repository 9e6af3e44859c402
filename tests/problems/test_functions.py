"""Benchmark functions: optima, shifted variants, and the multiplicative bias of DBO they reveal."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.errors import OptimizationError
from armtune.optim import minimize
from armtune.problems import function_names, get_problem, problem_names
from armtune.problems.functions import BenchmarkFunction, ackley, griewank, rastrigin, rosenbrock, schwefel


@pytest.mark.parametrize("name", function_names())
@pytest.mark.parametrize("shifted", [False, True])
def test_optimum_value_at_the_optimum(name, shifted):
    p = get_problem(("shifted-" if shifted else "") + name, dim=30)
    assert p.dim == 30 and p.name == ("shifted-" if shifted else "") + name
    assert np.all(p.x_opt >= p.lower) and np.all(p.x_opt <= p.upper)
    f, _ = p.evaluate_one(p.x_opt)
    assert f == pytest.approx(p.f_opt, abs=1e-9)
    assert abs(p.f_opt) < 1e-3  # Schwefel 2.26 is 0 up to the rounding of x* = 420.9687
    X = np.random.default_rng(0).uniform(p.lower, p.upper, (50, 30))
    assert np.all(p.evaluate(X)[0] > p.f_opt)


def test_values_by_hand():
    np.testing.assert_allclose(rosenbrock(np.array([[0.0, 0.0], [1.0, 2.0]])), [1.0, 100.0])
    np.testing.assert_allclose(rastrigin(np.array([[0.5, 0.0]])), [10 * 2 + 0.25 - 10 * np.cos(np.pi) - 10])
    np.testing.assert_allclose(ackley(np.zeros((1, 5))), [0.0], atol=1e-14)
    np.testing.assert_allclose(
        griewank(np.array([[np.pi * 2, 0.0]])), [1 + 4 * np.pi**2 / 4000 - np.cos(2 * np.pi)]
    )
    assert schwefel(np.full((1, 2), 420.9687463))[0] == pytest.approx(0.0, abs=1e-4)


def test_shift_is_fixed_and_inside_the_box():
    a, b = get_problem("shifted-rastrigin", dim=10), get_problem("shifted-rastrigin", dim=10)
    np.testing.assert_array_equal(a.shift, b.shift)
    assert np.all(np.abs(a.shift) > 0)
    c = BenchmarkFunction("sphere", 3, shift=np.array([1.0, 2.0, 3.0]))
    assert c.evaluate_one([1.0, 2.0, 3.0])[0] == 0.0
    with pytest.raises(OptimizationError, match="shape"):
        BenchmarkFunction("sphere", 3, shift=np.zeros(2))
    assert "shifted-levy" in problem_names() and "i-beam-paper" in problem_names()


def test_dbo_multiplicative_bias_shows_on_shifted_problems():
    """The spawning and foraging areas X (1 -+ R) pull towards 0: far better on sphere than shifted."""
    plain = minimize(get_problem("sphere", dim=10), "dbo", rng=np.random.default_rng(0), max_evals=6000)
    shifted = minimize(
        get_problem("shifted-sphere", dim=10), "dbo", rng=np.random.default_rng(0), max_evals=6000
    )
    assert plain.f < 1e-30
    assert shifted.f > 1e-10  # twenty orders of magnitude worse
    # a translation-invariant baseline (SciPy DE) does not care: same order of magnitude either way
    a = minimize(get_problem("sphere", dim=10), "de", rng=np.random.default_rng(0), max_evals=4000)
    b = minimize(get_problem("shifted-sphere", dim=10), "de", rng=np.random.default_rng(0), max_evals=4000)
    assert 0.1 < a.f / b.f < 10
