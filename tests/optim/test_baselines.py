"""SciPy DE and CMA-ES under the common budget and constraint handling."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.optim import minimize
from armtune.optim.baselines import rank_values
from armtune.optim.problem import order
from armtune.problems import get_problem


def test_rank_values_order_like_the_keys():
    cv = np.array([0.0, 0.3, 0.0, 0.1, np.inf, 0.0])
    fk = np.array([5.0, -9.0, 2.0, 100.0, np.inf, np.inf])
    v = rank_values(cv, fk)
    np.testing.assert_array_equal(np.argsort(v, kind="stable"), order(cv, fk))
    np.testing.assert_array_equal(v[[0, 2]], [5.0, 2.0])
    assert np.all(np.isfinite(v))
    np.testing.assert_array_equal(rank_values(np.zeros(2), np.array([3.0, 1.0])), [3.0, 1.0])


def test_de_counts_every_trial_and_uses_native_constraints():
    p = get_problem("three-bar-truss")
    res = minimize(p, "de", rng=np.random.default_rng(1), max_iters=5)
    assert (res.n_evals, res.n_iters) == (30 + 5 * 30, 5)
    res = minimize(p, "de", rng=np.random.default_rng(1), max_evals=15000)
    assert res.n_evals <= 15000 and res.feasible
    assert res.f == pytest.approx(263.8958434, rel=1e-7)
    res = minimize(
        get_problem("speed-reducer"), "de", rng=np.random.default_rng(1), max_evals=3000, pop_size=20
    )
    assert res.n_evals == 3000 and res.params["pop_size"] == 20


def test_cmaes_with_restarts_spends_the_budget():
    res = minimize(get_problem("three-bar-truss"), "cmaes", rng=np.random.default_rng(1), max_evals=4000)
    assert 4000 - 50 < res.n_evals <= 4000
    assert res.feasible and res.f == pytest.approx(263.8958434, rel=1e-5)
