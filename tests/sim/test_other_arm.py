"""Any serial arm from a URDF runs in the kernel: a 3-joint arm with an unaligned axis, against Pinocchio."""

from __future__ import annotations

import numpy as np

from armtune.controllers import ComputedTorquePD
from armtune.robot import from_urdf
from armtune.sim import simulate
from armtune.trajectories import minimum_jerk_move

URDF = """<robot name="three"><link name="base"/>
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
