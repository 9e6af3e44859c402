"""Rigid-body dynamics and kinematics on Pinocchio: the ground truth of armtune.

Every faster path (the compiled kernel, generated code) is tested against these functions. They take
one state at a time and favour clarity over speed. The Pinocchio model is built once per
:class:`~armtune.robot.model.RobotModel` and cached on it.

Conventions
-----------
* ``q, qd, qdd`` : ndarray, shape (n,), joint angles [rad], rates [rad/s], accelerations [rad/s^2].
* The dynamics are those of the rigid chain plus the armature (rotor inertia on M's diagonal):
  ``M(q) qdd + C(q, qd) qd + G(q) = tau + J(q)^T F``. Joint friction is a plant property and is
  applied by the simulator (:mod:`armtune.sim.kernel.template`), not here.
* ``f_ext`` is an external wrench applied *to* the flange, shape (6,): force [N] then moment [N m],
  both in world-aligned axes, the moment about the flange origin. It enters the joints as
  ``J(q)^T f_ext`` with the world-aligned flange Jacobian of :func:`jacobian`.
* Poses are 4x4 homogeneous matrices of the flange in the world frame [m].
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from armtune.errors import KinematicsError
from armtune.robot.model import RobotModel

FLANGE_FRAME = "flange"


def _axis_joint(axis: np.ndarray):
    for k, cls in enumerate((pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)):
        unit = np.zeros(3)
        unit[k] = 1.0
        if np.allclose(axis, unit, atol=0.0, rtol=0.0):
            return cls()
    return pin.JointModelRevoluteUnaligned(*axis)


def build_pinocchio(robot: RobotModel) -> pin.Model:
    """Translate a RobotModel into a :class:`pinocchio.Model` (revolute joints, one body each).

    The flange is added as an operational frame named ``"flange"`` on the last joint.
    """
    model = pin.Model()
    model.name = robot.name
    parent = 0
    for i in range(robot.n):
        placement = robot.placements[i]
        if i == 0:
            placement = robot.base @ placement
        jid = model.addJoint(
            parent,
            _axis_joint(robot.axes[i]),
            pin.SE3(placement[:3, :3].copy(), placement[:3, 3].copy()),
            robot.joint_names[i],
            np.array([robot.effort_limit[i]]),
            np.array([robot.velocity_limit[i]]),
            np.array([robot.lower[i]]),
            np.array([robot.upper[i]]),
        )
        inertia = pin.Inertia(float(robot.masses[i]), robot.coms[i].copy(), robot.inertias[i].copy())
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    model.addFrame(
        pin.Frame(
            FLANGE_FRAME,
            parent,
            0,
            pin.SE3(robot.flange[:3, :3].copy(), robot.flange[:3, 3].copy()),
            pin.FrameType.OP_FRAME,
        )
    )
    model.armature = robot.armature.copy()
    model.damping = robot.viscous.copy()
    model.friction = robot.coulomb.copy()
    model.gravity = pin.Motion(np.asarray(robot.gravity, dtype=float), np.zeros(3))
    return model


def pinocchio_model(robot: RobotModel) -> tuple[pin.Model, pin.Data]:
    """The cached ``(model, data)`` pair of ``robot``; do not modify the model.

    Built once per model instance and kept on it (the model is frozen, its arrays read-only).
    """
    cached = robot.__dict__.get("_pinocchio")
    if cached is None:
        model = build_pinocchio(robot)
        cached = robot.__dict__["_pinocchio"] = (model, model.createData())
    return cached


def _vec(robot: RobotModel, x: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (robot.n,):
        raise KinematicsError(f"{name} must have shape ({robot.n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise KinematicsError(f"{name} contains non-finite values")
    return arr


def _sym(M: np.ndarray) -> np.ndarray:
    return np.triu(M) + np.triu(M, 1).T


def mass_matrix(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (n, n) [kg m^2], armature included."""
    model, data = pinocchio_model(robot)
    return _sym(pin.crba(model, data, _vec(robot, q, "q")).copy())


def coriolis_matrix(robot: RobotModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Coriolis and centrifugal matrix C(q, qd), shape (n, n) [kg m^2/s].

    The Christoffel-consistent factorisation, so that ``Mdot - 2 C`` is skew-symmetric.
    """
    model, data = pinocchio_model(robot)
    return pin.computeCoriolisMatrix(model, data, _vec(robot, q, "q"), _vec(robot, qd, "qd")).copy()


def gravity(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Gravity torque G(q), shape (n,) [N m]."""
    model, data = pinocchio_model(robot)
    return pin.computeGeneralizedGravity(model, data, _vec(robot, q, "q")).copy()


def bias(robot: RobotModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Bias torque C(q, qd) qd + G(q), shape (n,) [N m]."""
    model, data = pinocchio_model(robot)
    return pin.nonLinearEffects(model, data, _vec(robot, q, "q"), _vec(robot, qd, "qd")).copy()


def fk(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Flange pose in the world frame, shape (4, 4) [m]."""
    model, data = pinocchio_model(robot)
    pin.framesForwardKinematics(model, data, _vec(robot, q, "q"))
    return data.oMf[model.getFrameId(FLANGE_FRAME)].homogeneous.copy()


def link_poses(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Poses of the link frames in the world, shape (n, 4, 4) [m]."""
    model, data = pinocchio_model(robot)
    pin.forwardKinematics(model, data, _vec(robot, q, "q"))
    return np.stack([data.oMi[i + 1].homogeneous for i in range(robot.n)])


def jacobian(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """World-aligned geometric Jacobian of the flange, shape (6, n).

    Rows 0-2 map qd to the flange origin's linear velocity [m/s] in world axes, rows 3-5 to the
    flange's angular velocity [rad/s] in world axes.
    """
    model, data = pinocchio_model(robot)
    q = _vec(robot, q, "q")
    return pin.computeFrameJacobian(
        model, data, q, model.getFrameId(FLANGE_FRAME), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ).copy()


def _fext(robot: RobotModel, q: np.ndarray, f_ext: np.ndarray | None):
    """External flange wrench (world-aligned, at the flange) as Pinocchio's per-joint forces."""
    model, data = pinocchio_model(robot)
    forces = pin.StdVec_Force()
    for _ in range(model.njoints):
        forces.append(pin.Force.Zero())
    if f_ext is None:
        return forces
    w = np.asarray(f_ext, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise KinematicsError(f"f_ext must be a finite wrench of shape (6,) [N, N m], got {w.shape}")
    pin.framesForwardKinematics(model, data, q)
    fid = model.getFrameId(FLANGE_FRAME)
    at_flange = pin.SE3(np.eye(3), data.oMf[fid].translation.copy())
    world = at_flange.act(pin.Force(w[:3], w[3:]))
    jid = model.frames[fid].parentJoint
    forces[jid] = data.oMi[jid].actInv(world)
    return forces


def _recursive(
    algorithm: Any, robot: RobotModel, q: Any, qd: Any, x: Any, name: str, f_ext: np.ndarray | None
) -> np.ndarray:
    """Pinocchio's ``algorithm`` (RNEA or ABA) at ``(q, qd)`` and ``x`` (``name``: ``qdd`` or ``tau``),
    under the flange wrench ``f_ext``; shape (n,)."""
    model, data = pinocchio_model(robot)
    q = _vec(robot, q, "q")
    args = (model, data, q, _vec(robot, qd, "qd"), _vec(robot, x, name))
    if f_ext is None:
        return algorithm(*args).copy()
    return algorithm(*args, _fext(robot, q, f_ext)).copy()


def inverse_dynamics(
    robot: RobotModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, f_ext: np.ndarray | None = None
) -> np.ndarray:
    """Joint torque that produces ``qdd`` at state ``(q, qd)`` under the flange wrench ``f_ext``.

    ``tau = M(q) qdd + C(q, qd) qd + G(q) - J(q)^T f_ext``, shape (n,) [N m] (RNEA).
    """
    return _recursive(pin.rnea, robot, q, qd, qdd, "qdd", f_ext)


def forward_dynamics(
    robot: RobotModel, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, f_ext: np.ndarray | None = None
) -> np.ndarray:
    """Joint accelerations under torque ``tau`` and flange wrench ``f_ext``, shape (n,) [rad/s^2].

    ``qdd = M(q)^-1 (tau + J(q)^T f_ext - C(q, qd) qd - G(q))`` (ABA).
    """
    return _recursive(pin.aba, robot, q, qd, tau, "tau", f_ext)


def kinetic_energy(robot: RobotModel, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic energy ``0.5 qd^T M(q) qd`` [J], armature included."""
    qd = _vec(robot, qd, "qd")
    return float(0.5 * qd @ mass_matrix(robot, q) @ qd)


def potential_energy(robot: RobotModel, q: np.ndarray) -> float:
    """Gravitational potential energy ``-sum m_i g . c_i(q)`` [J] (zero at the world origin)."""
    model, data = pinocchio_model(robot)
    return float(pin.computePotentialEnergy(model, data, _vec(robot, q, "q")))
