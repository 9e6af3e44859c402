"""The outcome of one optimisation run: best design, its true objective and feasibility, and histories.

The best design is the best point *evaluated* during the run under the run's constraint handling (for a
penalty that may be an infeasible design, which ``feasible`` and ``violation`` then say). ``f`` is always
the true objective at that design; ``fitness`` is the handled value the optimiser compared (the penalised
value under a penalty, ``f`` under the feasibility rules), both in the problem's own sense.

The per-evaluation history is stored compactly as the evaluation counts at which the best-so-far
improved (a step function); :meth:`History.per_evaluation` expands it to one value per evaluation.
A :class:`Result` round-trips exactly through :meth:`Result.to_dict` / :meth:`Result.from_dict` (JSON
floats are written with ``repr``), which the Table 1 checkpoints rely on.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armtune.errors import ResultsError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _f(a: ArrayLike) -> FloatArray:
    return np.asarray(a, dtype=float)


def _i(a: ArrayLike) -> IntArray:
    return np.asarray(a, dtype=np.int64)


@dataclass(frozen=True)
class History:
    """Best-so-far traces of a run.

    Attributes
    ----------
    iter_index : ndarray of int, shape (k,)
        Iteration number of each record (0 = after initialisation, when it evaluates).
    iter_evals : ndarray of int, shape (k,)
        Evaluations spent at the end of that iteration.
    iter_fitness, iter_f, iter_violation : ndarray, shape (k,)
        Best-so-far handled fitness, its true objective and its largest scaled violation.
    imp_evals : ndarray of int, shape (j,)
        1-based evaluation counts at which the best-so-far improved.
    imp_fitness, imp_f, imp_violation : ndarray, shape (j,)
        Best-so-far values from that evaluation on.
    """

    iter_index: IntArray
    iter_evals: IntArray
    iter_fitness: FloatArray
    iter_f: FloatArray
    iter_violation: FloatArray
    imp_evals: IntArray
    imp_fitness: FloatArray
    imp_f: FloatArray
    imp_violation: FloatArray

    def best_at(self, evals: ArrayLike, what: str = "fitness") -> FloatArray:
        """Best-so-far value after ``evals`` evaluations (NaN before the first evaluation).

        Parameters
        ----------
        evals : array_like of int
            Evaluation counts.
        what : {"fitness", "f", "violation"}
            Which trace.
        """
        values = {"fitness": self.imp_fitness, "f": self.imp_f, "violation": self.imp_violation}[what]
        e = np.asarray(evals)
        idx = np.searchsorted(self.imp_evals, e, side="right") - 1
        out = np.where(idx >= 0, values[np.maximum(idx, 0)] if values.size else np.nan, np.nan)
        return np.asarray(out, dtype=float)

    def per_evaluation(self, n_evals: int, what: str = "fitness") -> FloatArray:
        """Best-so-far after each of ``n_evals`` evaluations, shape ``(n_evals,)``."""
        return self.best_at(np.arange(1, n_evals + 1), what)

    def to_dict(self) -> dict[str, list[Any]]:
        """JSON-ready dictionary (lists of Python numbers)."""
        return {k: getattr(self, k).tolist() for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, d: dict[str, list[Any]]) -> History:
        """Inverse of :meth:`to_dict`."""
        ints = {"iter_index", "iter_evals", "imp_evals"}
        return cls(**{k: (_i(d[k]) if k in ints else _f(d[k])) for k in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Result:
    """One optimisation run.

    Attributes
    ----------
    x : ndarray, shape (d,)
        Best design found (integer/discrete variables already snapped).
    f : float
        True objective at ``x``, in the problem's own sense.
    fitness : float
        Handled value at ``x`` that the optimiser compared (penalised under a penalty).
    violation : float
        Largest scaled constraint violation ``max_i max(0, g_i/s_i)`` at ``x``.
    feasible : bool
        ``violation <= 1e-6`` (relative).
    g : ndarray, shape (m,)
        Raw constraint values at ``x``.
    n_evals, n_iters, n_nonfinite : int
        Evaluations, completed iterations, and evaluations whose objective or constraints were not finite.
    wall_time : float
        Seconds.
    seed : dict
        ``{"entropy": ..., "spawn_key": [...]}`` of the generator's seed sequence.
    algorithm, problem, handling : str
        Names.
    params : dict
        The algorithm's resolved parameters.
    stop_reason : str
        Which criterion ended the run.
    history : History
        Best-so-far traces.
    """

    x: FloatArray
    f: float
    fitness: float
    violation: float
    feasible: bool
    g: FloatArray
    n_evals: int
    n_iters: int
    n_nonfinite: int
    wall_time: float
    seed: dict[str, Any]
    algorithm: str
    problem: str
    handling: str
    params: dict[str, Any] = field(default_factory=dict)
    stop_reason: str = ""
    history: History | None = None

    @property
    def history_iter(self) -> FloatArray:
        """Best-so-far handled fitness per recorded iteration, shape ``(k,)``."""
        return self.history.iter_fitness if self.history is not None else np.empty(0)

    @property
    def history_evals(self) -> FloatArray:
        """Best-so-far handled fitness after each evaluation, shape ``(n_evals,)``."""
        if self.history is None:
            return np.empty(0)
        return self.history.per_evaluation(self.n_evals)

    def best_at(self, evals: ArrayLike, what: str = "fitness") -> FloatArray:
        """Best-so-far value after ``evals`` evaluations; see :meth:`History.best_at`."""
        if self.history is None:
            return np.full(np.shape(evals), np.nan)
        return self.history.best_at(evals, what)

    def compact(self) -> Result:
        """A copy without the per-iteration history (the per-evaluation steps, which are exact, are kept)."""
        if self.history is None:
            return self
        h = self.history
        empty_i, empty_f = np.empty(0, dtype=np.int64), np.empty(0)
        hist = History(
            empty_i, empty_i, empty_f, empty_f, empty_f, h.imp_evals, h.imp_fitness, h.imp_f, h.imp_violation
        )
        return replace(self, history=hist)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary that :meth:`from_dict` turns back into an identical result."""
        return {
            "x": self.x.tolist(),
            "f": float(self.f),
            "fitness": float(self.fitness),
            "violation": float(self.violation),
            "feasible": bool(self.feasible),
            "g": self.g.tolist(),
            "n_evals": int(self.n_evals),
            "n_iters": int(self.n_iters),
            "n_nonfinite": int(self.n_nonfinite),
            "wall_time": float(self.wall_time),
            "seed": self.seed,
            "algorithm": self.algorithm,
            "problem": self.problem,
            "handling": self.handling,
            "params": self.params,
            "stop_reason": self.stop_reason,
            "history": None if self.history is None else self.history.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Result:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        ResultsError
            If ``d`` is not a run record (a field missing or of another type), naming the field.
        """
        try:
            return cls._from_dict(d)
        except KeyError as exc:
            raise ResultsError(f"not a run record: field {exc.args[0]!r} is missing") from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise ResultsError(f"not a run record: {exc}") from None

    @classmethod
    def _from_dict(cls, d: dict[str, Any]) -> Result:
        if not isinstance(d, dict):
            raise TypeError(f"a JSON {type(d).__name__}, not an object")
        return cls(
            x=_f(d["x"]),
            f=float(d["f"]),
            fitness=float(d["fitness"]),
            violation=float(d["violation"]),
            feasible=bool(d["feasible"]),
            g=_f(d["g"]),
            n_evals=int(d["n_evals"]),
            n_iters=int(d["n_iters"]),
            n_nonfinite=int(d["n_nonfinite"]),
            wall_time=float(d["wall_time"]),
            seed=dict(d["seed"]),
            algorithm=str(d["algorithm"]),
            problem=str(d["problem"]),
            handling=str(d["handling"]),
            params=dict(d.get("params", {})),
            stop_reason=str(d.get("stop_reason", "")),
            history=None if d.get("history") is None else History.from_dict(d["history"]),
        )

    def to_frame(self) -> Any:
        """The per-iteration history as a :class:`pandas.DataFrame`."""
        import pandas as pd

        h = self.history
        if h is None:
            return pd.DataFrame()
        return pd.DataFrame(
            {
                "iteration": h.iter_index,
                "evals": h.iter_evals,
                "fitness": h.iter_fitness,
                "f": h.iter_f,
                "violation": h.iter_violation,
            }
        )

    def plot(self, ax: Any = None) -> Any:
        """Convergence curve (best-so-far fitness against evaluations); returns the figure."""
        from armtune.plotting.optim import plot_result

        return plot_result(self, ax=ax)

    def summary(self) -> str:
        """One line: algorithm, problem, f, violation, evaluations."""
        flag = "feasible" if self.feasible else f"INFEASIBLE (violation {self.violation:.3g})"
        return (
            f"{self.algorithm} on {self.problem} [{self.handling}]: f = {self.f:.10g}, fitness = "
            f"{self.fitness:.10g}, {flag}, {self.n_evals} evaluations, {self.n_iters} iterations, "
            f"{self.wall_time:.3f} s"
        )

    def __repr__(self) -> str:
        return f"Result({self.summary()})"
