"""A lean CMA-ES state, bit-identical to ``cmaes.CMA`` 0.13.1 (with pycma's step-size rate), and pycma's
lin-quad map onto [0, 1].

Why hand-written: the ``"cmaes"`` baseline of :mod:`armtune.optim.baselines` spent most of its time in
the packages' per-generation Python overhead, not in their arithmetic. On the pressure vessel (d = 4,
``lambda = 8`` with IPOP doubling, 15,000 evaluations, about 1,800 generations a run) a cProfile of the
package engine gave per run ``cmaes.CMA.tell`` 0.24 s (sorting a list of tuples with a key, one assert
per solution, ``np.diag`` products), ``should_stop`` 0.17 s (``np.all``/``np.any`` wrappers, the
``eigh`` of the cached decomposition) and pycma's ``BoxConstraintsLinQuadTransformation.__call__``
0.08 s (bound arrays re-derived, five masks per call), against about 0.15 s for a whole SciPy DE run.
With this module a run takes 0.26 s instead of 0.44 s (median of 15 seeds, both engines and DE
interleaved in one process on the 2-core VM, DE 0.14 s; the package's step-size rule):
``benchmarks/bench_optim.py``'s ``cmaes_over_de`` went from 2.8-3.3 to 1.6-2.0 (four runs each, busy
VM), and is 1.70 with pycma's step-size rate (0.43 s against DE's 0.25 s a run, busy VM).

:class:`CMAState` keeps the package's parameters (its ``__init__`` formulas copied: weights with the
negative ones, ``c1``, ``cmu``, ``cc``, ``chi_n``, the stopping thresholds and the function-value
history) except, by default, the step-size learning rate ``c_sigma`` and damping ``d_sigma``, which
are pycma's (:func:`pycma_step_size`; the package's with ``step_size="cmaes"``), and does the same
floating-point operations in the same order where the rounding depends on it (``y_k[:mu].T * w[:mu]``
reduced along axis 1, ``np.linalg.norm``'s ``dot`` and correctly rounded square root, the C update's
order of terms, ``np.exp``, the ``einsum`` of the rank-mu update); what goes is bookkeeping: one
stable ``argsort`` of the values (the order of Python's stable ``list.sort`` by value) instead of
sorting ``(x, value)`` tuples, one bounds check per generation instead of one per solution, scalar
constants computed once, ``ndarray`` methods instead of the ``np.all``/``np.max`` wrappers, and
``B * v`` for the products ``B @ diag(v)`` (one non-zero product per element). Learning-rate
adaptation, bounds and resampling (all off in ``"cmaes"``) are not ported.

:func:`linquad_unit` is pycma's lin-quad transformation for the bounds [0, 1] with its constants
(margins 0.05) precomputed, the identity region short-cut and steps skipped where the range of the
values shows they change nothing: the same operations element by element.

The tests drive :class:`CMAState` and ``cmaes.CMA`` (its ``_c_sigma`` and ``_d_sigma`` set to ours)
with the same solutions (d = 2 to 30, several population sizes, ties, every stopping rule) and compare
the bytes of mean, sigma, C, the paths and the eigendecomposition every generation, compare
:func:`pycma_step_size` with ``cma.CMAEvolutionStrategy``'s own values, and :func:`linquad_unit`'s
bytes with pycma's.

References
----------
N. Hansen, "The CMA evolution strategy: a tutorial", arXiv:1604.00772 (the equation numbers below).
M. Nomura, M. Shibata, "cmaes: a simple yet practical Python library for CMA-ES", arXiv:2402.01373.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError

FloatArray = NDArray[np.float64]

_EPS = 1e-8  # cmaes' floor for negative eigenvalues and in the negative weights' norms
_MEAN_MAX = 1e32
_SIGMA_MAX = 1e32


#: The step-size rules of :class:`CMAState`: pycma's ``c_sigma`` and damping, or the ``cmaes`` package's.
STEP_SIZE_RULES = ("pycma", "cmaes")


def check_step_size(step_size: str) -> str:
    """``step_size`` if it names one of :data:`STEP_SIZE_RULES`, else an :class:`OptimizationError`."""
    if step_size not in STEP_SIZE_RULES:
        raise OptimizationError(
            f"CMA-ES step_size must be one of {', '.join(STEP_SIZE_RULES)}, got {step_size!r}"
        )
    return step_size


def pycma_step_size(n_dim: int, population_size: int) -> tuple[float, float]:
    """pycma 4.6.0's CSA learning rate ``cs`` and damping ``damps`` for dimension ``n`` and ``lambda``.

    ``cma/sigma_adaptation.py``, ``CMAAdaptSigmaCSA.compute_cs`` and ``compute_damps`` with the default
    options and module settings (``_CSA_cs_max = 1/2``, ``_CSA_dampfac_mueff = 2``,
    ``_CSA_dampfac_mueff_inner = 3``, ``_CSA_dampfac_mueff_attenuation_dimension = 9``,
    ``CSA_damp_mueff_exponent = 1/2``) and no mirrored samples (``lam_mirr = 0``; this engine draws
    none, pycma mirrors by default only for ``lambda < 6``)::

        cs    = min(1/2, (mueff + 2) / (n + mueff + 3))
        damps = 1 + 2 max(0, max(1, 3 (1 - 2^(-n/9))) sqrt((mueff - 1) / (n + 1)) - 1) + cs

    against the ``cmaes`` package's ``(mueff + 2) / (n + mueff + 5)`` and
    ``1 + 2 max(0, sqrt((mueff - 1) / (n + 1)) - 1) + c_sigma``: at d = 4, ``lambda = 8`` pycma's
    ``cs`` is 0.479 against 0.397. ``mueff`` is pycma's (``cma/recombination_weights.py``,
    ``RecombinationWeights``: Python sums over the normalised weights), the same number as the
    package's up to the last bits; the operations are pycma's, in its order, so both values are
    pycma's bit for bit (tested against ``cma.CMAEvolutionStrategy``'s ``adapt_sigma.cs`` and
    ``adapt_sigma.damps``).
    """
    raw = [math.log((population_size + 1) / 2.0) - math.log(i) for i in range(1, population_size + 1)]
    mu = sum(w > 0 for w in raw)
    positive = sum(raw[:mu])
    mueff = 1 / sum((w / positive) ** 2 for w in raw[:mu])
    cs = min(1 / 2, (mueff + 2) / (n_dim + (mueff + 3)))
    damp_in = max(1, 3 * (1 - 0.5 ** (n_dim / 9)))
    damps = 0.5 + 1 / 2 + 2 * max(0, damp_in * ((mueff - 1) / (n_dim + 1)) ** 0.5 - 1) + cs
    return cs, damps


class CMAState:
    """CMA-ES distribution and update of ``cmaes.CMA`` 0.13.1 (no bounds, no learning-rate adaptation).

    The engine's choice (``step_size="pycma"``, the default): the ``cmaes`` package's rules, with
    pycma's step-size learning rate and damping (:func:`pycma_step_size`), so that the search is
    pycma's where the two packages differ in the one parameter that moved the final values. With the
    package's own ``c_sigma`` and ``d_sigma`` the ``benchmarks/bench_cmaes.py`` comparison with pycma
    4.6.0 (Mann-Whitney U, 30 seeds per Table 1 cell) found the pressure vessel under the feasibility
    rules different (median 5885.58 against pycma's 5887.16, p = 1.3e-5, Holm-corrected over the eight
    cells 1.1e-4); with pycma's two all eight cells are indistinguishable (that cell: 5886.19 against
    5887.16, p = 0.022, the smallest of the eight, Holm-corrected 0.17). Everything else (weights,
    ``c1``, ``cmu``, ``cc``, ``h_sigma``'s threshold, the stopping rules) stays the package's: the two
    values replace ``_c_sigma`` and ``_d_sigma`` where the package reads them (the evolution path, the
    step-size update, ``h_sigma``'s normalisation), and the tests drive ``cmaes.CMA`` with those two
    attributes set to ours. ``step_size="cmaes"`` is the package as it is (``table1-v2``'s CMA-ES).

    Parameters
    ----------
    mean : ndarray, shape (d,)
        Initial mean (genotype units; copied).
    sigma : float
        Initial step size (genotype units).
    population_size : int, optional
        ``lambda`` (at least 2); default ``4 + floor(3 ln d)``.
    step_size : {"pycma", "cmaes"}
        Whose ``c_sigma`` and ``d_sigma``: pycma's (default) or the ``cmaes`` package's.

    Attributes
    ----------
    mean, sigma, C, p_sigma, pc
        The distribution ``N(mean, sigma^2 C)`` and the evolution paths, as ``cmaes.CMA``'s ``_mean``,
        ``_sigma``, ``_C``, ``_p_sigma`` and ``_pc``.
    generation : int
        Number of updates so far.
    """

    def __init__(
        self, mean: FloatArray, sigma: float, population_size: int | None = None, *, step_size: str = "pycma"
    ) -> None:
        if not sigma > 0:
            raise OptimizationError(f"CMA-ES sigma must be positive, got {sigma!r}")
        if not np.all(np.abs(mean) < _MEAN_MAX):
            raise OptimizationError(f"CMA-ES mean must be below {_MEAN_MAX} in absolute value")
        n_dim = len(mean)
        if n_dim < 1:
            raise OptimizationError("CMA-ES needs at least one dimension")
        if population_size is None:
            population_size = 4 + math.floor(3 * math.log(n_dim))
        if population_size < 2:  # lambda = 1 has no positive weight (mu = 0)
            raise OptimizationError(f"CMA-ES population must be at least 2, got {population_size!r}")
        check_step_size(step_size)
        mu = population_size // 2

        weights_prime = np.array(
            [math.log((population_size + 1) / 2) - math.log(i + 1) for i in range(population_size)]
        )
        mu_eff = (np.sum(weights_prime[:mu]) ** 2) / np.sum(weights_prime[:mu] ** 2)
        mu_eff_minus = (np.sum(weights_prime[mu:]) ** 2) / np.sum(weights_prime[mu:] ** 2)
        alpha_cov = 2
        c1 = alpha_cov / ((n_dim + 1.3) ** 2 + mu_eff)
        cmu = min(
            1 - c1 - 1e-8,
            alpha_cov * (mu_eff - 2 + 1 / mu_eff) / ((n_dim + 2) ** 2 + alpha_cov * mu_eff / 2),
        )
        with np.errstate(divide="ignore"):  # cmu = 0 for lambda < 4: inf, as in the package
            min_alpha = min(
                1 + c1 / cmu,
                1 + (2 * mu_eff_minus) / (mu_eff + 2),
                (1 - c1 - cmu) / (n_dim * cmu),
            )
        positive_sum = np.sum(weights_prime[weights_prime > 0])
        negative_sum = np.sum(np.abs(weights_prime[weights_prime < 0]))
        weights = np.where(
            weights_prime >= 0,
            1 / positive_sum * weights_prime,
            min_alpha / negative_sum * weights_prime,
        )
        if step_size == "pycma":
            c_sigma, d_sigma = pycma_step_size(n_dim, population_size)
        else:
            c_sigma = (mu_eff + 2) / (n_dim + mu_eff + 5)
            d_sigma = 1 + 2 * max(0, math.sqrt((mu_eff - 1) / (n_dim + 1)) - 1) + c_sigma
        cc = (4 + mu_eff / n_dim) / (n_dim + 4 + 2 * mu_eff / n_dim)

        self.dim = n_dim
        self.step_size = step_size
        self.popsize = population_size
        self.mu = mu
        self.mu_eff = mu_eff
        self.c1, self.cmu, self.c_sigma, self.d_sigma, self.cc = c1, cmu, c_sigma, d_sigma, cc
        self.chi_n = math.sqrt(n_dim) * (1.0 - (1.0 / (4.0 * n_dim)) + 1.0 / (21.0 * (n_dim**2)))
        self.weights = weights
        self._w_mu = weights[:mu]
        self._neg = weights < 0  # the package's ``np.where(weights >= 0, 1, ...)``
        self._sum_w = np.sum(weights)
        self._ps_decay = 1 - c_sigma
        self._ps_gain = math.sqrt(c_sigma * (2 - c_sigma) * mu_eff)
        self._sigma_rate = c_sigma / d_sigma
        self._pc_decay = 1 - cc
        self._pc_gain = math.sqrt(cc * (2 - cc) * mu_eff)
        self._h_right = (1.4 + 2 / (n_dim + 1)) * self.chi_n
        # (eq. 47)'s factor of C, for h_sigma = 1 and h_sigma = 0 (delta_h_sigma = (1 - h) cc (2 - cc))
        self._c_decay = {h: 1 + c1 * ((1 - h) * cc * (2 - cc)) - c1 - cmu * self._sum_w for h in (1.0, 0.0)}

        self.p_sigma = np.zeros(n_dim)
        self.pc = np.zeros(n_dim)
        self.mean = mean.copy()
        self.C = np.eye(n_dim)
        self.sigma = sigma
        self._B: FloatArray | None = None
        self._D: FloatArray | None = None
        self.generation = 0

        self.tolx = 1e-12 * sigma
        self.tolxup = 1e4
        self.tolfun = 1e-12
        self.tolconditioncov = 1e14
        self.funhist_term = 10 + math.ceil(30 * n_dim / population_size)
        self.funhist_values = np.zeros(self.funhist_term * 2)

    def eigen(self) -> tuple[FloatArray, FloatArray]:
        """``(B, D)`` with ``C = B diag(D^2) B^T``, cached until the next :meth:`tell`.

        As ``cmaes.CMA._eigen_decomposition``: C is symmetrised, decomposed by ``eigh``, negative
        eigenvalues are raised to 1e-8 and C is rebuilt from the decomposition.
        """
        if self._B is not None and self._D is not None:
            return self._B, self._D
        C = (self.C + self.C.T) / 2
        D2, B = np.linalg.eigh(C)
        D = np.sqrt(np.where(D2 < 0, _EPS, D2) if D2.min() < 0 else D2)
        self.C = np.dot(B * D**2, B.T)
        self._B, self._D = B, D
        return B, D

    def tell(self, Y: FloatArray, values: FloatArray) -> None:
        """Update the distribution from one generation: genotypes ``Y`` (lambda, d) and their values.

        Smaller values are better; ties keep the order of ``Y`` (stable sort, as the package's).
        """
        if Y.shape != (self.popsize, self.dim) or values.shape != (self.popsize,):
            raise OptimizationError(
                f"CMA-ES tell needs ({self.popsize}, {self.dim}) genotypes and {self.popsize} values, got "
                f"{Y.shape} and {values.shape}"
            )
        if not np.abs(Y).max() < _MEAN_MAX:
            raise OptimizationError(f"CMA-ES genotypes must be below {_MEAN_MAX} in absolute value")
        self.generation += 1
        idx = np.argsort(values, kind="stable")
        i = 2 * (self.generation % self.funhist_term)
        self.funhist_values[i] = values[idx[0]]
        self.funhist_values[i + 1] = values[idx[-1]]

        B, D = self.eigen()
        self._B, self._D = None, None

        y_k = (Y[idx] - self.mean) / self.sigma
        y_w = np.add.reduce(y_k[: self.mu].T * self._w_mu, axis=1)  # np.sum's reduction (eq. 41)
        self.mean += self.sigma * y_w

        C_2 = np.dot(B * (1 / D), B.T)  # C^(-1/2)
        self.p_sigma = self._ps_decay * self.p_sigma + self._ps_gain * C_2.dot(y_w)
        norm_p_sigma = math.sqrt(self.p_sigma.dot(self.p_sigma))  # np.linalg.norm's, correctly rounded
        self.sigma *= np.exp(self._sigma_rate * (norm_p_sigma / self.chi_n - 1))
        self.sigma = min(self.sigma, _SIGMA_MAX)

        h_left = norm_p_sigma / math.sqrt(1 - self._ps_decay ** (2 * (self.generation + 1)))
        h_sigma = 1.0 if h_left < self._h_right else 0.0
        self.pc = self._pc_decay * self.pc + h_sigma * self._pc_gain * y_w  # (eq. 45)

        Cy = C_2.dot(y_k.T)
        w_io = self.weights * np.where(
            self._neg, self.dim / (np.sqrt(np.add.reduce(Cy * Cy, axis=0)) ** 2 + _EPS), 1
        )  # (eq. 46)
        rank_one = np.outer(self.pc, self.pc)
        rank_mu = np.add.reduce(w_io.reshape(-1, 1, 1) * np.einsum("...i,...j->...ij", y_k, y_k), axis=0)
        self.C = self._c_decay[h_sigma] * self.C + self.c1 * rank_one + self.cmu * rank_mu  # (eq. 47)

    def should_stop(self) -> bool:
        """``cmaes.CMA.should_stop``: TolFun, TolX, TolXUp, NoEffectCoord, NoEffectAxis, ConditionCov."""
        B, D = self.eigen()
        dC = np.diagonal(self.C)
        sigma = self.sigma
        if self.generation > self.funhist_term:
            h = self.funhist_values
            if h.max() - h.min() < self.tolfun:
                return True
        if (sigma * dC < self.tolx).all() and (sigma * self.pc < self.tolx).all():
            return True
        d_max = D.max()
        if sigma * d_max > self.tolxup:
            return True
        mean = self.mean
        if (mean == mean + (0.2 * sigma * np.sqrt(dC))).any():
            return True
        i = self.generation % self.dim
        if (mean == mean + (0.1 * sigma * D[i] * B[:, i])).all():
            return True
        return bool(d_max / D.min() > self.tolconditioncov)


_LB, _UB = 0.0, 1.0
_AL = min([(_UB - _LB) / 2, max((1, abs(_LB))) / 20])  # pycma's margin_width2: 0.05
_AU = min([(_UB - _LB) / 2, max((1, abs(_UB))) / 20])
_FAR_LO = _LB - 2 * _AL - (_UB - _LB) / 2.0  # beyond these, shift by whole periods
_FAR_HI = _UB + 2 * _AU + (_UB - _LB) / 2.0
_PERIOD = 2 * (_UB - _LB + _AL + _AU)
_OUT_LO = _LB - _AL  # beyond these, mirror
_OUT_HI = _UB + _AU
_LIN_LO = _LB + _AL  # the identity on [0.05, 0.95]
_LIN_HI = _UB - _AU


def _range(y: FloatArray) -> tuple[float, float]:
    """``(min, max)`` of ``y``; ``(-inf, inf)`` where it holds a NaN (so that no step is skipped)."""
    lo, hi = y.min(), y.max()
    return (lo, hi) if lo <= hi else (-math.inf, math.inf)


def linquad_genotype(U: FloatArray) -> FloatArray:
    """A genotype in [-0.05, 1.05] that :func:`linquad_unit` maps onto each point ``U`` of [0, 1]."""
    u = np.asarray(U, dtype=float)
    y = u.copy()
    low, high = u < _LIN_LO, u > _LIN_HI
    y[low] = _LB - _AL + 2.0 * np.sqrt(_AL * (u[low] - _LB))
    y[high] = _UB + _AU - 2.0 * np.sqrt(_AU * (_UB - u[high]))
    return y


def linquad_unit(Y: FloatArray) -> FloatArray:
    """pycma's ``BoxConstraintsLinQuadTransformation([[0, 1]])`` of genotypes ``Y`` (any shape), bitwise.

    Identity on [0.05, 0.95], quadratic to the bounds 0 and 1 (reached at -0.05 and 1.05), mirrored
    beyond and periodic with period 2.2; returns a new array (``Y`` is not changed).
    """
    y = np.array(Y, dtype=float)
    lo, hi = _range(y)
    if lo >= _LIN_LO and hi <= _LIN_HI:
        return y
    if lo < _FAR_LO or hi > _FAR_HI:
        idx = (y < _FAR_LO) | (y > _FAR_HI)
        z = y[idx]
        y[idx] = z - _PERIOD * ((z - _FAR_LO) // _PERIOD)
        lo, hi = _range(y)
        if lo < _FAR_LO or hi > _FAR_HI:  # the shift of a huge value lost its precision
            lo, hi = -math.inf, math.inf
    # the mirrors map (1.05, 1.6] onto [0.5, 1.05) and [-0.6, -0.05) onto (-0.05, 0.5], so lo and hi
    # still tell which of the later steps can apply
    if hi > _OUT_HI:
        idx = y > _OUT_HI
        z = y[idx]
        y[idx] = z - 2 * (z - _UB - _AU)
    if lo < _OUT_LO:
        idx = y < _OUT_LO
        z = y[idx]
        y[idx] = z + 2 * (_LB - _AL - z)
    if lo < _LIN_LO:
        idx = y < _LIN_LO
        y[idx] = _LB + (y[idx] - (_LB - _AL)) ** 2 / 4 / _AL
    if hi > _LIN_HI:
        idx = y > _LIN_HI
        y[idx] = _UB - (y[idx] - (_UB + _AU)) ** 2 / 4 / _AU
    return y
