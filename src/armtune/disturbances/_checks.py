"""Argument checks shared by the disturbance generators and the model mismatch (one-line errors)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from armtune._io import fmt
from armtune.errors import DisturbanceError

Space = Literal["force", "moment"]
Shape = Literal["rect", "half_sine", "raised_cosine"]
_SPACES = {"force": slice(0, 3), "moment": slice(3, 6)}
_SHAPES = ("rect", "half_sine", "raised_cosine")


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise DisturbanceError(
            f"rng must be a numpy.random.Generator, got {type(rng).__name__}; pass "
            "numpy.random.default_rng(seed) (there is no default, so that every draw is reproducible)"
        )
    return rng


def _check_int(value: object, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < minimum:
        raise DisturbanceError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_float(value: object, name: str, *, positive: bool = False, unit: str = "") -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DisturbanceError(f"{name} must be a number{unit and f' [{unit}]'}, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or (positive and x == 0.0):
        sign = "positive" if positive else "non-negative"
        raise DisturbanceError(f"{name} must be a finite {sign} number{unit and f' [{unit}]'}, got {value!r}")
    return x


def _check_dt(dt: object) -> float:
    return _check_float(dt, "dt (the control period)", positive=True, unit="s")


def _check_batch(batch: object) -> int | None:
    return None if batch is None else _check_int(batch, "batch", 1)


def _check_range(value: object, name: str, unit: str) -> tuple[float, float]:
    """A fixed value or a (low, high) pair, both finite and non-negative."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape == ():
        arr = np.array([arr, arr])
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.any(arr < 0.0) or arr[0] > arr[1]:
        raise DisturbanceError(
            f"{name} must be a non-negative number or a (low, high) pair with low <= high [{unit}], "
            f"got {value!r}"
        )
    return float(arr[0]), float(arr[1])


def _check_vector(value: object, name: str, size: int, unit: str, *, positive: bool = False) -> np.ndarray:
    """A scalar (broadcast) or a vector of length ``size``, finite and non-negative."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise DisturbanceError(f"{name} must be numeric [{unit}], got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise DisturbanceError(f"{name} must be a scalar or have shape ({size},) [{unit}], got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0) or (positive and np.any(arr == 0.0)):
        kind = "positive" if positive else "non-negative"
        raise DisturbanceError(f"{name} must be finite and {kind} [{unit}], got {arr}")
    return arr


def _check_space(space: object) -> slice:
    if space not in _SPACES:
        raise DisturbanceError(f"space must be 'force' (N) or 'moment' (N m), got {space!r}")
    return _SPACES[space]  # type: ignore[index]


def _check_direction(direction: object) -> np.ndarray | None:
    if direction is None:
        return None
    d = np.asarray(direction, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0.0:
        raise DisturbanceError(f"direction must be a finite non-zero 3-vector or None, got {direction!r}")
    return d / np.linalg.norm(d)


def _width_samples(width: object, dt: float, name: str = "width") -> int:
    w = _check_float(width, name, positive=True, unit="s")
    return max(1, round(w / dt))


def _directions(rng: np.random.Generator, count: int, fixed: np.ndarray | None) -> np.ndarray:
    """``count`` unit 3-vectors, uniform on the sphere unless a fixed direction is given."""
    if fixed is not None:
        return np.tile(fixed, (count, 1))
    v = rng.standard_normal((count, 3))
    norms = np.linalg.norm(v, axis=1)
    while np.any(norms == 0.0):  # probability zero; keeps the division exact
        bad = norms == 0.0
        v[bad] = rng.standard_normal((int(bad.sum()), 3))
        norms = np.linalg.norm(v, axis=1)
    return v / norms[:, None]


def _uniform(rng: np.random.Generator, lo: float, hi: float, size: int) -> np.ndarray:
    return np.full(size, lo) if lo == hi else rng.uniform(lo, hi, size)


def _stack(draw, batch: int | None) -> np.ndarray:
    """Realisations drawn one after another; realisation 0 of a batch equals the unbatched draw."""
    if batch is None:
        return draw()
    return np.stack([draw() for _ in range(batch)])


def _horizon(T: object, dt: object) -> tuple[int, float]:
    return _check_int(T, "T (number of samples)", 1), _check_dt(dt)


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(fmt(v, 3, nan="nan") for v in values) + "]"
