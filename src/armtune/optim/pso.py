"""Particle swarm optimisation with a linearly decreasing inertia weight (Shi & Eberhart 1998).

``v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x)``, clamped to ``+-v_max``, then ``x <- clip(x + v)``;
``w`` falls linearly from 0.9 to 0.4 over the binding budget; ``c1 = c2 = 2``; ``v_max`` is 20 % of the
box width; velocities start at zero.

References
----------
J. Kennedy, R. Eberhart, "Particle swarm optimization", Proc. ICNN'95 (1995) 1942-1948.
Y. Shi, R. Eberhart, "A modified particle swarm optimizer", Proc. IEEE ICEC (1998) 69-73.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from armtune.optim.base import Algorithm, check_positive, clip
from armtune.optim.init import random_population
from armtune.optim.problem import Problem, argbest
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]


def pso_velocity(
    v: FloatArray,
    x: FloatArray,
    pbest: FloatArray,
    gbest: FloatArray,
    w: float,
    c1: float,
    c2: float,
    r1: FloatArray,
    r2: FloatArray,
    vmax: FloatArray,
) -> FloatArray:
    """New velocities ``clip(w v + c1 r1 (pbest - x) + c2 r2 (gbest - x), -vmax, vmax)``.

    Parameters
    ----------
    v, x, pbest : ndarray, shape (n, d)
        Velocities, positions and personal bests of the particles.
    gbest : ndarray, shape (d,)
        The swarm's best position.
    w, c1, c2 : float
        Inertia weight and acceleration coefficients.
    r1, r2 : ndarray, shape (n, d)
        U(0,1) draws.
    vmax : ndarray, shape (d,)
        Velocity limit.
    """
    return clip(w * v + c1 * r1 * (pbest - x) + c2 * r2 * (gbest - x), -vmax, vmax)


class PSO(Algorithm):
    """Global-best particle swarm with linearly decreasing inertia.

    Parameters
    ----------
    pop_size : int
        Swarm size ``N``.
    w_start, w_end : float
        Inertia weight at the start and at the end of the run.
    c1, c2 : float
        Cognitive and social coefficients.
    vmax_frac : float
        Velocity limit as a fraction of the box width.

    Notes
    -----
    Evaluations: ``N`` at initialisation and per iteration. ``w = w_start - (w_start - w_end) t/T``
    at iteration ``t = 1..T``. Draws per iteration: ``random((2, N, d))``.
    """

    name: ClassVar[str] = "pso"

    def __init__(
        self,
        pop_size: int = 30,
        *,
        w_start: float = 0.9,
        w_end: float = 0.4,
        c1: float = 2.0,
        c2: float = 2.0,
        vmax_frac: float = 0.2,
    ) -> None:
        super().__init__(pop_size)
        check_positive("PSO", (("c1", c1), ("c2", c2), ("vmax_frac", vmax_frac)))
        self.w_start, self.w_end = float(w_start), float(w_end)
        self.c1, self.c2, self.vmax_frac = float(c1), float(c2), float(vmax_frac)

    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._rng = rng
        self._horizon = horizon
        self._lo, self._hi = problem.lower, problem.upper
        self._vmax = self.vmax_frac * (problem.upper - problem.lower)
        self._t = 0
        self._init = True

    def ask(self) -> FloatArray:
        if self._init:
            self.X = random_population(self.pop_size, self._lo, self._hi, self._rng)
            self.V = np.zeros_like(self.X)
            return self.X
        t = self._t + 1
        T = self._horizon.iterations
        frac = min(t / T, 1.0) if T is not None else self._horizon.fraction(t)
        w = self.w_start - (self.w_start - self.w_end) * frac
        r = self._rng.random((2, *self.X.shape))
        self.V = pso_velocity(self.V, self.X, self.P, self.gbest, w, self.c1, self.c2, r[0], r[1], self._vmax)
        self.X = clip(self.X + self.V, self._lo, self._hi)
        return self.X

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        if self._init:
            self.P, self.cv_p, self.f_p = self.X.copy(), cv.copy(), fk.copy()
            self._init = False
        else:
            imp = (cv < self.cv_p) | ((cv == self.cv_p) & (fk < self.f_p))
            self.P = np.where(imp[:, None], self.X, self.P)
            self.cv_p = np.where(imp, cv, self.cv_p)
            self.f_p = np.where(imp, fk, self.f_p)
            self._t += 1
        self.gbest = self.P[argbest(self.cv_p, self.f_p)].copy()
        return True
