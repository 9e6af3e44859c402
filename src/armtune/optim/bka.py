"""Black-winged kite algorithm (BKA, Wang et al. 2024).

Each iteration takes the leader ``L`` (the best individual at the start of the iteration) and, for every
kite, an *attack* then a *migration*, each followed by clipping, one evaluation and greedy acceptance,
so BKA spends ``2 N`` evaluations per iteration (twice DBO's or GWO's at equal iterations; the budget
here counts evaluations, so the comparison is fair).

* Attack, ``n = 0.05 exp(-2 (t/T)^2)``: ``y + n (1 + sin r) y`` if ``p < r``, else ``y + n e y`` with
  ``e = 2 U - 1`` per dimension. A multiplicative perturbation: not translation-invariant, and no move at
  ``y = 0``.
* Migration, ``m = 2 sin(r + pi/2)``, a random individual ``s`` and a Cauchy(0,1) step ``C``:
  ``y + C (y - L)`` if ``F_i < F_s``, else ``y + C (L - m y)``.

Paper vs reference ``BKA.m``, as named options (defaults follow the paper):

====================  =================================  ======================================
option                paper (default)                    ``BKA.m``
====================  =================================  ======================================
``r_draw``            ``"per-individual"``: fresh r       ``"once"``: one r for the whole run, so
                      for each kite and iteration         the branch ``p < r`` never changes
``cauchy``            ``"per-dimension"``                 ``"scalar"``: one draw for all dimensions
``attack_noise``      ``"vector"``: ``e = 2U - 1`` per    same; ``"scalar"`` uses ``e = 2r - 1``
                      dimension (the code's reading)      (the printed formula read literally)
``random_individual`` ``"population"``: s in 1..N          ``"first-30"``: ``randi([1, 30])``
``order``             ``"synchronous"``: all attacks,     ``"sequential"``: kite by kite, so
                      then all migrations, one batch      ``F_s`` may already be updated
                      each                                this iteration
====================  =================================  ======================================

The reported best is the best point evaluated (``BKA.m`` reports a leader that can lag one iteration;
that reporting quirk is not reproduced).

References
----------
J. Wang, W. Wang, X. Hu, L. Qiu, H. Zang, "Black-winged kite algorithm: a nature-inspired meta-heuristic
for solving benchmark functions and engineering problems", Artif. Intell. Rev. 57 (2024) 98
(eq. 5-7).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from armtune.errors import PopulationSizeError
from armtune.optim.base import Algorithm, check_choices, check_unit_interval, clip
from armtune.optim.init import random_population
from armtune.optim.problem import Problem, argbest
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]


def attack_factor(frac: float) -> float:
    """``n = 0.05 exp(-2 (t/T)^2)`` for ``frac = t/T`` (eq. 5)."""
    return 0.05 * math.exp(-2.0 * frac * frac)


def bka_attack(y: FloatArray, n: float, r: FloatArray, p: float, e: FloatArray) -> FloatArray:
    """Attacking behaviour (eq. 5).

    Parameters
    ----------
    y : ndarray, shape (k, d)
        Current positions.
    n : float
        Attack factor.
    r : ndarray, shape (k,)
        The kites' random numbers ``r``.
    p : float
        Threshold, 0.9.
    e : ndarray, shape (k, d) or (k, 1)
        ``2U - 1`` draws (or ``2r - 1``).

    Returns
    -------
    ndarray, shape (k, d)
        ``y + n (1 + sin r) y`` where ``p < r``, else ``y + n e y`` (not clipped).
    """
    sin_branch = (p < r)[:, None]
    return np.where(sin_branch, y + (n * (1.0 + np.sin(r)))[:, None] * y, y + n * e * y)


def bka_migrate(
    y: FloatArray, leader: FloatArray, first_better: NDArray[np.bool_], C: FloatArray, m: FloatArray
) -> FloatArray:
    """Migration behaviour (eq. 6-7).

    Parameters
    ----------
    y : ndarray, shape (k, d)
        The migrating kites.
    leader : ndarray, shape (d,)
        Leader ``L`` of the iteration.
    first_better : ndarray of bool, shape (k,)
        ``F_i < F_s`` (kite better than its random partner).
    C : ndarray, shape (k, d) or (k, 1)
        Cauchy(0,1) steps.
    m : ndarray, shape (k,)
        ``2 sin(r + pi/2)``.

    Returns
    -------
    ndarray, shape (k, d)
        ``y + C (y - L)`` where ``first_better``, else ``y + C (L - m y)`` (not clipped).
    """
    return np.where(first_better[:, None], y + C * (y - leader), y + C * (leader - m[:, None] * y))


def cauchy_from_uniform(u: FloatArray) -> FloatArray:
    """Cauchy(0,1) variates ``tan(pi (u - 0.5))`` from U(0,1) draws (as ``BKA.m``)."""
    return np.tan(np.pi * (u - 0.5))


class BKA(Algorithm):
    """Black-winged kite algorithm.

    Parameters
    ----------
    pop_size : int
        Population ``N``.
    p : float
        Attack threshold, 0.9.
    r_draw, cauchy, attack_noise, random_individual, order : str
        Paper / reference-code choices; see the module docstring.

    Notes
    -----
    Evaluations: ``N`` at initialisation, ``2 N`` per iteration. Draws per iteration, made at its start
    in this order: ``r`` (``N`` values, unless ``r_draw="once"``), the attack noise ``random((N, d))``
    (unless ``attack_noise="scalar"``), the partners ``s = integers(0, N or 30, N)``, the Cauchy
    uniforms ``random((N, d))`` (or ``(N, 1)`` when scalar). Both orders use the same draws.
    """

    name: ClassVar[str] = "bka"

    def __init__(
        self,
        pop_size: int = 30,
        *,
        p: float = 0.9,
        r_draw: str = "per-individual",
        cauchy: str = "per-dimension",
        attack_noise: str = "vector",
        random_individual: str = "population",
        order: str = "synchronous",
    ) -> None:
        super().__init__(pop_size)
        check_choices(
            "BKA",
            (
                ("r_draw", r_draw, ("per-individual", "once")),
                ("cauchy", cauchy, ("per-dimension", "scalar")),
                ("attack_noise", attack_noise, ("vector", "scalar")),
                ("random_individual", random_individual, ("population", "first-30")),
                ("order", order, ("synchronous", "sequential")),
            ),
        )
        check_unit_interval("BKA", (("p", p),))
        if random_individual == "first-30" and self.pop_size < 30:
            raise PopulationSizeError(
                f"BKA random_individual='first-30' (BKA.m's randi([1,30])) needs pop_size >= 30, got "
                f"{self.pop_size}; use random_individual='population'"
            )
        self.p = float(p)
        self.r_draw, self.cauchy, self.attack_noise = r_draw, cauchy, attack_noise
        self.random_individual, self.order = random_individual, order

    def evals_per_iter(self) -> int:
        return 2 * self.pop_size

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._rng = rng
        self._horizon = horizon
        self._problem = problem
        self._lo, self._hi = problem.lower, problem.upper
        self._t = 0
        self._phase = "init"
        self._r_once = rng.random() if self.r_draw == "once" else None
        self._pending: FloatArray | None = None

    def _draw(self) -> None:
        """Draws and schedule of iteration ``t`` (see the class Notes)."""
        rng, N, d = self._rng, self.pop_size, self._problem.dim
        t = self._t + 1
        T = self._horizon.iterations
        self._n = attack_factor(t / T if T is not None else self._horizon.fraction(t))
        r = np.full(N, self._r_once) if self._r_once is not None else rng.random(N)
        self._r = r
        self._e = (
            2.0 * rng.random((N, d)) - 1.0 if self.attack_noise == "vector" else (2.0 * r - 1.0)[:, None]
        )
        self._s = rng.integers(0, N if self.random_individual == "population" else 30, N)
        self._C = cauchy_from_uniform(rng.random((N, d) if self.cauchy == "per-dimension" else (N, 1)))
        self._m = 2.0 * np.sin(r + 0.5 * np.pi)
        self._leader = self.Y[argbest(self.cv, self.fk)].copy()
        self._i = 0

    def _attack(self, rows: slice) -> FloatArray:
        return clip(
            bka_attack(self.Y[rows], self._n, self._r[rows], self.p, self._e[rows]), self._lo, self._hi
        )

    def _migrate(self, rows: slice) -> FloatArray:
        s = self._s[rows]
        ci, fi, cs, fs = self.cv[rows], self.fk[rows], self.cv[s], self.fk[s]
        first_better = (ci < cs) | ((ci == cs) & (fi < fs))
        y = bka_migrate(self.Y[rows], self._leader, first_better, self._C[rows], self._m[rows])
        return clip(y, self._lo, self._hi)

    def ask(self) -> FloatArray:
        if self._phase == "init":
            self._pending = random_population(self.pop_size, self._lo, self._hi, self._rng)
            return self._pending
        rows = slice(None) if self.order == "synchronous" else slice(self._i, self._i + 1)
        self._rows = rows
        self._pending = self._attack(rows) if self._phase == "attack" else self._migrate(rows)
        return self._pending

    def _accept(self, rows: slice, X: FloatArray, cv: FloatArray, fk: FloatArray) -> None:
        old_cv, old_fk = self.cv[rows], self.fk[rows]
        imp = (cv < old_cv) | ((cv == old_cv) & (fk < old_fk))
        self.Y[rows] = np.where(imp[:, None], X, self.Y[rows])
        self.cv[rows] = np.where(imp, cv, old_cv)
        self.fk[rows] = np.where(imp, fk, old_fk)

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        X = self._pending
        assert X is not None
        if self._phase == "init":
            self.Y, self.cv, self.fk = X.copy(), cv.copy(), fk.copy()
            self._phase = "attack"
            self._draw()
            return True
        self._accept(self._rows, X, cv, fk)
        if self.order == "synchronous":
            if self._phase == "attack":
                self._phase = "migrate"
                return False
        else:
            if self._phase == "attack":
                self._phase = "migrate"
                return False
            self._i += 1
            if self._i < self.pop_size:
                self._phase = "attack"
                return False
        self._t += 1
        self._phase = "attack"
        self._draw()
        return True
