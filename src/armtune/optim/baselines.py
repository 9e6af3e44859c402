"""Strong baselines under the same budget and constraint handling: SciPy's DE and CMA-ES (``cma``).

Both go through the same :class:`~armtune.optim.base.Evaluator`, so evaluations are counted, the best
design is chosen and the histories are recorded exactly as for the other algorithms.

* :class:`ScipyDE` runs :func:`scipy.optimize.differential_evolution` (``best1bin``, vectorised,
  ``updating="deferred"``, no polishing, ``tol = atol = 0`` so it spends the whole budget). Under the
  feasibility rules the constraints are passed to SciPy natively, whose selection is Lampinen's
  feasibility rule (a feasible trial beats an infeasible one; infeasible ones by componentwise
  violation); every trial is evaluated once, through the evaluator. Under a penalty the penalised value
  is the energy.
* :class:`CMAES` (``"cmaes"``) is the CMA-ES of the ``cmaes`` package (the light implementation that
  Optuna uses) with IPOP restarts, sampled in one batch per generation. The search is pycma's: the
  distribution lives in an unbounded genotype space and every sample is mapped into the unit cube by
  pycma's lin-quad boundary transformation (identity on [0.05, 0.95]), then scaled to the box; the
  genotypes are told. ``cmaes``' per-point ``ask`` (one ``B diag(D) z`` and a resampling loop per
  sample) is replaced by one ``(lambda, d)`` draw from the run's generator and one matrix product,
  ``m + sigma Z (B D)^T``, the same formula over the same eigendecomposition. The update (``tell``),
  the stopping rules (``should_stop``) and the transformation are our ports in
  :mod:`armtune.optim.cma`, bitwise equal to ``cmaes`` 0.13.1's and pycma's (tested generation by
  generation against both packages): the packages' Python overhead per generation (sorting tuples,
  per-solution asserts, ``np.all`` wrappers, pycma re-deriving its bounds) was most of a run's cost.
  The one-BLAS-thread limit is entered once per run instead of around every ask and tell
  (``benchmarks/bench_optim.py`` and ``benchmarks/bench_cmaes.py`` measure a run against SciPy's DE
  and the pycma engine).
  Its step-size learning rate ``c_sigma`` and damping ``d_sigma`` are pycma's (``step_size="pycma"``,
  the default from ``table1-v3`` on; :func:`~armtune.optim.cma.pycma_step_size`), everything else is
  the ``cmaes`` package's. With the package's own two (``step_size="cmaes"``, ``table1-v2``'s engine)
  seven of the eight Table 1 cells were indistinguishable from the pycma engine over 30 seeds
  (Mann-Whitney U, ``benchmarks/bench_cmaes.py``, pycma 4.6.0), but on the pressure vessel under the
  feasibility rules this engine ended lower (median 5885.58 against 5887.16, p = 1.3e-5,
  Holm-corrected 1.1e-4): pycma's larger ``c_sigma`` (0.479 against 0.397 at d = 4, lambda = 8)
  converges more slowly there, and its ``tolupsigma`` restarts it after about 1,400 generations. With
  pycma's two all eight cells are indistinguishable (that cell 5886.19 against 5887.16, p = 0.022,
  the smallest of the eight; Holm-corrected 0.17).
* :class:`PyCMAES` (``"cmaes-pycma"``) drives ``cma.CMAEvolutionStrategy`` by ask/tell in the unit cube
  (bounds by ``cma``'s own ``BoundTransform``), with IPOP restarts (population doubled after each of
  ``cma``'s own stops) until the budget is spent: the engine of ``table1-v1``. Its cost is pycma's
  per-generation bookkeeping and the per-solution boundary transformation (about 1 ms a generation
  at d = 4, five to ten times SciPy DE's cost per run).

Both only rank, so each generation is told a value that orders it by the run's constraint handling
(feasible by objective, then the rest by key order). The normal draws come from the run's generator,
never from NumPy's global state.

References
----------
R. Storn, K. Price, "Differential evolution", J. Global Optim. 11 (1997) 341-359.
J. Lampinen, "A constraint handling approach for the differential evolution algorithm", CEC 2002.
N. Hansen, "The CMA evolution strategy: a tutorial", arXiv:1604.00772.
A. Auger, N. Hansen, "A restart CMA evolution strategy with increasing population size", CEC 2005.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError, PopulationSizeError
from armtune.optim.base import Algorithm, RunContext, check_first_batch, clip
from armtune.optim.cma import CMAState, check_step_size, linquad_genotype, linquad_unit
from armtune.optim.init import random_population
from armtune.optim.problem import FeasibilityRules, Problem, order
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]


class _Stop(Exception):
    """Internal: the budget is spent inside SciPy's loop."""


class ScipyDE(Algorithm):
    """SciPy's differential evolution under the run's budget and constraint handling.

    Parameters
    ----------
    pop_size : int, optional
        Population size; default SciPy's ``15 d`` (``popsize=15``, Latin hypercube start). Given
        explicitly, the start is uniform random from the run's generator.
    strategy : str
        SciPy strategy, ``"best1bin"``.
    mutation : float or (float, float)
        Differential weight (dithered range by default).
    recombination : float
        Crossover probability.

    Notes
    -----
    Evaluations: ``S`` at initialisation and ``S`` per generation (``S`` the population size); every
    trial counts, also one that repeats an earlier design. SciPy stops by itself when the population has
    collapsed (zero spread of energies, ``stop_reason="converged"``).
    """

    name: ClassVar[str] = "de"

    def __init__(
        self,
        pop_size: int | None = None,
        *,
        strategy: str = "best1bin",
        mutation: float | tuple[float, float] = (0.5, 1.0),
        recombination: float = 0.7,
    ) -> None:
        if pop_size is not None:
            if isinstance(pop_size, bool) or int(pop_size) != pop_size or pop_size < 5:
                raise PopulationSizeError(f"DE needs a population of at least 5, got {pop_size!r}")
            pop_size = int(pop_size)
        self.pop_size = pop_size  # type: ignore[assignment]
        self.strategy = strategy
        self.mutation = list(mutation) if isinstance(mutation, (tuple, list)) else float(mutation)
        self.recombination = float(recombination)
        self._S = pop_size

    def prepare(self, problem: Problem) -> None:
        self._S = self.pop_size if self.pop_size is not None else 15 * problem.dim

    def evals_init(self) -> int:
        return int(self._S or 0)

    def evals_per_iter(self) -> int:
        return int(self._S or 0)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        raise OptimizationError("ScipyDE runs SciPy's own loop; call minimize(), not setup/ask/tell")

    def ask(self) -> FloatArray:
        raise OptimizationError("ScipyDE runs SciPy's own loop; call minimize(), not setup/ask/tell")

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        raise OptimizationError("ScipyDE runs SciPy's own loop; call minimize(), not setup/ask/tell")

    def run(self, run: RunContext) -> tuple[int, str]:
        from scipy.optimize import NonlinearConstraint, differential_evolution

        problem, evaluator, termination, rng = run.problem, run.evaluator, run.termination, run.rng
        T = run.horizon(self)
        S = int(self._S)  # type: ignore[arg-type]
        maxiter = T if T is not None else 10**9
        native = isinstance(evaluator.handling, FeasibilityRules) and problem.n_constraints > 0
        tol = evaluator.handling.tol if native else 0.0  # type: ignore[attr-defined]
        cache: dict[bytes, tuple[float, FloatArray]] = {}
        state: dict[str, Any] = {"iters": 0, "reason": "converged"}
        inv_scale = 1.0 / problem.constraint_scale

        def evaluate(Xt: FloatArray, count_all: bool) -> FloatArray:
            """Keys ``fk`` (and cache the scaled constraints) of the columns of ``Xt``."""
            X = np.ascontiguousarray(Xt.T)
            keys = [x.tobytes() for x in X]
            new = list(range(X.shape[0])) if count_all else [i for i, k in enumerate(keys) if k not in cache]
            if new:
                if termination.max_evals is not None and evaluator.n_evals + len(new) > termination.max_evals:
                    raise _Stop
                n_before = evaluator.n_evals
                _, fk = evaluator(X[new])
                if native:
                    Gs = evaluator.last_G * inv_scale
                    Gs[~np.isfinite(Gs)] = np.inf
                    Gs[~np.isfinite(fk)] = np.inf
                else:
                    Gs = np.zeros((len(new), 0))
                for j, i in enumerate(new):
                    cache[keys[i]] = (float(fk[j]), Gs[j])
                if n_before < S <= evaluator.n_evals:
                    evaluator.record_iteration(0)
            return X, keys

        def energies(Xt: FloatArray) -> FloatArray:
            _, keys = evaluate(Xt, count_all=not native)
            return np.array([cache[k][0] for k in keys])

        def constraint_values(Xt: FloatArray) -> FloatArray:
            single = Xt.ndim == 1
            if single and evaluator.n_evals == 0:
                return np.zeros(problem.n_constraints)  # SciPy's shape probe at set-up, not a search step
            Xt = Xt[:, None] if single else Xt
            _, keys = evaluate(Xt, count_all=not single)
            G = np.array([cache[k][1] for k in keys]).T
            return G[:, 0] if single else G

        def on_generation(intermediate_result: Any) -> bool:
            state["iters"] += 1
            reason = run.completed(state["iters"], self.name) or run.reached()
            if reason is not None:
                state["reason"] = reason
                return True
            return False

        kwargs: dict[str, Any] = {}
        if native:
            m = problem.n_constraints
            kwargs["constraints"] = (NonlinearConstraint(constraint_values, -np.inf, np.full(m, tol)),)
        if self.pop_size is None:
            kwargs["init"] = "latinhypercube"
            kwargs["popsize"] = 15
            if self.initial is not None:
                if self.initial.shape[0] != 1:
                    raise OptimizationError(
                        f"de: {self.initial.shape[0]} initial designs, but SciPy's Latin hypercube start "
                        "takes one (x0); give pop_size to start from several"
                    )
                kwargs["x0"] = self.initial[0]
        else:
            kwargs["init"] = random_population(S, problem.lower, problem.upper, rng)
            if self.initial is not None:
                check_first_batch(self, kwargs["init"])
                kwargs["init"][: self.initial.shape[0]] = self.initial
        span = problem.upper - problem.lower
        bounds = list(zip(problem.lower, problem.upper + np.where(span == 0, 1e-12, 0.0), strict=True))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                differential_evolution(
                    energies,
                    bounds,
                    strategy=self.strategy,
                    maxiter=maxiter,
                    tol=0.0,
                    atol=0.0,
                    mutation=tuple(self.mutation) if isinstance(self.mutation, list) else self.mutation,
                    recombination=self.recombination,
                    rng=rng,
                    callback=on_generation,
                    polish=False,
                    updating="deferred",
                    vectorized=True,
                    **kwargs,
                )
            if state["reason"] == "converged" and state["iters"] >= maxiter:
                by_iters = termination.max_iters is not None and maxiter == termination.max_iters
                state["reason"] = "max_iters" if by_iters else "max_evals"
        except _Stop:
            state["reason"] = "max_evals"
        return int(state["iters"]), str(state["reason"])


class PyCMAES(Algorithm):
    """CMA-ES (``cma`` package, "pycma") with IPOP restarts, in the unit cube (``"cmaes-pycma"``).

    Parameters
    ----------
    pop_size : int, optional
        Initial population ``lambda``; default ``cma``'s ``4 + floor(3 ln d)``.
    sigma0 : float
        Initial step size in units of the box width.
    restarts : bool
        Restart (from a uniform random mean, population times ``incpopsize``) when ``cma`` stops.
    incpopsize : int
        Population factor per restart.

    Notes
    -----
    Evaluations: ``lambda`` per generation, none before the first. Each restart draws its start from
    the run's generator; ``cma``'s sampler draws from it too. ``cma``'s eigendecompositions run with
    one BLAS thread (threadpoolctl): OpenBLAS's threading makes a small ``eigh`` much slower than one
    thread does.
    """

    name: ClassVar[str] = "cmaes-pycma"

    def __init__(
        self, pop_size: int | None = None, *, sigma0: float = 0.3, restarts: bool = True, incpopsize: int = 2
    ) -> None:
        if pop_size is not None:
            if isinstance(pop_size, bool) or int(pop_size) != pop_size or pop_size < 2:
                raise PopulationSizeError(f"CMA-ES needs a population of at least 2, got {pop_size!r}")
            pop_size = int(pop_size)
        if not (np.isfinite(sigma0) and sigma0 > 0):
            raise OptimizationError(f"CMA-ES sigma0 must be positive, got {sigma0!r}")
        self.pop_size = pop_size  # type: ignore[assignment]
        self.sigma0 = float(sigma0)
        self.restarts = bool(restarts)
        self.incpopsize = int(incpopsize)
        self._lam = pop_size

    def prepare(self, problem: Problem) -> None:
        self._lam0 = self.pop_size if self.pop_size is not None else 4 + int(3 * math.log(problem.dim))
        self._lam = self._lam0

    def evals_init(self) -> int:
        return 0

    def evals_per_iter(self) -> int:
        return int(self._lam or 0)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        from threadpoolctl import ThreadpoolController

        self._rng = rng
        self._problem = problem
        self._es: Any = None
        self.n_restarts = -1
        self._blas = ThreadpoolController()

    def _start(self) -> None:
        import cma

        self.n_restarts += 1
        if self.n_restarts:
            self._lam = self._lam * self.incpopsize
        rng = self._rng
        d = self._problem.dim
        opts = {
            "bounds": [0.0, 1.0],
            "popsize": self._lam,
            "verbose": -9,
            "seed": np.nan,
            "randn": lambda *shape: rng.standard_normal(shape),
            "CMA_stds": None,
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._es = cma.CMAEvolutionStrategy(rng.random(d), self.sigma0, opts)

    def ask(self) -> FloatArray:
        if self._es is None or (self.restarts and self._es.stop()):
            self._start()
            if self.n_restarts == 0 and self.initial is not None:
                lo, span = self._problem.lower, self._problem.upper - self._problem.lower
                unit = (self.initial - lo) / np.where(span > 0, span, 1.0)
                geno = [self._es.boundary_handler.inverse(u) for u in unit]
                self._es.inject(geno, force=True)
        with warnings.catch_warnings(), self._blas.limit(limits=1, user_api="blas"):
            warnings.simplefilter("ignore")
            U = np.asarray(self._es.ask(), dtype=float)
        self._U = U
        lo, hi = self._problem.lower, self._problem.upper
        return clip(lo + U * (hi - lo), lo, hi)

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        with warnings.catch_warnings(), self._blas.limit(limits=1, user_api="blas"):
            warnings.simplefilter("ignore")
            self._es.tell(list(self._U), rank_values(cv, fk).tolist())
        return True

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first generation as pycma returns it: the seeds injected (``inject(..., force=True)``)
        at the start are its first members."""
        return X


class CMAES(PyCMAES):
    """CMA-ES (``cmaes`` 0.13.1's rules, pycma's step-size rate) with IPOP restarts and pycma's boundary
    map (``"cmaes"``).

    Parameters
    ----------
    pop_size : int, optional
        Initial population ``lambda``; default ``4 + floor(3 ln d)`` (as both packages).
    sigma0 : float
        Initial step size in units of the box width.
    restarts : bool
        Restart (from a uniform random mean, population times ``incpopsize``) when ``cmaes``' rules stop.
    incpopsize : int
        Population factor per restart.
    step_size : {"pycma", "cmaes"}
        The step-size learning rate ``c_sigma`` and damping ``d_sigma``: pycma's (default, from
        ``table1-v3`` on) or the ``cmaes`` package's (``table1-v2``'s CMA-ES); see
        :class:`~armtune.optim.cma.CMAState`.

    Notes
    -----
    Evaluations: ``lambda`` per generation, none before the first. Per generation the run's generator
    gives one ``(lambda, d)`` standard normal draw ``Z``; the genotypes are ``Y = m + sigma Z (B D)^T``
    with ``C = B D^2 B^T`` from the state's eigendecomposition (the formula of ``cmaes.CMA.ask``), and
    the designs are ``lb + T(Y) (ub - lb)`` with ``T`` pycma's lin-quad map onto [0, 1]
    (:func:`~armtune.optim.cma.linquad_unit`). The genotypes and the ranking values go to
    :meth:`CMAState.tell <armtune.optim.cma.CMAState.tell>`; a restart follows its ``should_stop``
    (``cmaes``' TolFun, TolX, NoEffectAxis, NoEffectCoord, ConditionCov and TolXUp), both bitwise the
    ``cmaes`` package's (with ``step_size="pycma"``: the package with its ``_c_sigma`` and ``_d_sigma``
    set to pycma's). Each restart draws its mean from the run's generator.

    The whole run, the evaluations included, runs with one BLAS thread (``blas_threads``: threadpoolctl,
    entered once by :func:`~armtune.optim.base.minimize`, left when the run ends): without it BLAS
    threads contend with the evaluator's, and entering the limit around every ask and tell (two a
    generation) costs a noticeable share of a run. The objective's own BLAS calls run under the limit
    too; the numbers are the same (Table 1 and ``armtune tune`` outputs compared).
    """

    name: ClassVar[str] = "cmaes"
    blas_threads: ClassVar[int | None] = 1

    def __init__(
        self,
        pop_size: int | None = None,
        *,
        sigma0: float = 0.3,
        restarts: bool = True,
        incpopsize: int = 2,
        step_size: str = "pycma",
    ) -> None:
        super().__init__(pop_size, sigma0=sigma0, restarts=restarts, incpopsize=incpopsize)
        self.step_size = check_step_size(step_size)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._rng = rng
        self._problem = problem
        self._es: Any = None
        self.n_restarts = -1
        self._span = problem.upper - problem.lower

    def _start(self) -> None:
        self.n_restarts += 1
        if self.n_restarts:
            self._lam = self._lam * self.incpopsize
        d = self._problem.dim
        self._es = CMAState(self._rng.random(d), self.sigma0, self._lam, step_size=self.step_size)

    def sample(self) -> FloatArray:
        """Genotypes of the next generation, ``(lambda, d)``: ``m + sigma Z (B D)^T``, ``Z`` from the run."""
        es = self._es
        B, D = es.eigen()
        Z = self._rng.standard_normal((self._lam, self._problem.dim))
        return es.mean + es.sigma * (Z @ (B * D).T)

    def to_unit(self, Y: FloatArray) -> FloatArray:
        """pycma's lin-quad boundary transformation of genotypes ``Y`` ``(n, d)`` into ``[0, 1]^d``."""
        return linquad_unit(Y)

    def ask(self) -> FloatArray:
        if self._es is None or (self.restarts and self._es.should_stop()):
            self._start()
        Y = self.sample()
        self._U = Y
        lo, hi = self._problem.lower, self._problem.upper
        return clip(lo + self.to_unit(Y) * self._span, lo, hi)

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        self._es.tell(self._U, rank_values(cv, fk))
        return True

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first generation with the seeds as its first members: their genotypes (the inverse of
        the lin-quad boundary map) replace the sampled ones, as pycma's forced injection does."""
        assert self.initial is not None
        k = self.initial.shape[0]
        lo = self._problem.lower
        unit = (self.initial - lo) / np.where(self._span > 0, self._span, 1.0)
        self._U[:k] = linquad_genotype(unit)
        X[:k] = self.initial
        return X


def rank_values(cv: FloatArray, fk: FloatArray) -> FloatArray:
    """Finite values that order a generation like its keys: feasible finite ``fk``, then the rest.

    Designs with ``cv = 0`` and finite ``fk`` keep ``fk``; every other design gets
    ``max(those) + 1 + its rank`` among the others (key order), so the order is Deb's (or the penalty's).
    """
    good = (cv == 0.0) & np.isfinite(fk)
    if good.all():
        return fk.copy()
    out = fk.copy()
    base = float(fk[good].max()) if good.any() else 0.0
    bad = np.flatnonzero(~good)
    ranks = np.empty(bad.size)
    ranks[order(cv[bad], fk[bad])] = np.arange(bad.size)
    out[bad] = base + 1.0 + ranks
    return out
