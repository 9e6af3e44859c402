"""PSO velocity rule and behaviour."""

from __future__ import annotations

import numpy as np

from armtune.optim import minimize
from armtune.optim.init import random_population
from armtune.optim.problem import FunctionProblem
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


def _recorded_run(seed: int, iters: int, **params):
    """A PSO run on a shifted sphere that records every population it evaluates."""
    seen = []

    def sphere(X):
        seen.append(np.array(X))
        return np.sum((X - 3.0) ** 2, axis=1)

    problem = FunctionProblem(sphere, np.full(4, -100.0), np.full(4, 100.0), vectorized=True)
    res = minimize(problem, "pso", rng=np.random.default_rng(seed), max_iters=iters, pop_size=12, **params)
    return seen, res


def test_inertia_weight_replayed_from_the_draws_falls_from_w_start_to_w_end():
    """Replay the swarm from the recorded positions and the same seeded draws, solving each
    iteration's inertia weight from the velocities: w(t) = w_start - (w_start - w_end) t / T."""
    T, w_start, w_end, c1, c2 = 40, 0.8, 0.3, 1.5, 1.7
    seen, res = _recorded_run(11, T, w_start=w_start, w_end=w_end, c1=c1, c2=c2)
    assert res.n_iters == T and len(seen) == T + 1
    lo, hi = np.full(4, -100.0), np.full(4, 100.0)
    vmax = 0.2 * (hi - lo)
    rng = np.random.default_rng(11)
    X = random_population(12, lo, hi, rng)
    np.testing.assert_array_equal(X, seen[0])
    V = np.zeros_like(X)
    P, fP = X.copy(), np.sum((X - 3.0) ** 2, axis=1)
    solved = []
    for t in range(1, T + 1):
        r1, r2 = rng.random((2, *X.shape))
        g = P[np.argmin(fP)]
        pull = c1 * r1 * (P - X) + c2 * r2 * (g - X)
        X_new = seen[t]
        inside = (X_new > lo) & (X_new < hi)
        step = X_new - X
        free = inside & (np.abs(step) < 0.999 * vmax) & (np.abs(V) > 1e-3)
        if t > 1:
            assert free.sum() >= 5, t
            w_t = np.median((step - pull)[free] / V[free])
            solved.append(w_t)
        else:
            w_t = 0.0  # V = 0: the first step does not depend on w
        V = np.clip(w_t * V + pull, -vmax, vmax)
        X = np.clip(X + V, lo, hi)
        np.testing.assert_allclose(X, X_new, rtol=0, atol=1e-9)  # the replay is the run
        f = np.sum((X - 3.0) ** 2, axis=1)
        better = f < fP
        P, fP = np.where(better[:, None], X, P), np.where(better, f, fP)
    t = np.arange(2, T + 1)
    np.testing.assert_allclose(solved, w_start - (w_start - w_end) * t / T, rtol=0, atol=1e-6)
    assert solved[0] > solved[-1] and abs(solved[-1] - w_end) < 1e-6


def test_the_algorithm_passes_the_scheduled_weight_to_its_update_rule(monkeypatch):
    import armtune.optim.pso as pso

    weights = []

    def spy(v, x, pbest, gbest, w, *rest):
        weights.append(w)
        return pso_velocity(v, x, pbest, gbest, w, *rest)

    monkeypatch.setattr(pso, "pso_velocity", spy)
    T = 25
    _recorded_run(3, T)
    t = np.arange(1, T + 1)
    np.testing.assert_allclose(weights, 0.9 - 0.5 * t / T, rtol=0, atol=1e-15)
