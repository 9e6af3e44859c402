"""Grey wolf optimizer (Mirjalili, Mirjalili & Lewis 2014), as the reference ``GWO.m`` runs it.

Each iteration ``l = 0..T-1`` evaluates the (clipped) pack, updates the leaders alpha, beta, delta and
moves every wolf to the mean of three points pulled towards the leaders:
``A = 2 a r1 - a``, ``C = 2 r2``, ``D = |C L - x|``, ``X_k = L - A D``, ``x <- (X1 + X2 + X3) / 3``,
with ``a = 2 - 2 l / T`` and independent ``r1, r2 ~ U(0,1)`` per leader, wolf and dimension. Positions
are always replaced (no greedy selection). The last update is never evaluated, so the budget is
``N T`` evaluations.

Leaders (``leader_update``):

* ``"reference"`` (default, ``GWO.m``): the wolves are visited in order and a wolf replaces alpha if
  better than alpha; else beta if between alpha and beta; else delta if between beta and delta. A new
  alpha does *not* push the old alpha down to beta. The leaders persist across iterations.
* ``"ranked"``: the three best points seen so far (the paper's "save the first three best solutions").

References
----------
S. Mirjalili, S. M. Mirjalili, A. Lewis, "Grey wolf optimizer", Adv. Eng. Softw. 69 (2014) 46-61
(eq. 3.1-3.7).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError
from armtune.optim.base import Algorithm, clip
from armtune.optim.init import random_population
from armtune.optim.problem import Problem, order
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]


def gwo_a(frac: float) -> float:
    """The control parameter ``a = 2 - 2 l / T`` for ``frac = l / T`` (eq. 3.3)."""
    return 2.0 - 2.0 * frac


def gwo_positions(X: FloatArray, leaders: FloatArray, a: float, r1: FloatArray, r2: FloatArray) -> FloatArray:
    """New positions ``(X1 + X2 + X3) / 3`` (eq. 3.5-3.7).

    Parameters
    ----------
    X : ndarray, shape (n, d)
        Current (clipped) positions.
    leaders : ndarray, shape (3, d)
        Alpha, beta and delta positions.
    a : float
        Control parameter.
    r1, r2 : ndarray, shape (3, n, d)
        U(0,1) draws, one per leader, wolf and dimension.

    Returns
    -------
    ndarray, shape (n, d)
    """
    A = r1 * (2.0 * a)
    A -= a
    L = leaders[:, None, :]
    D = r2 * 2.0
    D *= L
    D -= X
    np.abs(D, out=D)
    D *= A
    np.subtract(L, D, out=D)
    return D.sum(axis=0) / 3.0


def update_leaders_reference(
    X: FloatArray,
    cv: FloatArray,
    fk: FloatArray,
    lead_x: FloatArray,
    lead_cv: list[float],
    lead_fk: list[float],
) -> None:
    """``GWO.m``'s sequential leader update, in place on ``lead_x`` (3, d), ``lead_cv``, ``lead_fk`` (lists).

    Wolf ``i`` becomes alpha if better than alpha; beta if alpha < wolf < beta; delta if
    alpha, beta < wolf < delta ("<" in the key order of :mod:`armtune.optim.problem`).
    """
    dcv, dfk = lead_cv[2], lead_fk[2]
    cand = np.flatnonzero((cv < dcv) | ((cv == dcv) & (fk < dfk)))
    for i in cand.tolist():
        c, k = float(cv[i]), float(fk[i])
        ac, ak, bc, bk, dc, dk = lead_cv[0], lead_fk[0], lead_cv[1], lead_fk[1], lead_cv[2], lead_fk[2]
        if c < ac or (c == ac and k < ak):
            lead_x[0], lead_cv[0], lead_fk[0] = X[i], c, k
        elif (ac < c or (ac == c and ak < k)) and (c < bc or (c == bc and k < bk)):
            lead_x[1], lead_cv[1], lead_fk[1] = X[i], c, k
        elif (bc < c or (bc == c and bk < k)) and (c < dc or (c == dc and k < dk)):
            lead_x[2], lead_cv[2], lead_fk[2] = X[i], c, k


def update_leaders_ranked(
    X: FloatArray,
    cv: FloatArray,
    fk: FloatArray,
    lead_x: FloatArray,
    lead_cv: list[float],
    lead_fk: list[float],
) -> None:
    """The three best of the leaders and the wolves (stable key order), in place."""
    allx = np.concatenate((lead_x, X))
    allcv = np.concatenate((np.asarray(lead_cv), cv))
    allfk = np.concatenate((np.asarray(lead_fk), fk))
    top = order(allcv, allfk)[:3]
    lead_x[:] = allx[top]
    lead_cv[:] = allcv[top].tolist()
    lead_fk[:] = allfk[top].tolist()


class GWO(Algorithm):
    """Grey wolf optimizer.

    Parameters
    ----------
    pop_size : int
        Pack size ``N``.
    leader_update : {"reference", "ranked"}
        See the module docstring.

    Notes
    -----
    Evaluations: ``N`` per iteration, none before the first (initial positions are evaluated by
    iteration 1). ``a`` follows the binding budget: ``a = 2 - 2 (t-1)/T`` at iteration ``t = 1..T``.
    Draws per iteration: ``random((2, 3, N, d))``, ``r1`` then ``r2``.
    """

    name: ClassVar[str] = "gwo"
    _param_names: ClassVar[tuple[str, ...]] = ("pop_size", "leader_update")

    def __init__(self, pop_size: int = 30, *, leader_update: str = "reference") -> None:
        super().__init__(pop_size)
        if leader_update not in ("reference", "ranked"):
            raise OptimizationError(
                f"GWO leader_update must be 'reference' or 'ranked', got {leader_update!r}"
            )
        self.leader_update = leader_update

    def evals_init(self) -> int:
        return 0

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._rng = rng
        self._horizon = horizon
        self._lo = np.ascontiguousarray(np.broadcast_to(problem.lower, (self.pop_size, problem.dim)))
        self._hi = np.ascontiguousarray(np.broadcast_to(problem.upper, (self.pop_size, problem.dim)))
        self.X = random_population(self.pop_size, problem.lower, problem.upper, rng)
        self.leaders = np.zeros((3, problem.dim))
        self.leader_cv = [np.inf] * 3
        self.leader_fk = [np.inf] * 3
        self._l = 0
        self._update = (
            update_leaders_reference if self.leader_update == "reference" else update_leaders_ranked
        )

    def ask(self) -> FloatArray:
        self.X = clip(self.X, self._lo, self._hi)
        return self.X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        self._update(self.X, cv, fk, self.leaders, self.leader_cv, self.leader_fk)
        T = self._horizon.iterations
        a = gwo_a(self._l / T if T is not None else self._horizon.fraction(self._l))
        r = self._rng.random((2, 3, *self.X.shape))
        self.X = gwo_positions(self.X, self.leaders, a, r[0], r[1])
        self._l += 1
        return True
