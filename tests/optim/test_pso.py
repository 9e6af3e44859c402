"""PSO velocity rule and behaviour."""

from __future__ import annotations

import numpy as np

from armtune.optim import minimize
from armtune.optim.pso import pso_velocity
from armtune.problems import get_problem


def test_velocity_by_hand():
    v = pso_velocity(
        np.array([[1.0, -1.0]]),
        np.array([[0.0, 0.0]]),
        np.array([[1.0, 2.0]]),
        np.array([2.0, -2.0]),
        0.5,
        2.0,
        2.0,
        np.array([[0.5, 0.25]]),
        np.array([[0.25, 0.5]]),
        np.array([10.0, 1.0]),
    )
    # (0.5 + 1 + 1, -0.5 + 1 - 2) = (2.5, -1.5), then clamped to +-1 in the second component
    np.testing.assert_allclose(v, [[2.5, -1.0]])


def test_pso_solves_the_pressure_vessel_roughly():
    res = minimize(get_problem("pressure-vessel"), "pso", rng=np.random.default_rng(0), max_evals=15000)
    assert res.feasible and 5885.3 < res.f < 7400
    assert (res.n_evals, res.n_iters) == (15000, 499)
