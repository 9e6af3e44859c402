"""Model-based tuners for expensive, low-budget problems: Optuna's TPE and a Gaussian-process optimiser.

Both run through the same ask/tell loop and :class:`~armtune.optim.base.Evaluator` as the population
methods, so a campaign compares them at equal simulation budgets. Each asks a batch of ``pop_size``
designs per iteration (a campaign's simulations stay batched in one kernel call); how a model proposes
``k`` points before it sees their values:

* :class:`TPE` (``"tpe"``) is ``optuna.samplers.TPESampler``. With Optuna's constant liar
  (``constant_liar=True``: the trials still running count as worse than every finished one, so the
  ``k`` asks spread out) it runs Optuna's ask-and-tell API on an in-memory study as it is, ``k``
  ``study.ask()`` calls per iteration, then ``k`` ``study.tell()``. Without it a running trial does not
  enter TPE's model, so every ask of a batch would fit the same Parzen estimators: the sampler
  (``TPESampler`` with that fit shared, :func:`armtune.optim._parzen.batch_sampler_class`) fits them
  once per batch, from arrays of the finished designs, values and violations (no Optuna trials or
  storage), and draws each design as one ask would (the same designs as ``k`` ``study.ask()`` and
  ``study.tell()`` on a study, a test checks). The sampler's seed is one
  ``rng.integers(2**32)`` draw from the run's generator, so the run is a deterministic function of the
  generator (Optuna's own ``RandomState`` is seeded from it; Optuna offers no way to hand it a
  ``Generator``). Constraints go to TPE's own constrained mode (a trial's constraint ``cv``, Deb-like: a
  feasible trial beats an infeasible one, infeasible ones by violation) with the run's keys: the value
  is ``fk`` and the single constraint ``cv``, so the penalty handlings (``cv = 0``) reach TPE as plain
  penalised values.
* :class:`GaussianProcessBO` (``"gp"``) is Bayesian optimisation with scikit-learn's
  ``GaussianProcessRegressor`` model (Matern 5/2 kernel with one length scale per coordinate, a
  constant amplitude and a small white-noise term, hyperparameters by maximum marginal likelihood,
  started from the previous estimate, no random restarts) and expected improvement (EI). The kernel is
  a scikit-learn kernel object; what the regressor computes from it (the marginal likelihood, its
  gradient and L-BFGS-B maximisation, the posterior) is computed on arrays by :mod:`armtune.optim._gp`,
  without the regressor's input validation and kernel objects on the hot calls (equal to
  scikit-learn's to rounding, tested). The designs live in the unit cube; the model is fitted to the
  normal scores of the keys' ranks (a Gaussian copula: ``Phi^-1((r + 1/2) / n)`` of each design's rank
  ``r`` in the keys' order), which orders infeasible designs after feasible ones and makes the model
  indifferent to the objective's scale. EI is maximised over a batch's candidates drawn from the run's
  generator (uniform in the cube, and Gaussian steps about the best designs so far, which gives the
  local refinement). A batch of ``k`` is chosen by the constant liar "min" (Ginsbourger et al.): after
  each pick the model takes that point at the best score seen, at the fitted hyperparameters (the
  candidates' posterior updated by one row of the Cholesky factor, :class:`armtune.optim._gp.LiarPool`),
  and EI is maximised again over the same candidates. With more than ``max_points`` designs the model
  is fitted to the ``max_points`` best ones (a GP's cost grows as ``n^3``).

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
from scipy.special import ndtr, ndtri

from armtune.errors import OptimizationError
from armtune.optim._gp import LiarPool, Posterior, estimate
from armtune.optim._parzen import batch_sampler_class, scipy_truncnorm
from armtune.optim.base import Algorithm, check_positive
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
    Evaluations: ``pop_size`` per batch, the first batch counting as initialisation. With the liar each
    run builds a fresh in-memory study; Optuna's log messages below WARNING are silenced for its
    duration. Without it the finished designs, values and violations are kept as arrays for the batch
    sampler. Asks and tells run with one BLAS thread and SciPy's ``Phi``, ``log Phi`` and its inverse
    in Optuna's truncated normals (:func:`armtune.optim._parzen.scipy_truncnorm`).
    """

    name: ClassVar[str] = "tpe"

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
        self._dists = {
            n: FloatDistribution(float(lo), float(hi))
            for n, lo, hi in zip(self._names, problem.lower, problem.upper, strict=True)
        }
        with self._quiet():
            sampler = self._sampler(int(rng.integers(2**32)))
            self._by_trials = not hasattr(sampler, "ask_batch")
            if self._by_trials:
                self._study = optuna.create_study(sampler=sampler, direction="minimize")
                for x in self.initial if self.initial is not None else ():
                    self._study.enqueue_trial(dict(zip(self._names, x.tolist(), strict=True)))
        self._sampler_ = sampler
        self._trials: list[Any] = []
        self._X = np.empty((0, problem.dim))
        self._values = np.empty(0)
        self._cv = np.empty(0)
        self._pending = self._X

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
        return batch_sampler_class()(batch=self.pop_size, **kw)

    #: SciPy's ``Phi``, ``log Phi`` and its inverse in Optuna's truncated normals (see
    #: :func:`armtune.optim._parzen.scipy_truncnorm`).
    _fast_truncnorm: ClassVar[bool] = True

    def _quiet(self) -> Any:
        import contextlib

        import optuna

        fast = self._fast_truncnorm

        @contextlib.contextmanager
        def quiet() -> Any:
            level = optuna.logging.get_verbosity()
            optuna.logging.set_verbosity(logging.WARNING)
            try:
                with warnings.catch_warnings(), _blas().limit(limits=1, user_api="blas"):
                    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                    if fast:
                        with scipy_truncnorm():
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
                X = np.array([[t.params[n] for n in self._names] for t in self._trials], dtype=float)
            else:
                X = self._sampler_.ask_batch(self._X, self._values, self._cv, self._dists)
                self._pending = X.copy()
        return np.minimum(np.maximum(X, self._problem.lower), self._problem.upper)

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first batch with the seeds as its first designs: enqueued at set-up
        (``enqueue_trial``) where the study asks trial by trial, put in place of the batch's first
        designs where the sampler asks a whole batch."""
        if self._by_trials:
            return X
        X = super().seed_batch(X)
        k = self.initial.shape[0]
        self._pending[:k] = X[:k]
        return X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        v = np.clip(np.nan_to_num(fk, nan=_BIG, posinf=_BIG, neginf=-_BIG), -_BIG, _BIG)
        c = np.minimum(np.nan_to_num(cv, nan=_BIG, posinf=_BIG), _BIG)
        if self._by_trials:
            with self._quiet():
                for t, vi, ci in zip(self._trials, v.tolist(), c.tolist(), strict=True):
                    t.set_constraint("cv", ci)
                    self._study.tell(t, vi)
        else:
            self._X = np.vstack((self._X, self._pending))
            self._values = np.append(self._values, v)
            self._cv = np.append(self._cv, c)
        return True


_BLAS: Any = None


def _blas() -> Any:
    """One ``threadpoolctl.ThreadpoolController`` for the process (building one inspects every loaded
    library; limiting through it is cheap)."""
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()
    return _BLAS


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


class GaussianProcessBO(Algorithm):
    """Bayesian optimisation: a scikit-learn GP and expected improvement, constant-liar batches (``"gp"``).

    Parameters
    ----------
    pop_size : int
        Designs per iteration, chosen by constant liar.
    n_init : int, optional
        Uniform random designs before the first model; default ``max(5, 2 d + 1)``.
    n_candidates : int
        EI candidates per batch (half uniform, half Gaussian steps about the best designs), shared by
        the batch's liar steps.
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
    iteration. Draws per batch, from the run's generator: ``random((n_candidates // 2, d))`` uniform
    candidates, ``integers(0, min(5, n), n_candidates - n_candidates // 2)`` choices among the five
    best designs and ``standard_normal`` steps of the same shape. Each of the batch's designs is the
    candidate of largest EI under the model with the batch's earlier designs added at the best score
    (:class:`armtune.optim._gp.LiarPool`). A coordinate with ``lb = ub`` stays there. The linear
    algebra runs with one BLAS thread (threadpoolctl): on a shared 2-core machine OpenBLAS's threads
    made each small Cholesky solve some 50 times slower.
    """

    name: ClassVar[str] = "gp"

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
        check_positive("GP", (("local_sd", local_sd),))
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

    def _estimate(self, U: FloatArray, y: FloatArray) -> Any:
        """The kernel at maximum marginal likelihood on ``U`` (n, d) and ``y`` (n,), started from the
        last estimate (:func:`armtune.optim._gp.estimate`)."""
        start = self._last_kernel if self._last_kernel is not None else self._kernel()
        return estimate(start, U, y)

    def _model(self, U: FloatArray, y: FloatArray) -> Posterior:
        """The posterior on ``U`` (n, d) and ``y`` (n,) at the last estimated hyperparameters."""
        return Posterior(self._last_kernel, U, y)

    def _candidates(self, U: FloatArray, y: FloatArray) -> FloatArray:
        """The batch's EI candidates in the unit cube, shape (n_candidates, d)."""
        rng = self._rng
        d = U.shape[1]
        n_u = self.n_candidates // 2
        n_l = self.n_candidates - n_u
        best = np.argsort(y, kind="stable")[: min(5, y.shape[0])]
        centre = U[best[rng.integers(0, best.shape[0], n_l)]]
        local = centre + self.local_sd * rng.standard_normal((n_l, d))
        C = np.concatenate((rng.random((n_u, d)), np.clip(local, 0.0, 1.0)))
        C[:, self._span == 0] = 0.0
        return C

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
        y = normal_scores(self._cv, self._fk)
        U = self._U
        if U.shape[0] > self.max_points:
            keep = np.argsort(y, kind="stable")[: self.max_points]
            U, y = U[keep], y[keep]
        n = U.shape[0]
        if self._last_kernel is None or n >= self.hyper_growth * self._hyper_n:
            h = self.hyper_points
            sub = slice(None) if h is None or n <= h else np.argsort(y, kind="stable")[:h]
            self._last_kernel, self._hyper_n = self._estimate(U[sub], y[sub]), n
        C = self._candidates(U, y)
        pool = LiarPool(self._model(U, y), C, self.pop_size - 1)
        best = float(y.min())
        picks = np.empty((self.pop_size, U.shape[1]))
        for k in range(self.pop_size):
            i = int(np.argmax(expected_improvement(pool.mu, pool.sd(), best)))
            picks[k] = C[i]
            if k + 1 < self.pop_size:
                pool.add(i, best)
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
