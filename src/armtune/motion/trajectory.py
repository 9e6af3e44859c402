"""The :class:`Trajectory` container and the validation and sampling every builder shares.

A trajectory keeps its continuous curve (a spline, a closed form) next to the samples on a fixed grid,
so that any step size can be had later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import LimitViolationError, TrajectoryError, ViaPointTimeError
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    import pandas as pd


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
        T = _check_duration(duration)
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


def _check_duration(duration: float) -> float:
    T = float(duration)
    if not (np.isfinite(T) and T > 0.0):
        raise TrajectoryError(f"duration must be a positive finite time in seconds, got {duration}")
    return T


#: Most samples a motion may have (ten million: a 10,000 s motion at 1 ms, about 2 GB for six joints).
MAX_SAMPLES = 10_000_000


def check_samples(duration: float, dt: float) -> None:
    """Refuse a motion shorter than one step ``dt`` or of more than :data:`MAX_SAMPLES` steps, before
    anything is computed.

    Raises
    ------
    TrajectoryError
        Naming the duration, the step and the most samples allowed.
    """
    steps = float(duration) / float(dt)
    if not steps >= 1.0:
        raise TrajectoryError(
            f"a motion of {float(duration):.6g} s is shorter than one step dt = {float(dt):.6g} s; give it "
            "at least one step"
        )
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
