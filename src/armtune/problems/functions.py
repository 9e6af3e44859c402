"""Classic unconstrained benchmark functions (vectorised, any dimension, 30 by default) with optima.

Most have their optimum at the origin, which favours any algorithm whose moves are multiplicative about
the origin: DBO's spawning and foraging areas ``X (1 -+ R)`` shrink towards 0 whatever the problem. The
*shifted* variants ``f(x - o)`` move the optimum to a fixed point ``o`` inside the box, so that bias
shows (compare ``sphere`` with ``shifted-sphere``).

References
----------
X. Yao, Y. Liu, G. Lin, "Evolutionary programming made faster", IEEE Trans. Evol. Comput. 3 (1999)
82-102 (F1-F13); M. Jamil, X.-S. Yang, "A literature survey of benchmark functions for global
optimisation problems", Int. J. Math. Model. Numer. Optim. 4 (2013) 150-194.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError
from armtune.optim.problem import Problem

FloatArray = NDArray[np.float64]

#: Seed of the fixed shift vectors of the shifted variants (a constant, not a global generator).
SHIFT_SEED = 20250331
SCHWEFEL_X = 420.9687463


def sphere(X: FloatArray) -> FloatArray:
    """``sum x^2``; optimum 0 at 0."""
    return np.sum(X * X, axis=1)


def rosenbrock(X: FloatArray) -> FloatArray:
    """``sum 100 (x_{i+1} - x_i^2)^2 + (x_i - 1)^2``; optimum 0 at 1."""
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (X[:, :-1] - 1.0) ** 2, axis=1)


def rastrigin(X: FloatArray) -> FloatArray:
    """``10 d + sum x^2 - 10 cos(2 pi x)``; optimum 0 at 0."""
    return 10.0 * X.shape[1] + np.sum(X * X - 10.0 * np.cos(2.0 * np.pi * X), axis=1)


def ackley(X: FloatArray) -> FloatArray:
    """``-20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos 2 pi x) + 20 + e``; optimum 0 at 0."""
    return (
        -20.0 * np.exp(-0.2 * np.sqrt(np.mean(X * X, axis=1)))
        - np.exp(np.mean(np.cos(2.0 * np.pi * X), axis=1))
        + 20.0
        + np.e
    )


def griewank(X: FloatArray) -> FloatArray:
    """``1 + sum x^2 / 4000 - prod cos(x_i / sqrt(i))``; optimum 0 at 0."""
    i = np.sqrt(np.arange(1, X.shape[1] + 1))
    return 1.0 + np.sum(X * X, axis=1) / 4000.0 - np.prod(np.cos(X / i), axis=1)


def schwefel(X: FloatArray) -> FloatArray:
    """Schwefel 2.26, ``418.9829 d - sum x sin(sqrt|x|)``; optimum about 0 at ``x_i = 420.9687``."""
    return 418.9828872724338 * X.shape[1] - np.sum(X * np.sin(np.sqrt(np.abs(X))), axis=1)


def schwefel_1_2(X: FloatArray) -> FloatArray:
    """Schwefel 1.2, ``sum_i (sum_{j<=i} x_j)^2``; optimum 0 at 0."""
    return np.sum(np.cumsum(X, axis=1) ** 2, axis=1)


def schwefel_2_22(X: FloatArray) -> FloatArray:
    """Schwefel 2.22, ``sum |x| + prod |x|``; optimum 0 at 0."""
    A = np.abs(X)
    return np.sum(A, axis=1) + np.prod(A, axis=1)


def step(X: FloatArray) -> FloatArray:
    """Step, ``sum floor(x + 0.5)^2``; optimum 0 on ``[-0.5, 0.5)^d``."""
    return np.sum(np.floor(X + 0.5) ** 2, axis=1)


def zakharov(X: FloatArray) -> FloatArray:
    """``sum x^2 + (sum 0.5 i x_i)^2 + (sum 0.5 i x_i)^4``; optimum 0 at 0."""
    s = np.sum(0.5 * np.arange(1, X.shape[1] + 1) * X, axis=1)
    return np.sum(X * X, axis=1) + s**2 + s**4


def levy(X: FloatArray) -> FloatArray:
    """Levy function; optimum 0 at 1."""
    W = 1.0 + (X - 1.0) / 4.0
    w0, wd, wi = W[:, 0], W[:, -1], W[:, :-1]
    return (
        np.sin(np.pi * w0) ** 2
        + np.sum((wi - 1.0) ** 2 * (1.0 + 10.0 * np.sin(np.pi * wi + 1.0) ** 2), axis=1)
        + (wd - 1.0) ** 2 * (1.0 + np.sin(2.0 * np.pi * wd) ** 2)
    )


def alpine(X: FloatArray) -> FloatArray:
    """Alpine 1, ``sum |x sin x + 0.1 x|``; optimum 0 at 0."""
    return np.sum(np.abs(X * np.sin(X) + 0.1 * X), axis=1)


@dataclass(frozen=True)
class _Spec:
    fn: Callable[[FloatArray], FloatArray]
    lower: float
    upper: float
    x_opt: float


_FUNCTIONS: dict[str, _Spec] = {
    "sphere": _Spec(sphere, -100.0, 100.0, 0.0),
    "rosenbrock": _Spec(rosenbrock, -30.0, 30.0, 1.0),
    "rastrigin": _Spec(rastrigin, -5.12, 5.12, 0.0),
    "ackley": _Spec(ackley, -32.0, 32.0, 0.0),
    "griewank": _Spec(griewank, -600.0, 600.0, 0.0),
    "schwefel": _Spec(schwefel, -500.0, 500.0, SCHWEFEL_X),
    "schwefel-1.2": _Spec(schwefel_1_2, -100.0, 100.0, 0.0),
    "schwefel-2.22": _Spec(schwefel_2_22, -10.0, 10.0, 0.0),
    "step": _Spec(step, -100.0, 100.0, 0.0),
    "zakharov": _Spec(zakharov, -5.0, 10.0, 0.0),
    "levy": _Spec(levy, -10.0, 10.0, 1.0),
    "alpine": _Spec(alpine, -10.0, 10.0, 0.0),
}


class BenchmarkFunction(Problem):
    """An unconstrained benchmark function as a :class:`Problem`, optionally shifted.

    Parameters
    ----------
    name : str
        One of :func:`function_names` (without the ``shifted-`` prefix).
    dim : int
        Dimension (30 by default).
    shift : bool or array_like, optional
        ``True``: the fixed shift ``o`` (seeded by :data:`SHIFT_SEED`, inside 40 % of the half-width
        around the centre, so ``x_opt + o`` stays in the box); or an explicit shift of shape ``(dim,)``.
        The shifted function is ``f(x - o)``.
    """

    def __init__(self, name: str, dim: int = 30, shift: bool | FloatArray = False) -> None:
        if name not in _FUNCTIONS:
            raise OptimizationError(
                f"unknown benchmark function {name!r}; choose one of {', '.join(_FUNCTIONS)}"
            )
        if isinstance(dim, bool) or int(dim) != dim or dim < 2:
            raise OptimizationError(f"dimension must be an integer >= 2, got {dim!r}")
        spec = _FUNCTIONS[name]
        d = int(dim)
        if shift is True:
            half = 0.5 * (spec.upper - spec.lower)
            o = np.random.default_rng(SHIFT_SEED).uniform(-0.4, 0.4, d) * half
            o = np.clip(o, spec.lower - spec.x_opt, spec.upper - spec.x_opt)
        elif shift is False or shift is None:
            o = np.zeros(d)
        else:
            o = np.asarray(shift, dtype=float).reshape(-1)
            if o.shape != (d,):
                raise OptimizationError(f"shift must have shape ({d},), got {o.shape}")
        self.fn = spec.fn
        self.shift = o
        x_opt = np.full(d, spec.x_opt) + o
        super().__init__(
            np.full(d, spec.lower),
            np.full(d, spec.upper),
            name=("shifted-" if np.any(o != 0) else "") + name,
            x_opt=x_opt,
            f_opt=float(spec.fn(np.full((1, d), spec.x_opt))[0]),
        )

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self.fn(X - self.shift), np.zeros((X.shape[0], 0))


def function_names() -> tuple[str, ...]:
    """Names accepted by :func:`benchmark_function` (each also as ``shifted-<name>``)."""
    return tuple(_FUNCTIONS)


def benchmark_function(name: str, dim: int = 30) -> BenchmarkFunction:
    """A benchmark by name; ``"shifted-<name>"`` gives the shifted variant."""
    key = str(name).lower()
    if key.startswith("shifted-"):
        return BenchmarkFunction(key[len("shifted-") :], dim, shift=True)
    return BenchmarkFunction(key, dim)
