"""The linearised loop against closed forms and a step-by-step simulation of the sensing model."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from armtune.analysis.stability import (
    CASES,
    JointLoop,
    LoopParameters,
    analyse,
    analyse_loop,
    closed_loop_poles,
    feedback_gain,
    linearise,
    open_loop,
    stability_region,
)
from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ControllerError, SimulationError
from armtune.motion import via_point_spline
from armtune.robot import from_dh


def _zoh(m: float, b: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of ``m q'' + b q' = u`` by hand."""
    if b == 0.0:
        return np.array([[1.0, dt], [0.0, 1.0]]), np.array([dt**2 / (2 * m), dt / m])
    beta = b / m
    e = math.exp(-beta * dt)
    Ad = np.array([[1.0, -math.expm1(-beta * dt) / beta], [0.0, e]])
    # (dt - (1 - e) / beta) / b as its series, free of cancellation
    b0 = sum((-beta) ** k * dt ** (k + 2) / math.factorial(k + 2) for k in range(12)) / m
    Bd = np.array([b0, -math.expm1(-beta * dt) / b])
    return Ad, Bd


@pytest.mark.parametrize("b", [0.0, 3.0])
def test_plant_is_the_exact_zoh_discretisation(b):
    m, dt = 2.5, 1e-3
    G = open_loop(JointLoop(m, b), LoopParameters(dt=dt))
    Ad, Bd = _zoh(m, b, dt)
    np.testing.assert_allclose(np.asarray(G.A), Ad, rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.asarray(G.B)[:, 0], Bd, rtol=1e-11, atol=0)
    np.testing.assert_array_equal(np.asarray(G.C), np.eye(2))
    np.testing.assert_array_equal(np.asarray(G.D), np.zeros((2, 1)))


@pytest.mark.parametrize(("kp", "kd", "dt"), [(100.0, 20.0, 1e-3), (4e4, 300.0, 1e-3), (900.0, 5.0, 1e-2)])
def test_ideal_computed_torque_poles_are_the_hand_derived_roots(kp, kd, dt):
    # M0 = M: e'' + Kd e' + Kp e = 0 under ZOH with state feedback at the samples,
    # p(z) = z^2 - (2 - Kd dt - Kp dt^2 / 2) z + (1 - Kd dt + Kp dt^2 / 2).
    m = 1.7
    poles = closed_loop_poles(kp, kd, JointLoop(m, 0.0, m), LoopParameters(dt=dt))
    roots = np.roots([1.0, -(2 - kd * dt - kp * dt**2 / 2), 1 - kd * dt + kp * dt**2 / 2])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(roots), rtol=0, atol=1e-10)


def test_sampled_poles_approach_exp_lambda_dt_at_first_order():
    # The held torque is no continuous feedback: log(z) / dt -> lambda with an O(dt) error.
    kp, kd = 400.0, 30.0
    lam = np.sort_complex(np.roots([1.0, kd, kp]))
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        z = closed_loop_poles(kp, kd, JointLoop(1.0, 0.0, 1.0), LoopParameters(dt=dt))
        errors.append(np.max(np.abs(np.sort_complex(np.log(z) / dt) - lam)))
    assert errors[0] < 0.5
    np.testing.assert_allclose(errors[0] / errors[1], 2.0, rtol=0.02)
    np.testing.assert_allclose(errors[1] / errors[2], 2.0, rtol=0.02)


def _closed_form_lin():
    """A frictionless arm at rest, so each joint is a pure double integrator."""
    robot = _planar(viscous=(0.0, 0.0))
    ref = via_point_spline(np.array([0.0, 1.0]), np.zeros((2, 2)), dt=1e-3)
    return robot, ref


@pytest.mark.parametrize("law", ["computed_torque", "independent", "cascade"])
def test_jury_boundary_of_the_delay_free_loop(law):
    # Jury on p(z) above: stable iff Kp > 0 and Kp dt / 2 < Kd < 2 / dt. Independent-joint PD sees
    # Kp / m, Kd / m (the lightest joint binds); the cascade's K = Kd (Kp, 1) gives Kp < 2 / dt, Kd < 2 / dt.
    dt = 1e-2
    robot, ref = _closed_form_lin()
    ctrl = {
        "computed_torque": ComputedTorquePD(),
        "independent": IndependentJointPD(),
        "cascade": CascadePD(),
    }[law]
    lin = linearise(robot, ref, ctrl)
    m = lin.inertia.min() if law == "independent" else 1.0
    kp = np.linspace(0.0, 3.2e4, 41) * m if law != "cascade" else np.linspace(0.0, 260.0, 41) + 0.1
    kd = (np.linspace(0.0, 260.0, 53) + 0.3) * m  # no grid point on an edge
    region = stability_region(lin, LoopParameters(dt=dt), kp, kd)
    KP, KD = np.meshgrid(kp / m, kd / m, indexing="ij")
    if law == "cascade":
        expected = (KP < 2 / dt) & (KD < 2 / dt) & (KD > 0)
    else:
        expected = (KP > 0) & (KD > KP * dt / 2) & (KD < 2 / dt)
    assert 0.1 < expected.mean() < 0.9
    np.testing.assert_array_equal(region.stable, expected)
    pts = region.boundary(tol=1e-9) / m
    assert len(pts) > 40
    # each refined point lies on one of the closed-form edges
    if law == "cascade":
        edges = [pts[:, 1] / kd[1], np.abs(pts[:, 0] - 2 / dt) / kp[1], np.abs(pts[:, 1] - 2 / dt) / kd[1]]
    else:
        edges = [
            pts[:, 0] / kp[1],
            np.abs(pts[:, 1] - 2 / dt) / kd[1],
            np.abs(pts[:, 1] - pts[:, 0] * dt / 2) / kd[1],
        ]
    assert np.max(np.min(np.stack(edges), axis=0)) < 1e-5
    if law == "computed_torque":
        assert region.contains(1e4, 100.0) and not region.contains(1e4, 201.0)
        # the stable Kd range at each Kp > 0 is (Kp dt / 2, 2 / dt); the Kp range at each Kd, (0, 2 Kd / dt)
        lim = region.limits("kd", tol=1e-10)
        assert np.isnan(lim[0]).all()
        np.testing.assert_allclose(lim[1:, 1], 2 / dt, rtol=1e-9)
        low = np.maximum(kp[1:] * dt / 2, kd[0])
        np.testing.assert_allclose(lim[1:, 0], low, rtol=1e-8)  # rho < 1 - 1e-10 moves it by 2e-10 / dt
        lim_p = region.limits("kp", tol=1e-10)
        inside = (kd < 2 / dt) & (kp[1] < 2 * kd / dt) & (2 * kd / dt < kp[-1])
        assert inside.sum() > 20
        np.testing.assert_allclose(lim_p[inside, 1], 2 * kd[inside] / dt, rtol=1e-8)
        # the slow pole 1 - Kp dt / Kd passes 1 - 1e-10 at Kp = 1e-10 Kd / dt
        assert np.all((lim_p[inside, 0] > 0) & (lim_p[inside, 0] < 2e-10 * kd[inside] / dt))
        assert np.isnan(lim_p[kd > 2 / dt]).all()
        wide = stability_region(lin, LoopParameters(dt=dt), [100.0, 200.0], [10.0, 20.0])
        np.testing.assert_array_equal(wide.limits("kd")[:, 1], np.inf)
        with pytest.raises(ControllerError, match="limits axis"):
            region.limits("ki")


def _continuous_gain_margin(kp: float, kd: float, T: float) -> tuple[float, float]:
    """GM and phase crossover of ``(Kp + Kd s) e^{-sT} / s^2``: atan(Kd w / Kp) = w T."""
    w = brentq(lambda w: math.atan(kd * w / kp) - w * T, 1.0, 1e4)
    return w**2 / math.hypot(kp, kd * w), w


def test_margins_tend_to_the_continuous_double_integrator_with_delay():
    # L(s) = (Kp + Kd s) e^{-sT} / s^2: wc^2 = (Kd^2 + sqrt(Kd^4 + 4 Kp^2)) / 2,
    # PM = atan(Kd wc / Kp) - wc T. The ZOH adds dt / 2 of delay, so the sampled loop's margins are
    # the continuous ones at T + dt / 2 up to O(dt^2); without that correction, up to O(dt).
    kp, kd, T = 400.0, 30.0, 4e-3
    wc = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * kp**2)) / 2)
    pm_err, pm_raw, gm_err = [], [], []
    for dt in (1e-3, 5e-4, 2.5e-4):
        a = analyse_loop(kp, kd, JointLoop(1.0), LoopParameters(dt=dt, delay=round(T / dt)))
        assert a.stable
        assert a.gain_crossover == pytest.approx(wc, rel=1e-4)
        pm_raw.append(a.phase_margin - math.degrees(math.atan(kd * wc / kp) - wc * T))
        pm_err.append(a.phase_margin - math.degrees(math.atan(kd * wc / kp) - wc * (T + dt / 2)))
        gm, w180 = _continuous_gain_margin(kp, kd, T + dt / 2)
        assert a.phase_crossover == pytest.approx(w180, rel=1e-3)
        gm_err.append(a.gain_margin / gm - 1.0)
    assert abs(pm_err[0]) < 5e-3 and abs(gm_err[0]) < 5e-3
    for e in (pm_err, gm_err):
        assert 3.2 < e[0] / e[1] < 4.3 and 3.2 < e[1] / e[2] < 4.3
    np.testing.assert_allclose(np.array(pm_raw[:2]) / pm_raw[1:], 2.0, rtol=0.01)


@pytest.mark.parametrize("law", ["parallel", "cascade"])
def test_gain_margin_puts_the_poles_on_the_unit_circle(law):
    loop = LoopParameters(
        dt=1e-3, delay=2, actuator_tau=3e-3, velocity="difference", velocity_cutoff=40.0, velocity_order=2
    )
    joint = JointLoop(0.8, 0.5, 1.1)
    kp, kd = (150.0, 40.0) if law == "parallel" else (20.0, 60.0)
    a = analyse_loop(kp, kd, joint, loop, law)
    assert a.stable and 1.0 < a.gain_margin < 100.0 and 0.0 < a.phase_margin < 90.0
    # scaling the whole loop gain by GM: cascade's K = Kd (Kp, 1) scales with Kd alone
    kp2, kd2 = (kp * a.gain_margin, kd * a.gain_margin) if law == "parallel" else (kp, kd * a.gain_margin)
    rho = np.max(np.abs(closed_loop_poles(kp2, kd2, joint, loop, law)))
    assert rho == pytest.approx(1.0, abs=1e-8)
    assert a.stability_margin <= 1.0


def _simulate_spec(kp, kd, joint, loop, law, steps):
    """The sensing model of armtune.sim.sensing step by step; a unit torque impulse on the command at k=0."""
    Ad, Bd = _zoh(joint.inertia, joint.viscous, loop.dt)
    K = feedback_gain(kp, kd, joint.scale, law)
    x = np.zeros(2)
    q_prev = 0.0
    v1 = v2 = 0.0
    a = 1 - math.exp(-2 * math.pi * loop.velocity_cutoff * loop.dt) if loop.filtered else 1.0
    b = 1 - math.exp(-loop.dt / loop.actuator_tau) if loop.actuator_tau > 0 else 1.0
    queue = [0.0] * loop.delay
    lag = 0.0
    out = np.empty((steps, 2))
    for k in range(steps):
        q_m = x[0]
        if loop.velocity == "difference":
            v_raw = (q_m - q_prev) / loop.dt
            q_prev = q_m
            v1 += a * (v_raw - v1)
            v2 += a * (v1 - v2)
            v = v2 if (loop.filtered and loop.velocity_order == 2) else v1
        else:
            v = x[1]
        out[k] = q_m, v
        u = -(K[0] * q_m + K[1] * v) + (1.0 if k == 0 else 0.0)
        queue.append(u)
        applied = queue.pop(0)
        lag += b * (applied - lag)
        x = Ad @ x + Bd * lag
    return out


LOOPS = [
    LoopParameters(dt=1e-3),
    LoopParameters(dt=1e-3, delay=3),
    LoopParameters(dt=1e-3, actuator_tau=4e-3, velocity="difference"),
    LoopParameters(dt=1e-3, delay=1, actuator_tau=2e-3, velocity="difference", velocity_cutoff=60.0),
    LoopParameters(
        dt=5e-4, delay=2, actuator_tau=1e-3, velocity="difference", velocity_cutoff=80.0, velocity_order=2
    ),
]


@pytest.mark.parametrize("loop", LOOPS, ids=lambda p: p.describe())
def test_state_space_equals_the_step_by_step_loop(loop):
    joint = JointLoop(0.6, 0.2, 0.9)
    kp, kd = 300.0, 25.0
    G = open_loop(joint, loop)
    A, B, C = (np.asarray(M, float) for M in (G.A, G.B, G.C))
    Acl = A - B @ feedback_gain(kp, kd, joint.scale).reshape(1, 2) @ C
    steps = 400
    x = B[:, 0].copy()
    markov = np.empty((steps, 2))
    markov[0] = 0.0
    for k in range(1, steps):
        markov[k] = C @ x
        x = Acl @ x
    ref = _simulate_spec(kp, kd, joint, loop, "parallel", steps)
    np.testing.assert_allclose(markov, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))


def test_impulse_response_decays_iff_stable():
    loop = LoopParameters(dt=1e-3, delay=2, actuator_tau=3e-3, velocity="difference", velocity_cutoff=50.0)
    robot, ref = _closed_form_lin()
    lin = linearise(robot, ref, ComputedTorquePD(kp=1.0, kd=1.0))
    region = stability_region(lin, loop, np.linspace(0, 4000, 9), np.linspace(0, 200, 9))
    assert region.stable.any() and not region.stable.all()
    checked = 0
    for i, k in [(1, 1), (2, 4), (4, 6), (8, 8), (8, 2), (0, 4), (6, 8)]:
        kp, kd = region.kp[i], region.kd[k]
        for j in range(lin.n):
            for c in range(len(CASES)):
                y = _simulate_spec(kp, kd, lin.joint(j, c), loop, "parallel", 6000)[:, 0]
                peak, tail = np.max(np.abs(y)), np.max(np.abs(y[-500:]))
                stable = region.radius[j, c, i, k] < 1 - 1e-10
                if kp == 0:
                    assert not stable
                    continue
                assert (tail < 1e-3 * peak) == stable, (kp, kd, j, c, region.radius[j, c, i, k])
                checked += 1
    assert checked >= 30


def _planar(viscous=(0.4, 0.1), armature=(0.02, 0.01)):
    l1, c1, c2 = 0.4, 0.2, 0.15
    inertias = np.array([np.diag([0.03, 0.03, 0.05]), np.diag([0.02, 0.02, 0.03])])
    return from_dh(
        np.array([[0.0, 0.0, 0.0, 0.0], [l1, 0.0, 0.0, 0.0]]),
        [3.0, 2.0],
        [[c1, 0.0, 0.0], [c2, 0.0, 0.0]],
        inertias,
        viscous=viscous,
        armature=armature,
        gravity=(0.0, 0.0, -9.81),
    )


def test_linearise_planar_arm_inertia_along_the_path():
    robot = _planar()
    ref = via_point_spline(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 0.0], [0.5, 2.0], [1.0, 0.3]]), dt=1e-3)
    lin = linearise(robot, ref, ComputedTorquePD(kp=100.0, kd=20.0))
    q2 = ref.q[:, 1]
    m11 = 0.05 + 3.0 * 0.2**2 + 0.03 + 2.0 * (0.4**2 + 0.15**2 + 2 * 0.4 * 0.15 * np.cos(q2)) + 0.02
    m22 = 0.03 + 2.0 * 0.15**2 + 0.01
    np.testing.assert_allclose(
        lin.inertia[0], [m11.min(), np.sort(m11)[len(m11) // 2], m11.max()], rtol=1e-12
    )
    np.testing.assert_allclose(lin.inertia[1], m22, rtol=1e-12)
    np.testing.assert_allclose(m11[lin.samples[0]], lin.inertia[0], rtol=1e-12)
    np.testing.assert_array_equal(lin.viscous, [0.4, 0.1])
    np.testing.assert_array_equal(lin.nominal_inertia, lin.inertia)
    assert lin.law == "parallel" and lin.normalised
    jl = lin.joint(0, "max")
    assert jl.viscous == 0.4 and jl.inertia == jl.scale == pytest.approx(m11.max(), rel=1e-12)
    # a nominal model with half the armature: the PD scales by its own M0_jj at the same samples
    nominal = robot.replace(armature=np.array([0.01, 0.005]))
    lin0 = linearise(robot, ref, CascadePD(kp=10.0, kd=50.0), nominal=nominal)
    np.testing.assert_allclose(lin0.nominal_inertia, lin.inertia - [[0.01], [0.005]], rtol=1e-12)
    assert lin0.law == "cascade"
    ij = linearise(robot, ref, IndependentJointPD(kp=50.0, kd=2.0))
    assert not ij.normalised and ij.joint(1, 0).scale == 1.0
    # a fuzzy-PD is analysed at its base law and gains (the scheduler's factor on track)
    fz = linearise(robot, ref, FuzzyPD(base=CascadePD(kp=12.0, kd=70.0)))
    assert fz.law == "cascade" and fz.normalised
    np.testing.assert_array_equal(fz.kp, [12.0, 12.0])
    np.testing.assert_array_equal(fz.kd, [70.0, 70.0])
    frame = lin.to_frame()
    assert list(frame["case"][:3]) == list(CASES) and len(frame) == 6


def test_linearise_remembers_the_path_by_content_not_identity():
    """The inertia along the path is remembered per (model, motion): a repeat is the same array, a
    model that differs in one mass or the motion in one sample gets its own, equal to a fresh one."""
    from armtune.analysis import stability

    robot = _planar()
    ref = via_point_spline(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 0.0], [0.5, 2.0], [1.0, 0.3]]), dt=1e-3)
    law = ComputedTorquePD(kp=100.0, kd=20.0)
    first = linearise(robot, ref, law)
    again = linearise(robot, ref, law)
    np.testing.assert_array_equal(first.inertia, again.inertia)
    heavier = robot.replace(masses=np.array([3.0, 2.5]))
    lin = linearise(heavier, ref, law)
    m22 = 0.03 + 2.5 * 0.15**2 + 0.01
    np.testing.assert_allclose(lin.inertia[1], m22, rtol=1e-12)
    stability._DIAGONALS.clear()
    np.testing.assert_array_equal(linearise(heavier, ref, law).inertia, lin.inertia)
    shifted = via_point_spline(
        np.array([0.0, 1.0, 2.0]), np.array([[0.0, 0.0], [0.5, 1.0], [1.0, 0.3]]), dt=1e-3
    )
    assert not np.array_equal(linearise(robot, shifted, law).inertia[0], first.inertia[0])


def test_report_and_region_on_the_planar_arm():
    robot = _planar()
    ref = via_point_spline(np.array([0.0, 1.0]), np.array([[0.0, 0.0], [1.0, 2.0]]), dt=1e-3)
    loop = LoopParameters(dt=1e-3, delay=2, actuator_tau=2e-3, velocity="difference", velocity_cutoff=50.0)
    ctrl = IndependentJointPD(kp=np.array([40.0, 30.0]), kd=np.array([4.0, 1.0]))
    report = analyse(linearise(robot, ref, ctrl), loop)
    assert report.stable
    for j in range(2):
        for c in range(3):
            a = analyse_loop(ctrl.kp[j], ctrl.kd[j], report.linearisation.joint(j, c), loop)
            assert report.phase_margin[j, c] == a.phase_margin
    # heavier inertia, same PD: lower crossover; wc^2 = (b^2 + sqrt(b^4 + 4 a^2)) / 2 at low gains
    wgc = report.to_frame()["gain_crossover_rad_s"].to_numpy().reshape(2, 3)
    m = report.linearisation.inertia
    a_, b_ = ctrl.kp[:, None] / m, ctrl.kd[:, None] / m
    np.testing.assert_allclose(wgc, np.sqrt((b_**2 + np.sqrt(b_**4 + 4 * a_**2)) / 2), rtol=0.02)
    assert wgc[0, 2] < wgc[0, 1] < wgc[0, 0]
    frame = report.to_frame()
    assert len(frame) == 6 and frame["stable"].all() and (frame["gain_margin"] > 1).all()
    # the region per joint: joint 2 (lighter) loses stability first as Kd grows
    region = stability_region(report.linearisation, loop, np.linspace(0.0, 200.0, 11), np.linspace(0, 30, 16))
    assert region.stable_per_joint.shape == (2, 11, 16)
    np.testing.assert_array_equal(region.stable, region.stable_per_joint.all(axis=0))
    assert (region.stable_per_joint[0] >= region.stable_per_joint[1]).all()
    assert region.stable_per_joint[0].sum() > region.stable_per_joint[1].sum()
    for i, k in [(2, 3), (5, 8), (10, 15), (1, 0)]:
        assert region.contains(region.kp[i], region.kd[k]) == bool(region.stable[i, k])
    assert len(region.to_frame()) == 11 * 16


def test_loop_parameters_from_any_sensing_object():
    sensing = SimpleNamespace(
        velocity="difference",
        velocity_cutoff=80.0,
        velocity_order=2,
        delay=1,
        actuator_tau=2e-3,
        torque_rate_limit=math.inf,
    )
    loop = LoopParameters.from_sensing(sensing, dt=5e-4)
    assert loop == LoopParameters(5e-4, 1, 2e-3, "difference", 80.0, 2)
    assert LoopParameters.from_sensing(SimpleNamespace(), 1e-3) == LoopParameters(velocity="noisy")
    assert LoopParameters.from_sensing(loop, 1e-3).dt == 1e-3
    # "noisy" is the true velocity in the linear loop
    j = JointLoop(1.0)
    np.testing.assert_array_equal(
        closed_loop_poles(10.0, 5.0, j, LoopParameters(velocity="noisy")),
        closed_loop_poles(10.0, 5.0, j, LoopParameters(velocity="ideal")),
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dt", 0.0),
        ("delay", -1),
        ("delay", 1.5),
        ("actuator_tau", -1e-3),
        ("velocity", "kalman"),
        ("velocity_cutoff", -5.0),
        ("velocity_order", 3),
    ],
)
def test_bad_loop_parameters_name_the_field(field, value):
    with pytest.raises(SimulationError, match=field):
        LoopParameters(**{field: value})


def test_bad_inputs_raise_specific_errors():
    with pytest.raises(ControllerError, match="inertia"):
        JointLoop(0.0)
    with pytest.raises(ControllerError, match="law"):
        feedback_gain(1.0, 1.0, law="pid")
    robot, ref = _closed_form_lin()
    lin = linearise(robot, ref, ComputedTorquePD())
    with pytest.raises(ControllerError, match="kp axis"):
        stability_region(lin, LoopParameters(), [3.0, 1.0], [0.0, 1.0])
    with pytest.raises(ControllerError, match="one RobotModel"):
        linearise((robot, robot), ref, ComputedTorquePD())


def test_margins_figure_is_written_with_bars_per_joint_and_case(tmp_path):
    robot = _planar()
    ref = via_point_spline(np.array([0.0, 1.0]), np.array([[0.0, 0.0], [1.0, 2.0]]), dt=1e-3)
    loop = LoopParameters(dt=1e-3, delay=3, velocity="difference", velocity_cutoff=30.0)
    report = analyse(linearise(robot, ref, IndependentJointPD(kp=60.0, kd=np.array([170.0, 30.0]))), loop)
    # behind this filter and delay, Kd is too much for joint 2 (m = 0.085) and for joint 1 at its
    # lightest (0.485, limit ~151 N m s/rad), not at its median (0.715) or heaviest (0.825)
    np.testing.assert_array_equal(report.spectral_radius < 1, [[False, True, True], [False] * 3])
    from armtune.plotting.stability import margins_figure

    fig = margins_figure(report)
    top, bottom = fig.axes
    assert top.get_ylabel() == "phase margin [deg]" and bottom.get_ylabel() == "gain margin [dB]"
    assert [t.get_text() for t in bottom.get_xticklabels()] == list(robot.joint_names)
    assert len(top.patches) == len(bottom.patches) == 6
    hatched = [p.get_hatch() == "xx" for p in top.patches]
    unstable = [not a.stable for c in range(3) for a in (report.analyses[0][c], report.analyses[1][c])]
    assert hatched == unstable and any(hatched)
    heights = np.array([p.get_height() for p in top.patches]).reshape(3, 2).T
    np.testing.assert_allclose(heights, report.phase_margin)
    path = report.plot(tmp_path / "margins.png")
    assert path.stat().st_size > 10_000


@pytest.mark.parametrize(
    "sensing",
    [
        dict(velocity="difference", velocity_cutoff=40.0, velocity_order=2, delay=2, actuator_tau=3e-3),
        dict(velocity="noisy", delay=1, actuator_tau=5e-3),
    ],
    ids=["diff-lp2-delay2-lag3ms", "ideal-delay1-lag5ms"],
)
def test_the_simulator_with_sensing_crosses_the_predicted_kd_limit(sensing):
    # the compiled kernel with the realistic loop (xArm6 held at rest from a 0.01 rad offset, no
    # torque limits, no Coulomb friction): the error shrinks 10 % below the predicted Kd limit and
    # grows 10 % above (radius ~1.004: e^8 over the 2 s)
    from armtune.robot import xarm6
    from armtune.sim import simulate
    from armtune.sim.sensing import Sensing

    arm = xarm6(armature=0.05).replace(effort_limit=np.full(6, np.inf))
    plant = arm.replace(viscous=np.full(6, 0.1))
    ready = arm.configurations["ready"]
    rest = via_point_spline(np.array([0.0, 2.0]), np.stack([ready, ready]), dt=1e-3)
    sens = Sensing(**sensing)
    lin = linearise(plant, rest, ComputedTorquePD(), nominal=arm)
    region = stability_region(lin, LoopParameters.from_sensing(sens, rest.dt), [150.0, 151.0], [1.0, 4000.0])
    kd_c = region.limits("kd", tol=1e-9)[0, 1]
    assert 50.0 < kd_c < 2000.0
    ctrls = [ComputedTorquePD(kp=150.0, kd=f * kd_c) for f in (0.9, 1.1)]
    # either side of the stability limit, the loop mode is beyond what the step resolves: no step check
    res = simulate(
        plant, rest, ctrls, nominal=arm, sensing=sens, q0=ready + 0.01, record=True, step_check="off"
    )
    late = np.abs(res.error[:, -100:]).max(axis=(1, 2))
    assert res.status[0] == "ok" and late[0] < 0.01  # (the slow mode -Kp / Kd decays slowly)
    assert res.status[1] != "ok" or late[1] > 5 * 0.01
