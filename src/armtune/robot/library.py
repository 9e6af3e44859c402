"""Robots that ship with armtune, with the sources of every number.

The UFACTORY xArm6 is the arm of the paper: kinematics from its Table 2 (modified D-H), masses and
centres of mass from its Table 3. The paper gives no inertia tensors; UFACTORY's xarm_ros
(``link_inertial/xarm6_type6_HT_BR2.yaml``) does, for slightly different masses (2.3814, 2.2675, 1.875,
1.3192, 1.33854, 0.17 kg), so each tensor is scaled by ``paper mass / UFACTORY mass`` (a uniform density
change of the same shape). The centres of mass are written in UFACTORY's URDF link frames, which for
link 2 differ from the D-H frame by the joint-2 offset; the D-H build rotates them accordingly.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from armtune.robot.dh import from_dh
from armtune.robot.mjcf_read import MJCF_SUFFIXES, from_mjcf
from armtune.robot.model import RobotModel, rot_z, transform
from armtune.robot.urdf import from_urdf

#: Table 2 of the paper: a_{i-1} [mm], alpha_{i-1} [deg], d_i [mm], offset_i [deg].
XARM6_DH_MM_DEG = np.array(
    [
        [0.0, 0.0, 267.0, 0.0],
        [0.0, -90.0, 0.0, -79.34995],
        [289.48866, 0.0, 0.0, 79.34995],
        [77.5, -90.0, 342.5, 0.0],
        [0.0, 90.0, 0.0, 0.0],
        [76.0, -90.0, 97.0, 0.0],
    ]
)
#: Joint limits of Table 2 [deg].
XARM6_LIMITS_DEG = np.array(
    [
        [-360.0, 360.0],
        [-118.0, 120.0],
        [-225.0, 11.0],
        [-360.0, 360.0],
        [-97.0, 180.0],
        [-360.0, 360.0],
    ]
)
#: Table 3: link masses [kg].
XARM6_MASSES = np.array([2.177, 2.011, 1.725, 1.211, 1.206, 0.17])
#: Table 3: centres of mass in the URDF link frames [mm].
XARM6_COMS_MM = np.array(
    [
        [0.15, 27.24, -13.57],
        [36.7, -220.9, 33.56],
        [69.77, 113.5, 11.6],
        [-0.2, 20.0, -26.0],
        [63.87, 29.3, 3.5],
        [0.0, -6.77, -10.98],
    ]
)
#: UFACTORY xarm_ros inertias about the CoM, ``ixx, ixy, ixz, iyy, iyz, izz`` [kg m^2], and the masses
#: they belong to [kg].
XARM6_UFACTORY_INERTIAS = np.array(
    [
        [0.0058562, -1.79e-05, 3.55e-06, 0.0050316, -0.000888336, 0.003536652],
        [0.028315776, 0.005, 0.00066546, 0.0058, -0.0045741, 0.0273447],
        [0.0063483, -0.0015397, 0.00096858, 0.00379758, 0.00186567, 0.00595768],
        [0.004896, -6.925e-06, -1.418e-05, 0.00445694, -0.00023186, 0.00134332],
        [0.00146378, -0.000450624, 0.000284306, 0.00184192, 0.000130866, 0.002333524],
        [9.3e-05, 0.0, 0.0, 5.87e-05, -3.6e-06, 0.000132],
    ]
)
XARM6_UFACTORY_MASSES = np.array([2.3814, 2.2675, 1.875, 1.3192, 1.33854, 0.17])
XARM6_EFFORT = np.array([50.0, 50.0, 32.0, 32.0, 32.0, 20.0])
XARM6_VELOCITY = np.full(6, 3.14)
#: xarm_description's joint dynamics: damping [N m s/rad] and friction [N m] on every joint.
XARM6_URDF_DAMPING = 1.0
XARM6_URDF_FRICTION = 1.0
#: A ready pose with the tool pointing straight down, about 0.3 m in front of the base [rad].
XARM6_READY = np.array([0.0, -0.5, -0.6, 0.0, 1.1, 0.0])

_XARM6_SOURCE = (
    "xArm6: modified D-H Table 2 and masses/CoMs Table 3 of 'Improved DBO algorithm tunes fuzzy-PD "
    "controller for robot manipulator trajectory tracking' (doi 10.1177/17483026251331506); inertia "
    "tensors from UFACTORY xarm_ros xarm6_type6_HT_BR2.yaml scaled by paper/UFACTORY mass; effort "
    "limits 50, 50, 32, 32, 32, 20 N m, speed 3.14 rad/s."
)


def xarm6_urdf_path() -> Path:
    """Path of the xArm6 URDF shipped with armtune (UFACTORY link frames, the paper's numbers)."""
    return Path(str(resources.files("armtune") / "data" / "xarm6.urdf"))


def xarm6(*, friction: bool = False, armature: Any = 0.0) -> RobotModel:
    """The paper's UFACTORY xArm6, built from the modified D-H table.

    Parameters
    ----------
    friction : bool
        If true, every joint gets xarm_description's viscous 1.0 N m s/rad and Coulomb 1.0 N m
        (a plausible "true plant"); the paper's nominal model has none.
    armature : float or array_like, shape (6,)
        Rotor inertia reflected through each gear [kg m^2], added to M's diagonal. The paper's model
        has none; about 0.05 kg m^2 is plausible for the xArm's harmonic drives.

    Returns
    -------
    RobotModel
        Named configurations ``q_zero`` and ``ready``.
    """
    dh = XARM6_DH_MM_DEG.copy()
    table = np.column_stack([dh[:, 0] * 1e-3, np.radians(dh[:, 1]), dh[:, 2] * 1e-3, np.radians(dh[:, 3])])
    frames = np.tile(np.eye(4), (6, 1, 1))
    frames[1] = transform(rot_z(-table[1, 3]))
    inertias = XARM6_UFACTORY_INERTIAS * (XARM6_MASSES / XARM6_UFACTORY_MASSES)[:, None]
    lim = np.radians(XARM6_LIMITS_DEG)
    return from_dh(
        table,
        XARM6_MASSES,
        XARM6_COMS_MM * 1e-3,
        inertias,
        inertial_frames=frames,
        name="xArm6",
        lower=lim[:, 0],
        upper=lim[:, 1],
        velocity_limit=XARM6_VELOCITY,
        effort_limit=XARM6_EFFORT,
        viscous=XARM6_URDF_DAMPING if friction else 0.0,
        coulomb=XARM6_URDF_FRICTION if friction else 0.0,
        armature=armature,
        configurations={"ready": XARM6_READY},
        source=_XARM6_SOURCE,
    )


def xarm6_from_urdf(*, armature: Any = 0.0) -> RobotModel:
    """The xArm6 read from the shipped URDF (with its joint friction, viscous 1.0 and Coulomb 1.0)."""
    return from_urdf(
        xarm6_urdf_path(),
        tip_link="link6",
        armature=armature,
        name="xArm6",
        configurations={"ready": XARM6_READY},
        source=_XARM6_SOURCE + " Read from the shipped xarm6.urdf.",
    )


ROBOTS = {"xarm6": xarm6}


def load_robot(name_or_path: str | Path, **kwargs: Any) -> RobotModel:
    """A robot by registered name (``"xarm6"``), from a URDF path, or from an MJCF path (``.xml``).

    ``kwargs`` go to the builder (:func:`xarm6`, :func:`~armtune.robot.from_urdf`,
    :func:`~armtune.robot.from_mjcf`); ``armature=None`` means the builder's default.
    """
    key = str(name_or_path)
    if kwargs.get("armature", 0.0) is None and not key.lower().endswith(MJCF_SUFFIXES):
        kwargs.pop("armature")
    if key.lower() in ROBOTS:
        return ROBOTS[key.lower()](**kwargs)
    if key.lower().endswith(MJCF_SUFFIXES):
        return from_mjcf(name_or_path, **kwargs)
    return from_urdf(name_or_path, **kwargs)
