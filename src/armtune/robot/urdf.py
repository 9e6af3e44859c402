"""Build a :class:`~armtune.robot.model.RobotModel` from a URDF file as its vendor ships it.

The file is read twice: by :mod:`xml.etree` for checks that name the file, the link or joint and
the element, and by Pinocchio's parser, which merges links attached by fixed joints into their
parents (inertias by the parallel-axis theorem). ``base_link`` and ``tip_link`` pick the serial chain
of revolute (or continuous) joints between two links; every other movable joint (past the tip, on a
side branch such as a gripper's fingers or mimic joints, or before the base) is locked at a given
position, by default 0 (a mimic joint follows its leader's locked position), with Pinocchio's
:func:`pinocchio.buildReducedModel`, which welds the locked bodies onto the links that carry them.
The model records what was locked in :attr:`RobotModel.locked` and in its ``source``. Joint
placements, axes, inertials, limits and the ``<dynamics damping friction>`` values (as viscous and
Coulomb friction) are then read back from the reduced model. URDF has no armature field, so it is an
argument.

Decisions
---------
* A link without ``<inertial>`` (or with mass 0) is a massless frame. That is fine wherever it is
  welded to a link that has mass (``panda_link8``, ``tool0``), and an error where it would be the
  only body a chain joint moves ("link X has no <inertial>"): a massless moving link makes the mass
  matrix singular or depends on numbers the file never gave.
* Inertias are checked per URDF link. By default (strict) one that breaks the triangle inequality
  is an error naming the file and link; ``lenient_inertia=True`` repairs any within 1 % of it
  (:func:`repair_inertia`: same trace and principal axes, and ``I1 + I2 = I3`` exactly) with a
  warning naming file and link; beyond 1 % it stays an error. Strict is the default because the
  repair changes the vendor's numbers.
* ``q = 0`` outside a chain joint's limits is allowed (the Panda's joint 4); the default start of
  motions is :attr:`RobotModel.q_start` (``ready`` or the limits' midpoint).
* The world frame is the URDF's root link. ``base`` is ``base_link``'s pose in it at the locked
  positions; gravity is given in the world frame.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from armtune.errors import ModelError, UnsupportedJointError, URDFError
from armtune.robot.model import RobotModel

__all__ = ["LENIENT_INERTIA_TOLERANCE", "from_urdf", "repair_inertia"]

#: Largest relative excess ``(I3 - I1 - I2) / I3`` that ``lenient_inertia`` repairs.
LENIENT_INERTIA_TOLERANCE = 0.01
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def from_urdf(
    urdf: str | Path,
    *,
    base_link: str | None = None,
    tip_link: str | None = None,
    locked: Mapping[str, float] | None = None,
    lenient_inertia: bool = False,
    armature: Any = 0.0,
    name: str | None = None,
    gravity: Any = (0.0, 0.0, -9.81),
    configurations: Mapping[str, Any] | None = None,
    source: str | None = None,
) -> RobotModel:
    """Read the serial revolute chain from ``base_link`` to ``tip_link`` of a URDF.

    Parameters
    ----------
    urdf : str or Path
        Path to a ``.urdf`` file, or the XML text itself (a string that starts with ``<``).
    base_link : str, optional
        Link the chain starts from; the URDF's root link by default. Joints between the root and it
        are locked.
    tip_link : str, optional
        Link whose frame is the flange; its carrying joint is the chain's last. By default the chain
        follows the revolute joints down from ``base_link`` while there is exactly one way on
        (joints whose subtree holds no revolute joint, like prismatic fingers, are side branches),
        and the flange is the child link of its last joint.
    locked : mapping of str to float, optional
        Positions [rad or m] of joints to lock, by URDF joint name. Joints off the chain are locked
        whether named or not (at 0, or a mimic joint at ``multiplier * leader + offset``); a chain
        joint named here is locked too and leaves the chain.
    lenient_inertia : bool
        Repair link inertias within 1 % of the triangle inequality, with a warning (see Decisions in
        the module notes); the default refuses them.
    armature : float or array_like, shape (n,)
        Reflected rotor inertia per chain joint [kg m^2] (URDF cannot express it).
    name : str, optional
        Model name; defaults to the URDF's robot name.
    gravity : array_like, shape (3,)
        [m/s^2] in the world (root link) frame.
    configurations : mapping, optional
        Named configurations [rad] besides ``q_zero`` (e.g. ``ready``).
    source : str, optional
        Provenance text; by default the file, plus what was locked.

    Returns
    -------
    RobotModel
        Its ``locked`` maps every locked joint to its position.

    Raises
    ------
    URDFError
        Naming the file, the link or joint and the element: malformed XML, a missing or unknown link,
        a link without ``<inertial>`` that a chain joint moves, a bad inertia, a base not above the tip.
    UnsupportedJointError
        A prismatic, planar or floating joint inside the chain (lock it, or pick another tip).
    """
    text, origin = _read(urdf)
    tree = _parse_xml(text, origin)
    _check_numbers(tree, origin)
    info = _links_and_joints(tree, origin)
    text = _check_inertials(tree, info, origin, lenient_inertia, text)
    pmodel = _build(text, origin)
    bodies = {f.name: f for f in pmodel.frames if f.type == pin.FrameType.BODY}
    base_name = base_link if base_link is not None else info["root"]
    base_frame = _body(bodies, base_name, "base_link", origin)
    j_base = int(base_frame.parentJoint)
    if tip_link is None:
        chain = _default_chain(pmodel, j_base, origin, base_name)
        tip_name = _child_link(pmodel, chain[-1], bodies) if chain else None
    else:
        tip_name = tip_link
        j_tip = int(_body(bodies, tip_link, "tip_link", origin).parentJoint)
        support = [int(j) for j in pmodel.supports[j_tip]]
        if j_base not in support:
            raise URDFError(
                f"{origin}: base_link {base_name!r} is not on the path from the root to tip_link "
                f"{tip_link!r}; pick a base_link that carries the tip"
            )
        chain = support[support.index(j_base) + 1 :]
    if not chain:
        raise URDFError(
            f"{origin}: no movable joint between base_link {base_name!r} and tip_link {tip_name!r}; "
            "pick links with revolute joints between them"
        )
    given = {str(k): float(v) for k, v in dict(locked or {}).items()}
    known = [pmodel.names[j] for j in range(1, pmodel.njoints)]
    for key, value in given.items():
        if key not in known:
            raise URDFError(
                f"{origin}: locked names joint {key!r}, which is not a movable joint; joints are {known}"
            )
        if not math.isfinite(value):
            raise URDFError(f"{origin}: locked position of joint {key!r} is {value}; give a finite number")
    chain = [j for j in chain if pmodel.names[j] not in given]
    if not chain:
        raise URDFError(f"{origin}: every chain joint is locked; leave at least one free")
    for j in chain:
        _check_revolute(pmodel, j, origin, base_name, tip_name)
    lock_ids = [j for j in range(1, pmodel.njoints) if j not in chain]
    positions = _lock_positions(pmodel, lock_ids, given, info["mimic"])
    q_ref = pin.neutral(pmodel)
    for j in lock_ids:
        jm = pmodel.joints[j]
        value = positions[pmodel.names[j]]
        if jm.nq == 1:
            q_ref[jm.idx_q] = value
        elif jm.nq == 2 and jm.nv == 1:
            q_ref[jm.idx_q : jm.idx_q + 2] = (math.cos(value), math.sin(value))
    reduced = pin.buildReducedModel(pmodel, lock_ids, q_ref) if lock_ids else pmodel
    rdata = reduced.createData()
    pin.framesForwardKinematics(reduced, rdata, pin.neutral(reduced))
    base = rdata.oMf[reduced.getFrameId(base_name, pin.FrameType.BODY)].homogeneous
    tip_frame = reduced.frames[reduced.getFrameId(tip_name, pin.FrameType.BODY)]
    n = reduced.njoints - 1
    if int(tip_frame.parentJoint) != n:
        raise URDFError(f"{origin}: tip_link {tip_name!r} is not carried by the chain's last joint")
    model = _chain_arrays(reduced, info, origin, base)
    lock_note = ", ".join(f"{k} = {positions[k]:.6g}" for k in (pmodel.names[j] for j in lock_ids))
    default_source = f"URDF {origin}, chain {base_name} -> {tip_name}" + (
        f"; locked {lock_note}" if lock_ids else ""
    )
    try:
        return RobotModel(
            name=name or pmodel.name or "robot",
            joint_names=tuple(reduced.names[1:]),
            flange=tip_frame.placement.homogeneous,
            base=base,
            armature=np.broadcast_to(np.asarray(armature, dtype=float), (n,)).copy(),
            gravity=gravity,
            configurations=dict(configurations or {}),
            source=source if source is not None else default_source,
            locked={pmodel.names[j]: positions[pmodel.names[j]] for j in lock_ids},
            **model,
        )
    except ModelError as exc:
        raise type(exc)(f"{origin}: {exc}") from None


def repair_inertia(inertia: np.ndarray) -> tuple[np.ndarray, float]:
    """The nearest-in-spirit physical inertia and the relative excess it removed.

    Returns ``(repaired, excess)`` with ``excess = (I3 - I1 - I2) / I3`` of the principal moments
    ``I1 <= I2 <= I3``; when positive, with ``g = I3 - I1 - I2``, ``I3`` is lowered by ``g / 2`` and
    ``I1``, ``I2`` raised by ``g / 4`` (same trace, same principal axes), so ``I1 + I2 = I3`` holds.
    """
    sym = 0.5 * (np.asarray(inertia, dtype=float) + np.asarray(inertia, dtype=float).T)
    w, V = np.linalg.eigh(sym)
    gap = w[2] - w[0] - w[1]
    if gap <= 0.0 or w[2] <= 0.0:
        return sym, 0.0
    excess = float(gap / w[2])
    w = w + np.array([0.25 * gap, 0.25 * gap, -0.5 * gap])
    return (V * w) @ V.T, excess


# --- reading ---------------------------------------------------------------------------------
@contextlib.contextmanager
def _parser_console(lines: list[str]):
    """Collect what C++ code writes to file descriptor 2 in the block (urdfdom's ``Error:`` lines)
    into ``lines`` instead of the terminal, so that a bad file is reported in one line."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 (a detached process): nothing to keep off it
        yield
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())


def _build(text: str, origin: str) -> pin.Model:
    """Pinocchio's model of the URDF text; its parser's complaint as one :class:`URDFError` line."""
    console: list[str] = []
    try:
        with _parser_console(console):
            return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError, TypeError) as exc:
        said = [ln.strip()[len("Error:") :].strip() for ln in console if ln.strip().startswith("Error:")]
        first = str(exc).strip().splitlines()[0].rstrip(".") if str(exc).strip() else type(exc).__name__
        raise URDFError(
            f"{origin} does not parse as URDF: {first}" + (f" ({'; '.join(said[:2])})" if said else "") + ". "
            "Check that it is well-formed XML with <robot>, <link> and <joint> elements"
        ) from None


def _read(urdf: str | Path) -> tuple[str, str]:
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        return urdf, "the URDF text"
    path = Path(urdf)
    if not path.is_file():
        raise URDFError(f"URDF file {str(path)!r} does not exist; give the path of a .urdf file")
    try:
        return path.read_text(encoding="utf-8"), path.name
    except (OSError, UnicodeDecodeError) as exc:
        raise URDFError(f"cannot read URDF file {str(path)!r}: {exc}") from None


def _parse_xml(text: str, origin: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(f"{origin} does not parse as URDF: {exc}; check that it is well-formed XML") from None
    if root.tag != "robot":
        raise URDFError(f"{origin} does not parse as URDF: its root element is <{root.tag}>, not <robot>")
    return root


def _number(elem: ET.Element, key: str, where: str, origin: str, default: float | None = None) -> float:
    raw = elem.get(key)
    if raw is None:
        if default is not None:
            return default
        raise URDFError(f"{origin}: {where} <{elem.tag}> has no {key!r} attribute")
    try:
        value = float(raw)
    except ValueError:
        raise URDFError(f"{origin}: {where} <{elem.tag} {key}={raw!r}> is not a number") from None
    if not math.isfinite(value):
        raise URDFError(f"{origin}: {where} <{elem.tag} {key}={raw!r}> is not finite")
    return value


#: Largest magnitude of a number armtune reads from a URDF (SI units: m, rad, kg, kg m^2, N m, rad/s).
MAX_MAGNITUDE = 1e15

#: The numeric attributes of a joint's and an inertial's elements, and how many numbers each holds.
_NUMERIC = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
    "limit": dict.fromkeys(("lower", "upper", "effort", "velocity"), 1),
    "dynamics": dict.fromkeys(("damping", "friction"), 1),
    "mimic": dict.fromkeys(("multiplier", "offset"), 1),
}


def _check_numbers(root: ET.Element, origin: str) -> None:
    """Every number of the joints and inertials: the right count, finite, within :data:`MAX_MAGNITUDE`."""
    places = [(f"joint {j.get('name') or '?'}", j) for j in root.findall("joint")]
    places += [(f"link {k.get('name') or '?'} <inertial>", k.find("inertial")) for k in root.findall("link")]
    for where, place in places:
        if place is None:
            continue
        for elem in place:
            for key, count in _NUMERIC.get(elem.tag, {}).items():
                raw = elem.get(key)
                if raw is None:
                    continue
                try:
                    values = [float(v) for v in raw.split()]
                except ValueError:
                    raise URDFError(f"{origin}: {where} <{elem.tag} {key}={raw!r}> is not a number") from None
                if len(values) != count:
                    raise URDFError(
                        f"{origin}: {where} <{elem.tag} {key}={raw!r}> holds {len(values)} numbers; "
                        f"give {count}"
                    )
                if not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in values):
                    raise URDFError(
                        f"{origin}: {where} <{elem.tag} {key}={raw!r}> is not a finite number within "
                        f"+-{MAX_MAGNITUDE:.0e} (SI units: m, rad, kg, kg m^2, N m, rad/s)"
                    )


def _links_and_joints(root: ET.Element, origin: str) -> dict[str, Any]:
    links = {}
    for link in root.findall("link"):
        lname = link.get("name")
        if not lname:
            raise URDFError(f"{origin}: a <link> has no name attribute")
        if lname in links:
            raise URDFError(f"{origin}: two <link> elements are named {lname!r}; link names must be unique")
        links[lname] = link
    children, mimic, child_of, parent_of = set(), {}, {}, {}
    for joint in root.findall("joint"):
        jname = joint.get("name") or "?"
        if jname in child_of:
            raise URDFError(f"{origin}: two <joint> elements are named {jname!r}; joint names must be unique")
        for tag in ("parent", "child"):
            elem = joint.find(tag)
            if elem is None or elem.get("link") not in links:
                got = None if elem is None else elem.get("link")
                raise URDFError(
                    f"{origin}: joint {jname} <{tag} link={got!r}> does not name a <link> of the file"
                )
        child = joint.find("child").get("link")  # type: ignore[union-attr]
        if child in children:
            other = next(k for k, v in child_of.items() if v == child)
            raise URDFError(
                f"{origin}: link {child!r} is the child of two joints ({other} and {jname}); in a URDF "
                "every link has one parent joint"
            )
        children.add(child)
        child_of[jname] = child
        parent_of[child] = joint.find("parent").get("link")  # type: ignore[union-attr]
        limit = joint.find("limit")
        if limit is not None and joint.get("type") in ("revolute", "prismatic"):
            lo = _number(limit, "lower", f"joint {jname}", origin, 0.0)
            hi = _number(limit, "upper", f"joint {jname}", origin, 0.0)
            if lo > hi:
                raise URDFError(
                    f"{origin}: joint {jname} <limit lower={lo:.6g} upper={hi:.6g}> has lower above upper; "
                    "swap them"
                )
        m = joint.find("mimic")
        if m is not None:
            mimic[jname] = (
                m.get("joint"),
                _number(m, "multiplier", f"joint {jname}", origin, 1.0),
                _number(m, "offset", f"joint {jname}", origin, 0.0),
            )
    roots = [k for k in links if k not in children]
    if len(roots) != 1:
        raise URDFError(f"{origin}: the links must form one tree with one root, found roots {roots}")
    for link in links:
        seen = [link]
        while seen[-1] in parent_of:
            seen.append(parent_of[seen[-1]])
            if seen[-1] in seen[:-1]:
                loop = " -> ".join(seen[seen.index(seen[-1]) :])
                raise URDFError(f"{origin}: the joints form a cycle ({loop}); a URDF is a tree of links")
    return {"links": links, "root": roots[0], "mimic": mimic, "child_of": child_of}


def _check_inertials(root: ET.Element, info: dict, origin: str, lenient: bool, text: str) -> str:
    repaired = False
    for lname, link in info["links"].items():
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"link {lname} <inertial>"
        mass_elem = inertial.find("mass")
        mass = 0.0 if mass_elem is None else _number(mass_elem, "value", where, origin)
        if mass < 0.0:
            raise URDFError(f"{origin}: {where} <mass value={mass:.6g}> is negative; give a mass >= 0 kg")
        elem = inertial.find("inertia")
        if elem is None:
            continue
        a = {k: _number(elem, k, where, origin, 0.0) for k in _INERTIA_KEYS}
        inertia = np.array(
            [
                [a["ixx"], a["ixy"], a["ixz"]],
                [a["ixy"], a["iyy"], a["iyz"]],
                [a["ixz"], a["iyz"], a["izz"]],
            ]
        )
        w = np.linalg.eigvalsh(inertia)
        scale = max(float(np.max(np.abs(w))), 1e-300)
        if w[0] < -1e-12 * scale:
            raise URDFError(
                f"{origin}: {where} <inertia> is not positive semi-definite (principal moments "
                f"{np.array2string(w, precision=4)} kg m^2); check signs and units"
            )
        fixed, excess = repair_inertia(inertia)
        if excess <= 1e-9:
            continue
        if not lenient or excess > LENIENT_INERTIA_TOLERANCE:
            hint = (
                "pass lenient_inertia=True (config: lenient_inertia = true) to repair it"
                if excess <= LENIENT_INERTIA_TOLERANCE
                else "that is beyond the 1 % that lenient_inertia repairs; fix the file"
            )
            raise URDFError(
                f"{origin}: {where} <inertia> breaks the triangle inequality by {100 * excess:.2g} % "
                f"(principal moments {np.array2string(w, precision=5)} kg m^2, I1 + I2 < I3); {hint}"
            )
        warnings.warn(
            f"{origin}: {where} <inertia> broke the triangle inequality by {100 * excess:.2g} %; "
            "repaired (largest principal moment lowered, the others raised, same trace)",
            stacklevel=3,
        )
        for k, (r, c) in zip(_INERTIA_KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True):
            elem.set(k, repr(float(fixed[r, c])))
        repaired = True
    return ET.tostring(root, encoding="unicode") if repaired else text


# --- the chain ---------------------------------------------------------------------------------
def _body(bodies: dict, name: str, what: str, origin: str):
    if name not in bodies:
        raise URDFError(f"{origin}: {what} {name!r} is not a link of the file; links are {list(bodies)}")
    return bodies[name]


def _is_revolute(jm) -> bool:
    if jm.nv != 1:
        return False
    jdata = jm.createData()
    jm.calc(jdata, np.array([1.0, 0.0]) if jm.nq == 2 else np.zeros(jm.nq))
    S = np.asarray(jdata.S).reshape(6)
    return bool(np.linalg.norm(S[:3]) < 1e-12 and np.linalg.norm(S[3:]) > 0.5)


def _default_chain(pmodel: pin.Model, j_base: int, origin: str, base_name: str) -> list[int]:
    def leads_to_revolute(j: int) -> bool:
        return _is_revolute(pmodel.joints[j]) or any(leads_to_revolute(int(c)) for c in pmodel.children[j])

    chain, j = [], j_base
    while True:
        ways = [int(c) for c in pmodel.children[j] if leads_to_revolute(int(c))]
        if not ways:
            return chain
        if len(ways) > 1:
            names = " and ".join(repr(pmodel.names[c]) for c in ways)
            where = base_name if j == j_base else f"the link of joint {pmodel.names[j]!r}"
            raise URDFError(
                f"{origin}: joints {names} both start at {where}; armtune models serial chains only: "
                "give tip_link to pick one (the other branch is then locked)"
            )
        j = ways[0]
        chain.append(j)


def _child_link(pmodel: pin.Model, j: int, bodies: dict) -> str:
    return next(name for name, f in bodies.items() if int(f.parentJoint) == j)


def _check_revolute(pmodel: pin.Model, j: int, origin: str, base: str, tip: str | None) -> None:
    jm = pmodel.joints[j]
    if _is_revolute(jm):
        return
    jname = pmodel.names[j]
    kind = "prismatic" if jm.nv == 1 else f"{jm.nv}-DOF"
    raise UnsupportedJointError(
        f"{origin}: joint {jname} between {base} and {tip} is {kind} ({jm.shortname()}); armtune "
        f"models revolute chains only: lock it (locked = {{{jname!r}: 0.0}}) or pick another tip_link"
    )


def _lock_positions(pmodel: pin.Model, lock_ids: list[int], given: dict, mimic: dict) -> dict[str, float]:
    out = {}
    for j in lock_ids:
        name = pmodel.names[j]
        if name in given:
            out[name] = given[name]
        elif name in mimic and mimic[name][0] is not None:
            leader, mult, offset = mimic[name]
            out[name] = mult * given.get(leader, 0.0) + offset
        else:
            out[name] = 0.0
    return out


def _chain_arrays(reduced: pin.Model, info: dict, origin: str, base: np.ndarray) -> dict[str, Any]:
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
            link = info["child_of"].get(jname, "?")
            has = info["links"].get(link)
            what = "has no <inertial>" if has is None or has.find("inertial") is None else "has mass 0"
            raise URDFError(
                f"{origin}: link {link} {what}, and joint {jname} moves it with nothing of mass welded "
                "to it; give the link an <inertial> (mass, inertia) or lock the joint"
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
