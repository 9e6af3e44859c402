"""Jacobian against finite differences of fk; damped-least-squares IK on random reachable poses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from armtune.errors import IKError, KinematicsError
from armtune.robot import xarm6
from armtune.robot.kinematics import fk, ik, jacobian, pose_error

from ..helpers import random_arm, random_states


@pytest.fixture(scope="module")
def arm():
    return xarm6()


@pytest.mark.parametrize("which", ["xarm6", "random"])
def test_jacobian_matches_finite_differences(arm, rng, which):
    robot = arm if which == "xarm6" else random_arm(rng)
    h = 1e-6
    for q, _, _ in random_states(robot, rng, 20):
        J = jacobian(robot, q)
        T = fk(robot, q)
        for i in range(robot.n):
            dq = np.zeros(robot.n)
            dq[i] = h
            Tp, Tm = fk(robot, q + dq), fk(robot, q - dq)
            np.testing.assert_allclose((Tp[:3, 3] - Tm[:3, 3]) / (2 * h), J[:3, i], atol=1e-8)
            w = (pin.log3(Tp[:3, :3] @ T[:3, :3].T) - pin.log3(Tm[:3, :3] @ T[:3, :3].T)) / (2 * h)
            np.testing.assert_allclose(w, J[3:, i], atol=1e-8)


def test_ik_recovers_random_reachable_poses(arm, rng):
    worst_p, worst_r = 0.0, 0.0
    for q, _, _ in random_states(arm, rng, 100):
        target = fk(arm, q)
        res = ik(arm, target, q + rng.normal(0.0, 0.3, 6))
        assert res.success
        reached = fk(arm, res.q)
        worst_p = max(worst_p, np.linalg.norm(reached[:3, 3] - target[:3, 3]))
        worst_r = max(worst_r, np.linalg.norm(pose_error(reached, target)[3:]))
        assert np.all(res.q >= arm.lower) and np.all(res.q <= arm.upper)
    assert worst_p < 1e-8
    assert worst_r < 1e-8


def test_ik_position_only(arm):
    target = np.eye(4)
    target[:3, 3] = [0.35, 0.1, 0.25]
    res = ik(arm, target, arm.configurations["ready"], orientation=False)
    np.testing.assert_allclose(fk(arm, res.q)[:3, 3], target[:3, 3], atol=1e-9)


def test_ik_reports_unreachable_pose(arm):
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.3]
    with pytest.raises(IKError, match="reachable"):
        ik(arm, target, arm.q_zero)
    res = ik(arm, target, arm.q_zero, raise_on_failure=False)
    assert not res.success
    assert res.position_error > 0.5


def test_ik_rejects_malformed_input(arm):
    with pytest.raises(KinematicsError, match="4x4"):
        ik(arm, np.eye(3), arm.q_zero)
    bad = np.eye(4)
    bad[:3, :3] *= 2.0
    with pytest.raises(KinematicsError, match="rotation"):
        ik(arm, bad, arm.q_zero)
    with pytest.raises(KinematicsError, match="q0"):
        ik(arm, np.eye(4), np.zeros(5))
