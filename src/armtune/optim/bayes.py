"""Model-based tuners for expensive, low-budget problems: Optuna's TPE and a Gaussian-process optimiser.

Both run through the same ask/tell loop and :class:`~armtune.optim.base.Evaluator` as the population
methods, so a campaign compares them at equal simulation budgets. Each asks a batch of ``pop_size``
designs per iteration (a campaign's simulations stay batched in one kernel call); how a model proposes
``k`` points before it sees their values:

* :class:`TPE` (``"tpe"``) is ``optuna.samplers.TPESampler`` on an in-memory Optuna study. With
  Optuna's constant liar (``constant_liar=True``: the trials still running count as worse than every
  finished one, so the ``k`` asks spread out) it runs Optuna's ask-and-tell API as it is, ``k``
  ``study.ask()`` calls per iteration, then ``k`` ``study.tell()``. Without it a running trial does not
  enter TPE's model, so every ask of a batch would fit the same Parzen estimators: the sampler
  (``TPESampler`` with that fit shared, :func:`_batch_sampler_class`) fits them once per batch and
  draws each design as one ask would, and the evaluated designs enter the study by
  ``study.add_trials`` (the same designs as ``k`` ``study.ask()`` and ``study.tell()``, a test checks,
  without Optuna's per-trial bookkeeping). The sampler's seed is one
  ``rng.integers(2**32)`` draw from the run's generator, so the run is a deterministic function of the
  generator (Optuna's own ``RandomState`` is seeded from it; Optuna offers no way to hand it a
  ``Generator``). Constraints go to TPE's own constrained mode (a trial's constraint ``cv``, Deb-like: a
  feasible trial beats an infeasible one, infeasible ones by violation) with the run's keys: the value
  is ``fk`` and the single constraint ``cv``, so the penalty handlings (``cv = 0``) reach TPE as plain
  penalised values.
* :class:`GaussianProcessBO` (``"gp"``) is Bayesian optimisation with scikit-learn's
  ``GaussianProcessRegressor`` (Matern 5/2 kernel with one length scale per coordinate, a constant
  amplitude and a small white-noise term, hyperparameters by maximum marginal likelihood, started from
  the previous iteration's, no random restarts) and expected improvement (EI). The designs live in the
  unit cube; the model is fitted to the normal scores of the keys' ranks (a Gaussian copula:
  ``Phi^-1((r + 1/2) / n)`` of each design's rank ``r`` in the keys' order), which orders infeasible
  designs after feasible ones and makes the model indifferent to the objective's scale. EI is maximised over
  candidates drawn from the run's generator (uniform in the cube, and Gaussian steps about the best
  designs so far, which gives the local refinement), every candidate scored in one vectorised
  ``predict``. A batch of ``k`` is chosen by the constant liar "min" (Ginsbourger et al.): after each
  pick the model is refitted with that point at the best score seen, at the fitted hyperparameters (the
  Cholesky factor grown by one row, the posterior computed as scikit-learn's, :class:`_Posterior`), and
  EI is maximised again. With more than ``max_points`` designs the model is fitted to the
  ``max_points`` best ones (a GP's cost grows as ``n^3``).

Why not the packages named in the literature. Optuna's ``GPSampler`` needs PyTorch, several hundred
MB for one baseline. The ``bayesian-optimization`` package (scikit-learn based) draws from its own
``RandomState`` in ``suggest`` (its acquisition optimiser), has no batch ask (a second ``suggest``
before ``register`` returns the same point), and models constraints with one extra GP per constraint
rather than the keys every other armtune optimiser sees; the model here is the same scikit-learn GP
with the three gaps closed: every draw is the run's generator's, batches by constant liar, the run's
constraint handling.

References
----------
J. Bergstra, R. Bardenet, Y. Bengio, B. Kegl, "Algorithms for hyper-parameter optimization", NIPS 2011.
T. Akiba et al., "Optuna: a next-generation hyperparameter optimization framework", KDD 2019.
D. R. Jones, M. Schonlau, W. J. Welch, "Efficient global optimization of expensive black-box
functions", J. Global Optim. 13 (1998) 455-492.
D. Ginsbourger, R. Le Riche, L. Carraro, "Kriging is well-suited to parallelize optimization", in
Computational Intelligence in Expensive Optimization Problems, Springer, 2010.
"""

from __future__ import annotations

import logging
import warnings
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.special import ndtr, ndtri

from armtune.errors import OptimizationError
from armtune.optim.base import Algorithm
from armtune.optim.init import random_population
from armtune.optim.problem import Problem
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]
_BIG = 1e300


def _check_int(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise OptimizationError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


# --- TPE ------------------------------------------------------------------------------------
class TPE(Algorithm):
    """Optuna's tree-structured Parzen estimator by ask and tell (``"tpe"``).

    Parameters
    ----------
    pop_size : int
        Designs asked per iteration (constant liar among them).
    n_startup : int
        Random designs before TPE takes over (Optuna's ``n_startup_trials``).
    multivariate : bool
        Joint Parzen estimators over all coordinates (Optuna's ``multivariate``) instead of one per
        coordinate.
    n_ei_candidates : int
        Candidates per ask (Optuna's ``n_ei_candidates``).
    constant_liar : bool
        Optuna's constant liar among a batch's asks (the batch's pending trials count as worse than
        every finished one, so that its asks spread out).

    Notes
    -----
    Evaluations: ``pop_size`` per batch, the first batch counting as initialisation. Each run builds a
    fresh in-memory study; Optuna's log messages below WARNING are silenced for its duration. Asks and
    tells run with one BLAS thread and SciPy's ``log Phi`` in Optuna's truncated normals
    (:func:`_scipy_log_ndtr`).
    """

    name: ClassVar[str] = "tpe"
    _param_names: ClassVar[tuple[str, ...]] = (
        "pop_size",
        "n_startup",
        "multivariate",
        "n_ei_candidates",
        "constant_liar",
    )

    def __init__(
        self,
        pop_size: int = 5,
        *,
        n_startup: int = 10,
        multivariate: bool = True,
        n_ei_candidates: int = 24,
        constant_liar: bool = True,
    ) -> None:
        super().__init__(pop_size)
        self.constant_liar = bool(constant_liar)
        self.n_startup = _check_int("TPE n_startup", n_startup, 1)
        self.multivariate = bool(multivariate)
        self.n_ei_candidates = _check_int("TPE n_ei_candidates", n_ei_candidates, 1)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        import optuna
        from optuna.distributions import FloatDistribution

        self._problem = problem
        self._names = [f"x{j}" for j in range(problem.dim)]
        cls = FloatDistribution if self.constant_liar else _shared_float_class()
        self._dists = {
            n: cls(float(lo), float(hi))
            for n, lo, hi in zip(self._names, problem.lower, problem.upper, strict=True)
        }
        with self._quiet():
            sampler = self._sampler(int(rng.integers(2**32)))
            self._study = optuna.create_study(sampler=sampler, direction="minimize")
            self._by_trials = not hasattr(sampler, "ask_batch")
            for x in self.initial if self._by_trials and self.initial is not None else ():
                self._study.enqueue_trial(dict(zip(self._names, x.tolist(), strict=True)))
        self._trials: list[Any] = []

    def _sampler(self, seed: int) -> Any:
        """The run's ``TPESampler`` (the batch-sharing one where the liar is off)."""
        import optuna

        kw = {
            "n_startup_trials": self.n_startup,
            "n_ei_candidates": self.n_ei_candidates,
            "multivariate": self.multivariate,
            "constant_liar": self.constant_liar,
            "seed": seed,
        }
        if self.constant_liar:
            return optuna.samplers.TPESampler(**kw)
        return _batch_sampler_class()(batch=self.pop_size, **kw)

    #: Optuna's ``log Phi`` replaced by SciPy's within asks and tells (see :func:`_scipy_log_ndtr`).
    _fast_log_ndtr: ClassVar[bool] = True

    def _quiet(self) -> Any:
        import contextlib

        import optuna

        fast = self._fast_log_ndtr

        @contextlib.contextmanager
        def quiet() -> Any:
            level = optuna.logging.get_verbosity()
            optuna.logging.set_verbosity(logging.WARNING)
            try:
                with warnings.catch_warnings(), _blas().limit(limits=1, user_api="blas"):
                    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                    if fast:
                        with _scipy_log_ndtr():
                            yield
                    else:
                        yield
            finally:
                optuna.logging.set_verbosity(level)

        return quiet()

    def ask(self) -> FloatArray:
        with self._quiet():
            if self._by_trials:
                self._trials = [self._study.ask(self._dists) for _ in range(self.pop_size)]
                params = [t.params for t in self._trials]
            else:
                params = self._study.sampler.ask_batch(self._study, self._dists)
                self._trials = params
        X = np.array([[p[n] for n in self._names] for p in params], dtype=float)
        return np.minimum(np.maximum(X, self._problem.lower), self._problem.upper)

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first batch with the seeds as its first designs: enqueued at set-up
        (``enqueue_trial``) where the study asks trial by trial, put in place of the batch's first
        designs where the sampler asks a whole batch."""
        if self._by_trials:
            return X
        X = super().seed_batch(X)
        k = self.initial.shape[0]
        self._trials[:k] = [dict(zip(self._names, x.tolist(), strict=True)) for x in X[:k]]
        return X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        from optuna.trial import create_trial

        v = np.clip(np.nan_to_num(fk, nan=_BIG, posinf=_BIG, neginf=-_BIG), -_BIG, _BIG)
        c = np.minimum(np.nan_to_num(cv, nan=_BIG, posinf=_BIG), _BIG)
        with self._quiet():
            if self._by_trials:
                for t, vi, ci in zip(self._trials, v.tolist(), c.tolist(), strict=True):
                    t.set_constraint("cv", ci)
                    self._study.tell(t, vi)
            else:
                self._study.add_trials(
                    create_trial(params=p, distributions=self._dists, value=vi, constraints={"cv": ci})
                    for p, vi, ci in zip(self._trials, v.tolist(), c.tolist(), strict=True)
                )
        return True


def _scipy_log_ndtr() -> Any:
    """A context in which Optuna's truncated-normal helpers compute ``log Phi`` by
    ``scipy.special.log_ndtr``.

    Optuna evaluates ``log Phi`` element by element in Python (it avoids a SciPy dependency); its
    sampler's draws and densities call it for every candidate coordinate, which made it most of a
    TPE ask's time. SciPy's is the same function, vectorised (the two agree to rounding; a test
    compares them). Restored on exit; a no-op where Optuna has no such helper.
    """
    import contextlib

    @contextlib.contextmanager
    def swapped() -> Any:
        from optuna.samplers._tpe import _truncnorm
        from scipy.special import log_ndtr

        own = getattr(_truncnorm, "_log_ndtr", None)
        if own is None:
            yield
            return
        _truncnorm._log_ndtr = log_ndtr
        try:
            yield
        finally:
            _truncnorm._log_ndtr = own

    return swapped()


_BLAS: Any = None


def _blas() -> Any:
    """One ``threadpoolctl.ThreadpoolController`` for the process (building one inspects every loaded
    library; limiting through it is cheap)."""
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()
    return _BLAS


_SHARED_FLOAT: Any = None


def _shared_float_class() -> Any:
    """``optuna.distributions.FloatDistribution`` whose deep copy is itself.

    Optuna's in-memory storage deep-copies every trial it stores, its distributions with it, and a
    distribution is a value that is never modified: sharing it leaves every result as it was and drops
    most of a stored trial's copying cost.
    """
    global _SHARED_FLOAT
    if _SHARED_FLOAT is None:
        from optuna.distributions import FloatDistribution

        class SharedFloatDistribution(FloatDistribution):
            def __deepcopy__(self, memo: dict[int, Any]) -> SharedFloatDistribution:
                return self

        _SHARED_FLOAT = SharedFloatDistribution
    return _SHARED_FLOAT


_BATCH_SAMPLER: Any = None


def _batch_sampler_class() -> Any:
    """:class:`optuna.samplers.TPESampler` with one fit per batch of asks (built on first use, so
    that importing armtune does not import Optuna)."""
    global _BATCH_SAMPLER
    if _BATCH_SAMPLER is not None:
        return _BATCH_SAMPLER
    import optuna
    from optuna.samplers._tpe.sampler import _split_trials, default_gamma
    from optuna.trial import TrialState

    class BatchTPESampler(optuna.samplers.TPESampler):
        """Optuna's TPE whose asks between two tells share one pair of Parzen estimators.

        Without the constant liar a running trial does not enter TPE's model, so every ask until the
        next tell fits the same estimators ``l(x)`` (the best trials) and ``g(x)`` (the rest) and draws
        ``n_ei_candidates`` from ``l``, keeping the one of largest ``log l - log g``. This sampler
        fits them once, draws ``batch * n_ei_candidates`` candidates and keeps the best of each
        consecutive group of ``n_ei_candidates``: each design is distributed as one of
        ``TPESampler``'s asks (with ``batch = 1`` it is the same draw from the same seed). The
        estimators' log densities are Optuna's, computed by :func:`_mixture_log_pdf`, and each finished
        trial's parameters are converted to Optuna's internal representation once.

        Parameters
        ----------
        batch : int
            Designs drawn per fit (the asks between two tells).
        **kwargs
            ``TPESampler``'s; ``constant_liar`` must be False.
        """

        def __init__(self, *, batch: int, **kwargs: Any) -> None:
            if kwargs.get("constant_liar", False):
                raise OptimizationError("a batch-sharing TPE sampler needs constant_liar=False")
            super().__init__(**kwargs)
            self._batch = int(batch)
            self._queue: list[dict[str, Any]] = []
            self._queue_key: Any = None
            self._repr_key: Any = None
            self._repr_rows: dict[int, list[float]] = {}

        def ask_batch(self, study: Any, distributions: dict[str, Any]) -> list[dict[str, Any]]:
            """The next ``batch`` designs, as ``batch`` calls of ``study.ask(distributions)`` would
            draw them (Optuna's random start below ``n_startup_trials`` finished trials, then TPE over
            the search space in name order, as Optuna infers it), without creating their trials:
            they are added once evaluated, by ``study.add_trials``."""
            trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
            fixed = {n: d.low for n, d in distributions.items() if d.single()}
            if len(trials) < self._n_startup_trials:
                rand = self._random_sampler
                return [
                    {
                        n: fixed[n] if n in fixed else rand.sample_independent(study, None, n, d)
                        for n, d in distributions.items()
                    }
                    for _ in range(self._batch)
                ]
            space = {n: d for n, d in sorted(distributions.items()) if n not in fixed}
            return [{**p, **fixed} for p in self._draw(study, trials, space)]

        def _sample(self, study: Any, trial: Any, search_space: dict[str, Any]) -> dict[str, Any]:
            states = (TrialState.COMPLETE, TrialState.PRUNED)
            trials = study._get_trials(deepcopy=False, states=states, use_cache=True)
            key = (len(trials), tuple(search_space))
            if key != self._queue_key or not self._queue:
                self._queue = self._draw(study, trials, search_space)
                self._queue_key = key
            return self._queue.pop(0)

        def _draw(self, study: Any, trials: list[Any], search_space: dict[str, Any]) -> list[dict[str, Any]]:
            if self._gamma is None:
                self._gamma = default_gamma
            below, above = _split_trials(study, trials, self._gamma(len(trials)))
            mpe_below = self._build_parzen_estimator(study, search_space, below, handle_below=True)
            mpe_above = self._build_parzen_estimator(study, search_space, above, handle_below=False)
            m = self._n_ei_candidates
            samples = mpe_below.sample(self._rng.rng, self._batch * m)
            acq = self._compute_acquisition_func(samples, mpe_below, mpe_above)
            best = np.argmax(acq.reshape(self._batch, m), axis=1) + m * np.arange(self._batch)
            return [
                {n: dist.to_external_repr(samples[n][i].item()) for n, dist in search_space.items()}
                for i in best.tolist()
            ]

        def _get_internal_repr(
            self, trials: list[Any], search_space: dict[str, Any], study: Any
        ) -> dict[str, FloatArray]:
            """Optuna's, with each finished trial's row converted once per search space."""
            key = tuple(search_space)
            if key != self._repr_key:
                self._repr_key, self._repr_rows = key, {}
            cache = self._repr_rows
            rows = []
            for t in trials:
                row = cache.get(t.number)
                if row is None:
                    params = self._get_params(t, study)
                    if not search_space.keys() <= params.keys():
                        continue
                    row = [d.to_internal_repr(params[n]) for n, d in search_space.items()]
                    if t.state.is_finished():
                        cache[t.number] = row
                rows.append(row)
            A = np.array(rows, dtype=float).reshape(len(rows), len(key))
            return {n: A[:, j].copy() for j, n in enumerate(key)}

        def _compute_acquisition_func(self, samples: Any, mpe_below: Any, mpe_above: Any) -> FloatArray:
            below = _mixture_log_pdf(mpe_below, samples)
            above = _mixture_log_pdf(mpe_above, samples)
            if below is None or above is None:
                return super()._compute_acquisition_func(samples, mpe_below, mpe_above)
            return below - above

    _BATCH_SAMPLER = BatchTPESampler
    return _BATCH_SAMPLER


def _mixture_log_pdf(mpe: Any, samples: dict[str, FloatArray]) -> FloatArray | None:
    """Log density of an Optuna Parzen estimator, the mixture of products of truncated normals, at
    ``samples``; None where a coordinate is not a plain continuous one (Optuna's own then).

    The density is Optuna's (``_ParzenEstimator.log_pdf``): per component ``c``,
    ``log w_c - sum_d (log sigma_cd + log sqrt(2 pi) + log Z_cd) - sum_d (x_d - mu_cd)^2 / (2 sigma_cd^2)``
    with ``Z_cd`` the component's mass in the box, then log-sum-exp over components. The quadratic
    term is expanded into three matrix products, ``O(n C d)`` multiply-adds in BLAS instead of about
    ten passes over an ``(n, C, d)`` array.

    Parameters
    ----------
    mpe : optuna.samplers._tpe.parzen_estimator._ParzenEstimator
    samples : dict of str to ndarray, each of shape (n,)

    Returns
    -------
    ndarray, shape (n,), or None
    """
    from optuna.samplers._tpe import _truncnorm
    from optuna.samplers._tpe.probability_distributions import _BatchedTruncNormDistributions

    mix = mpe._mixture_distribution
    if not all(type(d) is _BatchedTruncNormDistributions for d in mix.distributions):
        return None
    X = mpe._transform(samples)
    mu = np.array([d.mu for d in mix.distributions]).T
    sigma = np.array([d.sigma for d in mix.distributions]).T
    lo = np.array([d.low for d in mix.distributions])
    hi = np.array([d.high for d in mix.distributions])
    prec = 1.0 / (sigma * sigma)
    log_mass = _truncnorm._log_gauss_mass((lo - mu) / sigma, (hi - mu) / sigma)
    const = np.log(mix.weights) - np.sum(np.log(sigma) + 0.5 * np.log(2.0 * np.pi) + log_mass, axis=1)
    quad = (X * X) @ prec.T - 2.0 * X @ (mu * prec).T + np.sum(mu * mu * prec, axis=1)
    lp = const - 0.5 * np.maximum(quad, 0.0)
    lp[np.any((X < lo) | (X > hi), axis=1)] = -np.inf
    top = lp.max(axis=1)
    top[np.isneginf(top)] = 0.0
    with np.errstate(divide="ignore"):
        return np.log(np.exp(lp - top[:, None]).sum(axis=1)) + top


# --- Gaussian process -----------------------------------------------------------------------
def normal_scores(cv: FloatArray, fk: FloatArray) -> FloatArray:
    """``Phi^-1((r + 1/2) / n)`` of each design's rank ``r`` in the keys' order (ties share a rank).

    Parameters
    ----------
    cv, fk : ndarray, shape (n,)
        Keys (violation, handled objective); a smaller score is better.

    Returns
    -------
    ndarray, shape (n,)
    """
    n = cv.shape[0]
    c = np.where(np.isnan(cv), np.inf, cv)
    f = np.where(np.isnan(fk), np.inf, fk)
    o = np.lexsort((f, c))
    cs, fs = c[o], f[o]
    new = np.ones(n, dtype=bool)
    new[1:] = (cs[1:] != cs[:-1]) | (fs[1:] != fs[:-1])
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], n)
    r = np.empty(n)
    r[o] = ((starts + ends - 1) / 2.0)[np.cumsum(new) - 1]
    return ndtri((r + 0.5) / n)


def expected_improvement(mu: FloatArray, sd: FloatArray, best: float) -> FloatArray:
    """EI of a minimisation, ``(best - mu) Phi(z) + sd phi(z)`` with ``z = (best - mu) / sd``.

    Parameters
    ----------
    mu, sd : ndarray, shape (n,)
        Posterior mean and standard deviation.
    best : float
        Best (smallest) value observed.

    Notes
    -----
    Jones, Schonlau and Welch (1998), eq. (15); zero where ``sd = 0`` and ``mu >= best``.
    """
    sd = np.maximum(sd, 1e-12)
    z = (best - mu) / sd
    return (best - mu) * ndtr(z) + sd * np.exp(-0.5 * z * z) / np.sqrt(2.0 * np.pi)


class _Posterior:
    """The GP's posterior at fixed hyperparameters, as scikit-learn's ``GaussianProcessRegressor``
    computes it (``normalize_y=False``, ``alpha = 1e-10`` on the diagonal), for the kernel
    ``amplitude * Matern(length_scale, nu=5/2) + White(noise)``, without sklearn's input validation
    and kernel objects on the hot calls.

    Parameters
    ----------
    kernel : sklearn kernel
        The fitted kernel (``gp.kernel_``) of :meth:`GaussianProcessBO._kernel`'s form.
    U : ndarray, shape (n, d)
        Designs in the unit cube.
    L : ndarray, shape (n, n)
        Lower Cholesky factor of ``kernel(U) + alpha I``.
    y : ndarray, shape (n,)
        Scores.
    """

    alpha: ClassVar[float] = 1e-10

    def __init__(self, kernel: Any, U: FloatArray, L: FloatArray, y: FloatArray) -> None:
        self.kernel, self.U, self.L = kernel, U, L
        self.amplitude = float(kernel.k1.k1.constant_value)
        self.scale = np.broadcast_to(np.asarray(kernel.k1.k2.length_scale, dtype=float), (U.shape[1],))
        self.noise = float(kernel.k2.noise_level)
        self._Us = U / self.scale
        self._sq = np.einsum("ij,ij->i", self._Us, self._Us)
        self.weights = cho_solve((L, True), y, check_finite=False)

    def cross(self, C: FloatArray) -> FloatArray:
        """``kernel(C, U)``, shape (m, n): the Matern 5/2 term (the white noise is zero off the data).

        In place, and with ``r`` capped at 700 (a covariance below ``1e-298`` of the amplitude), so that
        no product runs on subnormal numbers.
        """
        Cs = C / self.scale
        r = Cs @ self._Us.T
        r *= -2.0
        r += np.einsum("ij,ij->i", Cs, Cs)[:, None]
        r += self._sq[None, :]
        np.maximum(r, 0.0, out=r)
        r *= 5.0
        np.sqrt(r, out=r)
        np.minimum(r, 700.0, out=r)
        k = r * (1.0 / 3.0)
        k += 1.0
        k *= r
        k += 1.0
        k *= np.exp(-r)
        k *= self.amplitude
        return k

    def predict(self, C: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Posterior mean and standard deviation at ``C`` (shape (m, d)), each of shape (m,)."""
        Kc = self.cross(C)
        V = solve_triangular(self.L, Kc.T, lower=True, check_finite=False)
        var = (self.amplitude + self.noise) - np.einsum("ij,ij->j", V, V)
        return Kc @ self.weights, np.sqrt(np.maximum(var, 0.0))

    def extended(self, x: FloatArray, y: FloatArray) -> _Posterior:
        """The posterior with design ``x`` (shape (d,)) appended, scores ``y`` (shape (n + 1,)): the
        Cholesky factor grown by one row (``O(n^2)``; a full factorisation where that row is not
        positive definite)."""
        X = x[None, :]
        U = np.vstack((self.U, X))
        row = solve_triangular(self.L, self.cross(X)[0], lower=True, check_finite=False)
        pivot = self.amplitude + self.noise + self.alpha - float(row @ row)
        n = U.shape[0]
        if pivot > 0.0:
            L = np.zeros((n, n))
            L[:-1, :-1] = self.L
            L[-1, :-1] = row
            L[-1, -1] = np.sqrt(pivot)
        else:
            K = self.kernel(U)
            K[np.diag_indices_from(K)] += self.alpha
            L = cholesky(K, lower=True, check_finite=False)
        return _Posterior(self.kernel, U, L, y)


class GaussianProcessBO(Algorithm):
    """Bayesian optimisation: a scikit-learn GP and expected improvement, constant-liar batches (``"gp"``).

    Parameters
    ----------
    pop_size : int
        Designs per iteration, chosen by constant liar.
    n_init : int, optional
        Uniform random designs before the first model; default ``max(5, 2 d + 1)``.
    n_candidates : int
        EI candidates per pick (half uniform, half Gaussian steps about the best designs).
    local_sd : float
        Standard deviation of the local steps, in units of the box width.
    max_points : int
        Most designs the model is fitted to (the best ones).
    hyper_growth : float
        Re-estimate the kernel's hyperparameters (maximum marginal likelihood) only once the model's
        designs have grown by this factor since the last estimate, and fit the model at the last
        estimate in between (1: every iteration).
    hyper_points : int, optional
        Most designs the hyperparameters are estimated on (the best ones; the model itself is fitted
        to up to ``max_points``). None: all of the model's.

    Notes
    -----
    Evaluations: ``n_init`` at initialisation (default ``max(5, 2 d + 1)``), then ``pop_size`` per
    iteration. Draws per pick, from the run's generator: ``random((n_candidates // 2, d))`` uniform
    candidates, ``integers(0, min(5, n), n_candidates - n_candidates // 2)`` choices among the five
    best designs and ``standard_normal`` steps of the same shape. A coordinate with ``lb = ub`` stays
    there. The linear algebra runs with one BLAS thread (threadpoolctl): on a shared 2-core machine
    OpenBLAS's threads made each small Cholesky solve some 50 times slower.
    """

    name: ClassVar[str] = "gp"
    _param_names: ClassVar[tuple[str, ...]] = (
        "pop_size",
        "n_init",
        "n_candidates",
        "local_sd",
        "max_points",
        "hyper_growth",
        "hyper_points",
    )

    def __init__(
        self,
        pop_size: int = 5,
        *,
        n_init: int | None = None,
        n_candidates: int = 2000,
        local_sd: float = 0.05,
        max_points: int = 300,
        hyper_growth: float = 1.0,
        hyper_points: int | None = None,
    ) -> None:
        super().__init__(pop_size)
        self.n_init = None if n_init is None else _check_int("GP n_init", n_init, 2)
        self.n_candidates = _check_int("GP n_candidates", n_candidates, 2)
        if not (np.isfinite(local_sd) and local_sd > 0):
            raise OptimizationError(f"GP local_sd must be a positive number, got {local_sd!r}")
        self.local_sd = float(local_sd)
        self.max_points = _check_int("GP max_points", max_points, 10)
        if not (np.isfinite(hyper_growth) and hyper_growth >= 1.0):
            raise OptimizationError(f"GP hyper_growth must be a number >= 1, got {hyper_growth!r}")
        self.hyper_growth = float(hyper_growth)
        self.hyper_points = None if hyper_points is None else _check_int("GP hyper_points", hyper_points, 10)
        self._n0 = self.n_init

    def prepare(self, problem: Problem) -> None:
        self._n0 = self.n_init if self.n_init is not None else max(5, 2 * problem.dim + 1)

    def evals_init(self) -> int:
        return int(self._n0 or 0)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._problem = problem
        self._rng = rng
        self._lo, self._span = problem.lower, problem.upper - problem.lower
        self._U = np.empty((0, problem.dim))
        self._cv = np.empty(0)
        self._fk = np.empty(0)
        self._pending: FloatArray | None = None
        self._last_kernel: Any = None
        self._hyper_n = 0

    def _kernel(self) -> Any:
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        d = self._problem.dim
        return ConstantKernel(1.0, (1e-2, 1e2)) * Matern(np.full(d, 0.3), (1e-3, 1e2), nu=2.5) + WhiteKernel(
            1e-6, (1e-10, 1e-1)
        )

    def _fit(self, U: FloatArray, y: FloatArray, kernel: Any = None, optimize: bool = True) -> Any:
        from sklearn.gaussian_process import GaussianProcessRegressor

        gp = GaussianProcessRegressor(
            kernel if kernel is not None else self._kernel(),
            optimizer="fmin_l_bfgs_b" if optimize else None,
            n_restarts_optimizer=0,
            normalize_y=False,
            random_state=0,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gp.fit(U, y)
        return gp

    def _model(self, U: FloatArray, y: FloatArray) -> _Posterior:
        """The posterior on ``U`` (n, d) and ``y`` (n,) at the last estimated hyperparameters."""
        K = self._last_kernel(U)
        K[np.diag_indices_from(K)] += _Posterior.alpha
        return _Posterior(self._last_kernel, U, cholesky(K, lower=True, check_finite=False), y)

    def _pick(self, post: _Posterior, y: FloatArray) -> FloatArray:
        rng = self._rng
        U = post.U
        d = U.shape[1]
        n_u = self.n_candidates // 2
        n_l = self.n_candidates - n_u
        best = np.argsort(y, kind="stable")[: min(5, y.shape[0])]
        centre = U[best[rng.integers(0, best.shape[0], n_l)]]
        local = centre + self.local_sd * rng.standard_normal((n_l, d))
        C = np.concatenate((rng.random((n_u, d)), np.clip(local, 0.0, 1.0)))
        C[:, self._span == 0] = 0.0
        mu, sd = post.predict(C)
        return C[int(np.argmax(expected_improvement(mu, sd, float(y.min()))))]

    def ask(self) -> FloatArray:
        problem = self._problem
        if self._U.shape[0] == 0:
            X = random_population(self._n0, problem.lower, problem.upper, self._rng)
            self._pending = (X - self._lo) / np.where(self._span > 0, self._span, 1.0)
            return X
        with _blas().limit(limits=1, user_api="blas"):
            picks = self._batch()
        self._pending = picks
        return np.minimum(np.maximum(self._lo + picks * self._span, problem.lower), problem.upper)

    def _batch(self) -> FloatArray:
        """The next ``pop_size`` designs in the unit cube, by EI and constant liar."""
        problem = self._problem
        y = normal_scores(self._cv, self._fk)
        U = self._U
        if U.shape[0] > self.max_points:
            keep = np.argsort(y, kind="stable")[: self.max_points]
            U, y = U[keep], y[keep]
        n = U.shape[0]
        if self._last_kernel is None or n >= self.hyper_growth * self._hyper_n:
            h = self.hyper_points
            sub = None if h is None or n <= h else np.argsort(y, kind="stable")[:h]
            gp = self._fit(U if sub is None else U[sub], y if sub is None else y[sub], self._last_kernel)
            self._last_kernel, self._hyper_n = gp.kernel_, n
            post = _Posterior(gp.kernel_, U, gp.L_, y) if sub is None else self._model(U, y)
        else:
            post = self._model(U, y)
        picks = np.empty((self.pop_size, problem.dim))
        for k in range(self.pop_size):
            if k:
                y = np.append(y, y.min())
                post = post.extended(picks[k - 1], y)
            picks[k] = self._pick(post, y)
        return picks

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first batch with the seeds as its first points (also in the unit cube the GP fits)."""
        assert self.initial is not None and self._pending is not None
        k = self.initial.shape[0]
        X[:k] = self.initial
        self._pending[:k] = (self.initial - self._lo) / np.where(self._span > 0, self._span, 1.0)
        return X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        assert self._pending is not None
        self._U = np.vstack((self._U, self._pending))
        self._cv = np.append(self._cv, cv)
        self._fk = np.append(self._fk, fk)
        return True
