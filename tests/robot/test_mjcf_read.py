"""MJCF arms: the MJCF that MuJoCo writes from a vendor URDF, read back, equals the URDF's arm.

MuJoCo Menagerie's pip package fetches its models at run time, so the MJCF files here are those
MuJoCo itself writes (``mj_saveLastXML``) from example-robot-data's URDFs. Each is read with
:func:`armtune.robot.from_mjcf` by the same base and tip, and compared with the URDF twin read by
:func:`armtune.robot.from_urdf` (M, C qd + G, G to 1e-9 on random states), with MuJoCo's own
dynamics of the whole MJCF and with Pinocchio's own MJCF parser. Hand-written MJCF checks the
compiler's features (degrees, defaults, ``ref``, two hinges in a body, inertia from geoms, a site
as flange) against MuJoCo, and the one-line refusals.
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

from armtune.cli import app
from armtune.errors import MJCFError, UnsupportedJointError
from armtune.robot import bias, fk, from_mjcf, gravity, mass_matrix
from armtune.robot.zoo import ZOO

from ._vendor import full_state, mujoco_mjcf

runner = CliRunner()

#: The zoo arms whose URDF MuJoCo's importer accepts (it refuses bad inertias anywhere in a file,
#: TIAGo's antennas and PR2's sensor mount among them).
TWINS = ("ur5", "panda", "kinova", "xarm7", "z1", "so100", "baxter_left", "talos_left", "tiago_pro_left")


@pytest.fixture(scope="module")
def mjcf_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("mjcf")


def _states(robot, rng, count=10):
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.normal(0.0, 1.5, robot.n)


def _worst(a, b, rng) -> dict[str, float]:
    worst = {"M": 0.0, "bias": 0.0, "G": 0.0, "fk": 0.0}
    for q, qd in _states(a, rng):
        for key, fa, fb in (
            ("M", mass_matrix(a, q), mass_matrix(b, q)),
            ("bias", bias(a, q, qd), bias(b, q, qd)),
            ("G", gravity(a, q), gravity(b, q)),
            ("fk", fk(a, q), fk(b, q)),
        ):
            worst[key] = max(worst[key], float(np.max(np.abs(fa - fb))))
    return worst


def _mujoco_terms(m: mujoco.MjModel, robot, q, qd):
    """M, qfrc_bias and gravity of the whole MJCF at the chain state, locked joints at their locks."""
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    for name, value in robot.locked.items():
        d.qpos[m.joint(name).qposadr[0]] = value
    qadr = [m.joint(name).qposadr[0] for name in robot.joint_names]
    vadr = np.array([m.joint(name).dofadr[0] for name in robot.joint_names])
    d.qpos[qadr] = q
    out = {}
    for key, vel in (("bias", qd), ("G", np.zeros(robot.n))):
        d.qvel[:] = 0.0
        d.qvel[vadr] = vel
        mujoco.mj_forward(m, d)
        out[key] = d.qfrc_bias[vadr].copy()
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    out["M"] = M[np.ix_(vadr, vadr)]
    return out


@pytest.mark.parametrize("key", TWINS)
def test_mjcf_written_by_mujoco_equals_its_urdf_twin(key, mjcf_dir, rng):
    arm = ZOO[key]
    path = mujoco_mjcf(arm.file, mjcf_dir / f"{key}.xml")
    twin, ours = arm.load(), from_mjcf(path, **arm.kwargs())
    assert ours.joint_names == twin.joint_names and dict(ours.locked) == dict(twin.locked)
    worst = _worst(ours, twin, rng)
    assert max(worst.values()) < 1e-9, worst
    for field in ("lower", "upper", "effort_limit", "viscous", "coulomb"):
        np.testing.assert_array_equal(getattr(ours, field), getattr(twin, field), err_msg=field)
    np.testing.assert_allclose(ours.total_mass, twin.total_mass, rtol=1e-13)
    # and the same MJCF in MuJoCo's own algorithms
    m = mujoco.MjModel.from_xml_path(str(path))
    for q, qd in _states(ours, rng, 5):
        theirs = _mujoco_terms(m, ours, q, qd)
        np.testing.assert_allclose(mass_matrix(ours, q), theirs["M"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(bias(ours, q, qd), theirs["bias"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(gravity(ours, q), theirs["G"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("key", ("ur5", "so100", "panda"))
def test_pinocchios_own_mjcf_parser_agrees(key, mjcf_dir, rng):
    arm = ZOO[key]
    path = mujoco_mjcf(arm.file, mjcf_dir / f"{key}.xml")
    ours = from_mjcf(path, **arm.kwargs())
    model = pin.buildModelFromMJCF(str(path))
    data = model.createData()
    for q, qd in _states(ours, rng, 5):
        qf, vf, sel = full_state(model, ours, q, qd)
        M = pin.crba(model, data, qf)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(mass_matrix(ours, q), M[np.ix_(sel, sel)], rtol=0, atol=1e-9)
        b = pin.rnea(model, data, qf, vf, np.zeros(model.nv))
        np.testing.assert_allclose(bias(ours, q, qd), b[sel], rtol=0, atol=1e-9)


#: Degrees (MJCF's default unit), a default class, a hinge with ``ref``, two hinges in one body
#: about different anchors (one locked), a body whose inertia comes from its geom, a flange site,
#: armature, damping and friction loss, and a gripper finger (slide) that is locked.
FEATURES = """<mujoco model="features">
  <compiler eulerseq="zyx"/>
  <default><joint damping="0.3" armature="0.02"/><default class="wrist"><joint frictionloss="0.1"/>
  </default></default>
  <worldbody>
    <body name="base" pos="0 0 0.1" euler="10 0 0">
      <body name="l1" pos="0 0 0.2">
        <joint name="j1" axis="0 0 1" range="-170 170"/>
        <inertial pos="0 0.01 0.1" mass="2" fullinertia="0.02 0.018 0.01 0.001 0 0.0005"/>
        <body name="l2" pos="0 0.1 0.2" euler="0 90 0">
          <joint name="j2" axis="0 1 0" range="-90 90" ref="20"/>
          <geom type="box" size="0.03 0.04 0.15" pos="0 0 0.15" density="1200"/>
          <body name="l3" pos="0 0 0.3">
            <joint name="j3" class="wrist" axis="1 0 0" pos="0 0 0.02" range="-120 120"/>
            <joint name="j4" class="wrist" axis="0 0.6 0.8" pos="0.01 0 0.05"/>
            <inertial pos="0.02 0 0.06" quat="0.9 0.1 0.3 0.2" mass="0.8" diaginertia="0.004 0.003 0.002"/>
            <site name="flange" pos="0 0 0.12" euler="0 0 45"/>
            <body name="finger" pos="0 0 0.1">
              <joint name="slide" type="slide" axis="0 1 0" range="0 0.04"/>
              <inertial pos="0 0 0.02" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


LOCKS = {"j3": 0.3, "slide": 0.02}


def test_compiler_features_against_mujoco(rng, tmp_path):
    path = tmp_path / "features.xml"
    path.write_text(FEATURES)
    robot = from_mjcf(path, tip_link="flange", locked=LOCKS)
    assert robot.joint_names == ("j1", "j2", "j4") and dict(robot.locked) == LOCKS
    np.testing.assert_allclose(robot.lower[:2], np.radians([-170, -90]), rtol=1e-15)
    assert robot.lower[2] == -np.inf and robot.upper[2] == np.inf
    np.testing.assert_array_equal(robot.viscous, [0.3] * 3)
    np.testing.assert_array_equal(robot.coulomb, [0, 0, 0.1])
    np.testing.assert_array_equal(robot.armature, [0.02] * 3)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    for q, qd in _states(robot, rng, 8):
        theirs = _mujoco_terms(m, robot, q, qd)
        np.testing.assert_allclose(mass_matrix(robot, q), theirs["M"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias(robot, q, qd), theirs["bias"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(gravity(robot, q), theirs["G"], rtol=0, atol=1e-12)
        d.qpos[:] = m.qpos0
        for name, value in [*LOCKS.items(), *zip(robot.joint_names, q, strict=True)]:
            d.qpos[m.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(m, d)
        site = m.site("flange").id
        np.testing.assert_allclose(fk(robot, q)[:3, 3], d.site_xpos[site], rtol=0, atol=1e-14)
        np.testing.assert_allclose(fk(robot, q)[:3, :3], d.site_xmat[site].reshape(3, 3), rtol=0, atol=1e-14)


def test_armature_and_gravity_default_to_the_files(tmp_path):
    path = tmp_path / "features.xml"
    path.write_text(FEATURES.replace("<compiler", '<option gravity="0 0 -9.8"/><compiler'))
    robot = from_mjcf(path, tip_link="flange", locked=LOCKS, armature=0.05, gravity=(0.0, 0.0, -9.81))
    np.testing.assert_array_equal(robot.armature, [0.05] * 3)
    np.testing.assert_array_equal(robot.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(from_mjcf(path, tip_link="flange", locked=LOCKS).gravity, [0.0, 0.0, -9.8])


_BASE = '<body name="base" pos="0 0 0.1" euler="10 0 0">'
_FLANGE = {"tip_link": "flange", "locked": LOCKS}


@pytest.mark.parametrize(
    ("edit", "kwargs", "error", "says"),
    [
        (
            (_BASE, _BASE),
            {"tip_link": "finger", "locked": {"j3": 0.0}},
            UnsupportedJointError,
            "joint slide between world and finger is prismatic",
        ),
        ((_BASE, _BASE), {"tip_link": "flange"}, MJCFError, "joint j3 moves no body of its own"),
        (
            (_BASE, _BASE + '<freejoint name="float"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'),
            {"base_link": "base", **_FLANGE},
            MJCFError,
            "joint float between the root and base_link 'base' is free (a floating base)",
        ),
        (
            ('range="-170 170"/>', 'range="-170 170" stiffness="5"/>'),
            _FLANGE,
            MJCFError,
            "stiffness=5> is a joint spring",
        ),
        (
            ('<body name="l2" ', '<body name="l2" gravcomp="1" '),
            _FLANGE,
            MJCFError,
            "gravcomp=1> compensates gravity",
        ),
        (
            ("</worldbody>", '</worldbody><equality><weld body1="finger" body2="world"/></equality>'),
            _FLANGE,
            MJCFError,
            "<weld> between bodies 'finger' and 'world' closes a loop",
        ),
        (('<joint name="j1"', '<joint name="j1" type="bogus"'), {}, MJCFError, "does not compile as MJCF"),
        ((_BASE, _BASE), {"tip_link": "nowhere"}, MJCFError, "tip_link 'nowhere' is not a body of the file"),
    ],
)
def test_what_cannot_be_modelled_is_one_line(tmp_path, edit, kwargs, error, says):
    path = tmp_path / "arm.xml"
    path.write_text(FEATURES.replace(*edit, 1))
    with pytest.raises(error) as info:
        from_mjcf(path, **kwargs)
    message = str(info.value)
    assert message.startswith("arm.xml") and "\n" not in message, message
    assert says in message, message


def test_missing_file_and_text_input(tmp_path):
    with pytest.raises(MJCFError, match=r"MJCF file '.*nope\.xml' does not exist"):
        from_mjcf(tmp_path / "nope.xml")
    robot = from_mjcf(FEATURES, tip_link="l3", locked={"j4": 0.0})
    assert robot.n == 3 and robot.source.startswith("MJCF the MJCF text, chain world -> l3; locked j4 = 0")


def test_an_mjcf_arm_runs_through_armtune_run(tmp_path):
    from .test_zoo import _config, run_tiny

    arm = ZOO["so100"]
    path = mujoco_mjcf(arm.file, tmp_path / "so100.xml")
    # the file's own armature (none) unless [robot] armature is given: its small wrist then needs it
    refused = runner.invoke(app, ["config", "check", _config(tmp_path, arm, file=path)])
    assert refused.exit_code == 2 and "does not resolve the fastest mode" in refused.output
    assert len(refused.output.strip().splitlines()) == 1
    run_tiny(tmp_path, _config(tmp_path, arm, file=path, extra="armature = 0.05"), 5)


def test_without_mujoco_reading_mjcf_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(MJCFError, match=r"^reading MJCF needs MuJoCo's compiler: pip install mujoco"):
        from_mjcf(FEATURES)


@pytest.mark.parametrize(
    ("old", "new", "says"),
    [
        ('frictionloss="0.1"', 'frictionloss="nan"', "MuJoCo's compiler warns: XML contains a 'NaN'"),
        (
            'frictionloss="0.1"',
            'frictionloss="-1"',
            "<joint name='j3'> frictionloss is -1; frictionloss is a",
        ),
        ('damping="0.3"', 'damping="-0.3"', "<joint name='j1'> damping is -0.3; damping is a magnitude"),
        (
            '<body name="l1" pos="0 0 0.2">',
            '<body name="l1" pos="0 0 1e300">',
            "<body name='l1'> pos is 0 0 1e+300;",
        ),
        ('ref="20"', 'ref="1e300"', "<joint name='j2'> ref is 1.74533e+298; every number"),
    ],
)
def test_numbers_the_compiler_lets_through_are_refused_in_one_line(tmp_path, monkeypatch, old, new, says):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "bad.xml"
    assert old in FEATURES
    path.write_text(FEATURES.replace(old, new, 1))
    with pytest.raises(MJCFError) as err:
        from_mjcf(path, **_FLANGE)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"bad.xml: {says}"), msg
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()  # the compiler's warning is not logged to the folder
