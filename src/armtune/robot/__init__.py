"""Robot models: the frozen :class:`RobotModel`, its builders (D-H, URDF, MJCF), the shipped arms, the
reference dynamics."""

from armtune.robot.dh import dh_placement, from_dh
from armtune.robot.library import load_robot, xarm6, xarm6_from_urdf, xarm6_urdf_path
from armtune.robot.mjcf_read import from_mjcf
from armtune.robot.mjcf_write import to_mjcf
from armtune.robot.model import RobotModel, check_inertia
from armtune.robot.reference import (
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
    "inverse_dynamics",
    "jacobian",
    "kinetic_energy",
    "load_robot",
    "mass_matrix",
    "potential_energy",
    "to_mjcf",
    "xarm6",
    "xarm6_from_urdf",
    "xarm6_urdf_path",
]
