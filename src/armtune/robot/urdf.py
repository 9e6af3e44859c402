"""Build a :class:`~armtune.robot.model.RobotModel` from a URDF file, through Pinocchio's parser.

Pinocchio reads the URDF and merges links attached by fixed joints into their parents (inertias by
the parallel-axis theorem); this module then reads the serial chain of revolute (or continuous)
joints back out of the Pinocchio model: joint placements, axes, link inertials, limits and the
``<dynamics damping friction>`` values (as viscous and Coulomb friction). URDF has no armature
field, so it is given as an argument.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from armtune.errors import UnsupportedJointError, URDFError
from armtune.robot.model import RobotModel


def from_urdf(
    urdf: str | Path,
    *,
    tip_link: str | None = None,
    armature: Any = 0.0,
    name: str | None = None,
    gravity: Any = (0.0, 0.0, -9.81),
    configurations: Mapping[str, Any] | None = None,
    source: str | None = None,
) -> RobotModel:
    """Read a serial revolute arm from a URDF.

    Parameters
    ----------
    urdf : str or Path
        Path to a ``.urdf`` file, or the XML text itself (a string that starts with ``<``).
    tip_link : str, optional
        Link whose frame is the flange. Defaults to the child link of the last movable joint.
    armature : float or array_like, shape (n,)
        Reflected rotor inertia per joint [kg m^2] (URDF cannot express it).
    name : str, optional
        Model name; defaults to the URDF's robot name.
    gravity : array_like, shape (3,)
        [m/s^2] in the world frame.
    configurations : mapping, optional
        Named configurations [rad] besides ``q_zero``.
    """
    text, origin = _read(urdf)
    try:
        pmodel = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError, TypeError) as exc:
        raise URDFError(
            f"{origin} does not parse as URDF: {str(exc).strip().splitlines()[0].rstrip('.')}. "
            "Check that it is well-formed XML with <robot>, <link> and <joint> "
            "elements"
        ) from None
    n = pmodel.njoints - 1
    if n < 1:
        raise URDFError(f"{origin} has no movable joints")
    placements, axes, masses, coms, inertias = [], [], [], [], []
    lower, upper, vel, eff, visc, coul = [], [], [], [], [], []
    for j in range(1, pmodel.njoints):
        jm = pmodel.joints[j]
        jname = pmodel.names[j]
        if pmodel.parents[j] != j - 1:
            raise URDFError(
                f"{origin}: joint {jname!r} branches off joint {pmodel.names[pmodel.parents[j]]!r}; "
                "armtune models serial chains only (remove or fix the side branch)"
            )
        if jm.nv != 1:
            raise UnsupportedJointError(
                f"{origin}: joint {jname!r} is a {jm.shortname()} with {jm.nv} degrees of freedom; "
                "only revolute and continuous joints are supported"
            )
        jdata = jm.createData()
        jm.calc(jdata, pin.neutral(pmodel)[jm.idx_q : jm.idx_q + jm.nq])
        S = np.asarray(jdata.S).reshape(6)
        if np.linalg.norm(S[:3]) > 1e-12 or np.linalg.norm(S[3:]) < 0.5:
            raise UnsupportedJointError(
                f"{origin}: joint {jname!r} ({jm.shortname()}) is not a revolute joint; "
                "prismatic joints are not supported"
            )
        axes.append(S[3:])
        placements.append(pmodel.jointPlacements[j].homogeneous)
        inertia = pmodel.inertias[j]
        masses.append(inertia.mass)
        coms.append(np.asarray(inertia.lever))
        inertias.append(np.asarray(inertia.inertia))
        iv = jm.idx_v
        if jm.nq == 1:
            lower.append(pmodel.lowerPositionLimit[jm.idx_q])
            upper.append(pmodel.upperPositionLimit[jm.idx_q])
        else:
            lower.append(-np.inf)
            upper.append(np.inf)
        vel.append(pmodel.velocityLimit[iv])
        eff.append(pmodel.effortLimit[iv])
        visc.append(pmodel.damping[iv])
        coul.append(pmodel.friction[iv])
    flange = _tip_frame(pmodel, tip_link, origin)
    vel = [v if v > 0 else np.inf for v in vel]
    eff = [e if e > 0 else np.inf for e in eff]
    return RobotModel(
        name=name or pmodel.name or "robot",
        joint_names=tuple(pmodel.names[1:]),
        placements=np.stack(placements),
        axes=np.stack(axes),
        masses=np.asarray(masses),
        coms=np.stack(coms),
        inertias=np.stack(inertias),
        lower=np.asarray(lower),
        upper=np.asarray(upper),
        velocity_limit=np.asarray(vel),
        effort_limit=np.asarray(eff),
        viscous=np.asarray(visc),
        coulomb=np.asarray(coul),
        armature=np.broadcast_to(np.asarray(armature, dtype=float), (n,)).copy(),
        flange=flange,
        gravity=gravity,
        configurations=dict(configurations or {}),
        source=source if source is not None else f"URDF {origin}",
    )


def _read(urdf: str | Path) -> tuple[str, str]:
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        return urdf, "the URDF text"
    path = Path(urdf)
    if not path.is_file():
        raise URDFError(f"URDF file {str(path)!r} does not exist; give the path of a .urdf file")
    try:
        return path.read_text(encoding="utf-8"), f"URDF file {str(path)!r}"
    except (OSError, UnicodeDecodeError) as exc:
        raise URDFError(f"cannot read URDF file {str(path)!r}: {exc}") from None


def _tip_frame(pmodel: pin.Model, tip_link: str | None, origin: str) -> np.ndarray:
    last = pmodel.njoints - 1
    bodies = [f for f in pmodel.frames if f.type == pin.FrameType.BODY]
    if tip_link is None:
        on_last = [f for f in bodies if f.parentJoint == last]
        return on_last[0].placement.homogeneous if on_last else np.eye(4)
    for f in bodies:
        if f.name == tip_link:
            if f.parentJoint != last:
                raise URDFError(
                    f"{origin}: tip link {tip_link!r} is not carried by the last joint {pmodel.names[last]!r}"
                )
            return f.placement.homogeneous
    names = [f.name for f in bodies]
    raise URDFError(f"{origin}: no link named {tip_link!r}; links are {names}")
