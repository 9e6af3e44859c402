"""Optuna's TPE drawn a batch at a time: the sampler, its Parzen estimators on arrays, their densities.

Optuna is imported on first use (:func:`batch_sampler_class`), so that importing armtune does not
import it. Everything here reproduces Optuna's own computation (``optuna.samplers.TPESampler`` and
``optuna.samplers._tpe``), which the tests compare seed for seed or to rounding.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
from numba import njit
from numpy.typing import NDArray

from armtune.errors import OptimizationError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@contextlib.contextmanager
def scipy_truncnorm() -> Iterator[None]:
    """A context in which Optuna's truncated-normal helpers compute ``Phi``, ``log Phi`` and the
    inverse of ``log Phi`` by SciPy (``ndtr``, ``log_ndtr``, ``ndtri_exp``).

    Optuna evaluates ``log Phi`` element by element in Python, ``Phi`` through its own ``erf`` and the
    inverse of ``log Phi`` by Newton steps (it avoids a SciPy dependency); its sampler's draws and
    densities call them for every candidate coordinate. SciPy's are the same functions, vectorised
    (they agree to rounding, a test compares them). Restored on exit; a helper Optuna lacks is left
    alone.
    """
    from optuna.samplers._tpe import _truncnorm
    from scipy.special import log_ndtr, ndtr, ndtri_exp

    swaps = {"_log_ndtr": log_ndtr, "_ndtr": ndtr, "_ndtri_exp": ndtri_exp}
    own = {name: getattr(_truncnorm, name) for name in swaps if hasattr(_truncnorm, name)}
    for name in own:
        setattr(_truncnorm, name, swaps[name])
    try:
        yield
    finally:
        for name, fn in own.items():
            setattr(_truncnorm, name, fn)


def split_arrays(values: FloatArray, cv: FloatArray, n_below: int) -> tuple[IntArray, IntArray]:
    """Indices of the trials in TPE's ``l(x)`` group and in its ``g(x)`` group, each ascending.

    Optuna's ``_split_trials`` for finished single-objective trials with one constraint: the feasible
    ones (``cv <= 0``) by value, then the infeasible ones by violation, both in stable order; the
    first ``n_below`` of that ranking form ``l``.

    Parameters
    ----------
    values, cv : ndarray, shape (n,)
        Each trial's objective and constraint violation.
    n_below : int
        Size of the ``l`` group (Optuna's ``gamma(n)``).

    Returns
    -------
    below, above : ndarray of int
    """
    infeasible = cv > 0
    feasible = np.flatnonzero(~infeasible)
    bad = np.flatnonzero(infeasible)
    ranked = np.concatenate(
        (feasible[np.argsort(values[feasible], kind="stable")], bad[np.argsort(cv[bad], kind="stable")])
    )
    n_below = min(max(n_below, 0), ranked.size)
    return np.sort(ranked[:n_below]), np.sort(ranked[n_below:])


def mixture_log_pdf(
    weights: FloatArray, mu: FloatArray, sigma: FloatArray, lo: FloatArray, hi: FloatArray, X: FloatArray
) -> FloatArray:
    """Log density of a mixture of products of truncated normals at ``X`` (Optuna's ``log_pdf``).

    Per component ``c``,
    ``log w_c - sum_d (log sigma_cd + log sqrt(2 pi) + log Z_cd) - sum_d (x_d - mu_cd)^2 / (2 sigma_cd^2)``
    with ``Z_cd`` the component's mass in the box, then log-sum-exp over components. The quadratic
    term is expanded into three matrix products, ``O(n C d)`` multiply-adds in BLAS instead of about
    ten passes over an ``(n, C, d)`` array.

    Parameters
    ----------
    weights : ndarray, shape (C,)
    mu, sigma : ndarray, shape (C, d)
        The components' centres and widths.
    lo, hi : ndarray, shape (d,)
        The box.
    X : ndarray, shape (n, d)

    Returns
    -------
    ndarray, shape (n,)
    """
    from optuna.samplers._tpe import _truncnorm
    from scipy.special import ndtr

    prec = 1.0 / (sigma * sigma)
    a, b = (lo - mu) / sigma, (hi - mu) / sigma
    if np.all((a <= 0.0) & (b > 0.0)):  # every component's centre in the box: Optuna's central case
        log_mass = np.log1p(-ndtr(a) - ndtr(-b))
    else:
        log_mass = _truncnorm._log_gauss_mass(a, b)
    const = np.log(weights) - np.sum(np.log(sigma) + 0.5 * np.log(2.0 * np.pi) + log_mass, axis=1)
    quad = (X * X) @ prec.T
    quad -= 2.0 * X @ (mu * prec).T
    quad += np.sum(mu * mu * prec, axis=1)
    out = _log_sum_exp_rows(quad, const)
    out[np.any((X < lo) | (X > hi), axis=1)] = -np.inf
    return out


@njit(cache=True)
def _log_sum_exp_rows(quad: FloatArray, const: FloatArray) -> FloatArray:
    """``log sum_c exp(const_c - max(quad_ic, 0) / 2)`` for each row ``i`` of ``quad`` (n, C), in one
    compiled pass per row (the largest term factored out)."""
    n, C = quad.shape
    out = np.empty(n)
    for i in range(n):
        top = -np.inf
        for c in range(C):
            v = const[c] - 0.5 * max(quad[i, c], 0.0)
            quad[i, c] = v
            if v > top:
                top = v
        if top == -np.inf:
            out[i] = -np.inf
            continue
        acc = 0.0
        for c in range(C):
            acc += np.exp(quad[i, c] - top)
        out[i] = np.log(acc) + top
    return out


def sample_mixture(
    rng: np.random.RandomState,
    weights: FloatArray,
    mu: FloatArray,
    sigma: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    size: int,
) -> FloatArray:
    """``size`` draws from a mixture of products of truncated normals, shape (size, d): Optuna's
    ``_MixtureOfProductDistribution.sample`` for plain continuous coordinates (the same calls of
    ``rng``, the same values).

    Where every drawn component's centre lies strictly inside the box (Optuna's left case of ``ppf``
    with the central mass), the inverse CDF is taken directly,
    ``ndtri_exp(logaddexp(log Phi(a), log q + log Z))``; otherwise by Optuna's ``ppf``.

    Parameters
    ----------
    rng : numpy.random.RandomState
        The sampler's.
    weights : ndarray, shape (C,)
    mu, sigma : ndarray, shape (C, d)
    lo, hi : ndarray, shape (d,)
    size : int
    """
    from optuna.samplers._tpe import _truncnorm
    from scipy.special import log_ndtr, ndtr, ndtri_exp

    active = rng.choice(len(weights), p=weights, size=size)
    m, s = mu[active].T, sigma[active].T
    a = (lo[:, None] - m) / s
    b = (hi[:, None] - m) / s
    q = rng.uniform(low=0, high=1, size=a.shape)
    if np.all((a < 0.0) & (b > 0.0)):
        with np.errstate(divide="ignore"):
            x = ndtri_exp(np.logaddexp(log_ndtr(a), np.log(q) + np.log1p(-ndtr(a) - ndtr(-b))))
        zero = q == 0
        x[zero] = a[zero]
    else:
        x = _truncnorm.ppf(q, a, b)
    return (x * s + m).T


def estimator_arrays(mpe: Any) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(weights, mu, sigma, lo, hi)`` of an Optuna Parzen estimator over plain continuous
    coordinates, the arguments of :func:`mixture_log_pdf`."""
    from optuna.samplers._tpe.probability_distributions import _BatchedTruncNormDistributions

    mix = mpe._mixture_distribution
    if not all(type(d) is _BatchedTruncNormDistributions for d in mix.distributions):
        raise OptimizationError("TPE's batch sampler takes plain continuous coordinates only")
    mu = np.array([d.mu for d in mix.distributions]).T
    sigma = np.array([d.sigma for d in mix.distributions]).T
    lo = np.array([d.low for d in mix.distributions])
    hi = np.array([d.high for d in mix.distributions])
    return mix.weights, mu, sigma, lo, hi


_BATCH_SAMPLER: Any = None


def batch_sampler_class() -> Any:
    """:class:`optuna.samplers.TPESampler` with one fit per batch of asks (built on first use)."""
    global _BATCH_SAMPLER
    if _BATCH_SAMPLER is not None:
        return _BATCH_SAMPLER
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.samplers._tpe.parzen_estimator import EPS, _ParzenEstimator
    from optuna.samplers._tpe.probability_distributions import (
        _BatchedTruncNormDistributions,
        _MixtureOfProductDistribution,
    )
    from optuna.samplers._tpe.sampler import _split_trials, default_gamma
    from optuna.trial import TrialState

    class ArrayParzenEstimator(_ParzenEstimator):
        """Optuna's Parzen estimator over plain continuous coordinates, built from an array.

        The same mixture as ``_ParzenEstimator(observations, search_space, parameters)`` (a test
        compares them), its per-coordinate bandwidths computed for all coordinates at once; Optuna's
        ``sample`` and ``log_pdf`` work on it unchanged.

        Parameters
        ----------
        obs : ndarray, shape (n, d)
            The trials' coordinates, in ``search_space``'s order.
        search_space : dict of str to FloatDistribution
        parameters : optuna.samplers._tpe.parzen_estimator._ParzenEstimatorParameters
        """

        def __init__(self, obs: FloatArray, search_space: dict[str, Any], parameters: Any) -> None:
            if parameters.prior_weight < 0:
                raise ValueError(f"prior_weight must be non-negative, got {parameters.prior_weight}")
            self._search_space = search_space
            n = obs.shape[0]
            self.lo = np.array([d.low for d in search_space.values()], dtype=float)
            self.hi = np.array([d.high for d in search_space.values()], dtype=float)
            if n == 0:
                weights = np.array([1.0])
            else:
                weights = np.append(self._call_weights_func(parameters.weights, n), [parameters.prior_weight])
            weights /= weights.sum()
            lo, hi = self.lo, self.hi
            order = np.argsort(obs, axis=0)
            ends = np.empty((n + 2, obs.shape[1]))
            ends[0], ends[-1] = lo, hi
            ends[1:-1] = np.take_along_axis(obs, order, axis=0)
            gaps = np.maximum(ends[1:-1] - ends[:-2], ends[2:] - ends[1:-1])
            if not parameters.consider_endpoints and n + 2 >= 4:
                gaps[0] = ends[2] - ends[1]
                gaps[-1] = ends[-2] - ends[-3]
            sigmas = np.empty_like(gaps)
            np.put_along_axis(sigmas, order, gaps, axis=0)
            least = (hi - lo) / min(100.0, 1.0 + (n + 1)) if parameters.consider_magic_clip else EPS
            sigmas = np.clip(sigmas, least, hi - lo)
            self.mu = np.vstack((obs, 0.5 * (lo + hi)))
            self.sigma = np.vstack((sigmas, hi - lo))
            self.weights = weights
            self._mixture_distribution = _MixtureOfProductDistribution(
                weights=weights,
                distributions=[
                    _BatchedTruncNormDistributions(self.mu[:, j], self.sigma[:, j], d.low, d.high)
                    for j, d in enumerate(search_space.values())
                ],
            )

        def log_pdf_array(self, X: FloatArray) -> FloatArray:
            """:meth:`log_pdf` at the rows of ``X`` (shape (n, d)), by :func:`mixture_log_pdf`."""
            return mixture_log_pdf(self.weights, self.mu, self.sigma, self.lo, self.hi, X)

    class BatchTPESampler(optuna.samplers.TPESampler):
        """Optuna's TPE whose asks between two tells share one pair of Parzen estimators.

        Without the constant liar a running trial does not enter TPE's model, so every ask until the
        next tell fits the same estimators ``l(x)`` (the best trials) and ``g(x)`` (the rest) and draws
        ``n_ei_candidates`` from ``l``, keeping the one of largest ``log l - log g``. This sampler
        fits them once, draws ``batch * n_ei_candidates`` candidates in one call and keeps the best of
        each consecutive group of ``n_ei_candidates``: each design is distributed as one of
        ``TPESampler``'s asks (with ``batch = 1`` it is the same draw from the same seed, a test
        checks). The estimators are Optuna's (:class:`ArrayParzenEstimator`), their log densities
        computed by :func:`mixture_log_pdf`.

        :meth:`ask_batch` works on arrays of the finished trials (no Optuna trials or storage); the
        sampler also serves ``study.ask`` (Optuna's trials split by Optuna's ``_split_trials``), which
        the tests use to check the arrays' path against Optuna's.

        Parameters
        ----------
        batch : int
            Designs drawn per fit (the asks between two tells).
        **kwargs
            ``TPESampler``'s; ``constant_liar`` must be False.
        """

        #: The Parzen estimator it builds.
        estimator: ClassVar[type] = ArrayParzenEstimator

        def __init__(self, *, batch: int, **kwargs: Any) -> None:
            if kwargs.get("constant_liar", False):
                raise OptimizationError("a batch-sharing TPE sampler needs constant_liar=False")
            super().__init__(**kwargs)
            self._batch = int(batch)
            self._queue: list[dict[str, Any]] = []
            self._queue_key: Any = None

        def ask_batch(
            self, X: FloatArray, values: FloatArray, cv: FloatArray, distributions: dict[str, Any]
        ) -> FloatArray:
            """The next ``batch`` designs, as ``batch`` calls of ``study.ask(distributions)`` on a
            study of these finished trials would draw them (Optuna's random start below
            ``n_startup_trials`` trials, then TPE over the search space in name order, as Optuna
            infers it).

            Parameters
            ----------
            X : ndarray, shape (n, len(distributions))
                The finished trials' designs, columns in ``distributions``' order.
            values, cv : ndarray, shape (n,)
                Their objective values and constraint violations.
            distributions : dict of str to FloatDistribution

            Returns
            -------
            ndarray, shape (batch, len(distributions))
            """
            names = list(distributions)
            fixed = {n: d.low for n, d in distributions.items() if d.single()}
            if X.shape[0] < self._n_startup_trials:
                rand = self._random_sampler
                return np.array(
                    [
                        [
                            fixed[n] if n in fixed else rand.sample_independent(None, None, n, d)
                            for n, d in distributions.items()
                        ]
                        for _ in range(self._batch)
                    ],
                    dtype=float,
                ).reshape(self._batch, len(names))
            space = {n: distributions[n] for n in sorted(distributions) if n not in fixed}
            cols = [names.index(n) for n in space]
            if self._gamma is None:
                self._gamma = default_gamma
            below, above = split_arrays(values, cv, self._gamma(X.shape[0]))
            out = np.empty((self._batch, len(names)))
            for n, v in fixed.items():
                out[:, names.index(n)] = v
            out[:, cols] = self._draw(X[below][:, cols], X[above][:, cols], space)
            return out

        def _sample(self, study: Any, trial: Any, search_space: dict[str, Any]) -> dict[str, Any]:
            states = (TrialState.COMPLETE, TrialState.PRUNED)
            trials = study._get_trials(deepcopy=False, states=states, use_cache=True)
            key = (len(trials), tuple(search_space))
            if key != self._queue_key or not self._queue:
                if self._gamma is None:
                    self._gamma = default_gamma
                below, above = _split_trials(study, trials, self._gamma(len(trials)))
                obs = [self._get_internal_repr(part, search_space, study) for part in (below, above)]
                d = len(search_space)
                B, A = (np.array([o[n] for n in search_space], dtype=float).T.reshape(-1, d) for o in obs)
                drawn = self._draw(B, A, search_space)
                self._queue = [dict(zip(search_space, row.tolist(), strict=True)) for row in drawn]
                self._queue_key = key
            return self._queue.pop(0)

        def _draw(self, below: FloatArray, above: FloatArray, search_space: dict[str, Any]) -> FloatArray:
            """``batch`` designs, shape (batch, d), from the estimators of the ``below`` and ``above``
            trials' coordinates (shapes (n_b, d) and (n_a, d), in ``search_space``'s order)."""
            if any(
                not isinstance(d, FloatDistribution) or d.log or d.step is not None
                for d in search_space.values()
            ):
                raise OptimizationError("TPE's batch sampler takes plain continuous coordinates only")
            params = self._parzen_estimator_parameters
            mpe_below = self.estimator(below, search_space, params)
            mpe_above = self.estimator(above, search_space, params)
            m = self._n_ei_candidates
            lo, hi = mpe_below.lo, mpe_below.hi
            S = sample_mixture(
                self._rng.rng, mpe_below.weights, mpe_below.mu, mpe_below.sigma, lo, hi, self._batch * m
            )
            S = np.clip(S, lo, hi)
            acq = mpe_below.log_pdf_array(S) - mpe_above.log_pdf_array(S)
            best = np.argmax(acq.reshape(self._batch, m), axis=1) + m * np.arange(self._batch)
            return S[best]

    _BATCH_SAMPLER = BatchTPESampler
    return _BATCH_SAMPLER
