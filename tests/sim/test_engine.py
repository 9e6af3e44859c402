"""The compiled kernel against the Pinocchio reference engine, and the closed loop's behaviour."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.disturbances import Disturbance
from armtune.errors import SimulationError
from armtune.motion import minimum_jerk_move
from armtune.robot import jacobian, xarm6
from armtune.robot.mismatch import ModelMismatch
from armtune.sim import simulate
from armtune.sim.pinocchio_loop import series_metrics

from ..helpers import rough_disturbance

CONTROLLERS = {
    "ct_desired": lambda: ComputedTorquePD(kp=100.0, kd=20.0),
    "ct_measured": lambda: ComputedTorquePD(
        kp=[150.0, 120, 100, 90, 80, 60], kd=25.0, model_state="measured"
    ),
    "cascade": lambda: CascadePD(kp=40.0, kd=60.0),
    "cascade_measured": lambda: CascadePD(kp=30.0, kd=50.0, model_state="measured"),
    "pd_gravity": lambda: IndependentJointPD(kp=[300.0, 300, 150, 30, 30, 5], kd=[20.0, 20, 10, 1, 1, 0.2]),
    "pd_plain": lambda: IndependentJointPD(
        kp=[300.0, 300, 150, 30, 30, 5], kd=[20.0, 20, 10, 1, 1, 0.2], gravity_compensation=False
    ),
}


def _plant(arm, friction: bool):
    mismatch = ModelMismatch(
        mass_scale=[1.08, 0.95, 1.05, 0.9, 1.1, 1.2],
        payload_mass=0.3,
        payload_com=np.array([0.0, 0.0, 0.05]),
        armature=0.02,
        viscous=1.0 if friction else 0.0,
        coulomb=1.0 if friction else 0.0,
    )
    return mismatch.apply(arm)


def _compare(a, b):
    assert a.status == b.status
    np.testing.assert_array_equal(a.fail_step, b.fail_step)
    worst = 0.0
    for name, values in a.metrics.items():
        other = b.metrics[name]
        finite = np.isfinite(values)
        np.testing.assert_array_equal(finite, np.isfinite(other))
        err = np.abs(values[finite] - other[finite]) / np.maximum(1.0, np.abs(other[finite]))
        worst = max(worst, float(err.max(initial=0.0)))
    for key in ("q", "qd", "tau", "tau_disturbance"):
        x, y = getattr(a, key), getattr(b, key)
        worst = max(worst, float(np.max(np.abs(x - y) / np.maximum(1.0, np.abs(y)))))
    np.testing.assert_array_equal(a.saturation_time, b.saturation_time)
    return worst


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_kernel_agrees_with_reference_engine(arm, short_motion, rng, name):
    T = len(short_motion.t)
    dist = rough_disturbance(T, 6, rng)
    plant = _plant(arm, friction=name in ("ct_desired", "pd_gravity", "cascade"))
    # the bare wrist's friction mode is not resolved at 1 ms: the engines must agree regardless
    kwargs = dict(nominal=arm, disturbance=dist, q0=short_motion.q[0] + 0.01, step_check="off")
    k = simulate(plant, short_motion, [CONTROLLERS[name]()], **kwargs)
    r = simulate(plant, short_motion, [CONTROLLERS[name]()], engine="reference", **kwargs)
    assert k.status == ("ok",)
    assert _compare(k, r) < 1e-9


@pytest.mark.parametrize("integrator", ["rk4", "rk4_sdirk2", "semi_implicit_euler"])
def test_integrators_and_substeps_agree_with_reference(arm, short_motion, rng, integrator):
    T = len(short_motion.t)
    dist = rough_disturbance(T, 6, rng)
    plant = _plant(arm, friction=True)
    kwargs = dict(nominal=arm, disturbance=dist, integrator=integrator, substeps=3)
    k = simulate(plant, short_motion, [ComputedTorquePD(kp=100.0, kd=20.0)], **kwargs)
    r = simulate(plant, short_motion, [ComputedTorquePD(kp=100.0, kd=20.0)], engine="reference", **kwargs)
    assert _compare(k, r) < 1e-9
    assert k.integrator == integrator and k.substeps == 3


@pytest.mark.slow
def test_generated_and_generic_dynamics_agree(arm, short_motion, rng):
    dist = rough_disturbance(len(short_motion.t), 6, rng)
    plant = _plant(arm, friction=True)
    kwargs = dict(nominal=arm, disturbance=dist, step_check="off")  # the two dynamics, whatever the step
    a = simulate(plant, short_motion, [ComputedTorquePD(model_state="measured")], **kwargs)
    b = simulate(
        plant, short_motion, [ComputedTorquePD(model_state="measured")], dynamics="generic", **kwargs
    )
    assert _compare(a, b) < 1e-12


def test_disturbance_torque_is_jacobian_transpose_of_wrench(arm, short_motion, rng):
    dist = rough_disturbance(len(short_motion.t), 6, rng)
    res = simulate(arm, short_motion, [ComputedTorquePD()], disturbance=dist)
    for k in (0, 57, 123, 250):
        expected = jacobian(arm, res.q[0, k]).T @ dist.wrench[0, k]
        np.testing.assert_allclose(res.tau_disturbance[0, k], expected, atol=1e-12)
    assert np.max(np.abs(res.tau_disturbance)) > 0.5


def test_kernel_metrics_equal_metrics_of_its_series(arm, short_motion, rng):
    dist = rough_disturbance(len(short_motion.t), 6, rng)
    res = simulate(
        arm, short_motion, [CascadePD(kp=30.0, kd=40.0)], disturbance=dist, q0=short_motion.q[0] - 0.02
    )
    expected = series_metrics(res.t, res.error[0], res.tau[0, :-1], res.tau_ideal)
    for i, name in enumerate(res.metrics):
        np.testing.assert_allclose(res.metrics[name][0], expected[i], rtol=1e-12, atol=1e-300)


def test_batch_row_equals_row_alone(arm, short_motion, rng):
    T = len(short_motion.t)
    dist = rough_disturbance(T, 6, rng, batch=4)
    ctrls = [
        ComputedTorquePD(kp=kp, kd=kd) for kp, kd in ((50.0, 10.0), (100.0, 20.0), (150.0, 40.0), (80.0, 5.0))
    ]
    batch = simulate(arm, short_motion, ctrls, disturbance=dist)
    for b in (0, 2, 3):
        alone = simulate(arm, short_motion, [ctrls[b]], disturbance=dist.select(b))
        np.testing.assert_array_equal(batch.q[b], alone.q[0])
        for name in batch.metrics:
            np.testing.assert_array_equal(batch.metrics[name][b], alone.metrics[name][0])


def test_same_seed_same_numbers(arm, short_motion):
    T = len(short_motion.t)

    def run(seed):
        dist = rough_disturbance(T, 6, np.random.default_rng(seed))
        return simulate(arm, short_motion, [ComputedTorquePD()], disturbance=dist, seed=seed)

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.metric("IAE"), b.metric("IAE"))
    assert a.seed == 7
    assert not np.array_equal(a.q, c.q)


def test_unstable_gains_are_flagged_and_do_not_poison_the_batch(arm, short_motion):
    ctrls = [
        ComputedTorquePD(kp=100.0, kd=20.0),
        IndependentJointPD(kp=1e7, kd=1e4, gravity_compensation=True),
    ]
    with pytest.raises(SimulationError, match="share one control structure"):
        simulate(arm, short_motion, ctrls)
    good = IndependentJointPD(kp=[300.0, 300, 150, 30, 30, 5], kd=[20.0, 20, 10, 1, 1, 0.2])
    bad = IndependentJointPD(kp=1e5, kd=2e3)
    plant = arm.replace(effort_limit=np.full(6, 1e9))
    # the bad gains' loop is far beyond what the step resolves: the kernel's own flags are the subject
    res = simulate(plant, short_motion, [good, bad, good], q0=short_motion.q[0] + 0.01, step_check="off")
    assert res.status[0] == "ok" and res.status[2] == "ok"
    assert res.status[1] in ("diverged", "limit_violated", "error_bound", "solver_failed")
    assert 0 < res.fail_step[1] < len(short_motion.t)
    assert np.all(np.isinf(res.metric("IAE")[1]))
    np.testing.assert_array_equal(res.q[0], res.q[2])
    alone = simulate(plant, short_motion, [good], q0=short_motion.q[0] + 0.01, step_check="off")
    np.testing.assert_array_equal(res.q[0], alone.q[0])


def test_torque_saturates_at_effort_limits_and_time_is_recorded(arm, short_motion):
    ctrl = [IndependentJointPD(kp=2000.0, kd=50.0)]  # saturated: the unsaturated loop mode is not the subject
    res = simulate(arm, short_motion, ctrl, q0=short_motion.q[0] + 0.3, step_check="off")
    assert res.status == ("ok",)
    assert np.all(np.abs(res.tau[0]) <= arm.effort_limit + 1e-12)
    sat = res.saturation_time[0]
    assert sat[0] > 0.0 and sat[1] > 0.0
    counted = np.sum(np.isclose(np.abs(res.tau[0, :-1]), arm.effort_limit), axis=0) * res.dt
    np.testing.assert_allclose(sat, counted)


def test_computed_torque_error_decays_at_the_designed_poles(arm):
    """Exact model, no disturbance: e'' + Kd e' + Kp e = 0 up to the zero-order hold, O(dt)."""
    ready = arm.configurations["ready"]
    motion = minimum_jerk_move(ready, ready + [0.4, -0.3, 0.3, 0.5, -0.4, 0.6], 1.0, dt=1e-3)
    kp, kd = 200.0, 30.0  # poles -10 and -20 rad/s
    e0 = np.array([0.02, -0.01, 0.015, 0.03, -0.02, 0.01])
    t = motion.t
    expected = e0[None] * (2.0 * np.exp(-10.0 * t) - np.exp(-20.0 * t))[:, None]
    errs = []
    for dt in (1e-3, 5e-4):
        m = motion.resample(dt)
        res = simulate(arm, m, [ComputedTorquePD(kp=kp, kd=kd, model_state="measured")], q0=m.q[0] - e0)
        step = round(1e-3 / dt)
        errs.append(np.max(np.abs(res.error[0, ::step] - expected)))
    assert errs[0] < 0.01 * np.max(np.abs(e0))
    assert 1.8 < errs[0] / errs[1] < 2.2  # first order in the control period: the hold, nothing else


def test_integrators_converge_at_their_orders(arm, short_motion):
    """Plant-step refinement at a fixed control period: RK4 error ~ h^4, semi-implicit Euler ~ h."""
    ctrl = [ComputedTorquePD(kp=100.0, kd=20.0)]
    q0 = short_motion.q[0] + 0.05
    fine = simulate(arm, short_motion, ctrl, q0=q0, substeps=64).q[0, -1]
    for integrator, expected_ratio in (("rk4", 16.0), ("rk4_sdirk2", 16.0), ("semi_implicit_euler", 2.0)):
        errs = [
            np.max(
                np.abs(
                    simulate(arm, short_motion, ctrl, q0=q0, integrator=integrator, substeps=s).q[0, -1]
                    - fine
                )
            )
            for s in (1, 2, 4)
        ]
        ratios = [errs[0] / errs[1], errs[1] / errs[2]]
        for r in ratios:
            assert 0.75 * expected_ratio < r < 1.3 * expected_ratio, (integrator, errs)


def test_stiff_wrist_friction_stays_stable_and_accurate_at_1ms(arm, short_motion):
    """URDF friction (1.0 N m s/rad, 1.0 N m) on a wrist with M66 ~ 1.4e-4 kg m^2: b/M66 ~ 7000 1/s."""
    plant = xarm6(friction=True)
    from armtune.robot import mass_matrix

    stiffness = plant.viscous[5] / mass_matrix(plant, short_motion.q[0])[5, 5]
    h = 1e-3
    # explicit RK4 on the wrist's viscous friction alone diverges at the 1 ms control period
    z = h * stiffness
    assert abs(1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24) > 1.0
    ctrl = [ComputedTorquePD(kp=100.0, kd=20.0)]
    off = {"nominal": arm, "step_check": "off"}  # what the implicit friction does where the check refuses
    fine = simulate(plant, short_motion, ctrl, substeps=128, **off)
    runs = {s: simulate(plant, short_motion, ctrl, substeps=s, **off) for s in (1, 2, 4)}
    coarse = runs[1]
    assert coarse.status == ("ok",)
    assert np.max(np.abs(coarse.qd[0])) < 5.0
    # the wrist sticks (friction beats M66 Kp), so the 0.3 s motion leaves it ~0.5 rad behind; the
    # 1 ms step reproduces that to about 1 % of the error and converges under refinement
    assert np.max(np.abs(fine.error[0, -1, 3])) > 0.4
    assert np.max(np.abs(coarse.q[0] - fine.q[0])) < 1e-2
    np.testing.assert_allclose(coarse.metric("IAE", total=False), fine.metric("IAE", total=False), rtol=0.03)
    errs = [np.max(np.abs(runs[s].q[0] - fine.q[0])) for s in (1, 2, 4)]
    assert errs[0] / errs[1] > 1.7 and errs[1] / errs[2] > 1.7
    # the second-order friction half-steps buy nothing under stick-slip: same error at 1 ms
    sdirk = simulate(plant, short_motion, ctrl, integrator="rk4_sdirk2", **off)
    np.testing.assert_allclose(np.max(np.abs(sdirk.q[0] - fine.q[0])), errs[0], rtol=0.2)


def test_flange_metrics_from_series(arm, short_motion):
    from armtune.robot import fk

    res = simulate(arm, short_motion, [ComputedTorquePD()], q0=short_motion.q[0] + 0.02)
    tm = res.tracking(robot=arm)
    d = [
        np.linalg.norm(fk(arm, res.q[0, k])[:3, 3] - fk(arm, short_motion.q[k])[:3, 3])
        for k in range(0, 301, 30)
    ]
    assert tm.flange_max[0] >= max(d) - 1e-12
    np.testing.assert_allclose(tm.IAE[0], res.metric("IAE", total=False)[0], rtol=1e-12)


def test_bad_requests_give_clear_errors(arm, short_motion):
    ctrl = ComputedTorquePD()
    with pytest.raises(SimulationError, match=r"^integrator = \"euler\": must be one of 'rk4', "):
        simulate(arm, short_motion, ctrl, integrator="euler")
    with pytest.raises(SimulationError, match=r"^substeps = 0: must be an integer >= 1$"):
        simulate(arm, short_motion, ctrl, substeps=0)
    with pytest.raises(SimulationError, match=r"^unknown simulation option 'substep'; allowed: integrator, "):
        simulate(arm, short_motion, ctrl, substep=2)
    with pytest.raises(SimulationError, match="q0"):
        simulate(arm, short_motion, ctrl, q0=np.zeros(5))
    with pytest.raises(SimulationError, match="engine"):
        simulate(arm, short_motion, ctrl, engine="fast")
    wrong = Disturbance.none(len(short_motion.t) + 1, 6)
    with pytest.raises(ValueError, match="samples"):
        simulate(arm, short_motion, ctrl, disturbance=wrong)
    from armtune.robot import xarm6_from_urdf

    with pytest.raises(SimulationError, match="kinematics"):
        simulate(xarm6_from_urdf(), short_motion, ctrl, nominal=arm)


def test_result_frames_and_metrics(arm, short_motion):
    res = simulate(arm, short_motion, [ComputedTorquePD(), ComputedTorquePD(kp=50.0, kd=14.0)])
    frame = res.to_frame(1)
    assert len(frame) == len(short_motion.t)
    np.testing.assert_array_equal(frame["q3"].to_numpy(), res.q[1, :, 2])
    table = res.metrics_frame()
    np.testing.assert_allclose(table["IAE"].to_numpy(), res.metric("IAE"))
    np.testing.assert_allclose(res.metric("max_abs_error"), np.abs(res.error).max(axis=(1, 2)))
    np.testing.assert_allclose(res.rms_error(), np.sqrt(np.mean(res.error**2, axis=1)))
    np.testing.assert_allclose(res.tau_ideal[10], arm_ideal(arm, short_motion, 10), atol=1e-10)


def arm_ideal(arm, motion, k):
    from armtune.robot import inverse_dynamics

    return inverse_dynamics(arm, motion.q[k], motion.qd[k], motion.qdd[k])


def test_friction_half_steps_orders_with_smooth_friction(arm, short_motion):
    """Viscous friction only (smooth): backward-Euler halves are first order, SDIRK2 halves second."""
    plant = xarm6(armature=0.02).replace(viscous=np.full(6, 2.0))
    nominal = xarm6(armature=0.02)
    ctrl = [ComputedTorquePD(kp=100.0, kd=20.0)]
    q0 = short_motion.q[0] + 0.05
    fine = simulate(plant, short_motion, ctrl, nominal=nominal, q0=q0, substeps=64, integrator="rk4_sdirk2")
    fine = fine.q[0]
    for integrator, expected in (("rk4", 2.0), ("rk4_sdirk2", 4.0)):
        errs = [
            np.max(
                np.abs(
                    simulate(
                        plant, short_motion, ctrl, nominal=nominal, q0=q0, substeps=s, integrator=integrator
                    ).q[0]
                    - fine
                )
            )
            for s in (1, 2, 4)
        ]
        for r in (errs[0] / errs[1], errs[1] / errs[2]):
            assert 0.75 * expected < r < 1.3 * expected, (integrator, errs)
