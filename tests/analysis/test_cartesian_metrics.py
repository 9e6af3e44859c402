"""Cartesian tracking metrics (flange position and orientation error) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.metrics import CARTESIAN_COLUMNS, cartesian_metrics, flange_poses, pose_errors
from armtune.errors import MetricsError
from armtune.robot import fk, xarm6
from armtune.robot.model import transform


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def test_pose_errors_of_a_known_offset_and_known_rotations():
    rng = np.random.default_rng(3)
    angles = np.array([0.0, 1e-8, 0.3, 1.0, np.pi / 2, np.pi - 1e-6, np.pi])
    base = [transform(_axis_angle(rng.normal(size=3), rng.uniform(0, 3)), rng.normal(size=3)) for _ in angles]
    offset = np.array([0.003, -0.004, 0.012])
    ref = []
    for T, a in zip(base, angles, strict=True):
        R = _axis_angle(rng.normal(size=3), a) @ T[:3, :3]
        ref.append(transform(R, T[:3, 3] + offset))
    d, rot = pose_errors(np.stack(base), np.stack(ref))
    np.testing.assert_allclose(d, 0.013, rtol=1e-12)
    np.testing.assert_allclose(rot, angles, rtol=1e-9, atol=1e-9)
    assert rot[1] == pytest.approx(1e-8, rel=1e-6)


def test_a_last_joint_offset_is_a_pure_rotation_of_that_angle():
    robot = xarm6()
    q_ref = np.tile(robot.configurations["ready"], (200, 1))
    delta = 0.02 * np.sin(np.linspace(0.0, 4 * np.pi, 200)) + 0.01
    q = q_ref.copy()
    q[:, 5] += delta
    m = cartesian_metrics(robot, q, q_ref)
    assert set(m) == set(CARTESIAN_COLUMNS)
    assert m["flange_pos_max"] < 1e-9
    assert m["flange_rot_rms"] == pytest.approx(np.degrees(np.sqrt(np.mean(delta**2))), rel=1e-9)
    assert m["flange_rot_max"] == pytest.approx(np.degrees(np.max(np.abs(delta))), rel=1e-9)


def test_a_base_joint_offset_moves_the_flange_along_a_chord():
    robot = xarm6()
    ready = robot.configurations["ready"]
    r = np.linalg.norm(fk(robot, ready)[:2, 3])
    delta = np.array([0.0, 0.001, 0.05, -0.2, 0.1])
    q_ref = np.tile(ready, (len(delta), 1))
    q = q_ref.copy()
    q[:, 0] += delta
    m = cartesian_metrics(robot, q, q_ref)
    chord = 2 * r * np.sin(np.abs(delta) / 2)
    assert m["flange_pos_rms"] == pytest.approx(1e3 * np.sqrt(np.mean(chord**2)), rel=1e-9)
    assert m["flange_pos_max"] == pytest.approx(1e3 * chord.max(), rel=1e-9)
    assert m["flange_rot_max"] == pytest.approx(np.degrees(0.2), rel=1e-9)


def test_flange_poses_are_fk():
    robot = xarm6()
    q = np.random.default_rng(0).uniform(-1, 1, size=(5, 6))
    P = flange_poses(robot, q)
    for k in range(5):
        np.testing.assert_allclose(P[k], fk(robot, q[k]), atol=1e-15)


def test_bad_input_is_a_metrics_error():
    robot = xarm6()
    with pytest.raises(MetricsError, match=r"q must have shape \(T, 6\)"):
        cartesian_metrics(robot, np.zeros((4, 5)), np.zeros((4, 5)))
    with pytest.raises(MetricsError, match="same shape"):
        cartesian_metrics(robot, np.zeros((4, 6)), np.zeros((3, 6)))
    q = np.zeros((4, 6))
    q[2, 1] = np.nan
    with pytest.raises(MetricsError, match="non-finite"):
        cartesian_metrics(robot, q, np.zeros((4, 6)))
    with pytest.raises(MetricsError, match=r"shape \(T, 4, 4\)"):
        pose_errors(np.zeros((2, 4, 4)), np.zeros((3, 4, 4)))
