"""Any serial arm from a URDF runs in the kernel: a 3-joint arm with an unaligned axis, against Pinocchio."""

from __future__ import annotations

import numpy as np

from armtune.control import ComputedTorquePD
from armtune.motion import minimum_jerk_move
from armtune.robot import from_urdf
from armtune.sim import simulate

from ..helpers import THREE_JOINT_URDF as URDF


def test_urdf_arm_kernel_matches_reference_engine():
    plant = from_urdf(URDF, armature=[0.02, 0.01, 0.005])
    nominal = plant.without_friction()
    motion = minimum_jerk_move(np.zeros(3), np.array([0.6, -0.4, 0.8]), 0.3)
    ctrl = [ComputedTorquePD(kp=120.0, kd=25.0, model_state="measured")]
    k = simulate(plant, motion, ctrl, nominal=nominal, q0=[0.02, 0.0, -0.02])
    r = simulate(plant, motion, ctrl, nominal=nominal, q0=[0.02, 0.0, -0.02], engine="reference")
    assert k.status == r.status == ("ok",)
    np.testing.assert_allclose(k.q, r.q, rtol=0, atol=1e-10)
    for name in ("IAE", "ISE_sum", "effort_sq"):
        np.testing.assert_allclose(k.metric(name), r.metric(name), rtol=1e-9)
    assert 0.0 < k.metric("max_abs_error")[0] < 0.5  # unmodelled friction, but it tracks
