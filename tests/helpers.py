"""Helpers shared by several test modules: random robots and states, a test URDF arm, a rough disturbance.

Fixtures live in the conftest files; plain functions and data that tests import live here.
"""

from __future__ import annotations

import numpy as np

from armtune.disturbances import Disturbance, measurement_noise, poisson_bump_wrench
from armtune.motion import Trajectory, via_point_spline
from armtune.robot import RobotModel, from_dh
from armtune.robot.model import rot_x, rot_y, transform


def random_states(robot: RobotModel, rng: np.random.Generator, count: int):
    """``count`` random (q, qd, qdd) triples inside the joint limits (clipped to +-pi)."""
    lo = np.maximum(robot.lower, -np.pi)
    hi = np.minimum(robot.upper, np.pi)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.normal(0.0, 1.5, robot.n), rng.normal(0.0, 3.0, robot.n)


def random_arm(rng: np.random.Generator, n: int = 5) -> RobotModel:
    """A random serial arm with unaligned joint axes and full inertia tensors (not an xArm)."""
    placements, axes = [], []
    for _ in range(n):
        R = rot_x(rng.uniform(-np.pi, np.pi)) @ rot_y(rng.uniform(-np.pi, np.pi))
        placements.append(transform(R, rng.uniform(-0.3, 0.3, 3)))
        axes.append(rng.normal(size=3))
    inertias = []
    for _ in range(n):
        A = rng.normal(size=(3, 3))
        Q, _ = np.linalg.qr(A)
        moments = rng.uniform(0.5, 1.0, 3) * 1e-2
        inertias.append(Q @ np.diag(moments) @ Q.T)
    base = from_dh(np.zeros((n, 4)), np.ones(n), np.zeros((n, 3)), np.tile(np.eye(3) * 1e-2, (n, 1, 1)))
    return base.replace(
        name="random",
        placements=np.stack(placements),
        axes=np.stack(axes),
        masses=rng.uniform(0.5, 3.0, n),
        coms=rng.uniform(-0.1, 0.1, (n, 3)),
        inertias=np.stack(inertias),
        armature=rng.uniform(0.0, 0.05, n),
        flange=transform(rot_x(0.3), [0.05, 0.0, 0.1]),
    )


#: A 3-joint arm with an unaligned axis (0, 0.6, 0.8), full inertia tensors, friction and limits.
THREE_JOINT_URDF = """<robot name="three"><link name="base"/>
<link name="a"><inertial><origin xyz="0 0 0.1"/><mass value="2.0"/>
<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.018" iyz="0.0005" izz="0.01"/></inertial></link>
<link name="b"><inertial><origin xyz="0.15 0 0"/><mass value="1.2"/>
<inertia ixx="0.004" ixy="0" ixz="0.0002" iyy="0.012" iyz="0" izz="0.011"/></inertial></link>
<link name="c"><inertial><origin xyz="0.05 0.02 0"/><mass value="0.4"/>
<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0012"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.2"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="40" velocity="3"/>
<dynamics damping="0.5" friction="0.3"/></joint>
<joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
<origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0"/>
<axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="30" velocity="3"/>
<dynamics damping="0.3" friction="0.2"/></joint>
<joint name="j3" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0" rpy="0 0.2 0"/>
<axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="10" velocity="3"/>
<dynamics damping="0.1" friction="0.05"/></joint>
</robot>"""


def rough_disturbance(T: int, n: int, rng: np.random.Generator, batch: int = 1) -> Disturbance:
    """Flange bumps (forces and small moments), encoder noise and quantisation."""
    per = batch if batch > 1 else None
    force = poisson_bump_wrench(rng, T=T, dt=1e-3, rate=20.0, amplitude=(5.0, 15.0), width=0.01, batch=per)
    moment = poisson_bump_wrench(
        rng, T=T, dt=1e-3, rate=20.0, amplitude=(0.05, 0.2), width=0.01, space="moment", batch=per
    )
    wrench = force + moment
    qn, qdn = measurement_noise(rng, T=T, n=n, q_std=1e-4, qd_std=1e-3, batch=per)
    return Disturbance.from_parts(
        T=T,
        n=n,
        dt=1e-3,
        wrench=wrench,
        q_noise=qn,
        qd_noise=qdn,
        q_quantum=1e-5,
        qd_quantum=0.0,
        label="test",
    )


def via_motion(robot: RobotModel) -> Trajectory:
    """2 s through four via points around the ready pose and back, 1 ms step (2001 samples)."""
    ready = robot.configurations["ready"]
    points = np.stack(
        [
            ready,
            ready + [0.3, -0.2, 0.25, 0.4, -0.3, 0.5],
            ready + [0.5, 0.1, -0.15, 0.6, 0.2, -0.4],
            ready,
        ]
    )
    return via_point_spline(np.array([0.0, 0.7, 1.4, 2.0]), points, dt=1e-3)


def short_via_motion(robot: RobotModel) -> Trajectory:
    """0.3 s through three via points around the ready pose, 1 ms step (301 samples)."""
    ready = robot.configurations["ready"]
    points = np.stack(
        [ready, ready + [0.2, -0.1, 0.15, 0.3, -0.2, 0.4], ready + [0.3, 0.05, -0.1, 0.5, 0.1, -0.3]]
    )
    return via_point_spline(np.array([0.0, 0.15, 0.3]), points, dt=1e-3)


#: The realistic loop of the tuning tests: a filtered backward difference for the velocity, two samples
#: of delay, a 2 ms actuator lag.
REALISTIC_SENSING = {
    "velocity": "difference",
    "velocity_cutoff": 40.0,
    "velocity_order": 2,
    "delay": 2,
    "actuator_tau": 0.002,
}


#: The xArm6's joint step [rad] of the tuning tests' out-and-back moves.
XARM_STEP = np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5])


def out_and_back_motion(ready: np.ndarray, step: np.ndarray, duration: float, dt: float = 1e-3) -> Trajectory:
    """From ``ready`` to ``ready + step`` [rad] at ``duration / 2`` and back at ``duration`` [s]: the
    via-point spline sampled every ``dt`` [s]."""
    points = np.stack([ready, ready + step, ready])
    return via_point_spline(np.array([0.0, duration / 2, duration]), points, dt=dt)


def out_and_back_scenario(arm: RobotModel, plant: RobotModel, ready: np.ndarray, step: np.ndarray):
    """``plant`` (its model ``arm``) from ``ready`` to ``ready + step`` and back in 0.5 s (1 ms step)
    under :func:`rough_disturbance` of seed 5: the short scenario of the tuning tests."""
    from armtune.sim.scenario import Scenario

    motion = out_and_back_motion(ready, step, 0.5)
    dist = rough_disturbance(len(motion.t), arm.n, np.random.default_rng(5))
    return Scenario(plant=plant, nominal=arm, reference=motion, disturbance=dist)


def panda_scenario(sensing: dict | None = None):
    """:func:`out_and_back_scenario` of the Panda of the vendor zoo (0.05 kg m^2 of armature, unmodelled
    viscous 1.0 and Coulomb 0.05 friction), with ``sensing`` when given."""
    from armtune.robot.library import load_robot

    from .robot._vendor import ARMS

    spec = ARMS["panda"]
    arm = load_robot(spec.file, armature=0.05, **spec.kwargs())
    plant = arm.replace(viscous=np.full(arm.n, 1.0), coulomb=np.full(arm.n, 0.05))
    step = 0.2 * np.array([1, -1, 1, 1, -1, 1, 1])
    sc = out_and_back_scenario(arm, plant, np.array(spec.ready), step)
    return sc if sensing is None else sc.with_options(sensing=sensing)


class FailingWrites:
    """Make file writes fail as a full disk or a broken device does: installed over ``os.fdopen`` (which
    :func:`armtune._io.atomic_write_text` writes through), the ``skip + 1``-th written file whose name
    contains ``match`` gets ``after`` characters, then ``OSError(code)``; ``code`` None never fails.

    ``failed`` holds the names of the files whose write failed.
    """

    def __init__(self, match: str = "", *, skip: int = 0, after: int = 0, code: int | None = None) -> None:
        import os

        self.match, self.skip, self.after, self.code = match, skip, after, code
        self.seen = 0
        self.failed: list[str] = []
        self._fdopen = os.fdopen

    def install(self, monkeypatch) -> FailingWrites:
        import os

        monkeypatch.setattr(os, "fdopen", self)
        return self

    def __call__(self, fd: int, *args, **kwargs):
        import os

        fh = self._fdopen(fd, *args, **kwargs)
        name = os.path.basename(os.readlink(f"/proc/self/fd/{fd}")) if os.path.exists("/proc/self") else ""
        if self.code is None or self.match not in name or "w" not in (args[0] if args else "r"):
            return fh
        self.seen += 1
        if self.seen != self.skip + 1:
            return fh
        return _Failing(fh, self.after, self.code, name, self.failed)


class _Failing:
    def __init__(self, fh, after: int, code: int, name: str, failed: list[str]) -> None:
        self.fh, self.left, self.code, self.name, self.failed = fh, after, code, name, failed

    def write(self, text: str) -> int:
        import os

        if len(text) > self.left:
            self.fh.write(text[: self.left])
            self.fh.flush()
            self.left = 0
            self.failed.append(self.name)
            raise OSError(self.code, os.strerror(self.code))
        self.left -= len(text)
        return self.fh.write(text)

    def __getattr__(self, name: str):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.fh.close()
