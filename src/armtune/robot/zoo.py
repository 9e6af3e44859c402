"""The arms of ``example-robot-data`` (Pinocchio's robot package on PyPI), loaded as their vendors ship them.

Each :class:`ZooArm` names a URDF inside the package's ``robots`` folder and the base and tip links
of its arm chain: a suggestion (the flange most users want), not a restriction; any pair of links
works with :func:`armtune.robot.from_urdf`. The humanoids and mobile manipulators (Baxter, TIAGo,
Talos, PR2) give one arm each, picked by base and tip link, with the torso, head, other arm and
grippers locked. :data:`UNMODELLED` lists chains of the package's files that cannot be modelled as
shipped; loading one raises the error that says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from armtune.errors import ModelError
from armtune.robot.model import RobotModel
from armtune.robot.urdf import from_urdf

__all__ = ["UNMODELLED", "ZOO", "CatalogueRow", "ZooArm", "catalogue", "robots_dir"]


def robots_dir() -> Path:
    """``share/example-robot-data/robots`` of the installed ``example-robot-data`` wheel.

    Raises
    ------
    ModelError
        If the package is not installed.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ModelError(
            "example-robot-data is not installed; pip install example-robot-data to use its arms"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


@dataclass(frozen=True)
class ZooArm:
    """A vendor URDF of example-robot-data and the chain to take from it.

    Attributes
    ----------
    key : str
        Short name (``"so100"``, ``"baxter_left"``).
    path : str
        The URDF, relative to :func:`robots_dir`.
    base_link, tip_link : str or None
        The chain's ends (None: the root; the end of the single revolute chain).
    ready : tuple of float, optional
        A start pose inside the limits [rad] (default: the middle of the joint ranges).
    """

    key: str
    path: str
    base_link: str | None
    tip_link: str | None
    ready: tuple[float, ...] | None = None

    @property
    def file(self) -> Path:
        """The URDF's path in the installed package."""
        return robots_dir() / self.path

    def kwargs(self) -> dict[str, Any]:
        """The :func:`~armtune.robot.from_urdf` arguments that pick this chain."""
        out: dict[str, Any] = {"base_link": self.base_link, "tip_link": self.tip_link}
        if self.ready is not None:
            out["configurations"] = {"ready": np.array(self.ready)}
        return out

    def load(self, **kwargs: Any) -> RobotModel:
        """The arm as a :class:`RobotModel` (``kwargs`` go to :func:`~armtune.robot.from_urdf`)."""
        return from_urdf(self.file, **{**self.kwargs(), **kwargs})


def _arms(*rows: tuple) -> dict[str, ZooArm]:
    return {row[0]: ZooArm(*row) for row in rows}


_UR_READY = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
#: Talos's arm hanging by the side, elbow bent: the middle of the ranges holds the arm out at the
#: shoulder's torque limit.
_TALOS_LEFT_READY = (0.0, 0.2, 0.0, -0.5, 0.0, 0.0, 0.0)
#: PR2's arm pointing down and forward: its shoulder's counterbalance spring is not in the URDF,
#: so the middle of the ranges needs more than the 30 N m the shoulder lift may give.
_PR2_LEFT_READY = (0.3, 1.25, 0.0, -0.3, 0.0, -0.3, 0.0)

#: Every fixed-base serial arm of example-robot-data, by key.
ZOO: dict[str, ZooArm] = _arms(
    ("ur3", "ur_description/urdf/ur3_robot.urdf", None, "tool0", _UR_READY),
    ("ur3_joint_limited", "ur_description/urdf/ur3_joint_limited_robot.urdf", None, "tool0", _UR_READY),
    ("ur3_gripper", "ur_description/urdf/ur3_gripper.urdf", None, "tool0", _UR_READY),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", None, "tool0", _UR_READY),
    ("ur5_joint_limited", "ur_description/urdf/ur5_joint_limited_robot.urdf", None, "tool0", _UR_READY),
    ("ur5_gripper", "ur_description/urdf/ur5_gripper.urdf", None, "tool0", _UR_READY),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", None, "tool0", _UR_READY),
    ("ur10_joint_limited", "ur_description/urdf/ur10_joint_limited_robot.urdf", None, "tool0", _UR_READY),
    (
        "panda",
        "panda_description/urdf/panda.urdf",
        None,
        "panda_hand_tcp",
        (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
    ),
    (
        "panda_collision",
        "panda_description/urdf/panda_collision.urdf",
        None,
        "panda_hand_tcp",
        (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
    ),
    (
        "kinova",
        "kinova_description/robots/kinova.urdf",
        None,
        "j2s6s200_end_effector",
        (4.8046, 2.9248, 1.0021, 4.2031, 1.4458, 1.3233),
    ),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", None, "link_eef"),
    ("z1", "z1_description/urdf/z1.urdf", None, "gripperStator"),
    ("so100", "so_arm_description/urdf/so100.urdf", None, "gripper"),
    ("so101", "so_arm_description/urdf/so101.urdf", None, "gripper_frame_link"),
    ("baxter_left", "baxter_description/urdf/baxter.urdf", "torso", "left_gripper"),
    ("baxter_right", "baxter_description/urdf/baxter.urdf", "torso", "right_gripper"),
    ("tiago", "tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_tool_link"),
    ("tiago_no_hand", "tiago_description/robots/tiago_no_hand.urdf", "torso_lift_link", "arm_tool_link"),
    ("tiago_dual_left", "tiago_description/robots/tiago_dual.urdf", "torso_lift_link", "arm_left_tool_link"),
    (
        "tiago_pro_left",
        "tiago_pro_description/robots/tiago_pro.urdf",
        "torso_lift_link",
        "arm_left_tool_link",
    ),
    (
        "talos_left",
        "talos_data/robots/talos_reduced.urdf",
        "torso_2_link",
        "gripper_left_base_link",
        _TALOS_LEFT_READY,
    ),
    (
        "talos_right",
        "talos_data/robots/talos_reduced.urdf",
        "torso_2_link",
        "gripper_right_base_link",
        (0.0, -0.2, 0.0, -0.5, 0.0, 0.0, 0.0),
    ),
    (
        "talos_left_arm",
        "talos_data/robots/talos_left_arm.urdf",
        None,
        "gripper_left_base_link",
        _TALOS_LEFT_READY[1:],
    ),
    (
        "pr2_left",
        "pr2_description/urdf/pr2.urdf",
        "torso_lift_link",
        "l_wrist_roll_link",
        _PR2_LEFT_READY,
    ),
    ("finger_edu", "finger_edu_description/robots/finger_edu.urdf", None, "finger_tip_link"),
    ("two_dofs", "asr_twodof_description/urdf/TwoDofs.urdf", None, "Tip"),
    ("double_pendulum", "double_pendulum_description/urdf/double_pendulum_continuous.urdf", None, "link2"),
)

#: Chains of example-robot-data that cannot be modelled as shipped; loading one raises the error
#: that says why (an empty file, a joint range of zero width, a prismatic or mimic joint in the chain).
UNMODELLED: tuple[ZooArm, ...] = (
    ZooArm("ur3_empty", "ur_description/urdf/ur3.urdf", None, None),
    ZooArm("double_pendulum_zero_range", "double_pendulum_description/urdf/double_pendulum.urdf", None, None),
    ZooArm("tiago_with_torso_lift", "tiago_description/robots/tiago.urdf", None, "arm_tool_link"),
    ZooArm(
        "tiago_pro_finger",
        "tiago_pro_description/robots/tiago_pro.urdf",
        "gripper_left_base_link",
        "gripper_left_fingertip_left_link",
    ),
)


@dataclass(frozen=True)
class CatalogueRow:
    """One arm ``armtune robots`` lists: where it comes from, its joints and chain, whether it loads."""

    name: str
    source: str
    joints: int | None
    base_link: str | None
    tip_link: str | None
    status: str


def catalogue() -> list[CatalogueRow]:
    """The registered arms, then every :data:`ZOO` and :data:`UNMODELLED` chain when installed.

    Each is loaded to count its joints; ``status`` is ``"ok"`` or the one-line error that refuses
    it. Without example-robot-data only the registered arms are listed.
    """
    from armtune.errors import ArmtuneError
    from armtune.robot.library import ROBOTS

    rows = []
    for key, build in ROBOTS.items():
        robot = build()
        rows.append(CatalogueRow(key, "registered", robot.n, None, None, "ok"))
    try:
        folder = robots_dir()
    except ModelError:
        return rows
    for arm in (*ZOO.values(), *UNMODELLED):
        try:
            robot, status = arm.load(), "ok"
        except ArmtuneError as exc:
            robot, status = None, str(exc)
        rows.append(
            CatalogueRow(
                arm.key,
                str(folder / arm.path),
                None if robot is None else robot.n,
                arm.base_link,
                arm.tip_link,
                status,
            )
        )
    return rows
