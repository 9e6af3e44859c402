"""Iterative learning control (eq. 17): the law, its update step, the gains, the Q-filter, the schedule."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control.ilc import GainSchedule, IterativeLearningPD, QFilter, ilc_gains, inertia_along
from armtune.control.pd import IndependentJointPD
from armtune.errors import ControllerError
from armtune.robot import xarm6
from armtune.robot.pinocchio import inverse_dynamics


def test_ilc_gains_meet_both_conditions(arm, motion):
    g = ilc_gains(arm, motion, omega=20.0, zeta=1.0, beta_max=3.0)
    M = inertia_along(arm, motion)
    diag = np.diagonal(M, axis1=1, axis2=2)
    np.testing.assert_array_equal(g.m_min, diag.min(axis=0))
    np.testing.assert_allclose(g.kp, 400.0 * g.m_max, rtol=1e-15)
    np.testing.assert_allclose(g.kd, 40.0 * g.m_max, rtol=1e-15)
    np.testing.assert_allclose(g.monotone_margin(), 2.0, rtol=1e-14)
    assert np.all(g.stability_number(3.0, 1e-3) < 1.0)
    # a stiff request hits the sampled-loop bound where M_jj varies most along the motion (joint 1,
    # M_min / M_max = 0.66): Kd capped to meet beta Kd dt / M_min = 1, Kp lowered with it
    bare = xarm6()
    stiff = ilc_gains(bare, motion, omega=130.0, zeta=1.0, beta_max=3.0, loop_bound=1.0)
    kd_cap = stiff.m_min / 3e-3
    np.testing.assert_allclose(stiff.kd, np.minimum(260.0 * stiff.m_max, kd_cap), rtol=1e-14)
    capped = 260.0 * stiff.m_max > kd_cap
    assert capped[0] and not capped[5]
    np.testing.assert_allclose(stiff.stability_number(3.0, 1e-3)[capped], 1.0, rtol=1e-12)
    np.testing.assert_allclose(stiff.kp[~capped], 130.0**2 * stiff.m_max[~capped], rtol=1e-14)
    assert np.all(stiff.monotone_margin() >= 1.0 - 1e-12)


def test_q_filter_is_zero_phase_low_pass():
    t = np.arange(2001) * 1e-3
    slow = np.sin(2 * np.pi * 2.0 * t)[:, None] * [1.0, -2.0]
    fast = np.sin(2 * np.pi * 150.0 * t)[:, None] * [1.0, 1.0]
    out = QFilter(20.0, 2)(slow + fast, 1e-3)
    inner = slice(200, -200)
    assert np.max(np.abs(out[inner] - slow[inner])) < 0.02 * 2.0
    assert np.max(np.abs(QFilter(20.0, 2)(fast, 1e-3)[inner])) < 0.05
    with pytest.raises(ControllerError, match="Nyquist"):
        QFilter(600.0)(slow, 1e-3)
    with pytest.raises(ControllerError, match="positive frequency"):
        QFilter(-1.0)


def test_gain_schedule():
    lin = GainSchedule(0.5, 2.0)
    assert [lin(j) for j in (1, 2, 3, 4)] == [1.0, 1.5, 2.0, 2.0]
    geo = GainSchedule(1.0, 5.0, "geometric")
    assert [geo(j) for j in (1, 2, 3, 4)] == [1.0, 2.0, 4.0, 5.0]
    assert GainSchedule(0.0).peak == 1.0 and lin.peak == 2.0
    with pytest.raises(ControllerError, match="count from 1"):
        lin(0)
    with pytest.raises(ControllerError, match="cap"):
        GainSchedule(0.1, 0.5)


def test_update_step_is_eq_17_between_two_trials(arm, motion):
    # trial j's law: beta(j) (Kp, Kd), no gravity compensation, and Q of trial j-1's applied torque
    ilc = IterativeLearningPD.from_inertia(arm, motion)
    applied = np.sin(np.outer(motion.t, np.arange(1, 7)))
    ctrl, ff = ilc.update(3, applied, motion.dt)
    kp, kd = ilc.gains(1, 6)
    assert isinstance(ctrl, IndependentJointPD) and not ctrl.gravity_compensation
    np.testing.assert_array_equal(ctrl.kp, 1.5 * kp)
    np.testing.assert_array_equal(ctrl.kd, 1.5 * kd)
    np.testing.assert_array_equal(ff, QFilter()(applied, motion.dt))
    _, raw = IterativeLearningPD(1.0, 0.1, q_filter=None).update(1, applied, motion.dt)
    np.testing.assert_array_equal(raw, applied)
    assert raw is not applied


def test_initial_feedforward(arm, motion):
    zero = IterativeLearningPD(1.0, 0.1).initial_feedforward(motion, arm)
    np.testing.assert_array_equal(zero, np.zeros((len(motion.t), 6)))
    nominal = IterativeLearningPD(1.0, 0.1, initial="nominal").initial_feedforward(motion, arm)
    k = 700
    np.testing.assert_allclose(
        nominal[k], inverse_dynamics(arm, motion.q[k], motion.qd[k], motion.qdd[k]), rtol=1e-14, atol=1e-12
    )
    own = np.ones((len(motion.t), 6))
    np.testing.assert_array_equal(IterativeLearningPD(1.0, 0.1).initial_feedforward(motion, arm, own), own)
    with pytest.raises(ControllerError, match=r"\(T, n\) = \(2001, 6\)"):
        IterativeLearningPD(1.0, 0.1).initial_feedforward(motion, arm, np.zeros((10, 6)))


def test_bad_laws_name_the_fix():
    with pytest.raises(ControllerError, match="initial must be one of"):
        IterativeLearningPD(1.0, 0.1, initial="ideal")
    with pytest.raises(ControllerError, match="one entry per joint"):
        IterativeLearningPD([1.0, 2.0], 0.1).gains(1, 6)
    with pytest.raises(ControllerError, match="beta"):
        IterativeLearningPD(1.0, 0.1, schedule=lambda j: -1.0).gains(1, 6)
