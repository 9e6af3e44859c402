"""Joint-space builders: minimum-jerk/snap via-point splines, point-to-point moves and sinusoids.

Through given via points with clamped end derivatives, the quintic spline (C4) minimises the
integrated squared jerk and the septic spline (C6) the integrated squared snap (de Boor); SciPy
builds both exactly (:func:`scipy.interpolate.make_interp_spline`).

References
----------
C. de Boor, *A Practical Guide to Splines*, revised ed., Springer, 2001, ch. XIII (the odd-degree
interpolating spline as the minimiser of the integrated squared m-th derivative).
T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed mathematical
model", J. Neuroscience 5(7), 1985 (the single-segment minimum-jerk move).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import TrajectoryError
from armtune.motion.trajectory import (
    Trajectory,
    _check_dt,
    _check_duration,
    _check_via,
    _grid,
    _sample,
    check_samples,
)

if TYPE_CHECKING:
    from scipy.interpolate import BSpline


_ORDERS = (5, 7)


def _check_order(order: int) -> int:
    if order not in _ORDERS:
        raise TrajectoryError(
            f"order must be 5 (quintic, minimum jerk) or 7 (septic, minimum snap), got {order!r}"
        )
    return int(order)


# --- builders -------------------------------------------------------------------------------
def via_point_spline(
    times: np.ndarray,
    points: np.ndarray,
    *,
    order: int = 5,
    dt: float = 1e-3,
    start_velocity: np.ndarray | None = None,
    end_velocity: np.ndarray | None = None,
) -> Trajectory:
    """The minimum-jerk (or minimum-snap) joint spline through via points, by default at rest at both ends.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Via-point times [s], strictly increasing, K >= 2.
    points : ndarray, shape (K, n)
        Joint positions at the via points [rad].
    order : {5, 7}
        5: piecewise quintic, C4 at the interior via points, zero velocity and acceleration at both
        ends; the exact minimiser of the integrated squared jerk through the via points.
        7: piecewise septic, C6, zero velocity, acceleration and jerk at both ends; the minimiser of
        the integrated squared snap.
    dt : float
        Sampling step of the returned arrays [s]; must divide ``times[-1] - times[0]``.
    start_velocity, end_velocity : ndarray, shape (n,), optional
        Joint velocities at the first and last via point [rad/s] (zero by default: at rest); the
        higher clamped derivatives stay zero.

    Returns
    -------
    Trajectory
        Sampled from ``times[0]`` to ``times[-1]``; its ``spline`` is a :class:`scipy.interpolate.BSpline`.

    Raises
    ------
    ViaPointTimeError
        If the times are not strictly increasing.
    TrajectoryError
        For mismatched shapes, fewer than 2 via points, non-finite values, an unknown order, or a ``dt``
        that does not divide the duration.

    Notes
    -----
    The spline has knots at the via points (simple interior knots, ``order + 1``-fold end knots), so
    each interval between two via points is one polynomial of degree ``order``; ``(order - 1) / 2``
    derivatives are clamped to zero at each end. With two via points it is the single-segment
    minimum-jerk (or minimum-snap) move. The MATLAB function ``minjerkpolytraj`` used by the authors
    builds the same minimum-jerk curve.
    """
    order = _check_order(order)
    t, q = _check_via(times, points)
    dt = _check_dt(dt)
    check_samples(float(t[-1] - t[0]), dt)
    zeros = np.zeros(q.shape[1])
    bc = []
    for name, v in (("start_velocity", start_velocity), ("end_velocity", end_velocity)):
        vel = zeros if v is None else np.broadcast_to(np.asarray(v, dtype=float), zeros.shape)
        if not np.all(np.isfinite(vel)):
            raise TrajectoryError(f"{name} must be finite joint speeds in rad/s, got {v}")
        bc.append([(1, vel)] + [(d, zeros) for d in range(2, (order - 1) // 2 + 1)])
    from scipy.interpolate import make_interp_spline  # deferred: ~0.3 s to import

    spline: BSpline = make_interp_spline(t, q, k=order, bc_type=(bc[0], bc[1]))
    return _sample(spline, float(t[0]), float(t[-1]), dt, t, q, order)


def minimum_jerk_move(
    q0: np.ndarray, q1: np.ndarray, duration: float, *, dt: float = 1e-3, t0: float = 0.0
) -> Trajectory:
    """The single-segment minimum-jerk move from ``q0`` to ``q1``, at rest at both ends (closed form).

    ``q(t) = q0 + (q1 - q0) (10 s^3 - 15 s^4 + 6 s^5)`` with ``s = (t - t0) / duration``; its peak speed
    is ``1.875 |q1 - q0| / duration`` at mid-time.

    Parameters
    ----------
    q0, q1 : ndarray, shape (n,)
        Start and end joint positions [rad].
    duration : float
        Length of the move [s], positive.
    dt : float
        Sampling step [s]; must divide ``duration``.
    t0 : float
        Start time [s].

    Returns
    -------
    Trajectory
        Its ``spline`` is a :class:`scipy.interpolate.PPoly` holding the same polynomial.
    """
    a = np.atleast_1d(np.asarray(q0, dtype=float))
    b = np.atleast_1d(np.asarray(q1, dtype=float))
    if a.ndim != 1 or a.shape != b.shape:
        raise TrajectoryError(f"q0 and q1 must be vectors of one shape (n,), got {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise TrajectoryError("q0 and q1 must be finite joint angles in rad")
    T = _check_duration(duration)
    t0 = float(t0)
    if not np.isfinite(t0):
        raise TrajectoryError(f"t0 must be finite, got {t0}")
    dt = _check_dt(dt)
    t = _grid(t0, t0 + T, dt)
    s = (t - t0) / T
    d = b - a
    shape = np.stack(
        [
            10 * s**3 - 15 * s**4 + 6 * s**5,
            (30 * s**2 - 60 * s**3 + 30 * s**4) / T,
            (60 * s - 180 * s**2 + 120 * s**3) / T**2,
            (60 - 360 * s + 360 * s**2) / T**3,
        ]
    )
    q = a + shape[0][:, None] * d
    qd, qdd, jerk = (shape[i][:, None] * d for i in (1, 2, 3))
    # PPoly coefficients in descending powers of (t - t0)
    c = np.zeros((6, 1, a.size))
    c[0, 0], c[1, 0], c[2, 0] = 6 * d / T**5, -15 * d / T**4, 10 * d / T**3
    c[5, 0] = a
    from scipy.interpolate import PPoly

    spline = PPoly(c, np.array([t0, t0 + T]))
    return Trajectory(
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        jerk=jerk,
        dt=dt,
        spline=spline,
        via_times=np.array([t0, t0 + T]),
        via_points=np.stack([a, b]),
        order=5,
    )


# --- closed forms --------------------------------------------------------------------------
def sinusoid(
    amplitude: Any,
    frequency: Any,
    *,
    duration: float,
    phase: Any = 0.0,
    offset: Any = 0.0,
    dt: float = 1e-3,
    t0: float = 0.0,
) -> Trajectory:
    """A sinusoid per joint, ``q_j(t) = offset_j + amplitude_j sin(2 pi frequency_j t + phase_j)``.

    Parameters
    ----------
    amplitude : float or ndarray, shape (n,)
        [rad].
    frequency : float or ndarray, shape (n,)
        [Hz], >= 0.
    duration : float
        [s]; ``dt`` must divide it.
    phase : float or ndarray, shape (n,)
        [rad]; any phase but ``+-pi/2`` starts in motion.
    offset : float or ndarray, shape (n,)
        Centre of each joint's swing [rad] (e.g. ``robot.q_start``).
    dt : float
        Sampling step [s].
    t0 : float
        Start time [s] (the phase refers to t = 0).

    Returns
    -------
    Trajectory
        Every derivative from the closed form (``spline`` is it): ``qd = A w cos(.)``,
        ``qdd = -A w^2 sin(.)``, ``jerk = -A w^3 cos(.)`` with ``w = 2 pi frequency``.
    """
    try:
        A, f, ph, c = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(x, dtype=float)) for x in (amplitude, frequency, phase, offset))
        )
    except ValueError:
        raise TrajectoryError(
            "amplitude, frequency, phase and offset must be numbers or vectors of one length n, got shapes "
            f"{[np.shape(x) for x in (amplitude, frequency, phase, offset)]}"
        ) from None
    if A.ndim != 1:
        raise TrajectoryError(f"sinusoid parameters must be vectors of shape (n,), got {A.shape}")
    for name, arr in (("amplitude", A), ("frequency", f), ("phase", ph), ("offset", c)):
        if not np.all(np.isfinite(arr)):
            raise TrajectoryError(f"sinusoid {name} must be finite, got {arr}")
    if np.any(f < 0):
        raise TrajectoryError(f"sinusoid frequency must be >= 0 Hz, got {f}")
    w = 2.0 * np.pi * f
    A, w, ph, c = (np.array(x, dtype=float) for x in (A, w, ph, c))

    def closed_form(t: np.ndarray, nu: int = 0) -> np.ndarray:
        arg = np.outer(np.atleast_1d(t), w) + ph
        if nu == 0:
            return c + A * np.sin(arg)
        # d^nu/dt^nu sin(x) = sin(x + nu pi / 2)
        return A * w**nu * np.sin(arg + nu * np.pi / 2)

    T = _check_duration(duration)
    return _sample(closed_form, float(t0), float(t0) + T, dt, None, None, 7)
