"""Third-party arms as shipped by example-robot-data (Pinocchio's robot package on the package index)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from armtune.robot.zoo import robots_dir


@dataclass(frozen=True)
class VendorArm:
    """A vendor URDF and how to load it: the tip link and a ready pose inside its limits [rad]."""

    key: str
    path: str
    tip_link: str
    ready: tuple[float, ...]
    locked: dict[str, float] = field(default_factory=dict)

    @property
    def file(self) -> Path:
        return robots_dir() / self.path

    def kwargs(self) -> dict:
        return {"tip_link": self.tip_link, "configurations": {"ready": np.array(self.ready)}}


ARMS = {
    # 7 joints, two prismatic fingers (one a mimic joint) on the hand, q = 0 outside joint 4's range
    "panda": VendorArm(
        "panda",
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
    ),
    "ur5": VendorArm(
        "ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
    ),
    # Kinova Jaco 2 (j2s6s200): continuous joints 1, 4 and 6, q = 0 outside joints 2, 3 and 5
    "kinova": VendorArm(
        "kinova",
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_end_effector",
        (4.8046, 2.9248, 1.0021, 4.2031, 1.4458, 1.3233),
    ),
}


def moving_mass(path: Path) -> float:
    """Sum of the URDF masses of every link below the first movable joint (read with ElementTree)."""
    root = ET.parse(path).getroot()
    children: dict[str, list[tuple[str, str]]] = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(
            (j.get("type"), j.find("child").get("link"))
        )
    masses = {}
    for link in root.findall("link"):
        m = link.find("inertial/mass")
        masses[link.get("name")] = 0.0 if m is None else float(m.get("value"))
    parents = {c for kids in children.values() for _, c in kids}
    stack = [(next(k for k in masses if k not in parents), False)]
    total = 0.0
    while stack:
        link, moving = stack.pop()
        total += masses[link] if moving else 0.0
        for kind, child in children.get(link, []):
            stack.append((child, moving or kind != "fixed"))
    return total


def full_state(model: pin.Model, robot, q: np.ndarray, qd: np.ndarray):
    """The full file's configuration and velocity: chain joints at (q, qd), locked ones at rest.

    Returns ``(q_full, v_full, sel)``, ``sel`` the velocity indices of the chain joints in order.
    """
    qf, vf, idx = pin.neutral(model), np.zeros(model.nv), []
    for j in range(1, model.njoints):
        jm, name = model.joints[j], model.names[j]
        value = robot.joint_names.index(name) if name in robot.joint_names else None
        x = q[value] if value is not None else robot.locked[name]
        if jm.nq == 2:
            qf[jm.idx_q : jm.idx_q + 2] = (np.cos(x), np.sin(x))
        else:
            qf[jm.idx_q] = x
        if value is not None:
            vf[jm.idx_v] = qd[value]
            idx.append(jm.idx_v)
    order = [
        robot.joint_names.index(model.names[j])
        for j in range(1, model.njoints)
        if model.names[j] in robot.joint_names
    ]
    return qf, vf, np.array(idx)[np.argsort(order)]


def _xml_precision(digits: int) -> int:
    """Set the digits MuJoCo's XML writer prints (0: the shortest text that reads back exactly)."""
    import ctypes

    import mujoco

    lib = ctypes.CDLL(next((Path(mujoco.__file__).parent).glob("libmujoco.so*")).as_posix())
    before = lib._mjPRIVATE__get_xml_precision()
    lib._mjPRIVATE__set_xml_precision(digits)
    return before


def mujoco_mjcf(urdf: Path, out: Path) -> Path:
    """The MJCF that MuJoCo writes from a vendor URDF (``mj_saveLastXML``), every number exact.

    Meshes are dropped (the inertials are given explicitly) and no fixed link is fused, so the
    URDF's links are the MJCF's bodies. MuJoCo's writer prints six digits by default; the test
    knob its own tests use makes it print each number exactly.
    """
    import mujoco

    root = ET.parse(urdf).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for elem in link.findall(tag):
                link.remove(elem)
    extra = ET.SubElement(root, "mujoco")
    ET.SubElement(extra, "compiler", {"fusestatic": "false", "inertiafromgeom": "false"})
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    before = _xml_precision(0)
    try:
        mujoco.mj_saveLastXML(str(out), model)
    finally:
        _xml_precision(before)
    return out
