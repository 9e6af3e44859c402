"""Build a :class:`~armtune.robot.model.RobotModel` from a URDF file as its vendor ships it.

The file is read twice: by :mod:`xml.etree` for checks that name the file, the link or joint and
the element, and by Pinocchio's parser, which merges links attached by fixed joints into their
parents (inertias by the parallel-axis theorem). The chain is then picked and the rest locked by
:mod:`armtune.robot.chain` (``base_link``, ``tip_link``, ``locked``; a mimic joint follows its
leader's locked position). The model records what was locked in :attr:`RobotModel.locked` and in
its ``source``; the ``<dynamics damping friction>`` values become viscous and Coulomb friction. URDF
has no armature field, so it is an argument.

Decisions
---------
* A link without ``<inertial>`` (or with mass 0) is a massless frame. That is fine wherever it is
  welded to a link that has mass (``panda_link8``, ``tool0``), and an error where it would be the
  only body a chain joint moves ("link X has no <inertial>"): a massless moving link makes the mass
  matrix singular or depends on numbers the file never gave.
* Inertias are checked per URDF link, for the links the chain moves (a bad inertia on a link
  before the base, such as TIAGo's antennas, does not enter the arm's dynamics). By default
  (strict) one that breaks the triangle inequality is an error naming the file and link;
  ``lenient_inertia=True`` repairs any within 1 % of it (:func:`repair_inertia`: same trace and
  principal axes, and ``I1 + I2 = I3`` exactly) with a warning naming file and link; beyond 1 % it
  stays an error. Strict is the default because the
  repair changes the vendor's numbers.
* ``q = 0`` outside a chain joint's limits is allowed (the Panda's joint 4); the default start of
  motions is :attr:`RobotModel.q_start` (``ready`` or the limits' midpoint).
* The world frame is the URDF's root link. ``base`` is ``base_link``'s pose in it at the locked
  positions; gravity is given in the world frame.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from armtune.errors import URDFError
from armtune.robot.chain import Described, build_robot, moved_links, select_chain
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
    info = _links_and_joints(tree, origin)
    inertials = _read_inertials(info, origin)
    pmodel = _pinocchio(text, origin)
    described = Described(
        origin=origin,
        error=URDFError,
        root=info["root"],
        word="link",
        mimic={
            name: (leader, lambda x, m=mult, o=offset: m * x + o)
            for name, (leader, mult, offset) in info["mimic"].items()
            if leader is not None
        },
        massless=lambda link: (
            "has no <inertial>" if info["links"][link].find("inertial") is None else "has mass 0"
        ),
    )
    chain = select_chain(pmodel, described, base_link=base_link, tip_link=tip_link, locked=locked)
    moved = set(moved_links(pmodel, chain))
    if _check_inertias({k: v for k, v in inertials.items() if k in moved}, origin, lenient_inertia):
        pmodel = _pinocchio(ET.tostring(tree, encoding="unicode"), origin)
    return build_robot(
        pmodel,
        described,
        chain,
        armature=armature,
        name=name,
        gravity=gravity,
        configurations=configurations,
        source=source,
        kind="URDF",
    )


def _pinocchio(text: str, origin: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError, TypeError) as exc:
        raise URDFError(
            f"{origin} does not parse as URDF: {str(exc).strip().splitlines()[0].rstrip('.')}. "
            "Check that it is well-formed XML with <robot>, <link> and <joint> elements"
        ) from None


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


def _links_and_joints(root: ET.Element, origin: str) -> dict[str, Any]:
    links = {}
    for link in root.findall("link"):
        lname = link.get("name")
        if not lname:
            raise URDFError(f"{origin}: a <link> has no name attribute")
        links[lname] = link
    children, mimic = set(), {}
    for joint in root.findall("joint"):
        jname = joint.get("name") or "?"
        for tag in ("parent", "child"):
            elem = joint.find(tag)
            if elem is None or elem.get("link") not in links:
                got = None if elem is None else elem.get("link")
                raise URDFError(
                    f"{origin}: joint {jname} <{tag} link={got!r}> does not name a <link> of the file"
                )
        children.add(joint.find("child").get("link"))  # type: ignore[union-attr]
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
    if not links:
        raise URDFError(
            f"{origin}: <robot> has no <link> elements (a xacro wrapper not expanded?); give a URDF "
            "with the arm's links and joints"
        )
    roots = [k for k in links if k not in children]
    if len(roots) != 1:
        raise URDFError(f"{origin}: the links must form one tree with one root, found roots {roots}")
    return {"links": links, "root": roots[0], "mimic": mimic}


def _read_inertials(info: dict, origin: str) -> dict[str, ET.Element]:
    """Every link's ``<inertia>`` element, its numbers and mass checked for form (name -> element)."""
    out = {}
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
        for k in _INERTIA_KEYS:
            _number(elem, k, where, origin, 0.0)
        out[lname] = elem
    return out


def _check_inertias(elements: dict[str, ET.Element], origin: str, lenient: bool) -> bool:
    """Check the given links' inertias (repairing them in place when lenient); whether any changed."""
    repaired = False
    for lname, elem in elements.items():
        where = f"link {lname} <inertial>"
        a = {k: float(elem.get(k, "0")) for k in _INERTIA_KEYS}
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
    return repaired
