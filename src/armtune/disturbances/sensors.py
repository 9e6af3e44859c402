"""The sensor model: Gaussian noise on the measured ``q`` and ``qd``, and uniform quantisation.

The controller sees ``quantize(x + noise, quantum)`` (:func:`measure`); :func:`quantize_value` is the
compiled rounding rule (to nearest, halves to even) that the kernel and the reference engine call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armtune.disturbances._checks import (
    _check_batch,
    _check_int,
    _check_rng,
    _check_vector,
)
from armtune.errors import DisturbanceError


def measurement_noise(
    rng: np.random.Generator,
    *,
    T: int,
    n: int,
    q_std: float | np.ndarray,
    qd_std: float | np.ndarray,
    batch: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """White Gaussian noise for the measured joint positions and velocities.

    Parameters
    ----------
    rng : numpy.random.Generator
    T : int
        Number of samples.
    n : int
        Number of joints.
    q_std : float or ndarray, shape (n,)
        Standard deviation of the position noise [rad].
    qd_std : float or ndarray, shape (n,)
        Standard deviation of the velocity noise [rad/s].
    batch : int, optional
        Number of independent realisations; ``None`` gives one without the batch axis.

    Returns
    -------
    q_noise, qd_noise : ndarray, shape (T, n) or (batch, T, n)
        Noise added to the measured ``q`` [rad] and ``qd`` [rad/s].
    """
    rng = _check_rng(rng)
    T = _check_int(T, "T (number of samples)", 1)
    n = _check_int(n, "n (number of joints)", 1)
    sq = _check_vector(q_std, "q_std", n, "rad")
    sqd = _check_vector(qd_std, "qd_std", n, "rad/s")
    B = _check_batch(batch)
    z = rng.standard_normal((1 if B is None else B, 2, T, n))
    q_noise, qd_noise = z[:, 0] * sq, z[:, 1] * sqd
    return (q_noise[0], qd_noise[0]) if B is None else (q_noise, qd_noise)


@njit
def quantize_value(x: float, quantum: float) -> float:
    """The quantisation rule, for one value: ``rint(x / quantum) * quantum``, ``x`` where ``quantum`` is 0.

    The one copy of the rule: :func:`quantize` applies it to arrays, and the simulation kernel and
    the reference engine call it (through :mod:`armtune.control.laws`) on every measured sample.
    Rounding is to the nearest integer, halves to even (IEEE round-to-nearest).
    """
    if quantum > 0.0:
        return np.rint(x / quantum) * quantum
    return x


@njit(cache=True)
def _quantize_into(x: np.ndarray, quantum: np.ndarray, out: np.ndarray) -> None:
    for i in range(x.size):
        out[i] = quantize_value(x[i], quantum[i])


def quantize(x: np.ndarray | float, quantum: np.ndarray | float) -> np.ndarray:
    """Uniform quantisation ``round(x / quantum) * quantum``, the identity where ``quantum == 0``.

    Rounding is to the nearest integer, halves to even (:func:`quantize_value`, IEEE
    round-to-nearest), so ``|quantize(x) - x| <= quantum / 2`` and
    ``quantize(quantize(x)) == quantize(x)``.

    Parameters
    ----------
    x : ndarray, shape (..., n)
        Values [rad or rad/s].
    quantum : float or ndarray, shape (n,)
        Step per joint (broadcast against the last axis), non-negative.

    Returns
    -------
    ndarray, shape of ``x``
    """
    x = np.asarray(x, dtype=float)
    qt = np.asarray(quantum, dtype=float)
    if not np.all(np.isfinite(qt)) or np.any(qt < 0.0):
        raise DisturbanceError(f"quantum must be finite and non-negative, got {quantum!r}")
    xb, qb = np.broadcast_arrays(x, qt)
    flat = np.ascontiguousarray(xb).reshape(-1)
    out = np.empty_like(flat)
    _quantize_into(flat, np.ascontiguousarray(qb).reshape(-1), out)
    return out.reshape(xb.shape)


def measure(x: np.ndarray, noise: np.ndarray, quantum: np.ndarray | float) -> np.ndarray:
    """The sensor model: ``quantize(x + noise, quantum)``, noise first, so readings lie on the grid.

    This is the reference of what the simulator feeds the controller from the true state ``x``.

    Parameters
    ----------
    x : ndarray, shape (..., n)
        True joint positions [rad] or velocities [rad/s].
    noise : ndarray, broadcastable to ``x``
        Additive noise [rad or rad/s].
    quantum : float or ndarray, shape (n,)
        Quantisation step (0 for none).
    """
    return quantize(np.asarray(x, dtype=float) + np.asarray(noise, dtype=float), quantum)


def encoder_quantum(bits: int) -> float:
    """Angle step of an absolute encoder with ``bits`` bits per revolution, ``2 pi / 2^bits`` [rad]."""
    bits = _check_int(bits, "bits", 1)
    return 2.0 * np.pi / 2.0**bits
