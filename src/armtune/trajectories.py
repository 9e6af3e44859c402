"""Reference motions: minimum-jerk via-point splines, point-to-point moves and Cartesian paths.

A computed-torque controller feeds the reference acceleration forward, so a reference must be smooth
well beyond its position: the splines here are the classical optimal interpolants of odd degree
(de Boor): through given via points with clamped end derivatives, the quintic spline (C4) minimises
the integrated squared jerk and the septic spline (C6) the integrated squared snap. SciPy builds both
exactly (:func:`scipy.interpolate.make_interp_spline`); armtune only validates the input, samples the
result on a fixed grid and keeps the continuous spline, so that any step size can be had later.

Motions of one's own: :meth:`Trajectory.from_arrays` and :meth:`Trajectory.from_function` (samples or
a closed form), :func:`sinusoid` (per joint, may start in motion), via points with boundary
velocities, :func:`cartesian_shape` (a circle, line or figure-eight of the flange relative to the start
pose, tool orientation held, by multi-start IK, with its worst flange error) and :func:`from_csv`.

Every builder returns a :class:`Trajectory` with time-major arrays ``t`` (T,), ``q``, ``qd``, ``qdd``,
``jerk`` (T, n). :func:`paper_circle` is the reference motion of the paper (and of the authors' MATLAB
code): a Cartesian loop over 10 s, tool pointing down, solved by inverse kinematics into via points.

References
----------
C. de Boor, *A Practical Guide to Splines*, revised ed., Springer, 2001, ch. XIII (the odd-degree
interpolating spline as the minimiser of the integrated squared m-th derivative).
T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed mathematical
model", J. Neuroscience 5(7), 1985 (the single-segment minimum-jerk move).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import IKError, LimitViolationError, TrajectoryError, ViaPointTimeError
from armtune.kinematics import fk, ik, ik_multistart, pose_errors
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    import pandas as pd
    from scipy.interpolate import BSpline

__all__ = [
    "SHAPES",
    "Trajectory",
    "cartesian_path",
    "cartesian_shape",
    "from_csv",
    "ik_via_points",
    "minimum_jerk_move",
    "paper_circle",
    "paper_circle_poses",
    "shape_poses",
    "sinusoid",
    "via_point_spline",
]

_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
_ORDERS = (5, 7)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A joint-space reference motion, sampled on a fixed grid, with the continuous curve behind it.

    Build one with :meth:`from_arrays`, :meth:`from_function`, :func:`via_point_spline`,
    :func:`minimum_jerk_move`, :func:`sinusoid`, :func:`cartesian_shape`, :func:`cartesian_path`,
    :func:`from_csv` or :func:`paper_circle`; the arrays are read-only.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s], ``t[0] + dt * arange(T)`` (the last one exactly the end time).
    q, qd, qdd, jerk : ndarray, shape (T, n)
        Joint positions [rad], velocities [rad/s], accelerations [rad/s^2] and jerks [rad/s^3].
    dt : float
        Sampling step [s].
    spline : callable or None
        The continuous curve (a :class:`scipy.interpolate.BSpline`, :class:`~scipy.interpolate.PPoly`,
        :class:`~scipy.interpolate.BPoly`, or the closed form a builder was given);
        ``spline(t, nu)`` is its ``nu``-th derivative at times ``t``, shape (len(t), n). Prefer
        :meth:`evaluate`, which refuses times outside the motion. None for samples with no curve
        behind them (then :meth:`evaluate` and :meth:`resample` refuse).
    via_times : ndarray, shape (K,)
        Times of the via points the curve passes through [s]; empty (K = 0) when it has none.
    via_points : ndarray, shape (K, n)
        Joint positions at the via points [rad]; empty when there are none.
    order : int
        Highest derivative :meth:`evaluate` gives (the polynomial degree of spline pieces: 5 for
        minimum jerk, 7 for minimum snap).
    ik_error : tuple of float, optional
        For a motion solved by inverse kinematics from flange poses: the worst flange position [m]
        and orientation [rad] error over all samples against the poses asked for.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    jerk: np.ndarray
    dt: float
    spline: Any = None
    via_times: np.ndarray | None = None
    via_points: np.ndarray | None = None
    order: int = 5
    ik_error: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
        if self.via_times is None or self.via_points is None:
            n = np.shape(self.q)[1] if np.ndim(self.q) == 2 else 0
            object.__setattr__(self, "via_times", np.zeros(0))
            object.__setattr__(self, "via_points", np.zeros((0, n)))
        for name in ("t", "q", "qd", "qdd", "jerk", "via_times", "via_points"):
            arr = np.array(getattr(self, name), dtype=float)
            if name in ("q", "qd", "qdd", "jerk") and (arr.ndim != 2 or arr.shape[0] != t.size):
                raise TrajectoryError(f"{name} must have shape ({t.size}, n), got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not (self.q.shape == self.qd.shape == self.qdd.shape == self.jerk.shape):
            raise TrajectoryError("q, qd, qdd and jerk must share one shape (T, n)")
        object.__setattr__(self, "dt", float(self.dt))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """End time minus start time [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def start_time(self) -> float:
        """Time of the first sample [s]."""
        return float(self.t[0])

    @property
    def end_time(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    def __len__(self) -> int:
        return int(self.t.size)

    def evaluate(self, t: np.ndarray | float, derivative: int = 0, *, hold: bool = False) -> np.ndarray:
        """The ``derivative``-th time derivative of the continuous curve at times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (m,)
            Times [s].
        derivative : int
            0 for positions [rad], 1 velocities [rad/s], 2 accelerations, 3 jerks, ... up to ``order``.
        hold : bool
            If true, times beyond the ends hold the end positions (derivatives zero there) instead of
            raising.

        Returns
        -------
        ndarray, shape (n,) for a scalar ``t``, else (m, n)
        """
        if self.spline is None:
            raise TrajectoryError("this trajectory holds samples only, no continuous curve to evaluate")
        if not (isinstance(derivative, (int, np.integer)) and 0 <= derivative <= self.order):
            raise TrajectoryError(f"derivative must be an integer in [0, {self.order}], got {derivative!r}")
        tt = np.asarray(t, dtype=float)
        scalar = tt.ndim == 0
        tt = np.atleast_1d(tt)
        if not np.all(np.isfinite(tt)):
            raise TrajectoryError("evaluation times must be finite")
        t0, t1 = self.start_time, self.end_time
        eps = 1e-12 * max(1.0, abs(t0), abs(t1))
        outside = (tt < t0 - eps) | (tt > t1 + eps)
        if np.any(outside) and not hold:
            raise TrajectoryError(
                f"time {tt[outside][0]:.6g} s lies outside the motion [{t0:.6g}, {t1:.6g}] s; "
                "evaluate within it, or pass hold=True to hold the end pose"
            )
        out = np.asarray(self.spline(np.clip(tt, t0, t1), derivative), dtype=float)
        if derivative > 0:
            out[outside] = 0.0
        return out[0] if scalar else out

    def resample(self, dt: float) -> Trajectory:
        """The same continuous curve sampled every ``dt`` seconds (``dt`` must divide the duration)."""
        if self.spline is None:
            raise TrajectoryError("this trajectory holds samples only, no continuous curve to resample")
        return _sample(
            self.spline, self.start_time, self.end_time, dt, self.via_times, self.via_points, self.order
        )

    @classmethod
    def from_arrays(
        cls,
        t: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray | None = None,
        qdd: np.ndarray | None = None,
    ) -> Trajectory:
        """A trajectory from samples on a uniform grid.

        Parameters
        ----------
        t : ndarray, shape (T,)
            Sample times [s], uniformly spaced (checked to 1e-9 of the step), T >= 6.
        q : ndarray, shape (T, n) or (T,)
            Joint positions [rad].
        qd, qdd : ndarray, shape (T, n), optional
            Velocities [rad/s] and accelerations [rad/s^2]. Missing ones are the derivatives of the
            C4 quintic interpolating spline through ``q`` (not-a-knot ends).

        Returns
        -------
        Trajectory
            Its curve passes through every sample: the quintic spline when neither derivative is
            given, else the quintic Hermite curve (:class:`scipy.interpolate.BPoly`) matching ``q``,
            ``qd`` and ``qdd`` at every sample (C2); ``jerk`` is that curve's third derivative
            (taken from the right at the samples).
        """
        from scipy.interpolate import BPoly, make_interp_spline

        tt = np.asarray(t, dtype=float)
        if tt.ndim != 1 or tt.size < 6:
            raise TrajectoryError(f"t must be a 1-D array of at least 6 times, got shape {tt.shape}")
        if not np.all(np.isfinite(tt)):
            raise TrajectoryError("t must be finite")
        steps = np.diff(tt)
        dt = float((tt[-1] - tt[0]) / (tt.size - 1))
        if not dt > 0.0 or np.max(np.abs(steps - dt)) > 1e-9 * dt:
            k = int(np.argmax(np.abs(steps - dt)))
            raise TrajectoryError(
                f"t must be uniformly spaced (one step dt), but t[{k + 1}] - t[{k}] = {steps[k]:.9g} s "
                f"against the mean step {dt:.9g} s; resample the motion onto a uniform grid"
            )
        arrays = {}
        for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
            if value is None:
                continue
            arr = np.asarray(value, dtype=float)
            arr = arr[:, None] if arr.ndim == 1 else arr
            if arr.ndim != 2 or arr.shape[0] != tt.size:
                raise TrajectoryError(f"{name} must have shape ({tt.size}, n), got {np.shape(value)}")
            if not np.all(np.isfinite(arr)):
                bad = int(np.nonzero(~np.all(np.isfinite(arr), axis=1))[0][0])
                raise TrajectoryError(f"{name} has a NaN or inf at sample {bad} (t = {tt[bad]:.6g} s)")
            arrays[name] = arr
        n = arrays["q"].shape[1]
        for name in ("qd", "qdd"):
            if name in arrays and arrays[name].shape[1] != n:
                raise TrajectoryError(f"{name} has {arrays[name].shape[1]} joints, q has {n}")
        tt = tt[0] + dt * np.arange(tt.size)
        with np.errstate(over="ignore", invalid="ignore"):
            fit = make_interp_spline(tt, arrays["q"], k=5)
            if "qd" not in arrays and "qdd" not in arrays:
                curve: Any = fit
            else:
                qd_ = arrays.get("qd", fit(tt, 1))
                qdd_ = arrays.get("qdd", fit(tt, 2))
                curve = _Hermite(BPoly.from_derivatives(tt, np.stack([arrays["q"], qd_, qdd_], axis=1)))
            derived = {
                "qd": arrays["qd"] if "qd" in arrays else fit(tt, 1),
                "qdd": arrays["qdd"] if "qdd" in arrays else fit(tt, 2),
                "jerk": curve(tt, 3),
            }
        for name, arr in derived.items():
            if not np.all(np.isfinite(arr)):
                worst = float(np.max(np.abs(arrays["q"])))
                raise TrajectoryError(
                    f"the curve through the samples overflows ({name} is not finite; |q| reaches "
                    f"{worst:.3g} rad): give joint positions in rad"
                )
        return cls(t=tt, q=arrays["q"], dt=dt, spline=curve, **derived)

    @classmethod
    def from_function(
        cls, f: Any, duration: float, dt: float, *, t0: float = 0.0, derivatives: int | None = None
    ) -> Trajectory:
        """A trajectory from a function of time, sampled every ``dt`` seconds.

        Parameters
        ----------
        f : callable
            ``f(t)`` for times ``t`` of shape (m,) returns the positions (m, n) [rad], or a tuple of
            the positions and their first derivatives ``(q, qd, qdd, ...)``, each (m, n).
        duration : float
            Length [s]; ``dt`` must divide it.
        dt : float
            Sampling step [s].
        t0 : float
            Start time [s].
        derivatives : int, optional
            How many arrays ``f`` returns (1 for positions only); found by one call when omitted.

        Returns
        -------
        Trajectory
            Its curve is ``f`` itself for the derivatives ``f`` gives; higher ones (up to 5) come
            from the C4 quintic interpolating spline through the samples.
        """
        if not callable(f):
            raise TrajectoryError(f"f must be a function of time, got {type(f).__name__}")
        T = float(duration)
        if not (np.isfinite(T) and T > 0.0):
            raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
        t0 = float(t0)
        dt = _check_dt(dt)
        t = _grid(t0, t0 + T, dt)
        if t.size < 6:
            raise TrajectoryError(
                f"{t.size} samples are too few for the curve; use a smaller dt (>= 6 samples)"
            )
        curve = _FunctionCurve(f, t)
        if derivatives is not None and int(derivatives) != curve.given:
            raise TrajectoryError(f"f returns {curve.given} arrays, but derivatives = {derivatives}")
        return _sample(curve, t0, t0 + T, dt, None, None, 5)

    def to_frame(self) -> pd.DataFrame:
        """The samples as a pandas DataFrame.

        Columns ``t`` [s], ``q1..qn`` [rad], ``qd1..qdn`` [rad/s], ``qdd1..qddn`` [rad/s^2],
        ``jerk1..jerkn`` [rad/s^3]; one row per sample.
        """
        import pandas as pd

        data: dict[str, np.ndarray] = {"t": self.t}
        for name in ("q", "qd", "qdd", "jerk"):
            arr = getattr(self, name)
            for j in range(self.n):
                data[f"{name}{j + 1}"] = arr[:, j]
        return pd.DataFrame(data)

    def check_limits(self, robot: RobotModel) -> None:
        """Raise :class:`LimitViolationError` if the samples leave the robot's position or speed limits.

        Positions must lie in ``[robot.lower, robot.upper]`` and ``|qd|`` must not exceed
        ``robot.velocity_limit``. The check runs on the samples: a peak between two samples exceeds
        the nearest one by at most ``max|f''| dt^2 / 8`` (``qdd`` for positions, ``jerk`` for
        speeds; below 1e-5 rad/s for the paper circle at 1 kHz). The message names the worst joint,
        the time and value of its peak, the limit, and every other joint that violates.
        """
        if robot.n != self.n:
            raise TrajectoryError(f"the trajectory has {self.n} joints but {robot.name} has {robot.n}")
        names = robot.joint_names
        for key in ("q", "qd", "qdd"):
            bad = ~np.isfinite(getattr(self, key))
            if bad.any():
                k, j = (int(i) for i in np.argwhere(bad)[0])
                raise LimitViolationError(
                    f"the reference is not finite: joint {j + 1} ({names[j]}) has {key} = "
                    f"{getattr(self, key)[k, j]} at t = {self.t[k]:.4f} s"
                )
        over_q = np.maximum(np.maximum(self.q - robot.upper, robot.lower - self.q), 0.0)
        over_qd = np.maximum(np.abs(self.qd) - robot.velocity_limit, 0.0)
        for kind, excess in (("position", over_q), ("velocity", over_qd)):
            per_joint = excess.max(axis=0)
            if not np.any(per_joint > 0.0):
                continue
            j = int(np.argmax(per_joint))
            k = int(np.argmax(excess[:, j]))
            if kind == "position":
                value = float(self.q[k, j])
                side, limit = (
                    ("upper", robot.upper[j]) if value > robot.upper[j] else ("lower", robot.lower[j])
                )
                what = f"q = {value:.4g} rad, beyond its {side} limit {limit:.4g} rad"
                fix = "move the via points inside the joint range"
            else:
                value = abs(float(self.qd[k, j]))
                what = (
                    f"|qd| = {value:.4g} rad/s, beyond its velocity limit {robot.velocity_limit[j]:.4g} rad/s"
                )
                fix = "lengthen the duration (or space the via points further apart in time)"
            others = [f"{i + 1} ({names[i]})" for i in np.nonzero(per_joint > 0.0)[0] if i != j]
            also = f"; joints {', '.join(others)} also exceed theirs" if others else ""
            raise LimitViolationError(
                f"the reference leaves the {kind} limits of {robot.name}: joint {j + 1} ({names[j]}) "
                f"peaks at {what}, at t = {self.t[k]:.4f} s{also}. Fix: {fix}"
            )


# --- continuous curves behind sampled motions ----------------------------------------------
class _Hermite:
    """A BPoly (one piece per sample interval) called as ``curve(t, nu)``."""

    def __init__(self, bpoly: Any) -> None:
        self.bpoly = bpoly

    def __call__(self, t: np.ndarray, nu: int = 0) -> np.ndarray:
        return np.asarray(self.bpoly(t, nu), dtype=float)


class _FunctionCurve:
    """A user's closed form ``f(t) -> q`` or ``(q, qd, ...)``, with a quintic spline beyond it."""

    def __init__(self, f: Any, t: np.ndarray) -> None:
        self.f = f
        out = self._call(t)
        self.given = len(out)
        self.n = out[0].shape[1]
        from scipy.interpolate import make_interp_spline

        self.fit = make_interp_spline(t, out[0], k=5)

    def _call(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        try:
            out = self.f(np.asarray(t, dtype=float))
        except Exception as exc:  # a user's function: report what it raised, in one line
            raise TrajectoryError(f"the motion function raised {type(exc).__name__}: {exc}") from None
        parts = tuple(out) if isinstance(out, (tuple, list)) else (out,)
        arrays = []
        for i, a in enumerate(parts):
            arr = np.asarray(a, dtype=float)
            arr = arr[:, None] if arr.ndim == 1 else arr
            if arr.ndim != 2 or arr.shape[0] != np.size(t):
                raise TrajectoryError(
                    f"the motion function's output {i} has shape {np.shape(a)}; expected ({np.size(t)}, n)"
                )
            if not np.all(np.isfinite(arr)):
                raise TrajectoryError(f"the motion function's output {i} holds NaN or inf")
            arrays.append(arr)
        if len({a.shape for a in arrays}) != 1:
            raise TrajectoryError("the motion function's outputs must share one shape (m, n)")
        return tuple(arrays)

    def __call__(self, t: np.ndarray, nu: int = 0) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if nu < self.given:
            return self._call(tt)[nu]
        return np.asarray(self.fit(tt, nu), dtype=float)


# --- validation and sampling ----------------------------------------------------------------
def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise TrajectoryError(f"dt must be a positive finite step in seconds, got {dt}")
    return dt


#: Most samples a motion may have (ten million: a 10,000 s motion at 1 ms, about 2 GB for six joints).
MAX_SAMPLES = 10_000_000


def check_samples(duration: float, dt: float) -> None:
    """Refuse a motion of more than :data:`MAX_SAMPLES` steps of ``dt`` before anything is computed.

    Raises
    ------
    TrajectoryError
        Naming the duration, the step and the most samples allowed.
    """
    steps = float(duration) / float(dt)
    if not steps <= MAX_SAMPLES:
        raise TrajectoryError(
            f"a motion of {float(duration):.6g} s at dt = {float(dt):.6g} s has {steps:.3g} samples; at most "
            f"{MAX_SAMPLES:,} are allowed (shorten the motion or raise dt)"
        )


def _grid(t0: float, t1: float, dt: float) -> np.ndarray:
    check_samples(t1 - t0, dt)
    steps = (t1 - t0) / dt
    m = round(steps)
    if m < 1 or abs(steps - m) > 1e-6 * max(1.0, steps):
        raise TrajectoryError(
            f"dt = {dt:.6g} s does not divide the duration {t1 - t0:.6g} s into whole steps; choose a dt "
            "with an integer number of steps (e.g. 1e-3 s for durations in whole milliseconds)"
        )
    t = t0 + dt * np.arange(m + 1)
    t[-1] = t1
    return t


def _sample(
    spline: Any,
    t0: float,
    t1: float,
    dt: float,
    via_times: np.ndarray | None,
    via_points: np.ndarray | None,
    order: int,
    ik_error: tuple[float, float] | None = None,
) -> Trajectory:
    dt = _check_dt(dt)
    t = _grid(t0, t1, dt)
    q, qd, qdd, jerk = (np.asarray(spline(t, nu), dtype=float) for nu in range(4))
    return Trajectory(
        ik_error=ik_error,
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        jerk=jerk,
        dt=dt,
        spline=spline,
        via_times=via_times,
        via_points=via_points,
        order=order,
    )


def _check_via(times: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=float)
    q = np.asarray(points, dtype=float)
    if t.ndim != 1:
        raise TrajectoryError(f"via-point times must be a 1-D array of shape (K,), got shape {t.shape}")
    if t.size < 2:
        raise TrajectoryError(
            f"a spline needs at least 2 via points (start and end), got {t.size}; add the end point"
        )
    if q.ndim != 2 or q.shape[0] != t.size:
        raise TrajectoryError(
            f"via points must have shape (K, n) = ({t.size}, n) to match the {t.size} times, got shape "
            f"{q.shape}; pass one row per via point (for a single joint use points[:, None])"
        )
    if q.shape[1] < 1:
        raise TrajectoryError("via points need at least one joint column")
    if not np.all(np.isfinite(t)):
        raise TrajectoryError(
            f"via-point times must be finite, got non-finite at indices "
            f"{np.nonzero(~np.isfinite(t))[0].tolist()}; replace them with real times"
        )
    if not np.all(np.isfinite(q)):
        rows = np.nonzero(~np.all(np.isfinite(q), axis=1))[0].tolist()
        raise TrajectoryError(
            f"via points must be finite, got NaN or inf in rows {rows}; replace them with joint angles in rad"
        )
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if bad.size:
        k = int(bad[0])
        raise ViaPointTimeError(
            f"via-point times must be strictly increasing, but t[{k + 1}] = {t[k + 1]:.6g} s <= "
            f"t[{k}] = {t[k]:.6g} s; sort the via points by time and drop duplicates"
        )
    return t, q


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
    T = float(duration)
    if not (np.isfinite(T) and T > 0.0):
        raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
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


def ik_via_points(
    robot: RobotModel,
    poses: np.ndarray,
    q0: np.ndarray | None = None,
    *,
    times: np.ndarray | None = None,
    **ik_options: Any,
) -> np.ndarray:
    """Joint via points that put the flange at each pose, each IK seeded from the previous solution.

    Parameters
    ----------
    robot : RobotModel
    poses : ndarray, shape (K, 4, 4)
        Flange poses in the world frame [m].
    q0 : ndarray, shape (n,), optional
        Seed of the first solve [rad]; ``robot.q_start`` (``ready``, else the limits' midpoint) by
        default. Seeding each later solve from the previous solution keeps the solutions on one
        continuous IK branch when the poses are close.
    times : ndarray, shape (K,), optional
        Waypoint times [s], only used to name a failing waypoint.
    **ik_options
        Passed to :func:`armtune.kinematics.ik` (``position_tol``, ``rotation_tol``, ``max_iter``, ...).

    Returns
    -------
    ndarray, shape (K, n)
        Joint positions [rad].

    Raises
    ------
    IKError
        Naming the waypoint index (and time) whose pose could not be reached.
    """
    P = np.asarray(poses, dtype=float)
    if P.ndim != 3 or P.shape[1:] != (4, 4) or P.shape[0] < 1:
        raise TrajectoryError(f"poses must have shape (K, 4, 4), got {P.shape}")
    seed = robot.q_start if q0 is None else np.asarray(q0, dtype=float)
    out = np.empty((P.shape[0], robot.n))
    for k, pose in enumerate(P):
        try:
            seed = ik(robot, pose, seed, **ik_options).q
        except IKError as err:
            when = f" (t = {float(times[k]):.4g} s)" if times is not None else ""
            raise IKError(f"waypoint {k}{when}: {err}") from err
        out[k] = seed
    return out


def cartesian_path(
    robot: RobotModel,
    times: np.ndarray,
    poses: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    order: int = 5,
    dt: float = 1e-3,
    check_limits: bool = True,
    **ik_options: Any,
) -> Trajectory:
    """A joint trajectory through Cartesian waypoints: IK at each waypoint, then the via-point spline.

    Parameters
    ----------
    robot : RobotModel
    times : ndarray, shape (K,)
        Waypoint times [s], strictly increasing.
    poses : ndarray, shape (K, 4, 4)
        Flange poses at those times [m].
    q0 : ndarray, shape (n,), optional
        IK seed for the first waypoint [rad]; ``robot.q_start`` by default.
    order : {5, 7}
        Spline degree, see :func:`via_point_spline`.
    dt : float
        Sampling step [s].
    check_limits : bool
        Run :meth:`Trajectory.check_limits` on the result (default).
    **ik_options
        Passed to :func:`armtune.kinematics.ik`.

    Returns
    -------
    Trajectory

    Raises
    ------
    IKError
        Naming the waypoint index and time that cannot be reached.
    LimitViolationError
        If ``check_limits`` and the motion leaves the joint position or speed limits.

    Notes
    -----
    The flange passes exactly through the waypoints; between them it follows the joint-space spline,
    not a Cartesian straight line or arc.
    """
    t = np.asarray(times, dtype=float)
    P = np.asarray(poses, dtype=float)
    if P.ndim != 3 or P.shape[1:] != (4, 4) or t.ndim != 1 or P.shape[0] != t.size:
        raise TrajectoryError(
            f"poses must have shape (K, 4, 4) with K = len(times) = {t.size}, got {P.shape}"
        )
    _check_via(t, np.zeros((t.size, 1)))
    q = ik_via_points(robot, P, q0, times=t, **ik_options)
    traj = via_point_spline(t, q, order=order, dt=dt)
    if check_limits:
        traj.check_limits(robot)
    return traj


def paper_circle_poses(times: np.ndarray, duration: float = 10.0) -> np.ndarray:
    """Flange poses of the paper's reference loop at ``times``, shape (len(times), 4, 4) [m].

    ``x = 0.15 sin(phi) + 0.3``, ``y = 0.25 sin(phi + pi/2) + 0.25``, ``z = 0.02 sin(phi) + 0.3`` with
    ``phi = 2 pi t / duration`` (``pi t / 5`` for the paper's 10 s); the tool points down, rotation
    ``diag(1, -1, -1)``. Despite the name the curve is a tilted ellipse (semi-axes 0.15 m in x,
    0.25 m in y), one lap per ``duration``, starting and ending at (0.3, 0.5, 0.3).
    """
    t = np.atleast_1d(np.asarray(times, dtype=float))
    phi = 2.0 * np.pi * t / float(duration)
    poses = np.tile(np.eye(4), (t.size, 1, 1))
    poses[:, :3, :3] = _TOOL_DOWN
    poses[:, 0, 3] = 0.15 * np.sin(phi) + 0.3
    poses[:, 1, 3] = 0.25 * np.sin(phi + np.pi / 2) + 0.25
    poses[:, 2, 3] = 0.02 * np.sin(phi) + 0.3
    return poses


def paper_circle(
    robot: RobotModel,
    *,
    duration: float = 10.0,
    n_via: int = 11,
    dt: float = 1e-3,
    endpoints_at_zero: bool = True,
    order: int = 5,
    check_limits: bool = True,
) -> Trajectory:
    """The paper's reference motion: the Cartesian loop solved by IK into via points, then the spline.

    Parameters
    ----------
    robot : RobotModel
        The arm (the paper's: :func:`armtune.robot.xarm6`).
    duration : float
        Length of the motion and of one lap [s] (the paper: 10 s).
    n_via : int
        Number of via points, equally spaced in time over ``[0, duration]`` (the paper: about 11).
    dt : float
        Sampling step [s].
    endpoints_at_zero : bool
        Replace the first and last via points by ``robot.q_zero`` (as the authors' MATLAB code does),
        so the arm starts from and returns to the zero pose; otherwise the motion starts and ends on
        the loop.
    order : {5, 7}
        5: minimum-jerk quintic (the paper); 7: minimum-snap septic.
    check_limits : bool
        Raise :class:`LimitViolationError` if the motion leaves the joint range or the speed limits
        (3.14 rad/s on the xArm6), e.g. for a too short ``duration``.

    Returns
    -------
    Trajectory

    Notes
    -----
    Readings chosen where the paper and the authors' code leave room:

    - the via points sit at ``linspace(0, duration, n_via)``, equally spaced in time (and in phase);
    - the loop's phase is ``2 pi t / duration``, which is the paper's ``pi t / 5`` at 10 s, so a
      different ``duration`` runs the same loop once, faster or slower;
    - IK solves every via point in time order, including the two ends (on the loop, at
      (0.3, 0.5, 0.3)), the first seeded from ``robot.q_zero`` and each later one from the previous
      solution; with ``endpoints_at_zero`` the two ends are then overwritten by ``q_zero``, so during
      the first and last intervals the flange leaves and rejoins the loop (at q = 0 it is at
      (0.207, 0, 0.112) m, tool down);
    - IK tolerances are :func:`armtune.kinematics.ik`'s defaults (1e-10 m, 1e-9 rad);
    - between via points the flange follows the joint spline, so it only touches the loop at the
      via points. Measured on the xArm6 with the defaults (flange vs the loop at the same time): at
      most 6.5 mm between 4 and 6 s, 2.5 cm between 3 and 4 s, and up to 16 cm in the intervals
      next to the q = 0 ends (1-2 s, 8-9 s), where the spline overshoots after leaving q = 0.
      More via points hug the loop (41: 0.4 mm between 2 and 8 s) but shorten the legs from and to
      q = 0 and break the 3.14 rad/s limit (21 via points: 5.0 rad/s on joint 3).
    """
    n_via = int(n_via)
    if n_via < (3 if endpoints_at_zero else 2):
        raise TrajectoryError(
            f"n_via = {n_via} leaves no via point on the loop; use n_via >= 3 (the paper uses 11)"
        )
    T = float(duration)
    if not (np.isfinite(T) and T > 0.0):
        raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
    check_samples(T, _check_dt(dt))
    times = np.linspace(0.0, T, n_via)
    q = ik_via_points(robot, paper_circle_poses(times, T), robot.q_zero, times=times)
    if endpoints_at_zero:
        q[0] = robot.q_zero
        q[-1] = robot.q_zero
    traj = via_point_spline(times, q, order=order, dt=dt)
    if check_limits:
        traj.check_limits(robot)
    return traj


# --- motions of one's own: sinusoids, Cartesian shapes, CSV files ----------------------------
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

    T = float(duration)
    if not (np.isfinite(T) and T > 0.0):
        raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
    return _sample(closed_form, float(t0), float(t0) + T, dt, None, None, 7)


#: Cartesian shapes of :func:`cartesian_shape`: name -> unit shape ``(u(phi), v(phi))`` in its plane.
SHAPES = ("circle", "line", "figure_eight")
_PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2), "yx": (1, 0), "zx": (2, 0), "zy": (2, 1)}
_TIMINGS = ("constant", "smooth")


def shape_poses(
    shape: str,
    times: np.ndarray,
    *,
    centre: np.ndarray,
    size: float,
    plane: str = "xy",
    rotation: np.ndarray | None = None,
    duration: float,
    laps: float = 1.0,
    timing: str = "constant",
) -> np.ndarray:
    """Flange poses along a Cartesian shape at ``times``, shape (len(times), 4, 4) [m].

    With ``phi = 2 pi laps s`` and progress ``s = t / duration`` (``timing="constant"``, constant
    angular rate, in motion at both ends) or ``s`` the minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5``
    (``"smooth"``, at rest at both ends), and ``u``, ``v`` the plane's two world axes:

    - ``circle``: ``centre + size (cos(phi) u + sin(phi) v)``, radius ``size``;
    - ``line``: ``centre + size sin(phi) u``, back and forth, amplitude ``size`` (length ``2 size``);
    - ``figure_eight``: ``centre + size (sin(phi) u + sin(2 phi) / 2 v)`` (Gerono's lemniscate).

    The orientation is ``rotation`` (3x3) throughout.
    """
    if shape not in SHAPES:
        raise TrajectoryError(f"unknown Cartesian shape {shape!r}; choose one of {', '.join(SHAPES)}")
    if plane not in _PLANES:
        raise TrajectoryError(f"unknown plane {plane!r}; choose one of {', '.join(_PLANES)}")
    if timing not in _TIMINGS:
        raise TrajectoryError(f"unknown timing {timing!r}; choose one of {', '.join(_TIMINGS)}")
    size = float(size)
    if not (np.isfinite(size) and size > 0):
        raise TrajectoryError(f"size must be a positive length in m, got {size}")
    laps = float(laps)
    if not (np.isfinite(laps) and laps > 0):
        raise TrajectoryError(f"laps must be positive, got {laps}")
    c = np.asarray(centre, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise TrajectoryError(f"centre must be a finite 3-vector in m, got {centre}")
    t = np.atleast_1d(np.asarray(times, dtype=float))
    s = t / float(duration)
    if timing == "smooth":
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
    phi = 2.0 * np.pi * laps * s
    if shape == "circle":
        a, b = np.cos(phi), np.sin(phi)
    elif shape == "line":
        a, b = np.sin(phi), np.zeros_like(phi)
    else:
        a, b = np.sin(phi), 0.5 * np.sin(2.0 * phi)
    iu, iv = _PLANES[plane]
    poses = np.tile(np.eye(4), (t.size, 1, 1))
    poses[:, :3, :3] = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    poses[:, :3, 3] = c
    poses[:, iu, 3] += size * a
    poses[:, iv, 3] += size * b
    return poses


def cartesian_shape(
    robot: RobotModel,
    shape: str,
    *,
    size: float,
    duration: float,
    centre: Any = (0.0, 0.0, 0.0),
    plane: str = "xy",
    laps: float = 1.0,
    timing: str = "constant",
    seed: np.ndarray | None = None,
    starts: int = 8,
    ik_step: float = 0.02,
    dt: float = 1e-3,
    check_limits: bool = True,
    **ik_options: Any,
) -> Trajectory:
    """A Cartesian shape for the flange, relative to the arm's start pose, solved by IK.

    Parameters
    ----------
    robot : RobotModel
    shape : {"circle", "line", "figure_eight"}
        See :func:`shape_poses`.
    size : float
        Radius (circle), half-length (line) or half-width (figure-eight) [m].
    duration : float
        [s]; ``dt`` must divide it.
    centre : array_like, shape (3,)
        Centre of the shape relative to the flange position at ``seed`` [m], world axes.
    plane : {"xy", "xz", "yz"}
        World plane of the shape (``"yx"`` etc. swap the roles of the two axes).
    laps : float
        Times round the shape.
    timing : {"constant", "smooth"}
        Constant angular rate (starts and ends in motion) or minimum-jerk progress (at rest).
    seed : ndarray, shape (n,), optional
        The reference pose [rad]: its flange orientation is held along the motion and its flange
        position is the origin of ``centre``; also the first IK seed. ``robot.q_start`` by default.
    starts : int
        IK starts for the first pose (:func:`armtune.kinematics.ik_multistart`); later poses are
        seeded from the previous solution, so the motion stays on one IK branch.
    ik_step : float
        Spacing of the IK solves in time [s] (rounded so that they divide the duration); between
        them the joints follow the C4 quintic interpolating spline through the solutions.
    dt : float
        Sampling step [s].
    check_limits : bool
        Raise :class:`LimitViolationError` if the motion leaves the joint or speed limits.
    **ik_options
        Passed to :func:`armtune.kinematics.ik`.

    Returns
    -------
    Trajectory
        ``ik_error`` holds the worst flange position [m] and orientation [rad] error over all samples
        against the shape (IK residual plus the spline between solves; below 1e-6 m for the default
        step on smooth shapes of tens of centimetres over seconds).

    Raises
    ------
    IKError
        Naming the time and pose that no start reaches.
    LimitViolationError
        If ``check_limits`` and the joints leave their range or speed limits.
    """
    from scipy.interpolate import make_interp_spline

    q_ref = robot.q_start if seed is None else np.asarray(seed, dtype=float)
    if q_ref.shape != (robot.n,) or not np.all(np.isfinite(q_ref)):
        raise TrajectoryError(f"seed must be a finite vector of shape ({robot.n},), got {np.shape(seed)}")
    T = float(duration)
    if not (np.isfinite(T) and T > 0.0):
        raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
    step = float(ik_step)
    if not (np.isfinite(step) and step > 0.0):
        raise TrajectoryError(f"ik_step must be a positive time in seconds, got {ik_step}")
    check_samples(T, _check_dt(dt))
    home = fk(robot, q_ref)
    offset = np.asarray(centre, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise TrajectoryError(f"centre must be a finite 3-vector in m, got {centre}")
    kwargs = dict(size=size, plane=plane, rotation=home[:3, :3], duration=T, laps=laps, timing=timing)
    K = max(6, int(np.ceil(T / step - 1e-9)) + 1)
    times = np.linspace(0.0, T, K)
    poses = shape_poses(shape, times, centre=home[:3, 3] + offset, **kwargs)  # type: ignore[arg-type]
    q = np.empty((K, robot.n))
    prev = q_ref
    for k, pose in enumerate(poses):
        try:
            res = ik_multistart(robot, pose, prev, starts=starts if k == 0 else 1, **ik_options)
        except IKError as err:
            raise IKError(f"{shape} at t = {times[k]:.4g} s: {err}") from None
        q[k] = prev = res.q
    spline = make_interp_spline(times, q, k=5)
    traj = _sample(spline, 0.0, T, dt, times, q, 5)
    targets = shape_poses(shape, traj.t, centre=home[:3, 3] + offset, **kwargs)  # type: ignore[arg-type]
    pos, rot = pose_errors(robot, traj.q, targets)
    traj = dataclasses.replace(traj, ik_error=(float(pos.max()), float(rot.max())))
    if check_limits:
        traj.check_limits(robot)
    return traj


def from_csv(
    path: str | Path,
    *,
    kind: str = "samples",
    n: int | None = None,
    dt: float = 1e-3,
    order: int = 5,
) -> Trajectory:
    """A motion from a CSV file: samples on a uniform grid, or via points for the spline.

    The first row is a header. ``kind="samples"``: columns ``t, q1..qn`` and optionally
    ``qd1..qdn`` and ``qdd1..qddn`` (see :meth:`Trajectory.from_arrays`; the file's own step is
    kept). ``kind="via"``: columns ``t, q1..qn`` (optionally ``qd1..qdn`` on the first and last rows
    only, as boundary velocities, empty elsewhere); the via-point spline of ``order`` sampled every
    ``dt``. Lines starting with ``#`` are comments.

    Parameters
    ----------
    path : str or Path
    kind : {"samples", "via"}
    n : int, optional
        Expected number of joints (the robot's); checked against the columns.
    dt : float
        Sampling step for ``kind="via"`` [s].
    order : {5, 7}
        Spline degree for ``kind="via"``.

    Raises
    ------
    TrajectoryError
        In one line naming the file, and the row and column where one is at fault.
    """
    import csv

    p = Path(path)
    name = p.name
    if kind not in ("samples", "via"):
        raise TrajectoryError(f"{name}: kind must be 'samples' or 'via', got {kind!r}")
    if not p.is_file():
        raise TrajectoryError(f"motion file {str(p)!r} does not exist; give the path of a CSV file")
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read motion file {str(p)!r}: {exc}") from None
    numbered = [
        (i + 1, line) for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")
    ]
    if len(numbered) < 3:
        raise TrajectoryError(
            f"{name}: needs a header row and at least 2 data rows, got {max(len(numbered) - 1, 0)}"
        )
    rows = list(csv.reader([line for _, line in numbered]))
    header = [h.strip() for h in rows[0]]
    if not header or header[0] not in ("t", "time"):
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: the first column must be 't' (time in s), got {header[0]!r}"
        )
    cols: dict[str, int] = {}
    for c, h in enumerate(header):
        if h in cols:
            raise TrajectoryError(f"{name}: row {numbered[0][0]}: column {h!r} appears twice")
        cols[h] = c
    nq = 0
    while f"q{nq + 1}" in cols:
        nq += 1
    if nq == 0:
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: no joint columns; name them q1, q2, ... after 't'"
        )
    allowed = {"t", "time"} | {f"{p_}{j}" for p_ in ("q", "qd", "qdd") for j in range(1, nq + 1)}
    unknown = [h for h in header if h not in allowed]
    if unknown:
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: unknown column {unknown[0]!r}; allowed are t, q1..q{nq}, "
            f"qd1..qd{nq}" + (f", qdd1..qdd{nq}" if kind == "samples" else "")
        )
    if n is not None and nq != int(n):
        raise TrajectoryError(f"{name}: has {nq} joint columns (q1..q{nq}) but the robot has {n} joints")
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for r, row in enumerate(rows[1:]):
        lineno = numbered[r + 1][0]
        if len(row) != len(header):
            raise TrajectoryError(f"{name}: row {lineno} has {len(row)} values, the header {len(header)}")
        for c, cell in enumerate(row):
            cell = cell.strip()
            if cell == "":
                continue
            try:
                value = float(cell)
            except ValueError:
                raise TrajectoryError(
                    f"{name}: row {lineno}, column {header[c]}: {cell!r} is not a number"
                ) from None
            if not np.isfinite(value):
                raise TrajectoryError(f"{name}: row {lineno}, column {header[c]}: {cell!r} is not finite")
            data[r, c] = value

    def block(prefix: str, required: bool) -> np.ndarray | None:
        names = [f"{prefix}{j}" for j in range(1, nq + 1)]
        present = [h for h in names if h in cols]
        if not present:
            return None
        if len(present) != nq:
            missing = next(h for h in names if h not in cols)
            raise TrajectoryError(f"{name}: row {numbered[0][0]}: column {missing!r} is missing")
        arr = data[:, [cols[h] for h in names]]
        if required:
            for r in range(arr.shape[0]):
                empty = np.nonzero(np.isnan(arr[r]))[0]
                if empty.size:
                    raise TrajectoryError(
                        f"{name}: row {numbered[r + 1][0]}, column {names[empty[0]]}: empty; give a number"
                    )
        return arr

    t = data[:, cols[header[0]]]
    for r in range(t.size):
        if np.isnan(t[r]):
            raise TrajectoryError(
                f"{name}: row {numbered[r + 1][0]}, column {header[0]}: empty; give a time in s"
            )
    q = block("q", True)
    try:
        if kind == "samples":
            return Trajectory.from_arrays(t, q, block("qd", True), block("qdd", True))
        if any(f"qdd{j}" in cols for j in range(1, nq + 1)):
            raise TrajectoryError(
                f"{name}: via points take no qdd columns; give t, q1..q{nq} (and qd on the ends)"
            )
        qd = block("qd", False)
        v0 = v1 = None
        if qd is not None:
            inner = np.nonzero(~np.all(np.isnan(qd[1:-1]), axis=1))[0]
            if inner.size:
                raise TrajectoryError(
                    f"{name}: row {numbered[int(inner[0]) + 2][0]}: velocities are taken on the first and "
                    "last via points only; leave qd empty on the others"
                )
            v0, v1 = np.nan_to_num(qd[0]), np.nan_to_num(qd[-1])
        return via_point_spline(t, q, order=order, dt=dt, start_velocity=v0, end_velocity=v1)
    except TrajectoryError as exc:
        if str(exc).startswith(name):
            raise
        raise type(exc)(f"{name}: {exc}") from None
