"""The [motion] kinds of one's own (joint_via, sinusoid, cartesian, csv) and the URDF keys of [robot]."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.errors import ConfigError, URDFError
from armtune.experiments.registry import parse_config
from armtune.motion import cartesian_shape, sinusoid, via_point_spline
from armtune.motion.kinds import CartesianMotion, CsvMotion, JointViaMotion, SinusoidMotion, kinds
from armtune.robot import fk, xarm6
from armtune.sim.scenario import ScenarioConfig

from ..helpers import THREE_JOINT_URDF


@pytest.fixture(scope="module")
def robot():
    return xarm6()


def _scenario(motion: dict, robot: dict | None = None, base_dir=None) -> ScenarioConfig:
    data = {"motion": motion, **({"robot": robot} if robot else {})}
    return ScenarioConfig.model_validate(data, context={"base_dir": base_dir})


def test_every_kind_is_registered():
    assert {"paper_circle", "joint_via", "sinusoid", "cartesian", "csv"} <= set(kinds())


def test_kinds_build_what_the_library_builds(robot):
    ready = robot.configurations["ready"]
    sine = _scenario({"kind": "sinusoid", "duration": 2.0, "amplitude": 0.1, "frequency": [0.5] * 6})
    assert isinstance(sine.motion, SinusoidMotion)
    ref = sinusoid(0.1, [0.5] * 6, offset=ready, duration=2.0, dt=1e-3)
    np.testing.assert_array_equal(sine.build_motion(robot).q, ref.q)
    via = _scenario(
        {
            "kind": "joint_via",
            "times": [0, 1.5, 3],
            "points": [[0] * 6, [0.2, 0.1, -0.1, 0, 0.2, 0], [0] * 6],
            "relative": True,
            "end_velocity": [0.1, 0, 0, 0, 0, 0],
        }
    )
    assert isinstance(via.motion, JointViaMotion)
    pts = np.array([[0] * 6, [0.2, 0.1, -0.1, 0, 0.2, 0], [0] * 6]) + ready
    ref = via_point_spline([0, 1.5, 3], pts, dt=1e-3, end_velocity=[0.1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(via.build_motion(robot).q, ref.q)
    cart = _scenario({"kind": "cartesian", "shape": "line", "size": 0.05, "duration": 2.0, "plane": "xz"})
    assert isinstance(cart.motion, CartesianMotion)
    traj = cart.build_motion(robot)
    np.testing.assert_array_equal(
        traj.q, cartesian_shape(robot, "line", size=0.05, duration=2.0, plane="xz").q
    )
    P = np.stack([fk(robot, q)[:3, 3] for q in traj.q[::50]])
    np.testing.assert_allclose(P[:, 1], fk(robot, ready)[1, 3], atol=1e-6)


def test_csv_kind_resolves_the_file_and_resamples(robot, tmp_path):
    ready = robot.configurations["ready"]
    rows = ["t," + ",".join(f"q{j}" for j in range(1, 7))]
    for t in np.arange(0.0, 1.0001, 0.01):
        rows.append(",".join(repr(float(x)) for x in (t, *(ready + 0.1 * np.sin(2 * t)))))
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    cfg = _scenario({"kind": "csv", "file": "m.csv"}, base_dir=tmp_path)
    assert isinstance(cfg.motion, CsvMotion) and cfg.motion.file == str((tmp_path / "m.csv").resolve())
    traj = cfg.build_motion(robot)
    assert traj.dt == pytest.approx(1e-3) and len(traj) == 1001
    np.testing.assert_allclose(
        traj.q[::10], ready + 0.1 * np.sin(2 * np.arange(0, 1.0001, 0.01))[:, None], atol=1e-14
    )
    np.testing.assert_allclose(traj.qd[:, 0], 0.2 * np.cos(2 * traj.t), atol=1e-8)
    with pytest.raises(ValueError, match="no such CSV file"):
        _scenario({"kind": "csv", "file": "nope.csv"}, base_dir=tmp_path)


@pytest.mark.parametrize(
    ("motion", "message"),
    [
        (
            {"kind": "sinusoid", "duration": 2.0, "amplitude": [0.1, 0.2], "frequency": 1.0},
            "motion.amplitude has shape (2,); xArm6 needs one number or 6",
        ),
        (
            {"kind": "joint_via", "times": [0, 1], "points": [[0, 0], [1, 1]]},
            "motion.points has shape (2, 2); xArm6 needs rows of 6 joint angles",
        ),
        (
            {"kind": "sinusoid", "duration": 1.0, "amplitude": 2.0, "frequency": 2.0},
            "no reference motion: the reference leaves the",
        ),
        (
            {"kind": "cartesian", "size": 0.1, "duration": 1.0, "centre": [2.0, 0.0, 0.0]},
            "no reference motion: circle at t = 0 s: inverse kinematics failed",
        ),
    ],
)
def test_motion_errors_are_one_line_config_errors(robot, motion, message):
    with pytest.raises(ConfigError, match=None) as info:
        _scenario(motion).build_motion(robot)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_motion_fields_are_checked_by_the_schema():
    with pytest.raises(ConfigError, match=r"motion.shape = \"square\": must be"):
        parse_config({"experiment": "table4", "motion": {"kind": "cartesian", "shape": "square"}}, "my.toml")
    with pytest.raises(ConfigError, match=r"motion.starts = 0: must be an integer >= 1"):
        parse_config({"experiment": "table4", "motion": {"kind": "cartesian", "starts": 0}}, "my.toml")


def test_robot_section_urdf_keys(tmp_path):
    path = tmp_path / "three.urdf"
    path.write_text(THREE_JOINT_URDF)
    cfg = _scenario(
        {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.1, "frequency": 0.5},
        {"name": "three.urdf", "tip_link": "b", "ready": [0.1, 0.2]},
        base_dir=tmp_path,
    )
    nominal, _ = cfg.build_models()
    assert nominal.n == 2 and list(nominal.locked) == ["j3"]
    np.testing.assert_array_equal(nominal.q_start, [0.1, 0.2])
    with pytest.raises(URDFError, match=r"three\.urdf: tip_link 'nowhere' is not a link"):
        _scenario({}, {"name": "three.urdf", "tip_link": "nowhere"}, base_dir=tmp_path).build_models()
    with pytest.raises(ConfigError, match=r"robot\.tip_link applies to URDF and MJCF files only"):
        _scenario({}, {"name": "xarm6", "tip_link": "link6"}).build_models()
    with pytest.raises(ConfigError, match=r"robot\.ready = \[0\.1\]: 1 angles; xArm6 needs 6"):
        _scenario({}, {"name": "xarm6", "ready": [0.1]}).build_models()
