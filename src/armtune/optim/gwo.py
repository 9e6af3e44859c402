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

The move (with its clipping) and the reference leader update are compiled with Numba
(:mod:`armtune.optim._kernels`, where the measured speed-up is noted), in the operation order of the
former NumPy expressions, so seeded results are unchanged bit for bit.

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
from armtune.optim import _kernels as K
from armtune.optim.base import Algorithm, check_choices, clip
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

    Notes
    -----
    Compiled (:func:`armtune.optim._kernels.gwo_positions`), in the operation order of
    ``L - (2 a r1 - a) |2 r2 L - X|`` summed over the leaders and divided by 3.
    """
    X = _f64(X)
    n, d = X.shape
    out = np.empty((n, d))
    K.gwo_positions(X, _f64(leaders, (3, d)), float(a), _f64(r1, (3, n, d)), _f64(r2, (3, n, d)), out)
    return out


def _f64(a: object, shape: tuple[int, ...] | None = None) -> FloatArray:
    """``a`` as a C-contiguous float64 array (broadcast to ``shape`` when given), the kernels' input type."""
    a = np.asarray(a, dtype=np.float64)
    if shape is not None and a.shape != shape:
        a = np.broadcast_to(a, shape)
    return np.ascontiguousarray(a)


#: The ``leader_update`` rules (module notes).
LEADER_UPDATES = ("reference", "ranked")


def update_leaders(
    X: FloatArray,
    cv: FloatArray,
    fk: FloatArray,
    lead_x: FloatArray,
    lead_cv: list[float],
    lead_fk: list[float],
    rule: str = "reference",
) -> None:
    """Update the leaders with the wolves ``X`` ``(n, d)`` and their keys, in place.

    Parameters
    ----------
    X : ndarray, shape (n, d)
        The wolves, in the order ``GWO.m`` visits them.
    cv, fk : ndarray, shape (n,)
        Their comparison keys (violation, fitness; :mod:`armtune.optim.problem`).
    lead_x : ndarray, shape (3, d)
        Alpha, beta and delta, overwritten (a float array).
    lead_cv, lead_fk : list of float, length 3
        Their keys, overwritten.
    rule : {"reference", "ranked"}
        ``"reference"``, ``GWO.m``'s sequential update: wolf ``i`` becomes alpha if better than alpha;
        beta if alpha < wolf < beta; delta if alpha, beta < wolf < delta ("<" in the key order),
        compiled (:func:`armtune.optim._kernels.gwo_leaders_reference`). ``"ranked"``: the three best
        of the leaders and the wolves (stable key order).
    """
    if rule == "reference":
        lc, lf = np.array(lead_cv, dtype=np.float64), np.array(lead_fk, dtype=np.float64)
        K.gwo_leaders_reference(_f64(X), _f64(cv), _f64(fk), lead_x, lc, lf)
        lead_cv[:] = lc.tolist()
        lead_fk[:] = lf.tolist()
        return
    check_choices("GWO", (("leader_update", rule, LEADER_UPDATES),))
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

    def __init__(self, pop_size: int = 30, *, leader_update: str = "reference") -> None:
        super().__init__(pop_size)
        if leader_update not in LEADER_UPDATES:
            raise OptimizationError(
                f"GWO leader_update must be one of {LEADER_UPDATES}, got {leader_update!r}"
            )
        self.leader_update = leader_update

    def evals_init(self) -> int:
        return 0

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._rng = rng
        self._horizon = horizon
        self._lo = np.ascontiguousarray(np.broadcast_to(problem.lower, (self.pop_size, problem.dim)))
        self._hi = np.ascontiguousarray(np.broadcast_to(problem.upper, (self.pop_size, problem.dim)))
        self._lo1, self._hi1 = _f64(problem.lower), _f64(problem.upper)
        self.X = random_population(self.pop_size, problem.lower, problem.upper, rng)
        self._clipped = False
        self.leaders = np.zeros((3, problem.dim))
        self.leader_cv = [np.inf] * 3
        self.leader_fk = [np.inf] * 3
        self._lead_cv = np.full(3, np.inf)
        self._lead_fk = np.full(3, np.inf)
        self._l = 0
        self._reference = self.leader_update == "reference"

    def ask(self) -> FloatArray:
        if not self._clipped:  # the initial population; later positions are clipped by the move kernel
            self.X = clip(self.X, self._lo, self._hi)
            self._clipped = True
        return self.X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        if self._reference:
            K.gwo_leaders_reference(self.X, _f64(cv), _f64(fk), self.leaders, self._lead_cv, self._lead_fk)
            self.leader_cv, self.leader_fk = self._lead_cv.tolist(), self._lead_fk.tolist()
        else:
            update_leaders(self.X, cv, fk, self.leaders, self.leader_cv, self.leader_fk, "ranked")
        T = self._horizon.iterations
        a = gwo_a(self._l / T if T is not None else self._horizon.fraction(self._l))
        r = self._rng.random((2, 3, *self.X.shape))
        X = np.empty(self.X.shape)
        K.gwo_step(self.X, self.leaders, a, r, self._lo1, self._hi1, X)
        self.X = X
        self._l += 1
        return True
