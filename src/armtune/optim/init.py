"""Initial populations: uniform random and the good point set.

The good point set (GPS) of Hua and Wang places individual ``i`` at ``r_ij = frac(2 cos(2 pi j / p) i)``
in the unit cube. The I-DBO paper (eq. 12-13) uses the constant ``p = 7`` for every dimension. Since
``cos(2 pi j / 7) = cos(2 pi (7 - j) / 7)``, that choice repeats columns from ``D = 4`` on (column 4
equals column 3), and at ``D = 7`` column 7 is identically ``lb`` because ``2 cos(2 pi) = 2`` makes
every ``r_i7`` an integer. The classical construction takes ``p`` as the smallest prime ``>= 2D + 3``
(for ``D = 2`` that is 7, where both agree); it is offered as ``prime="classical"``.

The GPS is deterministic: with it, a seed no longer changes the initial population.

References
----------
L.-K. Hua and Y. Wang, *Applications of Number Theory to Numerical Analysis*, Springer, 1981.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armtune.errors import OptimizationError, PopulationSizeError

FloatArray = NDArray[np.float64]

INIT_NAMES = ("random", "good-point-set")


def _check_n(n: int) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise PopulationSizeError(f"population size must be a positive integer, got {n!r}")
    return int(n)


def random_population(n: int, lower: ArrayLike, upper: ArrayLike, rng: np.random.Generator) -> FloatArray:
    """Uniform random population ``lb + U(0,1) (ub - lb)``.

    Parameters
    ----------
    n : int
        Population size.
    lower, upper : array_like, shape (d,)
        Box bounds.
    rng : numpy.random.Generator
        Source of the draws (one ``(n, d)`` uniform draw).

    Returns
    -------
    ndarray, shape (n, d)
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    return lo + rng.random((_check_n(n), lo.size)) * (hi - lo)


def is_prime(m: int) -> bool:
    """Whether ``m`` is a prime number."""
    if m < 2:
        return False
    if m % 2 == 0:
        return m == 2
    return all(m % k for k in range(3, math.isqrt(m) + 1, 2))


def smallest_prime_at_least(m: int) -> int:
    """The smallest prime ``p >= m``."""
    p = max(int(m), 2)
    while not is_prime(p):
        p += 1
    return p


def gps_prime(dim: int, prime: str | int = "paper") -> int:
    """``p`` of the good point set: 7 (``"paper"``), smallest prime ``>= 2D+3`` (``"classical"``) or given."""
    if prime == "paper":
        return 7
    if prime == "classical":
        return smallest_prime_at_least(2 * dim + 3)
    if isinstance(prime, bool) or not isinstance(prime, (int, np.integer)) or prime < 2:
        raise OptimizationError(f"gps prime must be 'paper', 'classical' or an integer >= 2, got {prime!r}")
    return int(prime)


def good_point_set(n: int, dim: int, prime: str | int = "paper") -> FloatArray:
    """Good point set in the unit cube.

    Parameters
    ----------
    n : int
        Number of points (individuals ``i = 1..n``).
    dim : int
        Dimension ``D`` (coordinates ``j = 1..D``).
    prime : {"paper", "classical"} or int
        ``p`` in ``2 cos(2 pi j / p)``: the paper's constant 7, or the smallest prime ``>= 2D + 3``.

    Returns
    -------
    ndarray, shape (n, dim)
        ``r_ij = mod(2 cos(2 pi j / p) i, 1)`` in ``[0, 1)``.

    Notes
    -----
    Eq. (12) of the I-DBO paper; ``mod(y, 1)`` is non-negative, as MATLAB's ``mod``.
    """
    n = _check_n(n)
    p = gps_prime(dim, prime)
    j = np.arange(1, dim + 1, dtype=float)
    i = np.arange(1, n + 1, dtype=float)
    return np.mod(np.outer(i, 2.0 * np.cos(2.0 * np.pi * j / p)), 1.0)


def good_point_population(
    n: int, lower: ArrayLike, upper: ArrayLike, prime: str | int = "paper"
) -> FloatArray:
    """Good-point-set population ``lb + r (ub - lb)`` of shape ``(n, d)`` (eq. 13 of the I-DBO paper)."""
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    return lo + good_point_set(n, lo.size, prime) * (hi - lo)


def initial_population(
    method: str,
    n: int,
    lower: ArrayLike,
    upper: ArrayLike,
    rng: np.random.Generator,
    prime: str | int = "paper",
) -> FloatArray:
    """Initial population by name: ``"random"`` or ``"good-point-set"``; shape ``(n, d)``."""
    if method == "random":
        return random_population(n, lower, upper, rng)
    if method in ("good-point-set", "gps"):
        return good_point_population(n, lower, upper, prime)
    raise OptimizationError(f"unknown initialisation {method!r}; choose one of {', '.join(INIT_NAMES)}")
