"""Reference motions: minimum-jerk via-point splines, point-to-point moves and Cartesian paths.

A computed-torque controller feeds the reference acceleration forward, so a reference must be smooth
well beyond its position: the splines here are the classical optimal interpolants of odd degree
(de Boor): through given via points with clamped end derivatives, the quintic spline (C4) minimises
the integrated squared jerk and the septic spline (C6) the integrated squared snap. SciPy builds both
exactly (:func:`scipy.interpolate.make_interp_spline`); armtune only validates the input, samples the
result on a fixed grid and keeps the continuous spline, so that any step size can be had later.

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

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import IKError, LimitViolationError, TrajectoryError, ViaPointTimeError
from armtune.kinematics import ik
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    import pandas as pd
    from scipy.interpolate import BSpline

__all__ = [
    "Trajectory",
    "cartesian_path",
    "ik_via_points",
    "minimum_jerk_move",
    "paper_circle",
    "paper_circle_poses",
    "via_point_spline",
]

_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
_ORDERS = (5, 7)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A joint-space reference motion, sampled on a fixed grid, with the continuous curve behind it.

    Build one with :func:`via_point_spline`, :func:`minimum_jerk_move`, :func:`cartesian_path` or
    :func:`paper_circle`; the arrays are read-only.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s], ``t[0] + dt * arange(T)`` (the last one exactly the end time).
    q, qd, qdd, jerk : ndarray, shape (T, n)
        Joint positions [rad], velocities [rad/s], accelerations [rad/s^2] and jerks [rad/s^3].
    dt : float
        Sampling step [s].
    spline : scipy.interpolate.BSpline or scipy.interpolate.PPoly
        The continuous curve; ``spline(t, nu)`` is its ``nu``-th derivative at times ``t``, shape
        (len(t), n). Prefer :meth:`evaluate`, which refuses times outside the motion.
    via_times : ndarray, shape (K,)
        Times of the via points [s].
    via_points : ndarray, shape (K, n)
        Joint positions at the via points [rad].
    order : int
        Polynomial degree of the pieces (5: minimum jerk, 7: minimum snap).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    jerk: np.ndarray
    dt: float
    spline: Any
    via_times: np.ndarray
    via_points: np.ndarray
    order: int = 5

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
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
        return _sample(
            self.spline, self.start_time, self.end_time, dt, self.via_times, self.via_points, self.order
        )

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


# --- validation and sampling ----------------------------------------------------------------
def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise TrajectoryError(f"dt must be a positive finite step in seconds, got {dt}")
    return dt


def _grid(t0: float, t1: float, dt: float) -> np.ndarray:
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
    spline: Any, t0: float, t1: float, dt: float, via_times: np.ndarray, via_points: np.ndarray, order: int
) -> Trajectory:
    dt = _check_dt(dt)
    t = _grid(t0, t1, dt)
    q, qd, qdd, jerk = (np.asarray(spline(t, nu), dtype=float) for nu in range(4))
    return Trajectory(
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
    times: np.ndarray, points: np.ndarray, *, order: int = 5, dt: float = 1e-3
) -> Trajectory:
    """The minimum-jerk (or minimum-snap) joint spline through via points, at rest at both ends.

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
    ends = [(d, zeros) for d in range(1, (order - 1) // 2 + 1)]
    from scipy.interpolate import make_interp_spline  # deferred: ~0.3 s to import

    spline: BSpline = make_interp_spline(t, q, k=order, bc_type=(ends, ends))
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
        Seed of the first solve [rad]; ``robot.q_zero`` by default. Seeding each later solve from the
        previous solution keeps the solutions on one continuous IK branch when the poses are close.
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
    seed = robot.q_zero if q0 is None else np.asarray(q0, dtype=float)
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
        IK seed for the first waypoint [rad]; ``robot.q_zero`` by default.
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
    times = np.linspace(0.0, T, n_via)
    q = ik_via_points(robot, paper_circle_poses(times, T), robot.q_zero, times=times)
    if endpoints_at_zero:
        q[0] = robot.q_zero
        q[-1] = robot.q_zero
    traj = via_point_spline(times, q, order=order, dt=dt)
    if check_limits:
        traj.check_limits(robot)
    return traj
