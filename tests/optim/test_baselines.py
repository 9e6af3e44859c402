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


def test_pycma_engine_is_deterministic_and_finds_the_pressure_vessel_optimum():
    # pycma's linear algebra goes through OpenBLAS, whose kernels depend on the CPU: with seed 7 it
    # gave f = 5899.101127953217 with the SkylakeX kernels (OPENBLAS_CORETYPE=SkylakeX, the machine
    # that recorded table1-v1) and 5903.637271086537 with the Haswell/Zen ones, so the figures are
    # pinned per run, not across machines
    p = get_problem("pressure-vessel")
    res = minimize(p, "cmaes-pycma", rng=np.random.default_rng(7), max_evals=3000)
    again = minimize(p, "cmaes-pycma", rng=np.random.default_rng(7), max_evals=3000)
    assert (res.f, res.n_evals, res.n_iters) == (again.f, 3000, 375)
    np.testing.assert_array_equal(res.x, again.x)
    assert res.feasible and p.f_opt <= res.f <= 1.005 * p.f_opt


def test_cmaes_batched_sampling_is_the_packages_ask_and_pycmas_transform():
    import cmaes
    from cma.transformations import BoxConstraintsLinQuadTransformation

    from armtune.optim.base import get_algorithm
    from armtune.optim.termination import Horizon

    p = get_problem("speed-reducer")
    alg = get_algorithm("cmaes")
    alg.prepare(p)
    alg.setup(p, np.random.default_rng(3), Horizon(None, None, 0.0))
    X = alg.ask()
    for _ in range(4):  # a few generations, so that C is no longer the identity
        alg.tell(np.zeros(X.shape[0]), p.evaluate(X)[0])
        X = alg.ask()
    es, state = alg._es, alg._rng.bit_generator.state

    class Randn:  # cmaes' own ask, drawing the same normals from a copy of the run's generator
        def __init__(self) -> None:
            self.g = np.random.default_rng(0)
            self.g.bit_generator.state = state

        def randn(self, n: int) -> np.ndarray:
            return self.g.standard_normal(n)

    ref = cmaes.CMA(es.mean, es.sigma, population_size=alg._lam, seed=0)  # the package, on our state
    ref._C = es.C.copy()
    ref._B, ref._D = es.eigen()  # the decomposition cached for this generation (bitwise the package's)
    ref._rng = Randn()
    by_ask = np.array([ref.ask() for _ in range(alg._lam)])
    alg._rng.bit_generator.state = state
    np.testing.assert_allclose(alg.sample(), by_ask, rtol=0, atol=1e-12)
    Y = 0.6 * np.random.default_rng(1).standard_normal((40, 7)) + 0.5
    tf = BoxConstraintsLinQuadTransformation([[0.0, 1.0]])
    np.testing.assert_array_equal(alg.to_unit(Y), np.array([tf(y.copy()) for y in Y]))
    U = alg.to_unit(Y)
    assert np.all((U >= 0) & (U <= 1))
    inner = (Y > 0.05) & (Y < 0.95)
    np.testing.assert_array_equal(U[inner], Y[inner])  # identity inside


def test_cmaes_engines_agree_on_the_pressure_vessel():
    # independent check of the new engine: pycma's on the same problem and seeds (the 30-seed
    # Mann-Whitney comparison of every Table 1 cell is benchmarks/bench_cmaes.py)
    p = get_problem("pressure-vessel")
    new, old = (
        [minimize(p, a, rng=np.random.default_rng(s), max_evals=3000).f for s in range(5)]
        for a in ("cmaes", "cmaes-pycma")
    )
    assert np.median(new) == pytest.approx(np.median(old), rel=0.01)
    assert min(new) == pytest.approx(5885.3327736, rel=0.01)  # the known optimum (standard formulation)
