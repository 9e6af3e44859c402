"""Forward kinematics, the flange Jacobian, and damped-least-squares inverse kinematics.

Forward kinematics and the Jacobian come from Pinocchio (:mod:`armtune.robot.pinocchio`). The inverse
kinematics is a Levenberg-Marquardt damped least-squares iteration with the error-dependent damping
of Sugihara (2011), which keeps the step well defined near singularities and converges quadratically
near a solution; it is short, and written here because Pinocchio ships no IK solver. It never returns
a pose it did not reach: on failure it raises :class:`~armtune.errors.IKError` (or returns a result
flagged unsuccessful when asked to).

References
----------
T. Sugihara, "Solvability-unconcerned inverse kinematics by the Levenberg-Marquardt method",
IEEE Trans. Robotics 27(5), 2011.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from armtune.errors import IKError, KinematicsError
from armtune.robot.model import RobotModel
from armtune.robot.pinocchio import FLANGE_FRAME, fk, jacobian, pinocchio_model

__all__ = [
    "IKResult",
    "fk",
    "flange_poses",
    "frame_series",
    "ik",
    "ik_multistart",
    "jacobian",
    "pose_error",
    "pose_errors",
    "start_seeds",
]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`ik`.

    Attributes
    ----------
    q : ndarray, shape (n,)
        Joint angles of the last iterate [rad].
    success : bool
        True when both tolerances were met within the joint limits.
    position_error : float
        Distance of the reached flange origin from the target [m].
    rotation_error : float
        Angle between the reached and the target flange orientation [rad].
    iterations : int
        Iterations used.
    message : str
        Why the iteration stopped.
    """

    q: np.ndarray
    success: bool
    position_error: float
    rotation_error: float
    iterations: int
    message: str


def pose_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Pose error ``(p_t - p, log(R_t R^T))``, shape (6,), world-aligned [m, rad].

    Its first order change is ``-J(q) dq`` for the world-aligned flange Jacobian.
    """
    e = np.empty(6)
    e[:3] = target[:3, 3] - current[:3, 3]
    e[3:] = pin.log3(target[:3, :3] @ current[:3, :3].T)
    return e


def _check_pose(pose: np.ndarray) -> np.ndarray:
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise KinematicsError(f"a pose must be a finite 4x4 homogeneous matrix, got shape {T.shape}")
    R = T[:3, :3]
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-6 or np.linalg.det(R) < 0:
        raise KinematicsError("the pose's rotation part is not a rotation matrix (R^T R != I)")
    return T


def ik(
    robot: RobotModel,
    pose: np.ndarray,
    q0: np.ndarray,
    *,
    position_tol: float = 1e-10,
    rotation_tol: float = 1e-9,
    max_iter: int = 200,
    damping: float = 1e-6,
    orientation: bool = True,
    raise_on_failure: bool = True,
) -> IKResult:
    """Joint angles that put the flange at ``pose``, starting from ``q0``.

    Parameters
    ----------
    robot : RobotModel
        The arm: its kinematic chain, flange frame and joint ranges.
    pose : ndarray, shape (4, 4)
        Target flange pose in the world frame [m].
    q0 : ndarray, shape (n,)
        Initial guess [rad]; the solution found is the one "near" it.
    position_tol : float
        Accepted position error [m].
    rotation_tol : float
        Accepted orientation error [rad] (ignored when ``orientation`` is false).
    max_iter : int
        Iteration cap.
    damping : float
        Constant part of the Levenberg-Marquardt damping (the bias ``w_N`` of Sugihara).
    orientation : bool
        If false, only the flange position is matched (3 equations).
    raise_on_failure : bool
        Raise :class:`IKError` when the tolerances are not met (default), instead of returning an
        unsuccessful :class:`IKResult`.

    Returns
    -------
    IKResult
    """
    target = _check_pose(pose)
    q = np.asarray(q0, dtype=float).copy()
    if q.shape != (robot.n,) or not np.all(np.isfinite(q)):
        raise KinematicsError(f"q0 must be a finite vector of shape ({robot.n},), got {q.shape}")
    q = np.clip(q, robot.lower, robot.upper)
    rows = slice(0, 6) if orientation else slice(0, 3)
    weights = np.ones(6)
    message = "iteration limit reached"
    iterations = 0
    e = pose_error(fk(robot, q), target)
    for _ in range(max_iter):
        iterations += 1
        err = e[rows] * weights[rows]
        cost = float(err @ err)
        J = jacobian(robot, q)[rows]
        lam = cost + damping
        H = J.T @ J + lam * np.eye(robot.n)
        dq = np.linalg.solve(H, J.T @ err)
        q_new = np.clip(q + dq, robot.lower, robot.upper)
        e_new = pose_error(fk(robot, q_new), target)
        new_cost = float(np.sum((e_new[rows] * weights[rows]) ** 2))
        if new_cost < cost or np.linalg.norm(dq) < 1e-14:
            q, e = q_new, e_new
        else:
            damping *= 10.0
            if damping > 1e6:
                message = "stalled: no step reduces the error (unreachable pose or joint limits)"
                break
            continue
        damping = max(damping * 0.5, 1e-12)
        if np.linalg.norm(e[:3]) <= position_tol and (
            not orientation or np.linalg.norm(e[3:]) <= rotation_tol
        ):
            message = "converged"
            break
    pos_err = float(np.linalg.norm(e[:3]))
    rot_err = float(np.linalg.norm(e[3:]))
    success = pos_err <= position_tol and (not orientation or rot_err <= rotation_tol)
    result = IKResult(
        q=q,
        success=success,
        position_error=pos_err,
        rotation_error=rot_err,
        iterations=iterations,
        message=message if not success else "converged",
    )
    if not success and raise_on_failure:
        p = target[:3, 3]
        raise IKError(
            f"inverse kinematics failed for the flange at ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m: "
            f"{message}; position error {pos_err:.3g} m, rotation error {rot_err:.3g} rad. "
            "Check that the pose is reachable, or start from a closer q0"
        )
    return result


def start_seeds(robot: RobotModel, seed: np.ndarray, starts: int) -> np.ndarray:
    """``starts`` IK seeds, shape (starts, n) [rad]: ``seed`` first, then a Halton sequence in the limits.

    The Halton points (unscrambled, so deterministic) fill each joint's range, clipped to
    ``[-pi, pi]`` for unlimited joints; they are spread over the whole range, not drawn at random.
    """
    from scipy.stats import qmc

    q = np.asarray(seed, dtype=float)
    if q.shape != (robot.n,) or not np.all(np.isfinite(q)):
        raise KinematicsError(f"the IK seed must be a finite vector of shape ({robot.n},), got {q.shape}")
    starts = int(starts)
    if starts < 1:
        raise KinematicsError(f"starts must be a positive integer, got {starts}")
    lo = np.maximum(robot.lower, -np.pi)
    hi = np.minimum(robot.upper, np.pi)
    out = [np.clip(q, robot.lower, robot.upper)]
    if starts > 1:
        points = qmc.Halton(d=robot.n, scramble=False).random(starts)[1:]
        out.extend(lo + points * (hi - lo))
    return np.stack(out)


def ik_multistart(
    robot: RobotModel,
    pose: np.ndarray,
    seed: np.ndarray,
    *,
    starts: int = 8,
    **options: object,
) -> IKResult:
    """:func:`ik` from ``seed``, then, if that fails, from further seeds (:func:`start_seeds`).

    Parameters
    ----------
    robot : RobotModel
        The arm; its joint ranges bound the further seeds.
    pose : ndarray, shape (4, 4)
        Target flange pose [m].
    seed : ndarray, shape (n,)
        First seed [rad]; of several solutions the one nearest to it (Euclidean in joint space) wins.
    starts : int
        Number of seeds tried in all (1: plain :func:`ik`).
    **options
        Passed to :func:`ik` (tolerances, ``orientation``, ``max_iter``).

    Returns
    -------
    IKResult
        Every solution lies within the joint limits (the iteration clips to them).

    Raises
    ------
    IKError
        If no seed reaches the pose; the message gives the smallest errors any seed reached.
    """
    options = dict(options)
    raise_on_failure = bool(options.pop("raise_on_failure", True))
    seeds = start_seeds(robot, seed, starts)
    first = ik(robot, pose, seeds[0], raise_on_failure=False, **options)  # type: ignore[arg-type]
    if first.success:
        return first
    tried = [first]
    for q in seeds[1:]:
        tried.append(ik(robot, pose, q, raise_on_failure=False, **options))  # type: ignore[arg-type]
    good = [r for r in tried if r.success]
    if good:
        return min(good, key=lambda r: float(np.linalg.norm(r.q - seeds[0])))
    best = min(tried, key=lambda r: (r.position_error, r.rotation_error))
    if not raise_on_failure:
        return best
    p = np.asarray(pose, dtype=float)[:3, 3]
    raise IKError(
        f"inverse kinematics failed for the flange at ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m from "
        f"{len(tried)} starts within the joint limits: best position error {best.position_error:.3g} m, "
        f"rotation error {best.rotation_error:.3g} rad. Check that the pose is reachable, or give a "
        "closer seed"
    )


def _finite(arr: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise KinematicsError(f"{name} holds a non-finite value ({arr[idx]}) at index {idx}")


def frame_series(robot: RobotModel, q: np.ndarray, *, joints: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """World-frame joint origins and flange poses along a time series of joint angles (Pinocchio's
    forward kinematics, once per sample).

    Parameters
    ----------
    robot : RobotModel
        The arm whose kinematic chain is evaluated.
    q : ndarray, shape (T, n)
        Joint angles [rad].
    joints : bool
        Also read the joint frames' origins (else the first array has no columns).

    Returns
    -------
    origins : ndarray, shape (T, n, 3), or (T, 0, 3) without ``joints``
        Joint frame origins [m] (those of :func:`armtune.robot.pinocchio.link_poses`).
    flange : ndarray, shape (T, 4, 4)
        Homogeneous flange poses [m], those of :func:`armtune.robot.fk`.

    Raises
    ------
    KinematicsError
        If ``robot`` is not a RobotModel, or ``q`` is not a finite array of shape (T, n).
    """
    if not isinstance(robot, RobotModel):
        raise KinematicsError(f"robot must be a RobotModel, got {type(robot).__name__}")
    arr = np.asarray(q, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != robot.n:
        raise KinematicsError(f"q must have shape (T, {robot.n}) [rad], got {arr.shape}")
    _finite(arr, "q")
    model, data = pinocchio_model(robot)
    fid = model.getFrameId(FLANGE_FRAME)
    m = robot.n if joints else 0
    origins = np.empty((arr.shape[0], m, 3))
    flange = np.empty((arr.shape[0], 4, 4))
    for k, qk in enumerate(arr):
        pin.framesForwardKinematics(model, data, qk)
        for i in range(m):
            origins[k, i] = data.oMi[i + 1].translation
        flange[k] = data.oMf[fid].homogeneous
    return origins, flange


def flange_poses(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """The homogeneous flange poses [m], shape (T, 4, 4), in the world frame along the joint angles ``q``
    [rad], shape (T, n): those of :func:`armtune.robot.fk`, by :func:`frame_series`."""
    return frame_series(robot, q, joints=False)[1]


def pose_errors(poses: np.ndarray, poses_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample flange position and orientation errors between two pose series.

    Parameters
    ----------
    poses, poses_ref : ndarray, shape (T, 4, 4)
        Actual and reference flange poses [m].

    Returns
    -------
    position : ndarray, shape (T,)
        ``|p_ref,k - p_k|`` [m].
    rotation : ndarray, shape (T,)
        The angle of ``R_ref,k R_k^T``, ``arccos((tr - 1) / 2)`` computed as
        ``atan2(|vee(R - R^T)| / 2, (tr - 1) / 2)`` (accurate near 0 and pi) [rad], in [0, pi].
    """
    P, Pr = np.asarray(poses, dtype=float), np.asarray(poses_ref, dtype=float)
    if P.ndim != 3 or P.shape[1:] != (4, 4) or Pr.shape != P.shape:
        raise KinematicsError(
            f"poses and poses_ref must both have shape (T, 4, 4) [m], got {P.shape} and {Pr.shape}"
        )
    _finite(P, "poses")
    _finite(Pr, "poses_ref")
    position = np.linalg.norm(Pr[:, :3, 3] - P[:, :3, 3], axis=1)
    D = Pr[:, :3, :3] @ np.swapaxes(P[:, :3, :3], 1, 2)
    cos = (np.trace(D, axis1=1, axis2=2) - 1.0) / 2.0
    w = np.stack([D[:, 2, 1] - D[:, 1, 2], D[:, 0, 2] - D[:, 2, 0], D[:, 1, 0] - D[:, 0, 1]], axis=1)
    sin = np.linalg.norm(w, axis=1) / 2.0
    return position, np.arctan2(sin, cos)
