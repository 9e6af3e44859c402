"""Cartesian builders: flange paths solved by inverse kinematics into via points, the paper's
reference circle, and circle, line and figure-eight shapes relative to the start pose.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import IKError, TrajectoryError
from armtune.motion.splines import via_point_spline
from armtune.motion.trajectory import (
    Trajectory,
    _check_dt,
    _check_duration,
    _check_via,
    _sample,
    check_samples,
)
from armtune.robot.kinematics import fk, flange_poses, ik, ik_multistart, pose_errors
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    pass


_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])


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
        The arm whose flange is placed (its kinematics and joint ranges).
    poses : ndarray, shape (K, 4, 4)
        Flange poses in the world frame [m].
    q0 : ndarray, shape (n,), optional
        Seed of the first solve [rad]; ``robot.q_start`` (``ready``, else the limits' midpoint) by
        default. Seeding each later solve from the previous solution keeps the solutions on one
        continuous IK branch when the poses are close.
    times : ndarray, shape (K,), optional
        Waypoint times [s], only used to name a failing waypoint.
    **ik_options
        Passed to :func:`armtune.robot.kinematics.ik` (``position_tol``, ``rotation_tol``, ``max_iter``, ...).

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
        The arm: its kinematics for the IK and its limits for ``check_limits``.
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
        Passed to :func:`armtune.robot.kinematics.ik`.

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
    - IK tolerances are :func:`armtune.robot.kinematics.ik`'s defaults (1e-10 m, 1e-9 rad);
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
    T = _check_duration(duration)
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
        The arm whose flange draws the shape; its joint and speed limits are the ones checked.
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
        IK starts for the first pose (:func:`armtune.robot.kinematics.ik_multistart`); later poses are
        seeded from the previous solution, so the motion stays on one IK branch.
    ik_step : float
        Spacing of the IK solves in time [s] (rounded so that they divide the duration); between
        them the joints follow the C4 quintic interpolating spline through the solutions.
    dt : float
        Sampling step [s].
    check_limits : bool
        Raise :class:`LimitViolationError` if the motion leaves the joint or speed limits.
    **ik_options
        Passed to :func:`armtune.robot.kinematics.ik`.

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
    T = _check_duration(duration)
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
    pos, rot = pose_errors(flange_poses(robot, traj.q), targets)
    traj = dataclasses.replace(traj, ik_error=(float(pos.max()), float(rot.max())))
    if check_limits:
        traj.check_limits(robot)
    return traj
