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
    real, real_model = GaussianProcessBO._estimate, GaussianProcessBO._model

    def spy(self, U, y):
        fits.append((U.shape[0], True))
        return real(self, U, y)

    def spy_model(self, U, y):
        fits.append((U.shape[0], False))
        return real_model(self, U, y)

    monkeypatch.setattr(GaussianProcessBO, "_estimate", spy)
    monkeypatch.setattr(GaussianProcessBO, "_model", spy_model)
    kw = {"pop_size": 5, "n_candidates": 200}
    minimize(_smooth(), "gp", rng=np.random.default_rng(0), max_evals=60, **kw)
    every = [n for n, opt in fits if opt]
    assert every == list(range(5, 60, 5))  # the default: an estimate each iteration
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
    assert models == list(range(5, 60, 5)) and res.f < 0.5  # the model on all designs, every batch
    with pytest.raises(OptimizationError, match="GP hyper_growth must be a number >= 1"):
        minimize(_smooth(), "gp", rng=np.random.default_rng(0), max_evals=20, hyper_growth=0.5)


def _tpe_study_by_ask(sampler, dists, batches, batch, values):
    """Designs of ``batches`` rounds of ``batch`` ``study.ask(dists)`` calls, each round told ``values``."""
    import optuna

    from armtune.optim._parzen import scipy_truncnorm

    study = optuna.create_study(sampler=sampler)
    out = []
    with scipy_truncnorm():
        for _ in range(batches):
            trials = [study.ask(dists) for _ in range(batch)]
            X = np.array([[t.params[n] for n in dists] for t in trials])
            for t, v in zip(trials, values(X), strict=True):
                t.set_constraint("cv", 0.0)
                study.tell(t, float(v))
            out.append(X)
    return np.concatenate(out)


def _bowl(X: np.ndarray) -> np.ndarray:
    return ((X - [0.3, 0.5, 0.2]) ** 2).sum(axis=1)


def test_batch_tpe_sampler_of_one_is_optunas_tpe_sampler():
    import optuna
    from optuna.distributions import FloatDistribution

    from armtune.optim._parzen import batch_sampler_class

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dists = {f"x{j}": FloatDistribution(0.0, 1.0) for j in range(3)}
    kw = {"n_startup_trials": 5, "multivariate": True, "seed": 11}
    own = _tpe_study_by_ask(batch_sampler_class()(batch=1, **kw), dists, 25, 1, _bowl)
    ref = _tpe_study_by_ask(optuna.samplers.TPESampler(**kw), dists, 25, 1, _bowl)
    np.testing.assert_array_equal(own, ref)


def test_tpe_run_is_optunas_ask_and_tell_with_one_fit_per_batch():
    import optuna
    from optuna.distributions import FloatDistribution

    from armtune.optim._parzen import batch_sampler_class

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    seen: list[np.ndarray] = []

    def f(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return _bowl(X)

    p = FunctionProblem(f, [0.0, 0.5, 0.0], [1.0, 0.5, 1.0], vectorized=True)
    minimize(
        p, "tpe", rng=np.random.default_rng(4), max_evals=40, pop_size=5, constant_liar=False, n_startup=7
    )
    seed = int(np.random.default_rng(4).integers(2**32))
    sampler = batch_sampler_class()(batch=5, n_startup_trials=7, multivariate=True, seed=seed)
    dists = {f"x{j}": FloatDistribution(lo, hi) for j, (lo, hi) in enumerate([(0, 1), (0.5, 0.5), (0, 1)])}
    ref = _tpe_study_by_ask(sampler, dists, 8, 5, _bowl)
    np.testing.assert_array_equal(np.concatenate(seen), ref)
    assert np.unique(ref[10:, 0]).size == 30  # the batches after the start are TPE's, all distinct


def test_scipys_normal_functions_are_optunas_truncnorm_helpers():
    from optuna.samplers._tpe import _truncnorm
    from scipy.special import log_ndtr, ndtr, ndtri_exp

    z = np.concatenate((np.linspace(-40.0, 10.0, 501), [-1e3, 0.0, 1e-8]))
    np.testing.assert_allclose(log_ndtr(z), _truncnorm._log_ndtr(z), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ndtr(z), _truncnorm._ndtr(z), rtol=0, atol=3e-16)
    y = -np.logspace(-12.0, 3.0, 600)
    np.testing.assert_allclose(ndtri_exp(y), _truncnorm._ndtri_exp(y.copy()), rtol=1e-12)


def _study_of(X: np.ndarray, values: np.ndarray, cv: np.ndarray, dists: dict):
    import optuna
    from optuna.trial import create_trial

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    study.add_trials(
        create_trial(
            params=dict(zip(dists, x.tolist(), strict=True)),
            distributions=dists,
            value=float(v),
            constraints={"cv": float(c)},
        )
        for x, v, c in zip(X, values, cv, strict=True)
    )
    return study


def test_split_arrays_is_optunas_split_of_trials():
    from optuna.distributions import FloatDistribution
    from optuna.samplers._tpe.sampler import _split_trials

    from armtune.optim._parzen import split_arrays

    rng = np.random.default_rng(5)
    dists = {"x0": FloatDistribution(0.0, 1.0)}
    for n, n_bad in ((30, 0), (30, 12), (20, 19), (9, 9)):
        values = rng.integers(0, 6, n).astype(float)  # ties, broken by trial number as Optuna's
        cv = np.zeros(n)
        cv[rng.choice(n, n_bad, replace=False)] = rng.integers(1, 4, n_bad)
        study = _study_of(rng.random((n, 1)), values, cv, dists)
        trials = study.get_trials(deepcopy=False)
        for n_below in (0, 1, 3, n - n_bad, n - n_bad + 2, n):
            ref = _split_trials(study, trials, n_below)
            own = split_arrays(values, cv, n_below)
            for part, idx in zip(ref, own, strict=True):
                assert [t.number for t in part] == idx.tolist(), (n, n_bad, n_below)


def test_array_parzen_estimator_is_optunas():
    from optuna.distributions import FloatDistribution
    from optuna.samplers._tpe.parzen_estimator import _ParzenEstimator, _ParzenEstimatorParameters
    from optuna.samplers._tpe.sampler import default_weights

    from armtune.optim._parzen import batch_sampler_class, estimator_arrays

    Array = batch_sampler_class().estimator
    rng = np.random.default_rng(2)
    lo, hi = np.array([-1.0, 0.0, 3.0]), np.array([2.0, 0.5, 9.0])
    dists = {k: FloatDistribution(a, b) for k, a, b in zip("abc", lo.tolist(), hi.tolist(), strict=True)}
    for n in (0, 1, 2, 3, 7, 40):
        X = lo + (hi - lo) * rng.random((n, 3))
        if n > 3:
            X[1] = X[0]  # a tie in every coordinate
            X[2, 1] = hi[1]  # a design on the bound
        for magic, ends in ((True, False), (False, True), (True, True)):
            params = _ParzenEstimatorParameters(1.0, magic, ends, default_weights, True)
            ref = _ParzenEstimator({k: X[:, j] for j, k in enumerate(dists)}, dists, params)
            own = Array(X, dists, params)
            for a, b in zip(estimator_arrays(own), estimator_arrays(ref), strict=True):
                np.testing.assert_array_equal(a, b)
            S = ref.sample(np.random.RandomState(n), 50)
            lp = own.log_pdf_array(np.column_stack([S[k] for k in dists]))
            np.testing.assert_allclose(lp, ref.log_pdf(S), rtol=1e-11, atol=1e-9)


def test_tpe_densities_are_optunas():
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.samplers._tpe.sampler import _split_trials, default_gamma
    from optuna.trial import create_trial

    from armtune.optim._parzen import batch_sampler_class, estimator_arrays, mixture_log_pdf

    rng = np.random.default_rng(3)
    dists = {f"x{j}": FloatDistribution(-1.0, 2.0) for j in range(6)}
    X = rng.uniform(-1.0, 2.0, (80, 6))
    study = optuna.create_study()
    study.add_trials(
        create_trial(
            params=dict(zip(dists, x.tolist(), strict=True)),
            distributions=dists,
            value=float(_bowl(x[None, :3])[0]),
        )
        for x in X
    )
    sampler = batch_sampler_class()(batch=4, multivariate=True, seed=0)
    trials = study.get_trials(deepcopy=False)
    below, above = _split_trials(study, trials, default_gamma(len(trials)))
    for part, is_below in ((below, True), (above, False)):
        mpe = sampler._build_parzen_estimator(study, dists, part, handle_below=is_below)
        samples = mpe.sample(np.random.RandomState(0), 300)
        S = np.column_stack([samples[k] for k in dists])
        np.testing.assert_allclose(
            mixture_log_pdf(*estimator_arrays(mpe), S), mpe.log_pdf(samples), rtol=1e-11, atol=1e-9
        )


def _gp_data(d: int, n: int, seed: int):
    from armtune.optim.bayes import GaussianProcessBO

    rng = np.random.default_rng(seed)
    U = rng.random((n, d))
    y = normal_scores(np.zeros(n), np.sin(4.0 * U).sum(axis=1))
    alg = GaussianProcessBO()
    alg._problem = FunctionProblem(lambda X: X.sum(axis=1), [0.0] * d, [1.0] * d, vectorized=True)
    return rng, U, y, alg._kernel()


def test_gp_likelihood_and_its_gradient_are_scikit_learns():
    from sklearn.gaussian_process import GaussianProcessRegressor

    from armtune.optim._gp import NegativeLogLikelihood

    for d, n in ((1, 6), (3, 30), (12, 50)):
        rng, U, y, kernel = _gp_data(d, n, d)
        gp = GaussianProcessRegressor(kernel, optimizer=None).fit(U, y)
        f = NegativeLogLikelihood(U, y)
        lo, hi = kernel.bounds.T
        for _ in range(5):
            theta = lo + (hi - lo) * rng.random(lo.size)
            theta[-1] = min(theta[-1], np.log(1e-3))  # noise small enough to leave structure
            lml, grad = gp.log_marginal_likelihood(theta, eval_gradient=True)
            own, own_grad = f(theta)
            np.testing.assert_allclose(-own, lml, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(-own_grad, grad, rtol=1e-7, atol=1e-7 * np.abs(grad).max())


def test_gp_estimate_is_scikit_learns_fit():
    from sklearn.gaussian_process import GaussianProcessRegressor

    from armtune.optim._gp import NegativeLogLikelihood, estimate

    for d, n in ((2, 20), (6, 40)):
        _, U, y, kernel = _gp_data(d, n, 10 + d)
        ref = GaussianProcessRegressor(kernel, n_restarts_optimizer=0, random_state=0).fit(U, y)
        own = estimate(kernel, U, y)
        f = NegativeLogLikelihood(U, y)
        # the same maximum: L-BFGS-B from the same start on the same function (rounding apart)
        assert -f(own.theta)[0] == pytest.approx(ref.log_marginal_likelihood_value_, abs=1e-6)
        np.testing.assert_allclose(own.theta, ref.kernel_.theta, rtol=0, atol=1e-3)


def test_gp_posterior_and_its_liar_pool_are_scikit_learns():
    from sklearn.gaussian_process import GaussianProcessRegressor

    from armtune.optim._gp import LiarPool, Posterior, estimate

    rng, U, y, kernel = _gp_data(3, 40, 8)
    C = rng.random((200, 3))
    kernel = estimate(kernel, U, y)
    post = Posterior(kernel, U, y)
    ref = GaussianProcessRegressor(kernel, optimizer=None).fit(U, y)
    mu, sd = post.predict(C)
    mu_ref, sd_ref = ref.predict(C, return_std=True)
    np.testing.assert_allclose(mu, mu_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sd, sd_ref, rtol=1e-7, atol=1e-7)
    pool = LiarPool(post, C, 5)
    best, Ux, yx = float(y.min()), U, y
    for _ in range(5):  # each liar point: sklearn refitted on the extended data at the same kernel
        ref = GaussianProcessRegressor(kernel, optimizer=None).fit(Ux, yx)
        mu_ref, sd_ref = ref.predict(C, return_std=True)
        np.testing.assert_allclose(pool.mu, mu_ref, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(pool.sd(), sd_ref, rtol=1e-6, atol=1e-6)
        i = int(np.argmax(expected_improvement(pool.mu, pool.sd(), best)))
        pool.add(i, best)
        Ux, yx = np.vstack((Ux, C[i])), np.append(yx, best)


def test_gp_liar_pool_refactorises_where_the_row_update_breaks_down():
    from sklearn.gaussian_process import GaussianProcessRegressor

    from armtune.optim._gp import LiarPool, Posterior, estimate

    rng, U, y, kernel = _gp_data(2, 15, 4)
    kernel = estimate(kernel, U, y)
    C = rng.random((50, 2))
    pool = LiarPool(Posterior(kernel, U, y), C, 2)
    pool.var[7] = -1.0  # as if rounding had made the pivot non-positive
    pool.add(7, 0.3)
    ref = GaussianProcessRegressor(kernel, optimizer=None).fit(np.vstack((U, C[7])), np.append(y, 0.3))
    mu_ref, sd_ref = ref.predict(C, return_std=True)
    np.testing.assert_allclose(pool.mu, mu_ref, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(pool.sd(), sd_ref, rtol=1e-6, atol=1e-6)
    pool.add(3, 0.3)  # and the row update goes on from the fresh factor
    ref = GaussianProcessRegressor(kernel, optimizer=None).fit(
        np.vstack((U, C[[7, 3]])), np.append(y, [0.3, 0.3])
    )
    np.testing.assert_allclose(pool.mu, ref.predict(C), rtol=1e-8, atol=1e-8)


def test_mixture_sample_is_optunas_draw_for_draw():
    from optuna.samplers._tpe.probability_distributions import (
        _BatchedTruncNormDistributions,
        _MixtureOfProductDistribution,
    )

    from armtune.optim._parzen import sample_mixture, scipy_truncnorm

    rng = np.random.default_rng(6)
    lo, hi = np.array([0.0, -2.0, 1.0]), np.array([1.0, 2.0, 5.0])
    for on_bound in (False, True):
        mu = lo + (hi - lo) * rng.random((9, 3))
        if on_bound:
            mu[4, 1] = lo[1]  # a centre on the box: Optuna's ppf itself
        sigma = (hi - lo) * (0.02 + 0.3 * rng.random((9, 3)))
        w = rng.random(9)
        w /= w.sum()
        mix = _MixtureOfProductDistribution(
            w, [_BatchedTruncNormDistributions(mu[:, j], sigma[:, j], lo[j], hi[j]) for j in range(3)]
        )
        with scipy_truncnorm():
            own = sample_mixture(np.random.RandomState(3), w, mu, sigma, lo, hi, 400)
            ref = mix.sample(np.random.RandomState(3), 400)
        np.testing.assert_array_equal(own, ref)
