"""Flange wrench generators: steps, impulses, band-limited noise and Poisson bumps.

Wrenches act *on* the flange: force [N] then moment [N m], world-aligned axes, the moment about the
flange origin (the convention of :mod:`armtune.robot.pinocchio`). The simulator maps sample ``k``
through ``J(q)^T`` of the actual state and holds it over control step ``k`` (zero-order hold), so the
impulse a signal delivers is ``sum_k w_k dt``. Every draw comes from the caller's generator.

The generators share these parameters:

* ``rng`` (:class:`numpy.random.Generator`): the source of every draw;
* ``T`` (int): the number of samples; ``dt`` (float): the control period [s];
* ``space`` (``"force"`` or ``"moment"``): which half of the wrench the signal loads;
* ``direction`` (ndarray, shape (3,), optional): a fixed direction (normalised) instead of a random
  one uniform on the unit sphere;
* ``batch`` (int, optional): the number of independent realisations; ``None`` gives one without the
  batch axis.

and return the flange wrench samples [N, N m], an ndarray of shape (T, 6), or (batch, T, 6) with
``batch``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from armtune.disturbances._checks import (
    _SHAPES,
    Shape,
    Space,
    _check_batch,
    _check_direction,
    _check_float,
    _check_int,
    _check_range,
    _check_rng,
    _check_space,
    _check_vector,
    _directions,
    _horizon,
    _stack,
    _uniform,
    _width_samples,
)
from armtune.errors import DisturbanceError

#: Names of the six wrench components, in the order of the last axis of every wrench array.
WRENCH_LABELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def pulse_profile(shape: Shape, m: int) -> np.ndarray:
    """Unit-peak pulse of ``m`` samples, shape (m,), sampled at the midpoints of the control steps.

    ``"rect"`` is 1 throughout, ``"half_sine"`` is ``sin(pi s)`` and ``"raised_cosine"`` is
    ``(1 - cos(2 pi s)) / 2`` at ``s = (i + 1/2) / m``: the value held over step ``i`` is the
    continuous shape at the step's midpoint (so the sampled peak of an even-length pulse is slightly
    below 1).
    """
    m = _check_int(m, "pulse length m", 1)
    s = (np.arange(m) + 0.5) / m
    if shape == "rect":
        return np.ones(m)
    if shape == "half_sine":
        return np.sin(np.pi * s)
    if shape == "raised_cosine":
        return 0.5 * (1.0 - np.cos(2.0 * np.pi * s))
    raise DisturbanceError(f"shape must be one of {_SHAPES}, got {shape!r}")


def _pulse_train(
    T: int, cols: slice, onsets: np.ndarray, profiles: Sequence[np.ndarray], vectors: np.ndarray
) -> np.ndarray:
    """The sum of pulses on a wrench (T, 6): pulse ``i`` is ``profiles[i][:, None] * vectors[i]`` (3,)
    on the columns ``cols`` from sample ``onsets[i]`` on, cut at the end of the horizon."""
    out = np.zeros((T, 6))
    for k0, profile, vec in zip(onsets.astype(int), profiles, vectors, strict=True):
        k1 = min(T, k0 + profile.size)
        out[k0:k1, cols] += profile[: k1 - k0, None] * vec[None, :]
    return out


def step_wrench(
    rng: np.random.Generator,
    *,
    T: int,
    dt: float,
    count: int = 1,
    amplitude: float | tuple[float, float] = (1.0, 5.0),
    duration: float | tuple[float, float] = (0.2, 1.0),
    start: float = 0.0,
    space: Space = "force",
    direction: np.ndarray | None = None,
    batch: int | None = None,
) -> np.ndarray:
    """Rectangular steps of a constant force (or moment) at random times.

    Each of the ``count`` steps has an onset sample uniform in ``[round(start / dt), T - 1]``, a
    length of ``max(1, round(d / dt))`` samples with ``d`` uniform in ``duration``, a magnitude
    uniform in ``amplitude`` and a direction uniform on the unit sphere (or ``direction``). A step
    still on at the end of the horizon is cut there; overlapping steps add.

    Parameters
    ----------
    rng, T, dt, space, direction, batch
        As every generator of this module.
    count : int
        Steps per realisation (0 gives zeros).
    amplitude : float or (float, float)
        Magnitude of the force [N] (or moment [N m] when ``space="moment"``): fixed, or uniform
        in ``(low, high)``.
    duration : float or (float, float)
        Length of each step [s]: fixed, or uniform in ``(low, high)``.
    start : float
        Earliest onset, from the start of the motion [s].
    """
    rng = _check_rng(rng)
    T, dt = _horizon(T, dt)
    count = _check_int(count, "count", 0)
    a_lo, a_hi = _check_range(amplitude, "amplitude", "N or N m")
    d_lo, d_hi = _check_range(duration, "duration", "s")
    if d_hi <= 0.0:
        raise DisturbanceError(f"duration must be positive [s], got {duration!r}")
    k_start = round(_check_float(start, "start", unit="s") / dt)
    if k_start >= T:
        raise DisturbanceError(f"start = {start} s lies beyond the horizon of {T} samples at dt = {dt} s")
    cols, fixed = _check_space(space), _check_direction(direction)

    def draw() -> np.ndarray:
        onsets = rng.integers(k_start, T, size=count)
        lengths = np.maximum(1, np.round(_uniform(rng, d_lo, d_hi, count) / dt).astype(int))
        mags = _uniform(rng, a_lo, a_hi, count)
        dirs = _directions(rng, count, fixed)
        return _pulse_train(T, cols, onsets, [np.ones(m) for m in lengths], mags[:, None] * dirs)

    return _stack(draw, _check_batch(batch))


def impulse_wrench(
    rng: np.random.Generator,
    *,
    T: int,
    dt: float,
    impulse: float | tuple[float, float],
    width: float = 0.01,
    count: int = 1,
    shape: Shape = "half_sine",
    start: float = 0.0,
    space: Space = "force",
    direction: np.ndarray | None = None,
    batch: int | None = None,
) -> np.ndarray:
    """Short pulses that each deliver an exactly given impulse.

    Each pulse lasts ``m = max(1, round(width / dt))`` samples, has the shape of
    :func:`pulse_profile`, starts at a sample uniform in ``[round(start / dt), T - m]`` (so it
    ends inside the horizon) and is scaled so that under the zero-order hold its impulse
    ``sum_k w_k dt`` has exactly the drawn magnitude (to rounding) along a random unit direction
    (or ``direction``).

    Parameters
    ----------
    rng, T, dt, space, direction, batch
        As every generator of this module.
    impulse : float or (float, float)
        Impulse magnitude [N s] (or angular impulse [N m s] for ``space="moment"``): fixed, or uniform
        in ``(low, high)``.
    width : float
        Pulse duration [s]; one sample at least.
    count : int
        Pulses per realisation.
    shape : {"rect", "half_sine", "raised_cosine"}
    start : float
        Earliest onset [s].
    """
    rng = _check_rng(rng)
    T, dt = _horizon(T, dt)
    count = _check_int(count, "count", 0)
    j_lo, j_hi = _check_range(impulse, "impulse", "N s or N m s")
    m = _width_samples(width, dt)
    profile = pulse_profile(shape, m)
    unit = profile / (np.sum(profile) * dt)
    k_start = round(_check_float(start, "start", unit="s") / dt)
    if k_start > T - m:
        raise DisturbanceError(
            f"a pulse of {m} samples starting at or after sample {k_start} does not fit in T = {T} "
            "samples; lengthen the horizon, shorten the width or move start earlier"
        )
    cols, fixed = _check_space(space), _check_direction(direction)

    def draw() -> np.ndarray:
        onsets = rng.integers(k_start, T - m + 1, size=count)
        mags = _uniform(rng, j_lo, j_hi, count)
        dirs = _directions(rng, count, fixed)
        return _pulse_train(T, cols, onsets, [unit * J for J in mags], dirs)

    return _stack(draw, _check_batch(batch))


def band_limited_wrench(
    rng: np.random.Generator,
    *,
    T: int,
    dt: float,
    rms: float | np.ndarray,
    cutoff: float,
    order: int = 4,
    space: Space = "force",
    batch: int | None = None,
) -> np.ndarray:
    """Gaussian noise low-pass filtered by a Butterworth filter, scaled to an exact RMS.

    White unit Gaussian samples are filtered by a digital Butterworth low-pass of the given order
    and cutoff (:func:`scipy.signal.butter`, second-order sections, :func:`scipy.signal.sosfilt`).
    The filter runs ``ceil(5 / (cutoff dt))`` samples (five cutoff periods) before the horizon so
    that the kept part is stationary, not a start-up transient. Each component of each realisation
    is then scaled so that its RMS over the ``T`` samples, ``sqrt(mean_k x_k^2)``, equals ``rms``
    exactly (to rounding). The other half of the wrench is zero.

    Parameters
    ----------
    rng, T, dt, space, batch
        As every generator of this module (``T >= 2``).
    rms : float or ndarray, shape (3,)
        RMS of each force component [N] (or moment component [N m]).
    cutoff : float
        -3 dB cutoff frequency [Hz], below the Nyquist frequency ``1 / (2 dt)``.
    order : int
        Filter order (1 to 10); the spectrum falls as ``f^(-2 order)`` above the cutoff.
    """
    rng = _check_rng(rng)
    T, dt = _horizon(T, dt)
    if T < 2:
        raise DisturbanceError("band-limited noise needs T >= 2 samples to have an RMS")
    target = _check_vector(rms, "rms", 3, "N or N m")
    fc = _check_float(cutoff, "cutoff", positive=True, unit="Hz")
    nyquist = 0.5 / dt
    if fc >= nyquist:
        raise DisturbanceError(
            f"cutoff = {fc} Hz is not below the Nyquist frequency {nyquist} Hz of dt = {dt} s; "
            "lower the cutoff or shorten dt"
        )
    order = _check_int(order, "order", 1)
    if order > 10:
        raise DisturbanceError(f"order must be 1 to 10, got {order}")
    cols = _check_space(space)
    from scipy import signal  # deferred: scipy.signal takes ~0.5 s to import

    sos = signal.butter(order, fc, btype="lowpass", output="sos", fs=1.0 / dt)
    burn = math.ceil(5.0 / (fc * dt))
    B = _check_batch(batch)
    white = rng.standard_normal((1 if B is None else B, burn + T, 3))
    x = signal.sosfilt(sos, white, axis=1)[:, burn:, :]
    x *= target / np.sqrt(np.mean(x * x, axis=1, keepdims=True))
    out = np.zeros((x.shape[0], T, 6))
    out[:, :, cols] = x
    return out[0] if B is None else out


def poisson_event_times(rng: np.random.Generator, *, rate: float, duration: float) -> np.ndarray:
    """Event times of a homogeneous Poisson process on ``[0, duration)``, sorted, shape (K,) [s].

    The count is Poisson with mean ``rate * duration``; given the count, the times are independent
    and uniform (the order-statistics property).

    Parameters
    ----------
    rng : numpy.random.Generator
    rate : float
        Mean number of events per second [1/s], non-negative.
    duration : float
        Length of the window [s].
    """
    rng = _check_rng(rng)
    lam = _check_float(rate, "rate", unit="1/s")
    span = _check_float(duration, "duration", unit="s")
    k = int(rng.poisson(lam * span))
    return np.sort(rng.uniform(0.0, span, k)) if k else np.zeros(0)


def poisson_bump_wrench(
    rng: np.random.Generator,
    *,
    T: int,
    dt: float,
    rate: float,
    amplitude: float | tuple[float, float],
    width: float,
    shape: Shape = "half_sine",
    amplitude_distribution: Literal["uniform", "exponential"] = "uniform",
    space: Space = "force",
    direction: np.ndarray | None = None,
    batch: int | None = None,
) -> np.ndarray:
    """Force (or moment) bumps at the events of a Poisson process.

    Event times come from :func:`poisson_event_times` on ``[0, T dt)``; a bump starts at sample
    ``floor(t_event / dt)``, lasts ``max(1, round(width / dt))`` samples with the unit-peak shape of
    :func:`pulse_profile`, and has a peak magnitude drawn per bump along a direction uniform on the
    sphere (or ``direction``). Bumps overlapping each other add; one running past the horizon is cut.

    Parameters
    ----------
    rng, T, dt, space, direction, batch
        As every generator of this module.
    rate : float
        Mean number of bumps per second [1/s].
    amplitude : float or (float, float)
        Peak magnitude [N] (or [N m] for ``space="moment"``). With
        ``amplitude_distribution="uniform"``: fixed, or uniform in ``(low, high)``; with
        ``"exponential"``: the mean of an exponential distribution (a float).
    width : float
        Bump duration [s].
    shape : {"rect", "half_sine", "raised_cosine"}
    amplitude_distribution : {"uniform", "exponential"}
    """
    rng = _check_rng(rng)
    T, dt = _horizon(T, dt)
    lam = _check_float(rate, "rate", unit="1/s")
    profile = pulse_profile(shape, _width_samples(width, dt))
    if amplitude_distribution == "uniform":
        a_lo, a_hi = _check_range(amplitude, "amplitude", "N or N m")
    elif amplitude_distribution == "exponential":
        mean = _check_float(amplitude, "amplitude (the exponential mean)", unit="N or N m")
    else:
        raise DisturbanceError(
            f"amplitude_distribution must be 'uniform' or 'exponential', got {amplitude_distribution!r}"
        )
    cols, fixed = _check_space(space), _check_direction(direction)

    def draw() -> np.ndarray:
        times = poisson_event_times(rng, rate=lam, duration=T * dt)
        k = times.size
        if amplitude_distribution == "uniform":
            mags = _uniform(rng, a_lo, a_hi, k)
        else:
            mags = rng.exponential(mean, k) if mean > 0.0 else np.zeros(k)
        dirs = _directions(rng, k, fixed)
        onsets = np.minimum(np.floor(times / dt).astype(int), T - 1)
        return _pulse_train(T, cols, onsets, [profile] * k, mags[:, None] * dirs)

    return _stack(draw, _check_batch(batch))


def tool_offset_wrench(wrench: np.ndarray, rotations: np.ndarray, offset: Sequence[float]) -> np.ndarray:
    """The wrench about the flange origin when its forces act at a tool point offset from the flange.

    A force ``F_k`` applied at ``p_k = o_k + R_k r`` (``o_k``, ``R_k``: the flange pose at sample
    ``k``; ``r``: the offset in the flange frame) is the same force at the flange origin plus the
    moment ``(R_k r) x F_k``; on the xArm6 an offset across the tool axis makes a force turn joint 6.

    Parameters
    ----------
    wrench : ndarray, shape (B, T, 6) or (T, 6)
        Force [N] and moment [N m] at the flange origin, world axes.
    rotations : ndarray, shape (T, 3, 3)
        Flange orientations in the world (the presampled wrench uses the reference's: the arm is
        there up to its tracking error).
    offset : sequence of 3 floats
        Tool point in the flange frame [m]; all zero returns ``wrench`` itself (nothing changes).

    Returns
    -------
    ndarray, the shape of ``wrench``
    """
    try:
        r = np.array(offset, dtype=float)
    except (TypeError, ValueError):
        raise DisturbanceError(f"tool offset must be 3 numbers [m], got {offset!r}") from None
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise DisturbanceError(
            f"tool offset must be 3 finite numbers [m] in the flange frame, got {offset!r}"
        )
    w = np.asarray(wrench, dtype=float)
    if not np.any(r):
        return wrench
    R = np.asarray(rotations, dtype=float)
    if w.shape[-1] != 6 or R.shape != (w.shape[-2], 3, 3) or not np.all(np.isfinite(R)):
        raise DisturbanceError(
            f"tool offset: rotations must be finite, shape (T, 3, 3) with T = {w.shape[-2]}, got {R.shape}"
        )
    arm = R @ r
    out = w.copy()
    out[..., 3:] += np.cross(arm, w[..., :3])
    return out
