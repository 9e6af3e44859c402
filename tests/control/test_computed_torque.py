"""Computed-torque PD, against the closed form of its law evaluated with Pinocchio (not the kernel's code).

The kernel and the reference engine read the same torque mode, so their agreement cannot tell the
desired-state law from the measured-state one; here each mode's recorded torque is checked against
``M0(x)(qdd_d + Kd ed + Kp e) + h0(x)`` with ``x`` the state the mode names.
"""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD
from armtune.motion import minimum_jerk_move
from armtune.robot import pinocchio as pin_ref
from armtune.sim import simulate

KP, KD = 40.0, 9.0


@pytest.fixture(scope="module")
def run(arm):
    """A 0.3 s move started 0.01-0.02 rad off the reference, each mode, torques recorded."""
    q_start = arm.configurations["ready"]
    motion = minimum_jerk_move(q_start, q_start + np.array([0.2, -0.15, 0.1, 0.3, -0.2, 0.25]), 0.3)
    q0 = q_start + np.array([0.02, -0.015, 0.01, -0.02, 0.015, -0.01])
    out = {}
    for state in ("desired", "measured"):
        for cls in (ComputedTorquePD, CascadePD):
            ctrl = cls(kp=KP, kd=KD, model_state=state)
            res = simulate(arm, motion, [ctrl], nominal=arm, q0=q0, record=True)
            out[(state, cls.__name__)] = res
    return motion, out


@pytest.mark.parametrize("state", ["desired", "measured"])
@pytest.mark.parametrize("law", ["ComputedTorquePD", "CascadePD"])
def test_recorded_torque_is_the_closed_form_law(arm, run, state, law):
    motion, out = run
    res = out[(state, law)]
    assert res.status == ("ok",)
    assert not res.saturation_time.any()
    for k in (0, 1, 17, 40, 150, 299):
        qd, vd, ad = motion.q[k], motion.qd[k], motion.qdd[k]
        qm, vm = res.q[0, k], res.qd[0, k]
        e, ed = qd - qm, vd - vm
        g = KD * ed + KP * e if law == "ComputedTorquePD" else KD * (ed + KP * e)
        x, v = (qd, vd) if state == "desired" else (qm, vm)
        tau = pin_ref.mass_matrix(arm, x) @ (ad + g) + pin_ref.bias(arm, x, v)
        np.testing.assert_allclose(res.tau[0, k], tau, rtol=1e-9, atol=1e-9, err_msg=f"step {k}")
    # the two modes differ by far more than the tolerance, so the test sees which state is read
    other = out[("measured" if state == "desired" else "desired", law)]
    assert np.max(np.abs(other.tau[0, 0] - res.tau[0, 0])) > 1e-3
