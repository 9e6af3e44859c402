"""Termination criteria and the iteration horizon that drives iteration-dependent schedules.

Budgets are counted in objective evaluations (NFE), iterations, wall time, or a target value. Schedules
such as DBO's convergence factor ``R = 1 - t/T``, GWO's ``a = 2 - 2l/T`` and BKA's
``n = 0.05 exp(-2 (t/T)^2)`` need the horizon ``T``. It is the *binding* budget: the fewest iterations
that any of the evaluation and iteration budgets allows, given the algorithm's evaluations at
initialisation and per iteration (:meth:`Termination.horizon`). Only when no count budget is given does a
schedule follow the fraction of wall time spent (non-deterministic, as a time limit is).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from armtune.errors import BudgetError


def _check_count(name: str, value: int | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise BudgetError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Termination:
    """When to stop a run: whichever criterion is met first.

    Parameters
    ----------
    max_evals : int, optional
        Objective evaluations. A batch that would exceed it is not evaluated.
    max_iters : int, optional
        Iterations of the algorithm (initialisation not counted).
    target : float, optional
        Stop once the best *feasible* handled fitness reaches it (``<=`` when minimising, ``>=`` when
        maximising), in the problem's own sense.
    max_time : float, optional
        Wall time [s].

    Raises
    ------
    BudgetError
        If no budget (evaluations, iterations or time) is given, or one is not positive.
    """

    max_evals: int | None = None
    max_iters: int | None = None
    target: float | None = None
    max_time: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_evals", _check_count("max_evals", self.max_evals))
        object.__setattr__(self, "max_iters", _check_count("max_iters", self.max_iters))
        if self.max_time is not None and not (math.isfinite(self.max_time) and self.max_time > 0):
            raise BudgetError(f"max_time must be a positive number of seconds, got {self.max_time!r}")
        if self.target is not None and not math.isfinite(self.target):
            raise BudgetError(f"target must be a finite number, got {self.target!r}")
        if self.max_evals is None and self.max_iters is None and self.max_time is None:
            raise BudgetError(
                "give a budget: max_evals, max_iters or max_time (a target alone may never stop)"
            )

    def horizon(self, evals_init: int, evals_per_iter: int) -> int | None:
        """Number ``T`` of whole iterations the binding count budget allows.

        Parameters
        ----------
        evals_init : int
            Evaluations the algorithm spends before its first iteration.
        evals_per_iter : int
            Evaluations per iteration.

        Returns
        -------
        int or None
            ``min(max_iters, (max_evals - evals_init) // evals_per_iter)`` over the budgets given; None if
            only a time budget is set.

        Raises
        ------
        BudgetError
            If the evaluation budget does not cover initialisation plus one iteration.
        """
        candidates = []
        if self.max_iters is not None:
            candidates.append(self.max_iters)
        if self.max_evals is not None:
            n = (self.max_evals - evals_init) // evals_per_iter
            if n < 1:
                raise BudgetError(
                    f"max_evals={self.max_evals} is too small: this algorithm needs {evals_init} evaluations "
                    f"to initialise and {evals_per_iter} per iteration; give at least "
                    f"{evals_init + evals_per_iter}"
                )
            candidates.append(n)
        return min(candidates) if candidates else None

    def to_dict(self) -> dict[str, float | int | None]:
        """Plain dictionary of the criteria."""
        return {
            "max_evals": self.max_evals,
            "max_iters": self.max_iters,
            "target": self.target,
            "max_time": self.max_time,
        }


@dataclass(frozen=True)
class Horizon:
    """Progress through a run, for schedules: ``fraction(t) = t / T`` on the binding count budget.

    Attributes
    ----------
    iterations : int or None
        ``T``; None when only a time budget bounds the run.
    max_time : float or None
        Wall-time budget [s], used for the fraction only when ``iterations`` is None.
    start : float
        ``time.perf_counter()`` at the start of the run.
    """

    iterations: int | None
    max_time: float | None = None
    start: float = 0.0

    def fraction(self, t: float) -> float:
        """Fraction of the run done at iteration ``t`` (``t / T``, clipped to [0, 1])."""
        if self.iterations is not None:
            return min(max(t / self.iterations, 0.0), 1.0)
        if self.max_time is not None:
            return min(max((time.perf_counter() - self.start) / self.max_time, 0.0), 1.0)
        raise BudgetError("this schedule needs a horizon: give max_evals, max_iters or max_time")
