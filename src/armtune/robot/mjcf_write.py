"""Write a :class:`~armtune.robot.model.RobotModel` as MuJoCo MJCF, the independent second engine
(reading MJCF is :mod:`armtune.robot.mjcf_read`).

The MJCF carries exactly the model's parameters: nested bodies at the joint placements, hinge joints
about the model's axes, each link's inertial (mass, centre of mass, full inertia tensor), joint
limits, damping (viscous friction), frictionloss (Coulomb friction) and armature, and a site at the
flange. No geometry is written; inertias are given explicitly, so MuJoCo computes M, C qd + G and G
from the same numbers by its own algorithms.
"""

from __future__ import annotations

import numpy as np

from armtune.robot.model import RobotModel


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _f(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def to_mjcf(robot: RobotModel, *, zero_friction: bool = False, timestep: float = 1e-3) -> str:
    """The MJCF text of ``robot``.

    Parameters
    ----------
    robot : RobotModel
        The arm to write (kinematics, inertias, joint ranges, friction, armature).
    zero_friction : bool
        Write damping, frictionloss and armature as zero (the rigid-body comparison).
    timestep : float
        MuJoCo's integration step [s] (irrelevant for dynamics queries).
    """
    lines = [
        f'<mujoco model="{robot.name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{timestep!r}" gravity="{_f(robot.gravity)}" integrator="RK4"/>',
        "  <worldbody>",
    ]
    indent = "    "
    for i in range(robot.n):
        T = robot.placements[i] if i else robot.base @ robot.placements[0]
        m, c, I = robot.masses[i], robot.coms[i], robot.inertias[i]
        full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        damping = 0.0 if zero_friction else robot.viscous[i]
        frictionloss = 0.0 if zero_friction else robot.coulomb[i]
        armature = 0.0 if zero_friction else robot.armature[i]
        limited = np.isfinite(robot.lower[i]) and np.isfinite(robot.upper[i])
        rng = f' range="{float(robot.lower[i])!r} {float(robot.upper[i])!r}"' if limited else ""
        lines += [
            f'{indent}<body name="link{i + 1}" pos="{_f(T[:3, 3])}" quat="{_f(_quat_wxyz(T[:3, :3]))}">',
            f'{indent}  <inertial pos="{_f(c)}" mass="{float(m)!r}" fullinertia="{_f(full)}"/>',
            f'{indent}  <joint name="{robot.joint_names[i]}" type="hinge" axis="{_f(robot.axes[i])}"'
            f'{rng} damping="{float(damping)!r}" frictionloss="{float(frictionloss)!r}"'
            f' armature="{float(armature)!r}"/>',
        ]
        indent += "  "
    F = robot.flange
    lines.append(f'{indent}<site name="flange" pos="{_f(F[:3, 3])}" quat="{_f(_quat_wxyz(F[:3, :3]))}"/>')
    for _ in range(robot.n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
