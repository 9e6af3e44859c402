"""The ask/tell loop, the algorithm base class, the registry and :func:`minimize`.

An algorithm proposes batches of designs (:meth:`Algorithm.ask`), receives their comparison keys
(:meth:`Algorithm.tell`, see :mod:`armtune.optim.problem`) and says when an iteration is complete. The
:class:`Evaluator` between them evaluates each batch in one vectorised call, counts evaluations and
non-finite values, and keeps the best design and the best-so-far histories, so every algorithm is
measured the same way and stopped at the same evaluation count. Update rules live in pure functions of
arrays and random draws in each algorithm module; the classes only orchestrate.
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import inspect
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError, PopulationSizeError
from armtune.optim.problem import (
    FEASIBILITY_TOL,
    ConstraintHandling,
    DeathPenalty,
    FeasibilityRules,
    Problem,
    StaticPenalty,
    assess,
    better,
    get_handling,
)
from armtune.optim.result import History, Result
from armtune.optim.termination import Horizon, Termination

FloatArray = NDArray[np.float64]
_F8 = np.dtype(np.float64)  # native float64 arrays carry this very object (an identity test is cheap)


@dataclass(frozen=True)
class IterationInfo:
    """What a per-iteration callback sees.

    Attributes
    ----------
    iteration : int
        Completed iterations (0 right after initialisation).
    n_evals : int
        Evaluations so far.
    fitness, f, violation : float
        Best-so-far handled fitness, its true objective and largest scaled violation (problem's sense).
    feasible : bool
        Whether the best-so-far design is feasible.
    elapsed : float
        Seconds since the start of the run.
    algorithm : str
        Algorithm name.
    """

    iteration: int
    n_evals: int
    fitness: float
    f: float
    violation: float
    feasible: bool
    elapsed: float
    algorithm: str


#: A callback gets an :class:`IterationInfo` after every iteration; returning True stops the run.
Callback = Callable[[IterationInfo], "bool | None"]


class Evaluator:
    """Counts evaluations and keeps the best design and its histories.

    Parameters
    ----------
    problem : Problem
        The problem whose batches are evaluated.
    handling : ConstraintHandling
        Turns objective and constraint values into the comparison keys ``(cv, fk)``.
    """

    def __init__(self, problem: Problem, handling: ConstraintHandling) -> None:
        self.problem = problem
        self.handling = handling
        self.n_evals = 0
        self.n_nonfinite = 0
        self.best_cv = math.inf
        self.best_fk = math.inf
        self.best_x: FloatArray | None = None
        self.best_f = math.nan
        self.best_violation = math.inf
        self.best_g = np.full(problem.n_constraints, np.nan)
        self._imp: list[tuple[int, float, float, float]] = []
        self._iter: list[tuple[int, int, float, float, float]] = []
        # every built-in strategy gives (0, sign * f) for finite values of an unconstrained problem
        self._fast = problem.n_constraints == 0 and type(handling) in (
            FeasibilityRules,
            StaticPenalty,
            DeathPenalty,
        )
        self._zeros: dict[int, FloatArray] = {}

    def _objective(self, X: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        problem = self.problem
        Xr = problem.repair(X) if problem._needs_repair else X
        f, G = problem._evaluate(Xr)
        n = Xr.shape[0]
        m = problem.n_constraints
        if (
            isinstance(f, np.ndarray)
            and f.shape == (n,)
            and f.dtype is _F8
            and isinstance(G, np.ndarray)
            and G.shape == (n, m)
        ):
            return Xr, f, G
        if not (isinstance(f, np.ndarray) and f.shape == (n,) and f.dtype == np.float64):
            f = np.asarray(f, dtype=float).reshape(-1)
        if not (isinstance(G, np.ndarray) and G.shape == (n, m)):
            G = np.asarray(G, dtype=float).reshape(n, -1) if np.size(G) else np.zeros((n, 0))
        if f.shape != (n,) or G.shape != (n, m):
            raise OptimizationError(
                f"{problem.name}: _evaluate returned shapes {f.shape} and {G.shape}, expected ({n},) and "
                f"({n}, {m})"
            )
        return Xr, f, G

    def __call__(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Evaluate a batch ``X`` ``(n, d)``; returns the keys ``(cv, fk)``, each ``(n,)``."""
        problem = self.problem
        Xr, f, G = self._objective(X)
        self.last_f, self.last_G = f, G
        n = Xr.shape[0]
        if self._fast:
            fk = f if problem.sign > 0 else -f
            i = fk.argmin()
            lo, hi = float(fk[i]), float(fk[fk.argmax()])
            if math.isfinite(lo) and math.isfinite(hi):
                cv = self._zeros.get(n)
                if cv is None:
                    cv = self._zeros[n] = np.zeros(n)
                    cv.setflags(write=False)
                if self.best_cv != 0.0 or lo < self.best_fk:
                    self._improve_feasible(Xr, f, G, fk)
                self.n_evals += n
                return cv, fk
        a = assess(problem, f, G)
        cv, fk = self.handling.keys(problem, a)
        if a.nonfinite.any():
            self.n_nonfinite += int(a.nonfinite.sum())
        cand = np.flatnonzero(better(cv, fk, self.best_cv, self.best_fk))
        if cand.size:
            self._improve(cand, Xr, f, G, cv, fk, a.violation)
        self.n_evals += n
        return cv, fk

    def _improve_feasible(self, Xr: FloatArray, f: FloatArray, G: FloatArray, fk: FloatArray) -> None:
        """:meth:`_improve` for a batch of finite values of an unconstrained problem (all ``cv = 0``)."""
        if self.best_cv == 0.0:
            cand = np.flatnonzero(fk < self.best_fk).tolist()
            bk = self.best_fk
        else:
            cand = list(range(fk.shape[0]))
            bk = math.inf
        fkl = fk.tolist()
        sign = self.problem.sign
        base = self.n_evals + 1
        last = -1
        for i in cand:
            k = fkl[i]
            if k < bk:
                bk, last = k, i
                self._imp.append((base + i, sign * k, sign * k, 0.0))
        self.best_cv, self.best_fk = 0.0, bk
        self.best_x = Xr[last].copy()
        self.best_f = float(f[last])
        self.best_violation = 0.0
        self.best_g = G[last].copy()

    def _improve(
        self,
        cand: NDArray[np.intp],
        Xr: FloatArray,
        f: FloatArray,
        G: FloatArray,
        cv: FloatArray,
        fk: FloatArray,
        violation: FloatArray,
    ) -> None:
        """Walk the candidate rows in evaluation order; record each new best-so-far (per evaluation)."""
        sign = self.problem.sign
        bc, bk = self.best_cv, self.best_fk
        cvl, fkl, fl, vl = cv[cand].tolist(), fk[cand].tolist(), f[cand].tolist(), violation[cand].tolist()
        last = -1
        base = self.n_evals + 1
        for j, i in enumerate(cand.tolist()):
            c, k = cvl[j], fkl[j]
            if c < bc or (c == bc and k < bk):
                bc, bk, last = c, k, j
                self._imp.append((base + i, sign * k, fl[j], vl[j]))
        if last >= 0:
            i = int(cand[last])
            self.best_cv, self.best_fk = bc, bk
            self.best_x = Xr[i].copy()
            self.best_f = fl[last]
            self.best_violation = vl[last]
            self.best_g = G[i].copy()

    @property
    def best_fitness(self) -> float:
        """Best handled fitness in the problem's own sense."""
        return self.problem.sign * self.best_fk

    @property
    def best_feasible(self) -> bool:
        """Whether the best design so far is feasible (relative tolerance 1e-6)."""
        return self.best_x is not None and self.best_violation <= FEASIBILITY_TOL

    def record_iteration(self, iteration: int) -> None:
        """Append the best-so-far values to the per-iteration history."""
        self._iter.append((iteration, self.n_evals, self.best_fitness, self.best_f, self.best_violation))

    def info(self, iteration: int, elapsed: float, algorithm: str) -> IterationInfo:
        """Snapshot for callbacks."""
        return IterationInfo(
            iteration,
            self.n_evals,
            self.best_fitness,
            self.best_f,
            self.best_violation,
            self.best_feasible,
            elapsed,
            algorithm,
        )

    def reached(self, target: float | None) -> bool:
        """Whether the best feasible fitness has reached ``target`` (problem's sense)."""
        if target is None or not self.best_feasible:
            return False
        return self.best_fk <= self.problem.sign * target

    def history(self) -> History:
        """The histories recorded so far."""
        it = np.array(self._iter, dtype=float).reshape(-1, 5)
        im = np.array(self._imp, dtype=float).reshape(-1, 4)
        return History(
            iter_index=it[:, 0].astype(np.int64),
            iter_evals=it[:, 1].astype(np.int64),
            iter_fitness=it[:, 2].copy(),
            iter_f=it[:, 3].copy(),
            iter_violation=it[:, 4].copy(),
            imp_evals=im[:, 0].astype(np.int64),
            imp_fitness=im[:, 1].copy(),
            imp_f=im[:, 2].copy(),
            imp_violation=im[:, 3].copy(),
        )


@dataclass(frozen=True)
class RunContext:
    """One optimisation run, as :func:`minimize` hands it to :meth:`Algorithm.run`, and the stopping
    checks every algorithm's loop makes in the same order.

    Attributes
    ----------
    problem : Problem
        The problem being optimised.
    evaluator : Evaluator
        Evaluates every batch, counts the evaluations and keeps the best design and the histories.
    termination : Termination
        The stopping criteria.
    rng : numpy.random.Generator
        The run's only source of randomness.
    callback : callable or None
        Called with an :class:`IterationInfo` after initialisation and every iteration; True stops.
    t0 : float
        :func:`time.perf_counter` at the start of the run [s].
    """

    problem: Problem
    evaluator: Evaluator
    termination: Termination
    rng: np.random.Generator
    callback: Callback | None
    t0: float

    def horizon(self, alg: Algorithm) -> int | None:
        """Resolve ``alg``'s problem-dependent sizes and return its iteration budget (None: open).

        Raises
        ------
        BudgetError
            For a budget too small for one iteration.
        """
        alg.prepare(self.problem)
        return self.termination.horizon(alg.evals_init(), alg.evals_per_iter())

    def completed(self, n_iters: int, algorithm: str) -> str | None:
        """Record the end of iteration ``n_iters`` (0: initialisation) and return ``"callback"`` or
        ``"max_iters"`` when the callback or the iteration count stops the run, else None."""
        ev = self.evaluator
        ev.record_iteration(n_iters)
        if self.callback is not None and self.callback(
            ev.info(n_iters, time.perf_counter() - self.t0, algorithm)
        ):
            return "callback"
        max_iters = self.termination.max_iters
        if max_iters is not None and n_iters >= max_iters:
            return "max_iters"
        return None

    def reached(self) -> str | None:
        """``"target"`` or ``"max_time"`` when the best design so far or the clock stops the run, else
        None (checked after every batch)."""
        term = self.termination
        if term.target is not None and self.evaluator.reached(term.target):
            return "target"
        if term.max_time is not None and time.perf_counter() - self.t0 >= term.max_time:
            return "max_time"
        return None


def clip(X: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """``min(max(X, lower), upper)`` componentwise; ``upper`` wins where ``lower > upper`` (``Bounds.m``)."""
    return np.minimum(np.maximum(X, lower), upper)


class Algorithm(ABC):
    """Base class of population-based optimisers driven by the ask/tell loop.

    Subclasses implement :meth:`setup`, :meth:`ask` and :meth:`tell`, declare their evaluation cost
    (:meth:`evals_init`, :meth:`evals_per_iter`). Their parameters (:meth:`params`) are the keyword
    arguments of their ``__init__``, read as attributes of the same name; a class whose attributes are
    not its arguments lists them in ``_param_names``. One that runs a loop of its own (SciPy's DE)
    overrides :meth:`run` instead, and stops by the same checks of its :class:`RunContext`.

    Parameters
    ----------
    pop_size : int
        Population size ``N``.
    """

    name: ClassVar[str] = "algorithm"
    min_pop_size: ClassVar[int] = 1
    _param_names: ClassVar[tuple[str, ...]] = ("pop_size",)
    #: BLAS threads of the whole run, the evaluations included (threadpoolctl), or None: no limit.
    blas_threads: ClassVar[int | None] = None
    #: Designs the first batch evaluates in its first rows (:func:`minimize`'s ``initial``), or None.
    initial: FloatArray | None = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "_param_names" not in vars(cls):
            args = list(inspect.signature(cls.__init__).parameters.values())[1:]
            cls._param_names = tuple(a.name for a in args if a.kind is not a.VAR_KEYWORD)

    def __init__(self, pop_size: int = 30) -> None:
        if isinstance(pop_size, bool) or int(pop_size) != pop_size or pop_size < self.min_pop_size:
            raise PopulationSizeError(
                f"{self.name}: population size must be an integer >= {self.min_pop_size}, got {pop_size!r}"
            )
        self.pop_size = int(pop_size)

    def params(self) -> dict[str, Any]:
        """The resolved parameters (JSON-ready)."""
        out: dict[str, Any] = {"name": self.name}
        for k in self._param_names:
            v = getattr(self, k)
            out[k] = v.tolist() if isinstance(v, np.ndarray) else list(v) if isinstance(v, tuple) else v
        return out

    def prepare(self, problem: Problem) -> None:  # noqa: B027
        """Resolve problem-dependent sizes before the budget is checked (default: nothing)."""

    def evals_init(self) -> int:
        """Evaluations spent before the first iteration."""
        return self.pop_size

    def evals_per_iter(self) -> int:
        """Evaluations per iteration."""
        return self.pop_size

    @abstractmethod
    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        """Reset the state for a new run."""

    @abstractmethod
    def ask(self) -> FloatArray:
        """The next batch of designs to evaluate, shape ``(n, d)``, inside the box."""

    @abstractmethod
    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        """Keys of the last batch; returns True when this completes initialisation or an iteration."""

    def seed_batch(self, X: FloatArray) -> FloatArray:
        """The first batch ``X`` with its first rows replaced by :attr:`initial`.

        The default writes them into ``X`` in place, which is right for an algorithm whose first
        :meth:`ask` returns its own population array (its later steps then start from the seeds);
        one that keeps the batch in another form overrides this (or seeds itself in :meth:`setup`
        and returns ``X`` unchanged).
        """
        assert self.initial is not None
        X[: self.initial.shape[0]] = self.initial
        return X

    def run(self, run: RunContext) -> tuple[int, str]:
        """Drive the ask/tell loop until a criterion is met; returns ``(iterations, stop reason)``."""
        evaluator = run.evaluator
        self.setup(run.problem, run.rng, Horizon(run.horizon(self), run.termination.max_time, run.t0))
        init_pending = self.evals_init() > 0
        n_iters = 0
        max_evals = run.termination.max_evals
        first = self.initial is not None
        while True:
            X = self.ask()
            if first:
                check_first_batch(self, X)
                X = self.seed_batch(X)
                first = False
            if max_evals is not None and evaluator.n_evals + X.shape[0] > max_evals:
                return n_iters, "max_evals"
            cv, fk = evaluator(X)
            if self.tell(cv, fk):
                if init_pending:
                    init_pending = False
                else:
                    n_iters += 1
                reason = run.completed(n_iters, self.name)
                if reason is not None:
                    return n_iters, reason
                if max_evals is not None and evaluator.n_evals + self.evals_per_iter() > max_evals:
                    return n_iters, "max_evals"
            reason = run.reached()
            if reason is not None:
                return n_iters, reason

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items() if k != "name")
        return f"{type(self).__name__}({args})"


# --- registry -------------------------------------------------------------------------------
_BUILTIN: dict[str, tuple[str, str, dict[str, Any]]] = {
    "dbo": ("armtune.optim.dbo", "DBO", {}),
    "dbo-reference": ("armtune.optim.dbo", "DBO", {"variant": "reference"}),
    "idbo": ("armtune.optim.dbo", "IDBO", {}),
    "idbo-gps-only": ("armtune.optim.dbo", "IDBO", {"sine_factor": False}),
    "idbo-sine-only": ("armtune.optim.dbo", "IDBO", {"good_point_set": False}),
    "idbo-classical-gps": ("armtune.optim.dbo", "IDBO", {"gps_prime": "classical"}),
    "idbo-tuning": (
        "armtune.optim.dbo",
        "IDBO",
        {"gps_prime": "classical", "gps_shift": True, "regions": "box"},
    ),
    "gwo": ("armtune.optim.gwo", "GWO", {}),
    "bka": ("armtune.optim.bka", "BKA", {}),
    "pso": ("armtune.optim.pso", "PSO", {}),
    "de": ("armtune.optim.baselines", "ScipyDE", {}),
    "cmaes": ("armtune.optim.baselines", "CMAES", {}),
    "cmaes-pycma": ("armtune.optim.baselines", "PyCMAES", {}),
    "random": ("armtune.optim.random_search", "RandomSearch", {}),
    "tpe": ("armtune.optim.bayes", "TPE", {}),
    "gp": ("armtune.optim.bayes", "GaussianProcessBO", {}),
}
_USER: dict[str, tuple[type[Algorithm], dict[str, Any]]] = {}


def register(name: str, cls: type[Algorithm], **defaults: Any) -> None:
    """Register an algorithm class under ``name`` (with default keyword arguments)."""
    if not (isinstance(cls, type) and issubclass(cls, Algorithm)):
        raise OptimizationError(f"register: {cls!r} is not an Algorithm subclass")
    key = name.lower()
    if key in _BUILTIN:
        raise OptimizationError(f"register: {name!r} is a built-in algorithm name; pick another")
    _USER[key] = (cls, dict(defaults))


def unregister(name: str) -> None:
    """Remove a user-registered algorithm (built-ins cannot be removed)."""
    _USER.pop(name.lower(), None)


def algorithm_names() -> tuple[str, ...]:
    """Names accepted by :func:`get_algorithm`."""
    return (*_BUILTIN, *_USER)


def get_algorithm(name: str, **params: Any) -> Algorithm:
    """An algorithm instance by registered name, with ``params`` overriding its defaults.

    Raises
    ------
    OptimizationError
        For an unknown name (the message lists the known ones) or a bad parameter.
    """
    key = str(name).lower()
    if key in _BUILTIN:
        module, cls_name, defaults = _BUILTIN[key]
        cls = getattr(importlib.import_module(module), cls_name)
    elif key in _USER:
        cls, defaults = _USER[key]
    else:
        raise OptimizationError(f"unknown algorithm {name!r}; choose one of {', '.join(algorithm_names())}")
    kwargs = {**defaults, **params}
    try:
        alg = cls(**kwargs)
    except TypeError as exc:
        raise OptimizationError(f"{name}: bad parameters {sorted(params)}: {exc}") from None
    alg.name = key
    return alg


def initial_designs(problem: Problem, initial: Any) -> FloatArray:
    """``initial`` as a ``(k, d)`` array of finite designs inside the problem's box.

    Raises
    ------
    OptimizationError
        For another shape, a non-finite value or a design outside the box.
    """
    try:
        X0 = np.array(initial, dtype=float, ndmin=2)
    except (TypeError, ValueError):
        raise OptimizationError(
            f"initial = {initial!r}: give designs as a (k, {problem.dim}) array"
        ) from None
    if X0.ndim != 2 or X0.shape[0] == 0 or X0.shape[1] != problem.dim:
        raise OptimizationError(
            f"initial has shape {X0.shape}: give k >= 1 designs of {problem.dim} values, "
            f"shape (k, {problem.dim})"
        )
    if not np.isfinite(X0).all():
        raise OptimizationError("initial holds a non-finite value: every design must be finite")
    out = (X0 < problem.lower) | (X0 > problem.upper)
    if out.any():
        i, j = (int(v) for v in np.argwhere(out)[0])
        raise OptimizationError(
            f"initial design {i} has x[{j}] = {float(X0[i, j])!r} outside the box "
            f"[{float(problem.lower[j])!r}, {float(problem.upper[j])!r}]"
        )
    X0.setflags(write=False)
    return X0


def check_choices(owner: str, choices: Sequence[tuple[str, Any, Sequence[Any]]]) -> None:
    """Raise OptimizationError naming ``owner`` (``"DBO"``) and the option when a value of
    ``choices``, ``(option, value, allowed)`` triples, is not one of its allowed values."""
    for name, value, allowed in choices:
        if value not in allowed:
            raise OptimizationError(f"{owner} {name} must be one of {allowed}, got {value!r}")


def check_positive(owner: str, values: Sequence[tuple[str, float]]) -> None:
    """Raise OptimizationError naming ``owner`` and the parameter when a value of ``values``,
    ``(parameter, value)`` pairs, is not a positive finite number."""
    for name, value in values:
        if not (np.isfinite(value) and value > 0):
            raise OptimizationError(f"{owner} {name} must be a positive number, got {value!r}")


def check_unit_interval(owner: str, values: Sequence[tuple[str, float]]) -> None:
    """Raise OptimizationError naming ``owner`` and the parameter when a value of ``values``,
    ``(parameter, value)`` pairs (probabilities, thresholds), lies outside [0, 1]."""
    for name, value in values:
        if not 0.0 <= value <= 1.0:
            raise OptimizationError(f"{owner} {name} must lie in [0, 1], got {value!r}")


def check_first_batch(alg: Algorithm, X: FloatArray) -> None:
    """Raise OptimizationError when the first batch ``X`` has fewer rows than ``alg.initial``."""
    assert alg.initial is not None
    k = alg.initial.shape[0]
    if X.shape[0] < k:
        raise OptimizationError(
            f"{alg.name}: {k} initial designs, but its first batch evaluates {X.shape[0]}; give at most "
            f"{X.shape[0]} (or a larger population)"
        )


def seed_record(rng: np.random.Generator) -> dict[str, Any]:
    """``{"entropy", "spawn_key"}`` of the generator's seed sequence (None where it has none)."""
    ss = getattr(rng.bit_generator, "seed_seq", None)
    if isinstance(ss, np.random.SeedSequence):
        return {"entropy": int(ss.entropy), "spawn_key": [int(k) for k in ss.spawn_key]}  # type: ignore[arg-type]
    return {"entropy": None, "spawn_key": []}


def _blas_limit(threads: int | None) -> Any:
    """A context limiting BLAS to ``threads`` threads (threadpoolctl), or doing nothing for None."""
    if threads is None:
        return contextlib.nullcontext()
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController().limit(limits=threads, user_api="blas")


def minimize(
    problem: Problem,
    algorithm: str | Algorithm = "idbo",
    *,
    rng: np.random.Generator,
    max_evals: int | None = None,
    max_iters: int | None = None,
    target: float | None = None,
    max_time: float | None = None,
    termination: Termination | None = None,
    handling: str | ConstraintHandling = "deb",
    callback: Callback | None = None,
    initial: Any = None,
    **params: Any,
) -> Result:
    """Optimise ``problem`` with an algorithm given by name or instance.

    Parameters
    ----------
    problem : Problem
        The problem (maximisation problems are handled by their ``maximize`` flag).
    algorithm : str or Algorithm
        Registered name (see :func:`algorithm_names`) or an instance (copied, never mutated).
    rng : numpy.random.Generator
        The only source of randomness, required.
    max_evals, max_iters, target, max_time
        Termination criteria (see :class:`Termination`); or pass ``termination``.
    handling : str or ConstraintHandling
        ``"deb"`` (default), ``"penalty"``, ``"paper-penalty"``, ``"death"`` or a strategy instance.
    callback : callable, optional
        Called with an :class:`IterationInfo` after initialisation and every iteration; True stops.
    initial : array_like, optional
        Designs ``(k, d)`` (or one ``(d,)``) inside the box that the first batch evaluates in place of
        its first ``k`` rows, so that the run starts from them (e.g. a known good point); ``k`` at
        most the first batch's size, the other rows the algorithm's own.
    **params
        Algorithm parameters, when ``algorithm`` is a name.

    Returns
    -------
    Result

    Raises
    ------
    OptimizationError
        For a missing generator, an unknown algorithm or handling, or bad parameters; BudgetError for
        a missing or too small budget.

    Examples
    --------
    >>> import numpy as np
    >>> from armtune.problems import get_problem
    >>> res = minimize(get_problem("three-bar-truss"), "idbo", rng=np.random.default_rng(1), max_evals=3000)
    >>> res.feasible
    True
    """
    if not isinstance(rng, np.random.Generator):
        raise OptimizationError(
            "rng must be a numpy.random.Generator, e.g. numpy.random.default_rng(seed); there is no default"
        )
    if not isinstance(problem, Problem):
        raise OptimizationError(f"problem must be an armtune Problem, got {type(problem).__name__}")
    if isinstance(algorithm, Algorithm):
        if params:
            raise OptimizationError(
                "pass algorithm parameters to the instance's constructor, not to minimize"
            )
        alg = copy.deepcopy(algorithm)
    else:
        alg = get_algorithm(algorithm, **params)
    alg.initial = None if initial is None else initial_designs(problem, initial)
    if termination is None:
        termination = Termination(max_evals=max_evals, max_iters=max_iters, target=target, max_time=max_time)
    elif any(v is not None for v in (max_evals, max_iters, target, max_time)):
        raise OptimizationError("give either termination=... or the individual criteria, not both")
    strategy = get_handling(handling)
    evaluator = Evaluator(problem, strategy)
    seed = seed_record(rng)
    t0 = time.perf_counter()
    with _blas_limit(alg.blas_threads):
        n_iters, reason = alg.run(RunContext(problem, evaluator, termination, rng, callback, t0))
    wall = time.perf_counter() - t0
    if evaluator.best_x is None:
        raise OptimizationError(f"{alg.name} stopped before evaluating anything; raise the budget")
    return Result(
        x=evaluator.best_x,
        f=evaluator.best_f,
        fitness=evaluator.best_fitness,
        violation=evaluator.best_violation,
        feasible=evaluator.best_feasible,
        g=evaluator.best_g,
        n_evals=evaluator.n_evals,
        n_iters=n_iters,
        n_nonfinite=evaluator.n_nonfinite,
        wall_time=wall,
        seed=seed,
        algorithm=alg.name,
        problem=problem.name,
        handling=strategy.name,
        params=alg.params(),
        stop_reason=reason,
        history=evaluator.history(),
    )
