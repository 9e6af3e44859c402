"""Build a :class:`~armtune.robot.model.RobotModel` from a MuJoCo MJCF file (``arm.xml``).

The file is compiled by MuJoCo's own compiler, then the compiled model's tree (body placements,
joint anchors and axes, inertials, ranges, damping, friction loss, armature) is translated into a
full :class:`pinocchio.Model`, from which :mod:`armtune.robot.chain` picks the chain between
``base_link`` and ``tip_link`` (body or site names) and locks the rest, as for URDF. (Writing a
model as MJCF is :mod:`armtune.robot.mjcf_write`.)

Why MuJoCo's compiler and not Pinocchio's MJCF parser: MJCF is defined by what MuJoCo compiles.
Vendor files (MuJoCo Menagerie's arms among them) lean on its defaults and ``childclass``,
``<include>``, ``<frame>``, angles in degrees by default, inertias computed from geoms and meshes
when ``<inertial>`` is absent, ``autolimits``, joint ``ref`` and several joints in one body; the
compiled model has settled all of that into numbers, so reading them back leaves nothing to
re-implement. Pinocchio's parser covers a subset of these; it serves the tests as an independent
second reader.

Decisions
---------
* A hinge without a range (``limited="false"``) is continuous: its limits are minus and plus
  infinity. A joint ``ref`` is honoured: the angle is MuJoCo's ``qpos`` (the body is at its
  modelled pose at ``q = ref``).
* Sites become frames of the body that carries them, so a flange ``site`` can be the tip.
* Joint springs (``stiffness``), gravity compensation (``gravcomp``) and an active ``weld`` or
  ``connect`` on a body the chain moves change the arm's dynamics in ways armtune does not model:
  each is an :class:`~armtune.errors.MJCFError` naming the element. A ``<joint>`` equality is a
  mimic joint (the follower is locked at the position its leader's lock gives it). Actuators and
  tendons only act on the arm: they are not read (armtune's controllers give joint torques).
* Effort limits are the joints' ``actuatorfrcrange``; MJCF has no velocity limits (infinite).
* ``armature`` and ``gravity`` default to the file's (``<joint armature>``, ``<option gravity>``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from armtune.errors import MJCFError
from armtune.robot.chain import Described, build_robot, moved_links, select_chain
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    import mujoco

__all__ = ["MJCF_SUFFIXES", "from_mjcf"]

#: File name endings read as MJCF.
MJCF_SUFFIXES = (".xml", ".mjcf")


def _mujoco() -> Any:
    """The ``mujoco`` module (an optional dependency: ``pip install armtune[mjcf]``)."""
    try:
        import mujoco
    except ImportError:
        raise MJCFError(
            "reading MJCF needs MuJoCo's compiler: pip install mujoco (or armtune[mjcf])"
        ) from None
    return mujoco


def from_mjcf(
    mjcf: str | Path,
    *,
    base_link: str | None = None,
    tip_link: str | None = None,
    locked: Mapping[str, float] | None = None,
    armature: Any = None,
    name: str | None = None,
    gravity: Any = None,
    configurations: Mapping[str, Any] | None = None,
    source: str | None = None,
) -> RobotModel:
    """Read the serial revolute chain from ``base_link`` to ``tip_link`` of an MJCF model.

    Parameters
    ----------
    mjcf : str or Path
        Path to an MJCF file (its includes and meshes are found relative to it), or the XML text
        itself (a string that starts with ``<``).
    base_link : str, optional
        Body the chain starts from; the world body (``"world"``) by default.
    tip_link : str, optional
        Body or site whose frame is the flange. By default the chain follows the hinges down from
        ``base_link`` while there is one way on, and the flange is its last body.
    locked : mapping of str to float, optional
        Positions [rad or m] of joints to lock, by joint name (off-chain joints lock at 0, a
        ``<joint>`` equality's follower at its polynomial of the leader).
    armature : float, array_like of shape (n,), or None
        Reflected rotor inertia per chain joint [kg m^2]; None takes the file's ``armature``.
    name : str, optional
        Model name; defaults to the MJCF's ``model`` attribute.
    gravity : array_like of shape (3,), optional
        [m/s^2] in the world frame; None takes the file's ``<option gravity>``.
    configurations : mapping, optional
        Named configurations [rad] besides ``q_zero`` (e.g. ``ready``).
    source : str, optional
        Provenance text; by default the file, plus what was locked.

    Returns
    -------
    RobotModel

    Raises
    ------
    MJCFError
        Naming the file and the body, joint or element: a file that does not compile or that MuJoCo's
        compiler warns of, a number that is not finite, beyond 1e15 or a negative magnitude, an
        unknown body, a base not above the tip, a floating base, a joint spring, gravity
        compensation, a loop-closing equality on the arm.
    UnsupportedJointError
        A slide, ball or free joint inside the chain.
    """
    m, origin = _compile(mjcf)
    _check_numbers(m, origin)
    pmodel, frames_of = _pinocchio(m)
    described = Described(
        origin=origin,
        error=MJCFError,
        root=m.body(0).name or "world",
        word="body",
        mimic=_mimic(m),
        massless=lambda body: "has mass 0",
    )
    chain = select_chain(pmodel, described, base_link=base_link, tip_link=tip_link, locked=locked)
    _check_passive(m, pmodel, chain, origin, frames_of)
    return build_robot(
        pmodel,
        described,
        chain,
        armature=armature,
        name=name or m.names[: m.names.find(b"\0")].decode() or None,
        gravity=np.array(m.opt.gravity) if gravity is None else gravity,
        configurations=configurations,
        source=source,
        kind="MJCF",
    )


def _compile(mjcf: str | Path) -> tuple[mujoco.MjModel, str]:
    """The compiled model and the file's name for messages.

    What MuJoCo's compiler warns of (a NaN in the XML, an inertia too close to singular) is an error:
    the compiled numbers are not to be trusted. Its warnings are collected instead of being printed and
    appended to ``MUJOCO_LOG.TXT`` in the working folder, MuJoCo's default.
    """
    mujoco = _mujoco()
    if isinstance(mjcf, str) and mjcf.lstrip().startswith("<"):
        load, arg, origin = mujoco.MjModel.from_xml_string, mjcf, "the MJCF text"
    else:
        path = Path(mjcf)
        if not path.is_file():
            raise MJCFError(f"MJCF file {str(path)!r} does not exist; give the path of an MJCF .xml file")
        load, arg, origin = mujoco.MjModel.from_xml_path, str(path), path.name
    warned: list[str] = []
    before = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warned.append)
    try:
        model = load(arg)
    except (ValueError, RuntimeError) as exc:
        first = " ".join(str(exc).split())
        raise MJCFError(f"{origin} does not compile as MJCF: {first}") from None
    finally:
        mujoco.set_mju_user_warning(before)
    if warned:
        raise MJCFError(f"{origin}: MuJoCo's compiler warns: {' '.join(warned[0].split())}")
    return model, origin


#: Largest magnitude of a number armtune reads from a compiled MJCF (SI units, as for URDF).
MAX_MAGNITUDE = 1e15

#: The compiled model's arrays armtune reads: (array, MJCF attribute, what indexes it).
_NUMBERS = (
    ("body_pos", "pos", "body"),
    ("body_quat", "quat", "body"),
    ("body_mass", "mass", "body"),
    ("body_ipos", "inertial pos", "body"),
    ("body_iquat", "inertial quat", "body"),
    ("body_inertia", "inertia", "body"),
    ("body_gravcomp", "gravcomp", "body"),
    ("jnt_pos", "pos", "joint"),
    ("jnt_axis", "axis", "joint"),
    ("jnt_range", "range", "joint"),
    ("jnt_stiffness", "stiffness", "joint"),
    ("jnt_actfrcrange", "actuatorfrcrange", "joint"),
    ("qpos0", "ref", "qpos"),
    ("dof_damping", "damping", "dof"),
    ("dof_frictionloss", "frictionloss", "dof"),
    ("dof_armature", "armature", "dof"),
    ("site_pos", "pos", "site"),
    ("site_quat", "quat", "site"),
    ("eq_data", "data", "equality"),
)
#: Arrays whose entries are magnitudes (MuJoCo's compiler takes a negative one).
_NON_NEGATIVE = ("dof_damping", "dof_frictionloss", "dof_armature")


def _check_numbers(m: mujoco.MjModel, origin: str) -> None:
    """Every number armtune reads from the compiled model finite and within :data:`MAX_MAGNITUDE`.

    MuJoCo's compiler lets some through (a NaN ``frictionloss`` or ``damping``, a huge ``pos``); the
    message names the element and its attribute.
    """
    owner = {
        "body": lambda i: ("body", i),
        "joint": lambda i: ("joint", i),
        "site": lambda i: ("site", i),
        "dof": lambda i: ("joint", int(m.dof_jntid[i])),
        "qpos": lambda i: ("joint", int(np.searchsorted(m.jnt_qposadr, i, side="right")) - 1),
        "equality": lambda i: ("equality", i),
    }
    opt = np.asarray(m.opt.gravity, dtype=float)
    if not np.all(np.isfinite(opt) & (np.abs(opt) <= MAX_MAGNITUDE)):
        raise MJCFError(f"{origin}: <option gravity> is {_shown(opt)}; {_BOUND}")
    for array, attr, index in _NUMBERS:
        values = np.asarray(getattr(m, array), dtype=float)
        if values.size == 0:
            continue
        rows = values.reshape(values.shape[0], -1)
        bad = ~(np.isfinite(rows) & (np.abs(rows) <= MAX_MAGNITUDE))
        if array == "jnt_range":
            bad &= np.asarray(m.jnt_limited, dtype=bool)[:, None]
        rule = _BOUND
        if not bad.any() and array in _NON_NEGATIVE:
            bad, rule = rows < 0.0, f"{attr} is a magnitude, at least 0"
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            kind, k = owner[index](i)
            name = _name(m, kind, k) if kind != "equality" else f"equality{k}"
            raise MJCFError(f"{origin}: <{kind} name={name!r}> {attr} is {_shown(rows[i])}; {rule}")


_BOUND = (
    f"every number of a body, joint, inertial or site must be finite and within {MAX_MAGNITUDE:g} in "
    "magnitude"
)


def _shown(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.ravel(values))


def _name(m: mujoco.MjModel, kind: str, i: int) -> str:
    obj = m.body(i) if kind == "body" else m.joint(i) if kind == "joint" else m.site(i)
    return obj.name or f"{kind}{i}"


def _se3(pos: np.ndarray, quat: np.ndarray | None = None) -> pin.SE3:
    R = np.eye(3) if quat is None else pin.Quaternion(*np.asarray(quat, dtype=float)).toRotationMatrix()
    return pin.SE3(R, np.asarray(pos, dtype=float).copy())


def _joint_model(kind: Any, axis: np.ndarray):
    mj = _mujoco().mjtJoint
    if kind == int(mj.mjJNT_HINGE):
        return pin.JointModelRevoluteUnaligned(axis)
    if kind == int(mj.mjJNT_SLIDE):
        return pin.JointModelPrismaticUnaligned(axis)
    if kind == int(mj.mjJNT_BALL):
        return pin.JointModelSpherical()
    return pin.JointModelFreeFlyer()


def _pinocchio(m: mujoco.MjModel) -> tuple[pin.Model, dict[str, int]]:
    """The full Pinocchio model of a compiled MJCF, and each body's MuJoCo id by frame name."""
    hinge, slide = int(_mujoco().mjtJoint.mjJNT_HINGE), int(_mujoco().mjtJoint.mjJNT_SLIDE)
    model = pin.Model()
    model.name = m.names[: m.names.find(b"\0")].decode() or "robot"
    world = _name(m, "body", 0)
    model.addFrame(pin.Frame(world, 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    at = {0: (0, pin.SE3.Identity(), model.getFrameId(world, pin.FrameType.BODY))}
    bodies = {world: 0}
    effort, damping, friction, armature, lower, upper = [], [], [], [], [], []
    for b in range(1, m.nbody):
        parent_joint, X, prev = at[int(m.body_parentid[b])]
        F = X * _se3(m.body_pos[b], m.body_quat[b])
        for k in range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b])):
            kind, axis, anchor = int(m.jnt_type[k]), np.array(m.jnt_axis[k]), np.array(m.jnt_pos[k])
            placement = F * _se3(anchor)
            ref = float(m.qpos0[m.jnt_qposadr[k]]) if kind in (hinge, slide) else 0.0
            if kind == hinge and ref:
                placement = placement * pin.SE3(pin.exp3(-ref * axis), np.zeros(3))
            elif kind == slide and ref:
                placement = placement * _se3(-ref * axis)
            limited = bool(m.jnt_limited[k])
            jid = model.addJoint(parent_joint, _joint_model(kind, axis), placement, _name(m, "joint", k))
            jm = model.joints[jid]
            if jm.nq == 1:
                lo, hi = m.jnt_range[k] if limited else (-np.inf, np.inf)
                lower.append((jm.idx_q, float(lo)))
                upper.append((jm.idx_q, float(hi)))
            prev = model.addJointFrame(jid, prev)
            for d in range(jm.nv):
                dof = int(m.jnt_dofadr[k]) + d
                limit = m.jnt_actfrcrange[k] if m.jnt_actfrclimited[k] else (-np.inf, np.inf)
                effort.append((jm.idx_v + d, float(max(abs(limit[0]), abs(limit[1])))))
                damping.append((jm.idx_v + d, float(m.dof_damping[dof])))
                friction.append((jm.idx_v + d, float(m.dof_frictionloss[dof])))
                armature.append((jm.idx_v + d, float(m.dof_armature[dof])))
            parent_joint, F = jid, _se3(-anchor)
        R = pin.Quaternion(*np.asarray(m.body_iquat[b], dtype=float)).toRotationMatrix()
        inertia = pin.Inertia(
            float(m.body_mass[b]), np.array(m.body_ipos[b]), R @ np.diag(m.body_inertia[b]) @ R.T
        )
        model.appendBodyToJoint(parent_joint, inertia, F)
        bname = _name(m, "body", b)
        frame = model.addBodyFrame(bname, parent_joint, F, prev)
        at[b] = (parent_joint, F, frame)
        bodies[bname] = b
    for s in range(m.nsite):
        sname = _name(m, "site", s)
        if sname in bodies:
            continue
        parent_joint, X, prev = at[int(m.site_bodyid[s])]
        model.addBodyFrame(sname, parent_joint, X * _se3(m.site_pos[s], m.site_quat[s]), prev)
        bodies[sname] = int(m.site_bodyid[s])
    for field, values in (
        ("effortLimit", effort),
        ("damping", damping),
        ("friction", friction),
        ("armature", armature),
        ("lowerPositionLimit", lower),
        ("upperPositionLimit", upper),
    ):
        arr = np.array(getattr(model, field), dtype=float)
        for i, v in values:
            arr[i] = v
        setattr(model, field, arr)
    model.velocityLimit = np.full(model.nv, np.inf)
    model.gravity = pin.Motion(np.array(m.opt.gravity), np.zeros(3))
    return model, bodies


def _mimic(m: mujoco.MjModel) -> dict[str, tuple[str, Any]]:
    """``<equality><joint>`` constraints as mimic joints: follower -> (leader, position of leader)."""
    mujoco = _mujoco()
    out = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) != int(mujoco.mjtEq.mjEQ_JOINT) or not m.eq_active0[e]:
            continue
        follower, leader = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        y0 = float(m.qpos0[m.jnt_qposadr[follower]])
        x0 = float(m.qpos0[m.jnt_qposadr[leader]]) if leader >= 0 else 0.0
        coef = np.array(m.eq_data[e][:5], dtype=float)

        def position(x: float, c=coef, x0=x0, y0=y0, lead=leader) -> float:
            dx = (x - x0) if lead >= 0 else 0.0
            return y0 + float(sum(c[i] * dx**i for i in range(5)))

        out[_name(m, "joint", follower)] = (_name(m, "joint", leader) if leader >= 0 else "", position)
    return out


def _check_passive(m: mujoco.MjModel, pmodel: pin.Model, chain, origin: str, bodies: dict[str, int]) -> None:
    """Refuse the passive effects on the arm that armtune does not model, naming the element."""
    mujoco = _mujoco()
    chain_names = {pmodel.names[j] for j in chain.joints}
    for k in range(m.njnt):
        jname = _name(m, "joint", k)
        if jname in chain_names and float(m.jnt_stiffness[k]) != 0.0:
            raise MJCFError(
                f"{origin}: <joint name={jname!r} stiffness={float(m.jnt_stiffness[k]):.6g}> is a joint "
                "spring, which armtune does not model; set stiffness to 0 or lock the joint"
            )
    moved = {bodies[name] for name in moved_links(pmodel, chain) if name in bodies}
    for b in sorted(moved):
        if float(m.body_gravcomp[b]) != 0.0:
            raise MJCFError(
                f"{origin}: <body name={_name(m, 'body', b)!r} gravcomp={float(m.body_gravcomp[b]):.6g}> "
                "compensates gravity outside the joints, which armtune does not model; remove gravcomp"
            )
    for e in range(m.neq):
        kind = int(m.eq_type[e])
        if kind not in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)) or not m.eq_active0[e]:
            continue
        ids = [int(m.eq_obj1id[e]), int(m.eq_obj2id[e])]
        if int(m.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE):
            ids = [int(m.site_bodyid[i]) if i >= 0 else 0 for i in ids]
        if moved & set(ids):
            tag = "connect" if kind == int(mujoco.mjtEq.mjEQ_CONNECT) else "weld"
            names = " and ".join(repr(_name(m, "body", i)) for i in ids)
            raise MJCFError(
                f"{origin}: <equality><{tag}> between bodies {names} closes a loop on the arm; armtune "
                f'models serial chains only: remove it or make it inactive (active="false")'
            )
