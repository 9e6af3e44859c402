"""Robot models: the frozen :class:`RobotModel`, its builders (D-H, URDF, MJCF), the shipped arms,
their dynamics by Pinocchio (:mod:`~armtune.robot.pinocchio`, the oracle the compiled kernel is
checked against) and inverse kinematics (:mod:`~armtune.robot.kinematics`)."""

from armtune.robot.dh import dh_placement, from_dh
from armtune.robot.kinematics import IKResult, ik, ik_multistart, pose_error, start_seeds
from armtune.robot.library import load_robot, xarm6, xarm6_from_urdf, xarm6_urdf_path
from armtune.robot.mjcf_read import from_mjcf
from armtune.robot.mjcf_write import to_mjcf
from armtune.robot.model import RobotModel, check_inertia
from armtune.robot.pinocchio import (
    bias,
    coriolis_matrix,
    fk,
    forward_dynamics,
    gravity,
    inverse_dynamics,
    jacobian,
    kinetic_energy,
    mass_matrix,
    potential_energy,
)
from armtune.robot.urdf import from_urdf

__all__ = [
    "IKResult",
    "RobotModel",
    "bias",
    "check_inertia",
    "coriolis_matrix",
    "dh_placement",
    "fk",
    "forward_dynamics",
    "from_dh",
    "from_mjcf",
    "from_urdf",
    "gravity",
    "ik",
    "ik_multistart",
    "inverse_dynamics",
    "jacobian",
    "kinetic_energy",
    "load_robot",
    "mass_matrix",
    "pose_error",
    "potential_energy",
    "start_seeds",
    "to_mjcf",
    "xarm6",
    "xarm6_from_urdf",
    "xarm6_urdf_path",
]
