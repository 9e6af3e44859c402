"""The serial chain of a robot description: picked by base and tip link, the rest locked, read back.

Both file readers (:mod:`armtune.robot.urdf`, :mod:`armtune.robot.mjcf_read`) turn their file into a
full :class:`pinocchio.Model` (every movable joint, a ``BODY`` frame per link or body) and a
:class:`Described` of the file's own facts, then call :func:`select_chain` and :func:`build_robot`.
``base_link`` and ``tip_link`` pick the chain of revolute (or continuous) joints between two links;
every other movable joint (past the tip, on a side branch such as a gripper's fingers, or before the
base) is locked at a given position, by default 0 (a mimic joint follows its leader's locked
position), with :func:`pinocchio.buildReducedModel`, which welds the locked bodies onto the links
that carry them. Joint placements, axes, inertials, limits, damping and friction are then read
back from the reduced model.

Decisions
---------
* A joint and a link may share a name (the SO-100's ``gripper``): Pinocchio's reduction looks frames
  up by name, so such joints are renamed on a copy of the model for the reduction and get their
  names back afterwards.
* A free (floating) joint between the root and the base is an error, not a lock: the arm's
  dynamics on a floating body are not those of a fixed base.
* A mimic joint whose leader is a chain joint couples the chain to a joint armtune does not model;
  it is an error unless ``locked`` names it (then it is held at the given position).
* A link without mass is a massless frame: fine wherever it is welded to a link that has mass, an
  error where it would be the only body a chain joint moves (the mass matrix would be singular).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from armtune.errors import ModelError, UnsupportedJointError
from armtune.robot.model import RobotModel

__all__ = ["Chain", "Described", "build_robot", "child_link", "is_revolute", "moved_links", "select_chain"]


@dataclass(frozen=True)
class Described:
    """What a reader knows about its file beyond the Pinocchio model, for checks and messages.

    Attributes
    ----------
    origin : str
        The file's name as messages give it.
    error : type
        The exception a problem of this file raises (``URDFError``, ``MJCFError``).
    root : str
        The root link (body) of the tree: the default ``base_link``.
    word : str
        What the format calls a link: ``"link"`` or ``"body"``.
    mimic : mapping
        Joint name to ``(leader, position)``: ``position(x)`` is the joint's position when its
        leader is at ``x``.
    massless : callable
        Link name to the reason it has no mass, as a message fragment ("has no <inertial>").
    """

    origin: str
    error: type[ModelError]
    root: str
    word: str = "link"
    mimic: Mapping[str, tuple[str, Callable[[float], float]]] = field(default_factory=dict)
    massless: Callable[[str], str] = lambda link: "has mass 0"


@dataclass(frozen=True)
class Chain:
    """A chain picked in a full model: its joint ids (root to tip), end links and locked positions."""

    joints: tuple[int, ...]
    base: str
    tip: str
    given: dict[str, float]


def is_revolute(jm: Any) -> bool:
    """Whether a Pinocchio joint model is one rotation (bounded or continuous) about a fixed axis."""
    if jm.nv != 1:
        return False
    jdata = jm.createData()
    jm.calc(jdata, np.array([1.0, 0.0]) if jm.nq == 2 else np.zeros(jm.nq))
    S = np.asarray(jdata.S).reshape(6)
    return bool(np.linalg.norm(S[:3]) < 1e-12 and np.linalg.norm(S[3:]) > 0.5)


def _bodies(pmodel: pin.Model) -> dict[str, Any]:
    return {f.name: f for f in pmodel.frames if f.type == pin.FrameType.BODY}


def _body(bodies: dict, name: str, what: str, d: Described):
    if name not in bodies:
        raise d.error(
            f"{d.origin}: {what} {name!r} is not a {d.word} of the file; {d.word}s are {list(bodies)}"
        )
    return bodies[name]


def child_link(pmodel: pin.Model, j: int) -> str | None:
    """The link (body) that joint ``j`` carries first (None: it shares one with the next joint)."""
    return next(
        (f.name for f in pmodel.frames if f.type == pin.FrameType.BODY and int(f.parentJoint) == j), None
    )


def _default_chain(pmodel: pin.Model, j_base: int, d: Described, base_name: str) -> list[int]:
    def leads_to_revolute(j: int) -> bool:
        return is_revolute(pmodel.joints[j]) or any(leads_to_revolute(int(c)) for c in pmodel.children[j])

    chain, j = [], j_base
    while True:
        ways = [int(c) for c in pmodel.children[j] if leads_to_revolute(int(c))]
        if not ways:
            return chain
        if len(ways) > 1:
            names = " and ".join(repr(pmodel.names[c]) for c in ways)
            where = base_name if j == j_base else f"the {d.word} of joint {pmodel.names[j]!r}"
            raise d.error(
                f"{d.origin}: joints {names} all start at {where}; armtune models serial chains only: "
                "give tip_link to pick one (the other branches are then locked)"
            )
        j = ways[0]
        chain.append(j)


def select_chain(
    pmodel: pin.Model,
    d: Described,
    *,
    base_link: str | None,
    tip_link: str | None,
    locked: Mapping[str, float] | None,
) -> Chain:
    """The chain from ``base_link`` to ``tip_link`` in the full model, checked.

    Raises
    ------
    ModelError
        (``d.error``) naming the file and the link or joint: an unknown link, a base not above the
        tip, no joint between them, a bad ``locked`` entry, a floating base, a mimic joint that
        follows a chain joint.
    UnsupportedJointError
        A prismatic, ball or free joint inside the chain.
    """
    bodies = _bodies(pmodel)
    base_name = base_link if base_link is not None else d.root
    j_base = int(_body(bodies, base_name, "base_link", d).parentJoint)
    if tip_link is None:
        chain = _default_chain(pmodel, j_base, d, base_name)
        tip_name = (child_link(pmodel, chain[-1]) or base_name) if chain else base_name
    else:
        tip_name = tip_link
        j_tip = int(_body(bodies, tip_link, "tip_link", d).parentJoint)
        support = [int(j) for j in pmodel.supports[j_tip]]
        if j_base not in support:
            raise d.error(
                f"{d.origin}: base_link {base_name!r} is not on the path from the root to tip_link "
                f"{tip_link!r}; pick a base_link that carries the tip"
            )
        chain = support[support.index(j_base) + 1 :]
    if not chain:
        raise d.error(
            f"{d.origin}: no movable joint between base_link {base_name!r} and tip_link {tip_name!r}; "
            f"pick {d.word}s with revolute joints between them"
        )
    for j in pmodel.supports[j_base]:
        if int(j) and pmodel.joints[int(j)].nv == 6:
            raise d.error(
                f"{d.origin}: joint {pmodel.names[int(j)]} between the root and base_link {base_name!r} is "
                "free (a floating base); armtune models fixed-base arms: fix the body to the world "
                "(remove the free joint) or pick a base_link it does not carry"
            )
    given = {str(k): float(v) for k, v in dict(locked or {}).items()}
    known = [pmodel.names[j] for j in range(1, pmodel.njoints)]
    for key, value in given.items():
        if key not in known:
            raise d.error(
                f"{d.origin}: locked names joint {key!r}, which is not a movable joint; joints are {known}"
            )
        if not math.isfinite(value):
            raise d.error(f"{d.origin}: locked position of joint {key!r} is {value}; give a finite number")
    chain = [j for j in chain if pmodel.names[j] not in given]
    if not chain:
        raise d.error(f"{d.origin}: every chain joint is locked; leave at least one free")
    for j in chain:
        _check_revolute(pmodel, j, d, base_name, tip_name)
    names = {pmodel.names[j] for j in chain}
    for follower, (leader, _) in d.mimic.items():
        if leader in names and follower not in given:
            raise d.error(
                f"{d.origin}: joint {follower} mimics chain joint {leader}, a coupling armtune does not "
                f"model; lock it (locked = {{{follower!r}: 0.0}}) or end the chain before {leader}"
            )
        if follower in names:
            raise d.error(
                f"{d.origin}: chain joint {follower} mimics joint {leader}, a coupling armtune does not "
                f"model; lock it (locked = {{{follower!r}: 0.0}}) or pick another tip_link"
            )
    return Chain(tuple(chain), base_name, tip_name, given)


def moved_links(pmodel: pin.Model, chain: Chain) -> list[str]:
    """The links (bodies) a chain joint moves: those whose carrying joint the chain's first supports."""
    first = chain.joints[0]
    return [
        name
        for name, f in _bodies(pmodel).items()
        if first in [int(j) for j in pmodel.supports[int(f.parentJoint)]]
    ]


def _check_revolute(pmodel: pin.Model, j: int, d: Described, base: str, tip: str) -> None:
    jm = pmodel.joints[j]
    if is_revolute(jm):
        return
    jname = pmodel.names[j]
    kind = "prismatic" if jm.nv == 1 else f"{jm.nv}-DOF"
    raise UnsupportedJointError(
        f"{d.origin}: joint {jname} between {base} and {tip} is {kind} ({jm.shortname()}); armtune "
        f"models revolute chains only: lock it (locked = {{{jname!r}: 0.0}}) or pick another tip_link"
    )


def _lock_positions(pmodel: pin.Model, lock_ids: list[int], chain: Chain, d: Described) -> dict[str, float]:
    out = {}
    for j in lock_ids:
        name = pmodel.names[j]
        if name in chain.given:
            out[name] = chain.given[name]
        elif name in d.mimic:
            leader, position = d.mimic[name]
            out[name] = float(position(chain.given.get(leader, 0.0)))
        else:
            out[name] = 0.0
    return out


def _unclashed(pmodel: pin.Model) -> tuple[pin.Model, dict[int, str]]:
    """A copy whose joints and fixed-joint frames share no name with another frame (Pinocchio's reduction
    looks frames up by name), and the joint names it changed by joint id."""
    counts: dict[str, int] = {}
    for f in pmodel.frames:
        counts[f.name] = counts.get(f.name, 0) + 1
    clashes = {j: pmodel.names[j] for j in range(1, pmodel.njoints) if counts.get(pmodel.names[j], 0) > 1}
    fixed = [
        i for i, f in enumerate(pmodel.frames) if counts[f.name] > 1 and f.type == pin.FrameType.FIXED_JOINT
    ]
    if not clashes and not fixed:
        return pmodel, {}
    model = pin.Model(pmodel)
    taken = set(counts)
    for j, name in clashes.items():
        new, k = f"{name}#joint", 1
        while new in taken:
            k += 1
            new = f"{name}#joint{k}"
        taken.add(new)
        model.names[j] = new
        for i, f in enumerate(model.frames):
            if f.name == name and f.type == pin.FrameType.JOINT and int(f.parentJoint) == j:
                f.name = new
                model.frames[i] = f
    for i in fixed:
        f = model.frames[i]
        new, k = f"{f.name}#fixed", 1
        while new in taken:
            k += 1
            new = f"{f.name}#fixed{k}"
        taken.add(new)
        f.name = new
        model.frames[i] = f
    return model, clashes


def build_robot(
    pmodel: pin.Model,
    d: Described,
    chain: Chain,
    *,
    armature: Any,
    name: str | None,
    gravity: Any,
    configurations: Mapping[str, Any] | None,
    source: str | None,
    kind: str,
) -> RobotModel:
    """The :class:`RobotModel` of ``chain``: every other joint locked, the chain read back.

    Parameters
    ----------
    armature : float, array_like of shape (n,), or None
        Reflected rotor inertia per chain joint [kg m^2]; None takes the model's own.
    kind : str
        The format's name for the default ``source`` ("URDF", "MJCF").
    """
    lock_ids = [j for j in range(1, pmodel.njoints) if j not in chain.joints]
    positions = _lock_positions(pmodel, lock_ids, chain, d)
    q_ref = pin.neutral(pmodel)
    for j in lock_ids:
        jm = pmodel.joints[j]
        value = positions[pmodel.names[j]]
        if jm.nq == 1:
            q_ref[jm.idx_q] = value
        elif jm.nq == 2 and jm.nv == 1:
            q_ref[jm.idx_q : jm.idx_q + 2] = (math.cos(value), math.sin(value))
    work, renamed = _unclashed(pmodel)
    reduced = pin.buildReducedModel(work, lock_ids, q_ref) if lock_ids else work
    if renamed:
        reduced = pin.Model(reduced)
        back = {work.names[j]: old for j, old in renamed.items()}
        for j in range(1, reduced.njoints):
            reduced.names[j] = back.get(reduced.names[j], reduced.names[j])
    rdata = reduced.createData()
    pin.framesForwardKinematics(reduced, rdata, pin.neutral(reduced))
    base = rdata.oMf[reduced.getFrameId(chain.base, pin.FrameType.BODY)].homogeneous
    tip_frame = reduced.frames[reduced.getFrameId(chain.tip, pin.FrameType.BODY)]
    n = reduced.njoints - 1
    if int(tip_frame.parentJoint) != n:
        raise d.error(f"{d.origin}: tip_link {chain.tip!r} is not carried by the chain's last joint")
    arrays = _chain_arrays(reduced, pmodel, d, base)
    if armature is None:
        arm = np.array([reduced.armature[reduced.joints[j].idx_v] for j in range(1, reduced.njoints)])
    else:
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (n,)).copy()
    lock_note = ", ".join(f"{k} = {positions[k]:.6g}" for k in (pmodel.names[j] for j in lock_ids))
    default_source = f"{kind} {d.origin}, chain {chain.base} -> {chain.tip}" + (
        f"; locked {lock_note}" if lock_ids else ""
    )
    try:
        return RobotModel(
            name=name or pmodel.name or "robot",
            joint_names=tuple(reduced.names[1:]),
            flange=tip_frame.placement.homogeneous,
            base=base,
            armature=arm,
            gravity=gravity,
            configurations=dict(configurations or {}),
            source=source if source is not None else default_source,
            locked={pmodel.names[j]: positions[pmodel.names[j]] for j in lock_ids},
            **arrays,
        )
    except ModelError as exc:
        raise type(exc)(f"{d.origin}: {exc}") from None


def _chain_arrays(reduced: pin.Model, full: pin.Model, d: Described, base: np.ndarray) -> dict[str, Any]:
    placements, axes, masses, coms, inertias = [], [], [], [], []
    lower, upper, vel, eff, visc, coul = [], [], [], [], [], []
    base_inv = np.linalg.inv(base)
    for j in range(1, reduced.njoints):
        jm = reduced.joints[j]
        jname = reduced.names[j]
        jdata = jm.createData()
        jm.calc(jdata, pin.neutral(reduced)[jm.idx_q : jm.idx_q + jm.nq])
        axes.append(np.asarray(jdata.S).reshape(6)[3:])
        T = reduced.jointPlacements[j].homogeneous
        placements.append(base_inv @ T if j == 1 else T)
        inertia = reduced.inertias[j]
        if not inertia.mass > 0.0:
            link = child_link(full, full.getJointId(jname))
            if link is None:
                raise d.error(
                    f"{d.origin}: joint {jname} moves no {d.word} of its own (it shares its {d.word} with "
                    f"the next joint); armtune models one joint per {d.word}: lock one of them"
                )
            raise d.error(
                f"{d.origin}: {d.word} {link} {d.massless(link)}, and joint {jname} moves it with nothing "
                f"of mass welded to it; give the {d.word} a mass and inertia or lock the joint"
            )
        masses.append(inertia.mass)
        coms.append(np.asarray(inertia.lever))
        inertias.append(np.asarray(inertia.inertia))
        iv = jm.idx_v
        if jm.nq == 1:
            lower.append(reduced.lowerPositionLimit[jm.idx_q])
            upper.append(reduced.upperPositionLimit[jm.idx_q])
        else:
            lower.append(-np.inf)
            upper.append(np.inf)
        vel.append(reduced.velocityLimit[iv] if reduced.velocityLimit[iv] > 0 else np.inf)
        eff.append(reduced.effortLimit[iv] if reduced.effortLimit[iv] > 0 else np.inf)
        visc.append(reduced.damping[iv])
        coul.append(reduced.friction[iv])
    return {
        "placements": np.stack(placements),
        "axes": np.stack(axes),
        "masses": np.asarray(masses),
        "coms": np.stack(coms),
        "inertias": np.stack(inertias),
        "lower": np.asarray(lower),
        "upper": np.asarray(upper),
        "velocity_limit": np.asarray(vel),
        "effort_limit": np.asarray(eff),
        "viscous": np.asarray(visc),
        "coulomb": np.asarray(coul),
    }
