"""Three third-party arms as their vendors ship them: Franka Panda (7 joints, fingers), UR5, Kinova Jaco 2.

Each is loaded from example-robot-data's URDF untouched, its dynamics checked against raw Pinocchio on
the full file and against MuJoCo's own URDF import, then simulated in closed loop with the paper's
disturbance (compiled kernel against the reference engine) and tuned on a short motion.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.motion import cartesian_shape, sinusoid, via_point_spline
from armtune.robot import RobotModel, bias, fk, from_urdf, gravity, mass_matrix
from armtune.sim import simulate
from armtune.tuning.problem import Cost, GainSpace, Scenario, tune

from ._vendor import ARMS, full_state, moving_mass

_CACHE: dict[str, RobotModel] = {}


def _arm(key: str) -> RobotModel:
    if key not in _CACHE:
        _CACHE[key] = from_urdf(ARMS[key].file, **ARMS[key].kwargs())
    return _CACHE[key]


@pytest.fixture(scope="module", params=list(ARMS))
def vendor(request):
    return ARMS[request.param], _arm(request.param)


def _states(robot: RobotModel, rng: np.random.Generator, count: int):
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.normal(0.0, 1.5, robot.n)


def test_loads_as_shipped(vendor):
    spec, robot = vendor
    assert robot.n == len(spec.ready)
    assert robot.total_mass == pytest.approx(moving_mass(spec.file), rel=1e-12)
    if spec.key == "panda":
        assert dict(robot.locked) == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
        assert not robot.lower[3] <= 0.0 <= robot.upper[3]  # q = 0 is outside joint 4's range
    else:
        assert dict(robot.locked) == {}
    np.testing.assert_array_equal(robot.q_start, spec.ready)


def test_dynamics_match_raw_pinocchio_on_the_full_file(vendor, rng):
    spec, robot = vendor
    model = pin.buildModelFromUrdf(str(spec.file))
    data = model.createData()
    worst = {"M": 0.0, "bias": 0.0, "G": 0.0, "fk": 0.0}
    tip = model.getFrameId(spec.tip_link)
    for q, qd in _states(robot, rng, 20):
        qf, vf, sel = full_state(model, robot, q, qd)
        M = pin.crba(model, data, qf)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.rnea(model, data, qf, vf, np.zeros(model.nv))
        G = pin.computeGeneralizedGravity(model, data, qf)
        pin.framesForwardKinematics(model, data, qf)
        for key, ours, theirs in (
            ("M", mass_matrix(robot, q), M[np.ix_(sel, sel)]),
            ("bias", bias(robot, q, qd), b[sel]),
            ("G", gravity(robot, q), G[sel]),
            ("fk", fk(robot, q), data.oMf[tip].homogeneous),
        ):
            worst[key] = max(
                worst[key], float(np.max(np.abs(ours - theirs)) / max(1.0, np.max(np.abs(theirs))))
            )
    assert max(worst.values()) < 1e-10, worst


def _mujoco_from_urdf(path) -> mujoco.MjModel:
    """MuJoCo's own URDF import of the file, meshes dropped (inertials are given explicitly)."""
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for elem in link.findall(tag):
                link.remove(elem)
    extra = ET.SubElement(root, "mujoco")
    ET.SubElement(extra, "compiler", {"fusestatic": "true", "inertiafromgeom": "false"})
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


def test_dynamics_match_mujocos_urdf_import(vendor, rng):
    spec, robot = vendor
    model = _mujoco_from_urdf(spec.file)
    data = mujoco.MjData(model)
    qadr = [model.joint(name).qposadr[0] for name in robot.joint_names]
    vadr = np.array([model.joint(name).dofadr[0] for name in robot.joint_names])
    worst = {"M": 0.0, "bias": 0.0, "G": 0.0}
    for q, qd in _states(robot, rng, 20):
        data.qpos[:] = 0.0
        for name, value in robot.locked.items():
            data.qpos[model.joint(name).qposadr[0]] = value
        data.qpos[qadr] = q
        for key, vel in (("bias", qd), ("G", np.zeros(robot.n))):
            data.qvel[:] = 0.0
            data.qvel[vadr] = vel
            mujoco.mj_forward(model, data)
            ours = bias(robot, q, qd) if key == "bias" else gravity(robot, q)
            worst[key] = max(worst[key], float(np.max(np.abs(data.qfrc_bias[vadr] - ours))))
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        worst["M"] = max(worst["M"], float(np.max(np.abs(M[np.ix_(vadr, vadr)] - mass_matrix(robot, q)))))
    assert max(worst.values()) < 1e-9, worst


def _motion(spec, robot: RobotModel, duration: float = 2.0):
    """Each arm a motion of its own kind: a Cartesian circle, a sinusoid, via points with a start speed."""
    ready = robot.q_start
    if spec.key == "panda":
        return cartesian_shape(robot, "circle", size=0.08, duration=duration, plane="yz")
    if spec.key == "ur5":
        return sinusoid(0.2, [0.5, 0.5, 0.4, 0.6, 0.5, 0.7], phase=0.3, offset=ready, duration=duration)
    times = np.linspace(0.0, duration, 4)
    points = ready + 0.5 * np.array(
        [[0, 0, 0, 0, 0, 0], [0.2, -0.1, 0.15, 0.2, -0.1, 0.2], [-0.1, 0.1, 0.0, 0, 0.1, 0], [0] * 6]
    )
    return via_point_spline(times, points, start_velocity=[0.1, 0, 0, 0, 0, 0.1])


@pytest.mark.slow
def test_closed_loop_with_the_paper_disturbance(vendor):
    spec, robot = vendor
    motion = _motion(spec, robot)
    motion.check_limits(robot)
    dist = make_disturbance("paper", T=len(motion), n=robot.n, dt=motion.dt, rng=np.random.default_rng(7))
    ctrl = [ComputedTorquePD(kp=100.0, kd=20.0, model_state="measured")]
    k = simulate(robot, motion, ctrl, disturbance=dist)
    r = simulate(robot, motion, ctrl, disturbance=dist, engine="reference")
    calm = simulate(robot, motion, ctrl)
    assert k.status == r.status == calm.status == ("ok",)
    np.testing.assert_allclose(k.q, r.q, rtol=0, atol=1e-9)
    # the exact model tracks to a few mrad; the paper's flange pushes and sensor noise cost more
    assert calm.metric("max_abs_error").max() < 0.005
    assert 3 * calm.metric("max_abs_error").max() < k.metric("max_abs_error").max() < 0.25
    np.testing.assert_array_equal(k.q[0, 0], motion.q[0])


@pytest.mark.parametrize(
    "vendor",
    ["panda", pytest.param("ur5", marks=pytest.mark.slow), pytest.param("kinova", marks=pytest.mark.slow)],
    indirect=True,
)
def test_short_tune(vendor):
    spec, robot = vendor
    motion = _motion(spec, robot, duration=1.0)
    dist = make_disturbance("paper", T=len(motion), n=robot.n, dt=motion.dt, rng=np.random.default_rng(3))
    scenario = Scenario(plant=robot, nominal=robot, reference=motion, disturbance=dist)
    res = tune(
        scenario, GainSpace(ComputedTorquePD()), rng=np.random.default_rng(5), population=6, iterations=2
    )
    assert res.optimizer.n_evals == 18
    again = Cost()(scenario.simulate([res.controller]))[0]
    assert res.cost == pytest.approx(again, rel=1e-14)
    baseline = Cost()(scenario.simulate([ComputedTorquePD(kp=25.0, kd=10.0)]))[0]
    assert res.cost < baseline
