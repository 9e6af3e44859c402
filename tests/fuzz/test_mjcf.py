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

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz.test_urdfs import NUMBERS
from tests.fuzzing import fuzz_settings, guarded, guarded_call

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
                "number",
                "number",
                "number",
                "number",
                "remove_element",
                "remove_attribute",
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
    if kind == "number":
        targets = [(e, a) for e in elems for a in NUMERIC.get(e.tag, ()) if e.get(a) is not None]
        targets += [(e, a) for e in elems if e.tag in ("inertial", "joint", "body") for a in NUMERIC[e.tag]]
        elem, attr = draw(st.sampled_from(targets))
        elem.set(attr, draw(NUMBERS))
    elif kind == "remove_element":
        parent, child = draw(st.sampled_from([(p, c) for p in elems for c in p]))
        parent.remove(child)
    elif kind == "remove_attribute":
        elem = draw(st.sampled_from([e for e in elems if e.attrib]))
        del elem.attrib[draw(st.sampled_from(sorted(elem.attrib)))]
    elif kind == "duplicate_name":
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
    if kind == "cut":
        text = text[: draw(st.integers(0, len(text) - 1))]
    elif kind == "garbage":
        at = draw(st.integers(0, len(text)))
        text = (
            text[:at]
            + draw(st.sampled_from(["<", ">", "&", "</mujoco>", "<mujoco>", "\x00", '"']))
            + text[at:]
        )
    return key, text


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("mjcf")


def load(folder: Path, key: str, text: str):
    from armtune.robot import from_mjcf
    from armtune.robot.pinocchio import mass_matrix

    path = folder / f"{key}-fuzzed.xml"
    path.write_text(text, encoding="utf-8")
    model = guarded_call(from_mjcf, path, **bases()[key][1], names=[path.name], fmt="mjcf")
    if model is not None:
        for name in ("masses", "coms", "inertias", "placements", "axes", "flange", "gravity", "armature"):
            assert np.all(np.isfinite(getattr(model, name))), f"{path.name}: {name} is not finite"
        for name in ("lower", "upper", "viscous", "coulomb"):  # an unlimited hinge's range is infinite
            assert not np.any(np.isnan(getattr(model, name))), f"{path.name}: {name} is NaN"
        q = np.clip(np.zeros(model.n), model.lower, model.upper)
        assert np.all(np.isfinite(mass_matrix(model, q))), f"{path.name}: M(q) is not finite"
    return model


@fuzz_settings("mjcf", 0.94)
@given(case=mutated_mjcf())
@example(case=("features", FEATURES))
@example(case=("ur5", bases()["ur5"][0]))
def test_mjcf_mutated(folder, case):
    load(folder, *case)


CONFIG = """experiment = "table4"

[robot]
name = "{file}"
{extra}
[motion]
kind = "sinusoid"
duration = 1.0
amplitude = 0.05
frequency = 0.5

[disturbance]
preset = "none"
"""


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
    path.write_text(CONFIG.format(file=mjcf.name, extra=extra), encoding="utf-8")
    guarded(["config", "check", path], names=[mjcf.name, "robot.", "simulation."], fmt="mjcf")
