"""Fuzzing URDF files: the shipped xArm6 and vendor arms with one thing broken, through the loader.

Each input is ``armtune/data/xarm6.urdf`` or a vendor file of example-robot-data (UR5, Panda, Kinova
Jaco 2) with one mutation: an element or attribute removed, a number changed (NaN, infinite,
negative or zero mass, a huge or non-numeric value, a vector of the wrong length), a joint renamed to
a link's name, a link renamed away from its joints, a cycle or a link with two parents, a joint of a
type armtune does not model, malformed XML. :func:`armtune.robot.urdf.from_urdf` must return a model
whose numbers are finite or raise one line naming the file; a share of the inputs also goes through
``armtune config check`` of an experiment file whose ``[robot] name`` is the mutated URDF.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz._shared import XML_KINDS, check_config, damaged, load_fuzzed, xml_mutation
from tests.fuzzing import fuzz_settings, guarded
from tests.robot._vendor import ARMS

XARM6 = Path(str(resources.files("armtune") / "data" / "xarm6.urdf"))

#: (file, from_urdf keywords): the shipped arm and the vendor arms of the vendor tests.
BASES = {"xarm6": (XARM6, {})} | {k: (a.file, {"tip_link": a.tip_link}) for k, a in ARMS.items()}

NUMERIC = {
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "mimic": ("multiplier", "offset"),
}
NUMBERS = st.one_of(
    st.sampled_from(
        [
            "nan",
            "NaN",
            "inf",
            "-inf",
            "0",
            "-0",
            "-1",
            "-1e-9",
            "1e308",
            "-1e308",
            "1e999",
            "",
            "abc",
            "1 2",
            "1 2 3 4",
            "nan 0 0",
            "0 0 0",
            "1e-300",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=4).map(
        lambda v: " ".join(map(repr, v))
    ),
)
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "screw", ""]


def _tree(key: str) -> ET.Element:
    return ET.parse(BASES[key][0]).getroot()


TREES = {k: _tree(k) for k in BASES}


def _loads_shared_names() -> bool:
    """Whether the loader reads an arm one of whose joints is named like a link (the Panda's first
    joint named like its root link): Pinocchio then finds two frames of that name, which the loader must
    tell apart."""
    from armtune.errors import ArmtuneError
    from armtune.robot.urdf import from_urdf

    path, kwargs = BASES["panda"]
    text = path.read_text().replace('joint name="panda_joint1"', 'joint name="panda_link0"')
    try:
        from_urdf(text, **kwargs)
    except ArmtuneError:  # refused in one line: as good as read
        return True
    except ValueError:  # Pinocchio's "several frames match"
        return False
    return True


#: A joint renamed to a link's name is generated where the loader reads such files.
SHARED_NAMES = _loads_shared_names()


@st.composite
def mutated_urdf(draw) -> tuple[str, str]:
    """(base key, URDF text) with one mutation."""
    key = draw(st.sampled_from(sorted(BASES)))
    root = copy.deepcopy(TREES[key])
    elems = list(root.iter())
    links = root.findall("link")
    joints = root.findall("joint")
    kind = draw(
        st.sampled_from(
            [
                *XML_KINDS,
                *(["joint_as_link"] if SHARED_NAMES else []),
                "rename_link",
                "cycle",
                "two_parents",
                "joint_type",
                "duplicate_link",
                "cut",
                "garbage",
            ]
        )
    )
    targets = [(e, a) for e in elems for a in NUMERIC.get(e.tag, ()) if e.get(a) is not None]
    xml_mutation(draw, kind, elems, targets, NUMBERS)
    if kind == "joint_as_link":
        draw(st.sampled_from(joints)).set("name", draw(st.sampled_from(links)).get("name"))
    elif kind == "rename_link":
        draw(st.sampled_from(links)).set("name", draw(st.sampled_from(["renamed", "", "a b", "world"])))
    elif kind == "cycle":
        joint = draw(st.sampled_from(joints))
        joint.find("child").set("link", draw(st.sampled_from(links)).get("name"))
    elif kind == "two_parents":
        extra = copy.deepcopy(draw(st.sampled_from(joints)))
        extra.set("name", "extra_joint")
        extra.find("parent").set("link", draw(st.sampled_from(links)).get("name"))
        root.append(extra)
    elif kind == "joint_type":
        draw(st.sampled_from(joints)).set("type", draw(st.sampled_from(JOINT_TYPES)))
    elif kind == "duplicate_link":
        root.append(copy.deepcopy(draw(st.sampled_from(links))))
    text = ET.tostring(root, encoding="unicode")
    return key, damaged(draw, kind, text, ["<", ">", "&", "</robot>", "<robot>", "\x00", '"'])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("urdf")


def load(folder: Path, key: str, text: str):
    from armtune.robot.urdf import from_urdf

    finite = ("masses", "coms", "inertias", "placements", "axes", "flange")
    return load_fuzzed(  # a continuous joint's range is infinite
        from_urdf,
        folder / f"{key}-fuzzed.urdf",
        text,
        BASES[key][1],
        fmt="urdf",
        finite=finite,
        not_nan=("lower", "upper"),
    )


def _set(key: str, tag: str, attr: str, value: str) -> tuple[str, str]:
    """The base ``key`` with ``attr`` of its first ``<tag>`` (in a joint or an inertial) set to ``value``."""
    root = copy.deepcopy(TREES[key])
    elem = next(
        e for p in (*root.findall("joint"), *root.findall("link/inertial")) for e in p if e.tag == tag
    )
    elem.set(attr, value)
    return key, ET.tostring(root, encoding="unicode")


#: A link with two parent joints: Pinocchio's parser crashed the process (SIGSEGV).
TWO_PARENTS = XARM6.read_text().replace(
    "</robot>",
    '<joint name="extra_joint" type="fixed"><parent link="link5"/><child link="link2"/></joint></robot>',
)


@fuzz_settings("urdf", 0.97)
@given(case=mutated_urdf())
@example(case=("xarm6", XARM6.read_text()))
@example(case=("xarm6", TWO_PARENTS))
@example(case=("xarm6", XARM6.read_text().replace("</robot>", '<link name="link3"/></robot>')))  # ValueError
@example(case=_set("xarm6", "inertia", "ixx", "1e308"))  # RuntimeWarning (overflow) in the inertia check
@example(case=_set("xarm6", "origin", "xyz", "0 nan 0"))  # urdfdom's own lines on stderr besides ours
def test_urdf_mutated(folder, case):
    load(folder, *case)


@fuzz_settings("urdf", 0.03)
@given(case=mutated_urdf())
def test_urdf_mutated_through_config_check(folder, case):
    key, text = case
    urdf = folder / f"{key}-config.urdf"
    urdf.write_text(text, encoding="utf-8")
    tip = BASES[key][1].get("tip_link")
    path = folder / "urdf-robot.toml"
    path.write_text(
        check_config(robot=urdf.name, robot_lines=f'tip_link = "{tip}"\n' if tip else ""), encoding="utf-8"
    )
    guarded(["config", "check", path], names=[urdf.name, "robot."], fmt="urdf")
