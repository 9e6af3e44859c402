"""Fuzzing MJCF files: hand-written and MuJoCo-written arms with one thing broken, through the loader.

The valid inputs are the compiler-features arm of the MJCF tests (degrees, a default class, ``ref``,
two hinges in a body, inertia from a geom, a flange site, a locked slide) and the MJCF that MuJoCo
writes from example-robot-data's UR5, Panda and Kinova Jaco 2. Each input is one of them with one
mutation: a number of a body, joint, inertial, geom, site or option NaN, infinite, negative, zero,
huge, not a number or a vector of the wrong length; an element or attribute removed; a name made a
duplicate of another body's, joint's or site's; the tip renamed away; a joint of another type; a joint
spring, gravity compensation, a weld or an unlimited hinge added; an unknown element or attribute;
malformed XML (cut short, a stray ``<``, ``&`` or NUL).

:func:`armtune.robot.from_mjcf` must return a model whose numbers are finite or raise one line naming
the file; a share of the inputs also goes through ``armtune config check`` of a Table 4 file whose
``[robot] name`` is the mutated MJCF.
"""

from __future__ import annotations

import copy
import functools
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz._shared import XML_KINDS, check_config, damaged, load_fuzzed, xml_mutation
from tests.fuzz.test_urdfs import NUMBERS
from tests.fuzzing import fuzz_settings, guarded

pytest.importorskip("mujoco")

from tests.robot._vendor import ARMS, mujoco_mjcf
from tests.robot.test_mjcf_read import FEATURES, LOCKS

NUMERIC = {
    "body": ("pos", "quat", "euler", "axisangle", "gravcomp"),
    "joint": ("pos", "axis", "range", "ref", "damping", "frictionloss", "armature", "stiffness"),
    "inertial": ("pos", "quat", "mass", "diaginertia", "fullinertia"),
    "geom": ("pos", "size", "density"),
    "site": ("pos", "euler", "quat"),
    "option": ("gravity", "timestep"),
}
JOINT_TYPES = ["hinge", "slide", "ball", "free", "", "revolute", "HINGE"]
ADDED = [
    ("joint", "stiffness", "10"),
    ("joint", "limited", "false"),
    ("joint", "range", "0 0"),
    ("joint", "ref", "1e6"),
    ("joint", "bogus", "1"),
    ("body", "gravcomp", "1"),
    ("body", "childclass", "missing"),
    ("body", "mocap", "true"),
    ("inertial", "mass", "-1"),
    ("compiler", "angle", "radian"),
    ("compiler", "autolimits", "false"),
]
ELEMENTS = [
    '<equality><weld body1="{a}" body2="{b}"/></equality>',
    '<equality><connect body1="{a}" body2="{b}" anchor="0 0 0"/></equality>',
    '<equality><joint joint1="{j}" joint2="{k}"/></equality>',
    '<equality><joint joint1="{j}"/></equality>',
    '<include file="missing.xml"/>',
    "<bogus/>",
    '<default><joint damping="nan"/></default>',
]


@functools.lru_cache(maxsize=1)
def bases() -> dict[str, tuple[str, dict]]:
    """Name -> (MJCF text, from_mjcf keywords)."""
    out = {"features": (FEATURES, {"tip_link": "flange", "locked": dict(LOCKS)})}
    folder = Path(tempfile.mkdtemp(prefix="armtune-fuzz-mjcf-"))
    for key in ("ur5", "panda", "kinova"):
        path = mujoco_mjcf(ARMS[key].file, folder / f"{key}.xml")
        out[key] = (path.read_text(encoding="utf-8"), {"tip_link": ARMS[key].tip_link})
    return out


@functools.lru_cache(maxsize=8)
def _tree(key: str) -> ET.Element:
    return ET.fromstring(bases()[key][0])


@st.composite
def mutated_mjcf(draw) -> tuple[str, str]:
    """(base key, MJCF text) with one mutation."""
    key = draw(st.sampled_from(sorted(bases())))
    root = copy.deepcopy(_tree(key))
    elems = list(root.iter())
    named = [e for e in elems if e.tag in ("body", "joint", "site") and e.get("name")]
    kind = draw(
        st.sampled_from(
            [
                *XML_KINDS,
                "duplicate_name",
                "rename_tip",
                "joint_type",
                "added",
                "added",
                "element",
                "cut",
                "garbage",
            ]
        )
    )
    targets = [(e, a) for e in elems for a in NUMERIC.get(e.tag, ()) if e.get(a) is not None]
    targets += [(e, a) for e in elems if e.tag in ("inertial", "joint", "body") for a in NUMERIC[e.tag]]
    xml_mutation(draw, kind, elems, targets, NUMBERS)
    if kind == "duplicate_name":
        draw(st.sampled_from(named)).set("name", draw(st.sampled_from(named)).get("name"))
    elif kind == "rename_tip":
        tip = bases()[key][1]["tip_link"]
        for e in named:
            if e.get("name") == tip:
                e.set("name", draw(st.sampled_from(["renamed", "", "world", "a b"])))
    elif kind == "joint_type":
        draw(st.sampled_from([e for e in elems if e.tag == "joint"])).set(
            "type", draw(st.sampled_from(JOINT_TYPES))
        )
    elif kind == "added":
        tag, attr, value = draw(st.sampled_from(ADDED))
        hosts = [e for e in elems if e.tag == tag]
        if not hosts and tag == "compiler":
            hosts = [ET.Element("compiler")]
            root.insert(0, hosts[0])
        if hosts:
            draw(st.sampled_from(hosts)).set(attr, value)
    elif kind == "element":
        bodies = [e.get("name") for e in named if e.tag == "body"]
        joints = [e.get("name") for e in named if e.tag == "joint"]
        text = draw(st.sampled_from(ELEMENTS)).format(
            a=draw(st.sampled_from(bodies)),
            b=draw(st.sampled_from(["world", *bodies])),
            j=draw(st.sampled_from(joints)),
            k=draw(st.sampled_from(joints)),
        )
        root.append(ET.fromstring(text))
    text = ET.tostring(root, encoding="unicode")
    return key, damaged(draw, kind, text, ["<", ">", "&", "</mujoco>", "<mujoco>", "\x00", '"'])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("mjcf")


def load(folder: Path, key: str, text: str):
    from armtune.robot import from_mjcf

    finite = ("masses", "coms", "inertias", "placements", "axes", "flange", "gravity", "armature")
    return load_fuzzed(  # an unlimited hinge's range is infinite
        from_mjcf,
        folder / f"{key}-fuzzed.xml",
        text,
        bases()[key][1],
        fmt="mjcf",
        finite=finite,
        not_nan=("lower", "upper", "viscous", "coulomb"),
    )


@fuzz_settings("mjcf", 0.94)
@given(case=mutated_mjcf())
@example(case=("features", FEATURES))
@example(case=("ur5", bases()["ur5"][0]))
def test_mjcf_mutated(folder, case):
    load(folder, *case)


@fuzz_settings("mjcf", 0.06)
@given(case=mutated_mjcf())
def test_mjcf_mutated_through_config_check(folder, case):
    key, text = case
    mjcf = folder / f"{key}-config.xml"
    mjcf.write_text(text, encoding="utf-8")
    kwargs = bases()[key][1]
    extra = f'tip_link = "{kwargs["tip_link"]}"\n'
    if kwargs.get("locked"):
        extra += "locked = {" + ", ".join(f"{k} = {v!r}" for k, v in kwargs["locked"].items()) + "}\n"
    path = folder / "mjcf-robot.toml"
    path.write_text(check_config(robot=mjcf.name, robot_lines=extra), encoding="utf-8")
    guarded(["config", "check", path], names=[mjcf.name, "robot.", "simulation."], fmt="mjcf")
