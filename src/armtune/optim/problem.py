"""Optimisation problems and constraint handling.

A :class:`Problem` is a box ``[lower, upper]`` with inequality constraints ``g(x) <= 0``, evaluated for a
whole population at once: ``evaluate(X)`` maps ``X`` of shape ``(n, d)`` to objectives ``(n,)`` and
constraint values ``(n, m)``. Integer and discrete variables are snapped to their allowed values before
evaluation (:meth:`Problem.repair`), so an optimiser can move in continuous space and the design it
reports is always admissible.

Every algorithm compares designs through a *key pair* ``(cv, fk)``: ``a`` is better than ``b`` when
``cv_a < cv_b``, or ``cv_a == cv_b`` and ``fk_a < fk_b`` (lexicographic). A constraint handling strategy
turns (objective, constraints) into that pair:

* :class:`FeasibilityRules` (Deb 2000, the default): ``cv`` is the total scaled violation (zero when
  feasible), ``fk`` the objective. That is exactly Deb's three rules.
* :class:`StaticPenalty`: ``cv = 0``, ``fk = f + w * sum(max(0, g)**e)``; ``paper_penalty()`` is the
  paper's ``f + 1000 * sum(max(0, g)**2)`` on the raw constraint values.
* :class:`DeathPenalty`: ``cv = 0``, ``fk = +inf`` for any infeasible design.

A non-finite objective or constraint value makes the design infeasible under every strategy
(``cv = fk = +inf``, the worst key there is) and is counted by the evaluator.

References
----------
K. Deb, "An efficient constraint handling method for genetic algorithms", Comput. Methods Appl. Mech.
Engrg. 186 (2000) 311-338.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armtune.errors import InvalidBoundsError, OptimizationError

FloatArray = NDArray[np.float64]

_F8 = np.dtype(np.float64)  # native float64 arrays carry this very object (an identity test is cheap)
_EMPTY_G = np.zeros((1024, 0))
_EMPTY_G.setflags(write=False)

#: Relative feasibility tolerance: a design is feasible when every scaled constraint ``g_i / s_i <= tol``.
FEASIBILITY_TOL = 1e-6


class Problem:
    """A box-bounded problem with inequality constraints, evaluated for a population at once.

    Subclass and implement :meth:`_evaluate`, or wrap callables with :class:`FunctionProblem`.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Box bounds, finite, ``lower <= upper``.
    n_constraints : int
        Number ``m`` of inequality constraints ``g_i(x) <= 0``.
    name : str
        Identifier used in results and tables.
    maximize : bool
        If true the objective is maximised; algorithms minimise ``-f`` internally and every reported value
        (``Result.f``, ``Result.fitness``, histories) is in the problem's own sense.
    integer : sequence of int, optional
        Indices of variables rounded to the nearest integer before evaluation.
    discrete : mapping int -> array_like, optional
        Variables restricted to a finite set of values; snapped to the nearest allowed value.
    constraint_scale : array_like, shape (m,), optional
        Positive scales ``s_i``; the violation reported and used by the feasibility rules is
        ``max(0, g_i / s_i)``, so the tolerance is relative. Default: ones.
    x_opt : array_like, shape (d,), optional
        Best known design (published), for reference.
    f_opt : float, optional
        Best known objective value, for reference.
    variable_names : sequence of str, optional
        Names of the ``d`` variables.

    Raises
    ------
    InvalidBoundsError
        If the bounds have different shapes, are non-finite, or ``lower > upper`` somewhere.
    """

    def __init__(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        n_constraints: int = 0,
        name: str = "problem",
        maximize: bool = False,
        integer: Sequence[int] | None = None,
        discrete: Mapping[int, ArrayLike] | None = None,
        constraint_scale: ArrayLike | None = None,
        x_opt: ArrayLike | None = None,
        f_opt: float | None = None,
        variable_names: Sequence[str] | None = None,
    ) -> None:
        lo = np.atleast_1d(np.asarray(lower, dtype=float)).copy()
        hi = np.atleast_1d(np.asarray(upper, dtype=float)).copy()
        if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
            raise InvalidBoundsError(
                f"lower and upper bounds must be 1-D arrays of the same length, got shapes {lo.shape} "
                f"and {hi.shape}"
            )
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InvalidBoundsError(
                "bounds must be finite; give every variable a finite lower and upper bound"
            )
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            j = int(bad[0])
            raise InvalidBoundsError(
                f"lower bound above upper bound for variable {j}: {float(lo[j])!r} > {float(hi[j])!r}; "
                "swap them or fix the box"
            )
        if int(n_constraints) != n_constraints or n_constraints < 0:
            raise OptimizationError(f"n_constraints must be a non-negative integer, got {n_constraints!r}")
        lo.setflags(write=False)
        hi.setflags(write=False)
        self.lower: FloatArray = lo
        self.upper: FloatArray = hi
        self.dim: int = lo.size
        self.n_constraints: int = int(n_constraints)
        self.name = str(name)
        self.maximize = bool(maximize)
        self.sign = -1.0 if self.maximize else 1.0
        self.integer = np.zeros(self.dim, dtype=bool)
        if integer is not None:
            idx = np.asarray(list(integer), dtype=int)
            if idx.size and (idx.min() < 0 or idx.max() >= self.dim):
                raise OptimizationError(f"integer variable index out of range 0..{self.dim - 1}: {idx}")
            self.integer[idx] = True
        self.discrete: dict[int, FloatArray] = {}
        for j, values in (discrete or {}).items():
            if not 0 <= int(j) < self.dim:
                raise OptimizationError(f"discrete variable index {j} out of range 0..{self.dim - 1}")
            v = np.unique(np.asarray(values, dtype=float))
            v = v[(v >= lo[j]) & (v <= hi[j])]
            if v.size == 0:
                raise OptimizationError(f"discrete variable {j} has no allowed value inside its bounds")
            self.discrete[int(j)] = v
        if constraint_scale is None:
            scale = np.ones(self.n_constraints)
        else:
            scale = np.asarray(constraint_scale, dtype=float).reshape(-1)
            if scale.shape != (self.n_constraints,) or np.any(~np.isfinite(scale)) or np.any(scale <= 0):
                raise OptimizationError(
                    f"constraint_scale must hold {self.n_constraints} positive finite numbers, got {scale}"
                )
        scale.setflags(write=False)
        self.constraint_scale: FloatArray = scale
        self._inv_scale = 1.0 / scale
        self.x_opt = None if x_opt is None else np.asarray(x_opt, dtype=float)
        self.f_opt = None if f_opt is None else float(f_opt)
        self.variable_names = (
            tuple(variable_names)
            if variable_names is not None
            else tuple(f"x{j + 1}" for j in range(self.dim))
        )
        self._needs_repair = bool(self.integer.any() or self.discrete)

    # --- evaluation -----------------------------------------------------------------------
    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Objective ``(n,)`` and constraints ``(n, m)`` of admissible designs ``X`` ``(n, d)``."""
        raise NotImplementedError(f"{type(self).__name__} must implement _evaluate(X) -> (f, G)")

    def repair(self, X: ArrayLike) -> FloatArray:
        """Snap integer and discrete variables to admissible values.

        Parameters
        ----------
        X : array_like, shape (n, d)
            Designs, one per row.

        Returns
        -------
        ndarray, shape (n, d)
            ``X`` itself when the problem has no integer or discrete variables, else a repaired copy.
        """
        X = np.asarray(X, dtype=float)
        if not self._needs_repair:
            return X
        X = X.copy()
        if self.integer.any():
            cols = self.integer
            X[:, cols] = np.clip(np.round(X[:, cols]), np.ceil(self.lower[cols]), np.floor(self.upper[cols]))
        for j, values in self.discrete.items():
            X[:, j] = snap(X[:, j], values)
        return X

    def evaluate(self, X: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Evaluate a population.

        Parameters
        ----------
        X : array_like, shape (n, d)
            Designs; integer/discrete variables are repaired first (see :meth:`repair`).

        Returns
        -------
        f : ndarray, shape (n,)
            Objective values, in the problem's own sense (not negated for maximisation).
        G : ndarray, shape (n, m)
            Constraint values; ``g <= 0`` is satisfied.

        Raises
        ------
        OptimizationError
            If ``X`` is not of shape ``(n, d)`` or the implementation returns wrong shapes.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise OptimizationError(
                f"{self.name}: evaluate expects an array of shape (n, {self.dim}), got {X.shape}; "
                "use evaluate_one for a single design"
            )
        f, G = self._evaluate(self.repair(X))
        f = np.asarray(f, dtype=float).reshape(-1)
        G = np.asarray(G, dtype=float)
        n = X.shape[0]
        if self.n_constraints == 0 and G.size == 0:
            G = G.reshape(n, 0)
        if f.shape != (n,) or G.shape != (n, self.n_constraints):
            raise OptimizationError(
                f"{self.name}: _evaluate returned shapes {f.shape} and {G.shape}, expected ({n},) and "
                f"({n}, {self.n_constraints})"
            )
        return f, G

    def evaluate_one(self, x: ArrayLike) -> tuple[float, FloatArray]:
        """Evaluate one design ``x`` of shape ``(d,)``; returns ``(f, g)`` with ``g`` of shape ``(m,)``."""
        f, G = self.evaluate(np.asarray(x, dtype=float).reshape(1, -1))
        return float(f[0]), G[0]

    def violation(self, G: ArrayLike) -> FloatArray:
        """Largest scaled violation ``max_i max(0, g_i / s_i)`` per row, shape ``(n,)`` (0: unconstrained)."""
        G = np.asarray(G, dtype=float)
        if G.shape[-1] == 0:
            return np.zeros(G.shape[:-1])
        return np.maximum(np.max(G * self._inv_scale, axis=-1), 0.0)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, dim={self.dim}, n_constraints={self.n_constraints})"
        )


def snap(values: FloatArray, allowed: FloatArray) -> FloatArray:
    """Nearest allowed value for each entry of ``values`` (``allowed`` sorted ascending), ties go down."""
    i = np.clip(np.searchsorted(allowed, values), 1, allowed.size - 1) if allowed.size > 1 else None
    if i is None:
        return np.full_like(values, allowed[0])
    left, right = allowed[i - 1], allowed[i]
    return np.where(values - left <= right - values, left, right)


class FunctionProblem(Problem):
    """A :class:`Problem` from callables.

    Parameters
    ----------
    objective : callable
        ``objective(x) -> float`` for ``x`` of shape ``(d,)``; with ``vectorized=True``
        ``objective(X) -> (n,)`` for ``X`` of shape ``(n, d)``.
    lower, upper : array_like, shape (d,)
        Box bounds.
    constraints : callable, optional
        ``constraints(x) -> (m,)`` (or ``(n, m)`` when vectorised), ``g <= 0`` satisfied.
    n_constraints : int, optional
        Needed when ``constraints`` is given; inferred from one call otherwise.
    vectorized : bool
        Whether the callables take the whole population.
    **kwargs
        Passed to :class:`Problem` (``name``, ``maximize``, ``integer``, ...).
    """

    def __init__(
        self,
        objective: Callable[..., object],
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        constraints: Callable[..., object] | None = None,
        n_constraints: int | None = None,
        vectorized: bool = False,
        **kwargs: object,
    ) -> None:
        if not callable(objective):
            raise OptimizationError("objective must be callable: f(x) -> float")
        if constraints is not None and not callable(constraints):
            raise OptimizationError("constraints must be callable: g(x) -> array of shape (m,)")
        self._objective = objective
        self._constraints = constraints
        self._vectorized = bool(vectorized)
        if constraints is not None and n_constraints is None:
            lo = np.asarray(lower, dtype=float)
            hi = np.asarray(upper, dtype=float)
            probe = 0.5 * (lo + hi)
            g = constraints(probe[None, :]) if vectorized else constraints(probe)
            n_constraints = int(np.asarray(g, dtype=float).reshape(-1).size)
        super().__init__(lower, upper, n_constraints=n_constraints or 0, **kwargs)  # type: ignore[arg-type]

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = X.shape[0]
        if self._vectorized:
            f = self._objective(X)
            if not (isinstance(f, np.ndarray) and f.dtype is _F8 and f.ndim == 1):
                f = np.asarray(f, dtype=float).reshape(-1)
            if self._constraints is None:
                return f, _EMPTY_G[:n] if n <= _EMPTY_G.shape[0] else np.zeros((n, 0))
            return f, np.asarray(self._constraints(X), dtype=float).reshape(n, self.n_constraints)
        f = np.array([float(self._objective(x)) for x in X], dtype=float)  # type: ignore[arg-type]
        if self._constraints is None:
            return f, np.zeros((n, 0))
        G = np.array([np.asarray(self._constraints(x), dtype=float).reshape(-1) for x in X], dtype=float)
        return f, G.reshape(n, self.n_constraints)


# --- comparisons on key pairs ---------------------------------------------------------------
def better(cv_a: ArrayLike, f_a: ArrayLike, cv_b: ArrayLike, f_b: ArrayLike) -> NDArray[np.bool_]:
    """Elementwise "a is strictly better than b" in the lexicographic order of ``(cv, fk)``."""
    cv_a = np.asarray(cv_a)
    cv_b = np.asarray(cv_b)
    return (cv_a < cv_b) | ((cv_a == cv_b) & (np.asarray(f_a) < np.asarray(f_b)))


def argbest(cv: FloatArray, fk: FloatArray) -> int:
    """Index of the best key (first one on ties, like ``numpy.argmin``); ``cv >= 0`` is assumed."""
    j = cv.argmax()
    if cv[j] == 0.0:
        return int(fk.argmin())
    m = cv.min()
    idx = np.flatnonzero(cv == m)
    return int(idx[fk[idx].argmin()])


def argworst(cv: FloatArray, fk: FloatArray) -> int:
    """Index of the worst key (first one on ties, like ``numpy.argmax``); ``cv >= 0`` is assumed."""
    j = cv.argmax()
    m = cv[j]
    if m == 0.0:
        return int(fk.argmax())
    idx = np.flatnonzero(cv == m)
    return int(idx[fk[idx].argmax()])


def order(cv: FloatArray, fk: FloatArray) -> NDArray[np.intp]:
    """Indices that sort the keys from best to worst (stable)."""
    return np.lexsort((fk, cv))


# --- constraint handling --------------------------------------------------------------------
@dataclass(frozen=True)
class Assessment:
    """Objective and constraint values of a batch, with derived feasibility.

    Attributes
    ----------
    f : ndarray, shape (n,)
        Objective, problem's sense.
    G : ndarray, shape (n, m)
        Raw constraint values.
    violation : ndarray, shape (n,)
        Largest scaled violation ``max_i max(0, g_i/s_i)`` (``inf`` where non-finite).
    total : ndarray, shape (n,)
        Sum of scaled violations (``inf`` where non-finite).
    feasible : ndarray of bool, shape (n,)
        ``violation <= tol`` and all values finite.
    nonfinite : ndarray of bool, shape (n,)
        Objective or a constraint value is NaN or infinite.
    """

    f: FloatArray
    G: FloatArray
    violation: FloatArray
    total: FloatArray
    feasible: NDArray[np.bool_]
    nonfinite: NDArray[np.bool_]


def assess(problem: Problem, f: FloatArray, G: FloatArray, tol: float = FEASIBILITY_TOL) -> Assessment:
    """Feasibility of a batch: scaled violations, feasibility flags and non-finite flags."""
    if G.shape[1] == 0:
        nonfinite = ~np.isfinite(f)
        zeros = np.zeros(f.shape)
        if nonfinite.any():
            inf = np.where(nonfinite, np.inf, 0.0)
            return Assessment(f, G, inf, inf, ~nonfinite, nonfinite)
        return Assessment(f, G, zeros, zeros, np.ones(f.shape, dtype=bool), nonfinite)
    S = np.maximum(G * problem._inv_scale, 0.0)
    nonfinite = ~(np.isfinite(f) & np.all(np.isfinite(G), axis=1))
    violation = S.max(axis=1)
    total = S.sum(axis=1)
    if nonfinite.any():
        violation = np.where(nonfinite, np.inf, violation)
        total = np.where(nonfinite, np.inf, total)
    feasible = (violation <= tol) & ~nonfinite
    return Assessment(f, G, violation, total, feasible, nonfinite)


class ConstraintHandling(ABC):
    """Turns objective and constraint values into comparison keys ``(cv, fk)`` and a reported fitness."""

    name: str = "handling"

    @abstractmethod
    def keys(self, problem: Problem, a: Assessment) -> tuple[FloatArray, FloatArray]:
        """Key pair ``(cv, fk)``, both shape ``(n,)``, for minimisation (smaller is better)."""

    def fitness(self, problem: Problem, fk: FloatArray) -> FloatArray:
        """The handled value in the problem's own sense (``-fk`` when maximising)."""
        return problem.sign * fk

    def params(self) -> dict[str, object]:
        """The strategy's parameters, for the results' resolved configuration."""
        return {"name": self.name}


class FeasibilityRules(ConstraintHandling):
    """Deb's feasibility rules: feasible beats infeasible, feasible by objective, infeasible by violation.

    Parameters
    ----------
    tol : float
        Relative tolerance: a design with every ``g_i / s_i <= tol`` counts as feasible (``cv = 0``).
        Default 0 (strict), so an optimiser cannot gain by sitting just outside an active constraint; the
        reported ``Result.feasible`` uses 1e-6.
    """

    name = "deb"

    def __init__(self, tol: float = 0.0) -> None:
        if not (np.isfinite(tol) and tol >= 0):
            raise OptimizationError(f"feasibility tolerance must be a non-negative number, got {tol!r}")
        self.tol = float(tol)

    def keys(self, problem: Problem, a: Assessment) -> tuple[FloatArray, FloatArray]:
        cv = np.where((a.violation <= self.tol) & ~a.nonfinite, 0.0, a.total)
        fk = problem.sign * a.f
        if a.nonfinite.any():
            fk = np.where(a.nonfinite, np.inf, fk)
        return cv, fk

    def params(self) -> dict[str, object]:
        return {"name": self.name, "tol": self.tol}


class StaticPenalty(ConstraintHandling):
    """Static penalty ``F = f + w * sum_i max(0, g_i)**e`` (minimisation; ``f - ...`` when maximising).

    Parameters
    ----------
    weight : float
        Penalty weight ``w > 0``.
    exponent : float
        Exponent ``e > 0`` of each violation.
    scaled : bool
        Penalise the scaled violations ``g_i / s_i`` instead of the raw ``g_i``.
    name : str
        Label in results.
    """

    def __init__(
        self, weight: float = 1e6, exponent: float = 1.0, *, scaled: bool = True, name: str = "penalty"
    ):
        if not (np.isfinite(weight) and weight > 0 and np.isfinite(exponent) and exponent > 0):
            raise OptimizationError(
                f"penalty weight and exponent must be positive, got {weight!r}, {exponent!r}"
            )
        self.weight = float(weight)
        self.exponent = float(exponent)
        self.scaled = bool(scaled)
        self.name = name

    def penalty(self, problem: Problem, G: FloatArray) -> FloatArray:
        """Penalty term ``w * sum max(0, g)**e`` per row, shape ``(n,)``."""
        if G.shape[1] == 0:
            return np.zeros(G.shape[0])
        V = np.maximum(G * problem._inv_scale if self.scaled else G, 0.0)
        if self.exponent == 2.0:
            V = V * V
        elif self.exponent != 1.0:
            V = V**self.exponent
        return self.weight * V.sum(axis=1)

    def keys(self, problem: Problem, a: Assessment) -> tuple[FloatArray, FloatArray]:
        fk = problem.sign * a.f + self.penalty(problem, a.G)
        cv = np.zeros(fk.shape)
        if a.nonfinite.any():
            fk = np.where(a.nonfinite, np.inf, fk)
            cv = np.where(a.nonfinite, np.inf, cv)
        return cv, fk

    def params(self) -> dict[str, object]:
        return {"name": self.name, "weight": self.weight, "exponent": self.exponent, "scaled": self.scaled}


def paper_penalty() -> StaticPenalty:
    """The paper's penalty ``f + 1000 * sum max(0, g)**2`` on raw constraint values (optimizers.md 2.5)."""
    return StaticPenalty(1000.0, 2.0, scaled=False, name="paper-penalty")


class DeathPenalty(ConstraintHandling):
    """Death penalty: every infeasible design gets ``fk = +inf``.

    Parameters
    ----------
    tol : float
        Feasibility tolerance (relative, on scaled constraints).
    """

    name = "death"

    def __init__(self, tol: float = FEASIBILITY_TOL) -> None:
        self.tol = float(tol)

    def keys(self, problem: Problem, a: Assessment) -> tuple[FloatArray, FloatArray]:
        feasible = a.violation <= self.tol
        fk = np.where(feasible & ~a.nonfinite, problem.sign * a.f, np.inf)
        cv = np.where(a.nonfinite, np.inf, 0.0)
        return cv, fk

    def params(self) -> dict[str, object]:
        return {"name": self.name, "tol": self.tol}


HANDLING_NAMES = ("deb", "penalty", "paper-penalty", "death")


def get_handling(handling: str | ConstraintHandling) -> ConstraintHandling:
    """A constraint handling strategy by name (``deb``, ``penalty``, ``paper-penalty``, ``death``).

    ``penalty`` is a strong exact penalty ``1e6 * sum max(0, g/s)`` on scaled violations.
    """
    if isinstance(handling, ConstraintHandling):
        return handling
    name = str(handling).lower()
    if name in ("deb", "feasibility", "feasibility-rules"):
        return FeasibilityRules()
    if name == "penalty":
        return StaticPenalty(1e6, 1.0, scaled=True, name="penalty")
    if name == "paper-penalty":
        return paper_penalty()
    if name == "death":
        return DeathPenalty()
    raise OptimizationError(
        f"unknown constraint handling {handling!r}; choose one of {', '.join(HANDLING_NAMES)}"
    )
