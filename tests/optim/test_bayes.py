"""Random search, Optuna's TPE and the Gaussian-process optimiser under the common ask/tell loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from armtune.errors import OptimizationError
from armtune.optim import FunctionProblem, minimize
from armtune.optim.bayes import expected_improvement, normal_scores
from armtune.problems import get_problem

MODELS = ("tpe", "gp")
SEEDS = range(8)


def _smooth(record: list[np.ndarray] | None = None) -> FunctionProblem:
    """A smooth 2-D valley, minimum 0 at (1.2, -0.7), rotated, in [-3, 3]^2."""

    def f(X: np.ndarray) -> np.ndarray:
        if record is not None:
            record.append(X.copy())
        u, v = X[:, 0] - 1.2, X[:, 1] + 0.7
        return (u + 0.5 * v) ** 2 + 4.0 * (v - 0.3 * u) ** 2

    return FunctionProblem(f, [-3.0, -3.0], [3.0, 3.0], vectorized=True)


@pytest.mark.parametrize("name", ("random", *MODELS))
def test_seed_bounds_and_budget(name):
    seen: list[np.ndarray] = []
    p = _smooth(seen)
    a, b, c = (minimize(p, name, rng=np.random.default_rng(s), max_evals=60) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.x, b.x)
    assert a.f == b.f and not np.array_equal(a.x, c.x)
    assert a.n_evals == b.n_evals == 60
    X = np.concatenate(seen)
    assert X.shape == (180, 2) and np.all((X >= -3.0) & (X <= 3.0))
    assert a.f == pytest.approx(min(p.evaluate(X[:60])[0]), rel=0, abs=0)  # the best of what was asked


def test_random_search_is_one_uniform_draw():
    p = _smooth()
    res = minimize(p, "random", rng=np.random.default_rng(5), max_evals=90, pop_size=30)
    X = -3.0 + 6.0 * np.random.default_rng(5).random((90, 2))
    f = p.evaluate(X)[0]
    assert res.f == f.min() and np.array_equal(res.x, X[f.argmin()])


@pytest.mark.parametrize("name", MODELS)
def test_model_based_tuners_beat_random_search_on_a_smooth_problem(name):
    p = _smooth()
    rand = np.array([minimize(p, "random", rng=np.random.default_rng(s), max_evals=60).f for s in SEEDS])
    model = np.array([minimize(p, name, rng=np.random.default_rng(s), max_evals=60).f for s in SEEDS])
    assert np.median(model) < 0.5 * np.median(rand)
    assert mannwhitneyu(model, rand, alternative="less").pvalue < 0.05


@pytest.mark.parametrize("name", MODELS)
def test_constraints_and_a_fixed_coordinate(name):
    res = minimize(get_problem("three-bar-truss"), name, rng=np.random.default_rng(0), max_evals=80)
    assert res.feasible and res.f < 263.8958434 * 1.03
    p = FunctionProblem(
        lambda X: ((X - [0.3, 0.5, 0.2]) ** 2).sum(axis=1), [0.0, 0.5, 0.0], [1.0, 0.5, 1.0], vectorized=True
    )
    res = minimize(p, name, rng=np.random.default_rng(1), max_evals=40)
    assert res.x[1] == 0.5 and res.f < 0.05


def test_batches_are_spread_by_the_liar():
    from armtune.optim.base import get_algorithm
    from armtune.optim.termination import Horizon

    p = _smooth()
    for name in MODELS:
        alg = get_algorithm(name, pop_size=5)
        alg.prepare(p)
        alg.setup(p, np.random.default_rng(2), Horizon(None, None, 0.0))
        for _ in range(3):
            X = alg.ask()
            alg.tell(np.zeros(X.shape[0]), p.evaluate(X)[0])
        X = alg.ask()
        d = np.linalg.norm(X[:, None] - X[None], axis=-1)[np.triu_indices(5, 1)]
        assert d.min() > 1e-6, name  # no two designs of a batch coincide


def test_normal_scores_and_expected_improvement():
    cv = np.array([0.0, 0.0, 2.0, 0.0, 1.0, np.inf])
    fk = np.array([3.0, 1.0, -5.0, 3.0, 9.0, np.inf])
    s = normal_scores(cv, fk)
    assert s[1] < s[0] == s[3] < s[4] < s[2] < s[5]  # feasible by f, then by violation; ties share
    np.testing.assert_allclose(s[1], -s[5])  # symmetric scores
    from scipy.stats import norm

    mu, sd, best = np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.5, 1e-14]), 1.0
    z = (best - mu) / sd
    ei = (best - mu) * norm.cdf(z) + sd * norm.pdf(z)
    ei[2] = 0.0
    np.testing.assert_allclose(expected_improvement(mu, sd, best), ei, atol=1e-15)
    np.testing.assert_allclose(expected_improvement(np.array([1.0]), np.array([1.0]), 1.0), norm.pdf(0.0))


def test_bad_parameters_are_named():
    with pytest.raises(OptimizationError, match="GP local_sd must be a positive number"):
        minimize(_smooth(), "gp", rng=np.random.default_rng(0), max_evals=20, local_sd=0.0)
    with pytest.raises(OptimizationError, match="TPE n_startup must be an integer >= 1"):
        minimize(_smooth(), "tpe", rng=np.random.default_rng(0), max_evals=20, n_startup=0)


def test_gp_reestimates_its_hyperparameters_on_the_growth_schedule_and_subset(monkeypatch):
    from armtune.optim.bayes import GaussianProcessBO

    fits: list[tuple[int, bool]] = []
    real = GaussianProcessBO._fit

    def spy(self, U, y, kernel=None, optimize=True):
        fits.append((U.shape[0], optimize))
        return real(self, U, y, kernel, optimize)

    monkeypatch.setattr(GaussianProcessBO, "_fit", spy)
    kw = {"pop_size": 5, "n_candidates": 200}
    minimize(_smooth(), "gp", rng=np.random.default_rng(0), max_evals=60, **kw)
    every = [n for n, opt in fits if opt]
    assert every == list(range(5, 60, 5))  # today's behaviour: an estimate each iteration
    fits.clear()
    res = minimize(
        _smooth(), "gp", rng=np.random.default_rng(0), max_evals=60, hyper_growth=1.5, hyper_points=12, **kw
    )
    estimated = [n for n, opt in fits if opt]
    models = [n for n, opt in fits if not opt]
    # designs 5, 10, ..., 55: re-estimated at 5, then at the first n >= 1.5 x the last (on <= 12 of them)
    schedule, last = [], 0
    for n in range(5, 60, 5):
        if not schedule or n >= 1.5 * last:
            schedule.append(min(n, 12))
            last = n
    assert estimated == schedule
    assert 12 in models and res.f < 0.5  # the model is fitted to all designs at the estimate
    with pytest.raises(OptimizationError, match="GP hyper_growth must be a number >= 1"):
        minimize(_smooth(), "gp", rng=np.random.default_rng(0), max_evals=20, hyper_growth=0.5)
