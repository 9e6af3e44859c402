"""Every controller passes the shipped conformance checker; same seed, same result; new seed, new result."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.disturbances import make_disturbance
from armtune.errors import ControllerError
from armtune.motion import minimum_jerk_move
from armtune.robot import xarm6
from armtune.sim import simulate
from armtune.sim.check import check_controller

ALL = {
    "ct-desired": ComputedTorquePD(kp=100.0, kd=20.0),
    "ct-measured": ComputedTorquePD(kp=[90.0, 90, 80, 70, 60, 50], kd=18.0, model_state="measured"),
    "cascade": CascadePD(kp=40.0, kd=60.0),
    "ij-gravity": IndependentJointPD(kp=[300.0, 300, 150, 30, 30, 10], kd=[20.0, 20, 10, 2, 2, 1]),
    "ij-plain": IndependentJointPD(kp=200.0, kd=5.0, gravity_compensation=False),
    "fuzzy-ct": FuzzyPD(ComputedTorquePD(kp=100.0, kd=20.0), rules="critical", e_max=0.002, de_max=0.02),
    "fuzzy-cascade": FuzzyPD(
        CascadePD(kp=40.0, kd=60.0), rules="overdamped", e_max=0.002, de_max=0.02, rate=50.0
    ),
}


@pytest.mark.parametrize("name", sorted(ALL))
def test_every_controller_conforms(name):
    figures = check_controller(ALL[name])
    assert figures["kernel_vs_reference"] < 1e-9
    assert np.isfinite(figures["iae"]) and figures["iae"] > 0.0


@pytest.mark.parametrize("name", sorted(ALL))
def test_seed_determines_the_run(name):
    robot = xarm6(armature=0.05)
    q0 = robot.configurations["ready"]
    motion = minimum_jerk_move(q0, q0 + 0.2, 0.2)

    def run(seed):
        dist = make_disturbance("paper", T=len(motion.t), n=6, dt=motion.dt, rng=np.random.default_rng(seed))
        return simulate(robot, motion, [ALL[name]], disturbance=dist, seed=seed)

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.metric("IAE"), b.metric("IAE"))
    assert not np.array_equal(a.q, c.q)


def test_checker_rejects_a_broken_controller():
    class Broken(ComputedTorquePD):
        def param_row(self, n):
            return np.zeros(3)

    with pytest.raises(ControllerError, match="param_row"):
        check_controller(Broken())
    with pytest.raises(ControllerError, match="not a Controller"):
        check_controller(object())  # type: ignore[arg-type]
