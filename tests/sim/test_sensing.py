"""The realistic loop (armtune.sim.sensing): off values, kernel against reference, closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from armtune.control import ComputedTorquePD, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.disturbances import Disturbance
from armtune.errors import SimulationError
from armtune.motion import via_point_spline
from armtune.robot import pinocchio as pin_ref
from armtune.robot.mismatch import ModelMismatch
from armtune.sim import Sensing, simulate

from ..helpers import rough_disturbance

DT = 1e-3


def _worst(a, b) -> float:
    """Largest relative difference of two results' metrics and series (1 as the floor of the scale)."""
    assert a.status == b.status
    worst = 0.0
    for name, values in a.metrics.items():
        worst = max(worst, float(np.max(np.abs(values - b.metrics[name]) / np.maximum(1.0, np.abs(values)))))
    for key in ("q", "qd", "tau"):
        x, y = getattr(a, key), getattr(b, key)
        worst = max(worst, float(np.max(np.abs(x - y) / np.maximum(1.0, np.abs(y)))))
    np.testing.assert_array_equal(a.saturation_time, b.saturation_time)
    return worst


# -- off values ------------------------------------------------------------------------------

# main (e3330cd) before the realistic loop existed: a measured-model fuzzy-PD on a plant with
# friction and mass mismatch, bumps, encoder noise and quantisation (float.hex, joints 1-6)
MAIN_IAE = (
    "0x1.9b1d367f4d166p-8 0x1.008dc83549658p-8 0x1.7cd6725ac1d15p-8 "
    "0x1.3d400eb219e7fp-4 0x1.e60d542b2ee8dp-6 0x1.f14415f70bbeap-5"
)
MAIN_EFFORT_SQ = (
    "0x1.f52739c9ec48dp+1 0x1.3e3fb12bc256bp+4 0x1.fc66cfa95e8aep+5 "
    "0x1.31ee6289a9b8fp-7 0x1.f9962334f264dp-2 0x1.592df31369155p-14"
)
MAIN_Q_END = (
    "0x1.14c7c82749012p-2 -0x1.ddbdb13f38f16p-2 -0x1.4d48605555a54p-1 "
    "0x1.6f58f6bc89498p-6 0x1.1b73e2995de2cp+0 0x1.847006e844b60p-7"
)


def _hex(text: str) -> np.ndarray:
    return np.array([float.fromhex(x) for x in text.split()])


def _main_case(arm, short_motion, sensing):
    plant = ModelMismatch(mass_scale=1.1, viscous=1.0, coulomb=0.5).apply(arm)
    dist = rough_disturbance(len(short_motion.t), 6, np.random.default_rng(3))
    c = FuzzyPD(
        ComputedTorquePD(kp=100.0, kd=20.0, model_state="measured"), e_max=0.01, de_max=0.1, alpha=0.5
    )
    return simulate(
        plant, short_motion, [c], nominal=arm, disturbance=dist, q0=short_motion.q[0] + 0.01, sensing=sensing
    )


def test_off_values_reproduce_the_loop_without_sensing(arm, short_motion):
    base = _main_case(arm, short_motion, None)
    # main's numbers before the realistic loop, to 1e-11: the warm-started friction solve since
    # then finds the same roots to its tolerance (about 1e-12), not bit for bit
    np.testing.assert_allclose(base.metrics["IAE"][0], _hex(MAIN_IAE), rtol=1e-11, atol=0)
    np.testing.assert_allclose(base.metrics["effort_sq"][0], _hex(MAIN_EFFORT_SQ), rtol=1e-11, atol=0)
    np.testing.assert_allclose(base.q[0, -1], _hex(MAIN_Q_END), rtol=1e-11, atol=0)
    offs = (
        Sensing(),
        Sensing(velocity="noisy", velocity_cutoff=40.0, velocity_order=2),
        Sensing(delay=0, actuator_tau=0.0, torque_rate_limit=math.inf),
    )
    for off in offs:
        assert off.is_off
        other = _main_case(arm, short_motion, off)
        for key in ("q", "qd", "tau", "gains", "saturation_time"):
            assert np.array_equal(getattr(base, key), getattr(other, key)), key
        for name in base.metrics:
            assert np.array_equal(base.metrics[name], other.metrics[name]), name
        assert other.sensing == off
    assert base.sensing == Sensing()


# -- kernel against reference ----------------------------------------------------------------

OPTIONS = {
    "difference_raw": Sensing(velocity="difference"),
    "difference_1st": Sensing(velocity="difference", velocity_cutoff=60.0),
    "difference_2nd": Sensing(velocity="difference", velocity_cutoff=90.0, velocity_order=2),
    "delay": Sensing(delay=2),
    "lag": Sensing(actuator_tau=0.003),
    "rate_limit": Sensing(torque_rate_limit=400.0),
    "all": Sensing(
        velocity="difference",
        velocity_cutoff=80.0,
        velocity_order=2,
        delay=1,
        actuator_tau=0.002,
        torque_rate_limit=600.0,
    ),
}


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_each_option_agrees_with_reference_engine(arm, short_motion, name):
    T = len(short_motion.t)
    dist = rough_disturbance(T, 6, np.random.default_rng(11))
    plant = ModelMismatch(
        mass_scale=[1.08, 0.95, 1.05, 0.9, 1.1, 1.2], armature=0.02, viscous=1.0, coulomb=1.0
    ).apply(arm)
    if name == "all":
        ctrl = FuzzyPD(
            ComputedTorquePD(kp=60.0, kd=15.0, model_state="measured"), e_max=0.01, de_max=0.1, alpha=0.5
        )
    else:
        ctrl = ComputedTorquePD(kp=[80.0, 80, 70, 60, 50, 40], kd=15.0, model_state="measured")
    start = dict(q0=short_motion.q[0] + 0.01, qd0=short_motion.qd[0] + [0.05, -0.05, 0.1, -0.1, 0.2, 0.1])
    kw = dict(nominal=arm, disturbance=dist, sensing=OPTIONS[name], **start)
    k = simulate(plant, short_motion, [ctrl], **kw)
    r = simulate(plant, short_motion, [ctrl], engine="reference", **kw)
    assert k.status == ("ok",)
    assert _worst(k, r) < 1e-9
    off = simulate(plant, short_motion, [ctrl], nominal=arm, disturbance=dist, **start)
    assert not np.allclose(k.tau, off.tau, rtol=0, atol=1e-6)  # the option acts
    if name == "rate_limit":
        rates = np.abs(np.diff(k.tau[0, :-1], axis=0)) / DT
        assert rates.max() == pytest.approx(400.0, rel=1e-9)  # the bound binds ...
        assert np.all(rates <= 400.0 * (1 + 1e-12))  # ... and holds


# -- per-candidate sensing ---------------------------------------------------------------------

PER_CANDIDATE = (
    Sensing(velocity="difference", velocity_cutoff=30.0, velocity_order=2, delay=3, actuator_tau=0.002),
    Sensing(velocity="difference", velocity_cutoff=120.0, velocity_order=2, delay=0, actuator_tau=0.0),
    Sensing(velocity="difference", velocity_cutoff=60.0, velocity_order=2, delay=1, actuator_tau=0.005),
)


def test_per_candidate_sensing_equals_each_candidate_alone_and_the_reference(arm, short_motion):
    T = len(short_motion.t)
    dist = rough_disturbance(T, 6, np.random.default_rng(5))
    plant = ModelMismatch(mass_scale=1.05, viscous=1.0, coulomb=1.0).apply(arm)
    ctrls = [ComputedTorquePD(kp=60.0 + 10 * i, kd=12.0, model_state="measured") for i in range(3)]
    kw = dict(nominal=arm, disturbance=dist, q0=short_motion.q[0] + 0.01)
    batch = simulate(plant, short_motion, ctrls, sensing=PER_CANDIDATE, **kw)
    ref = simulate(plant, short_motion, ctrls, sensing=PER_CANDIDATE, engine="reference", **kw)
    assert batch.status == ("ok",) * 3
    assert _worst(batch, ref) < 1e-9
    for b, (c, s) in enumerate(zip(ctrls, PER_CANDIDATE, strict=True)):
        alone = simulate(plant, short_motion, [c], sensing=s, **kw)
        for key in ("q", "qd", "tau"):
            assert np.array_equal(getattr(batch, key)[b], getattr(alone, key)[0]), key
        for name in alone.metrics:
            assert np.array_equal(batch.metrics[name][b], alone.metrics[name][0]), name
        assert batch.select(b).sensing == s
    same = simulate(plant, short_motion, ctrls, sensing=[PER_CANDIDATE[0]] * 3, **kw)
    shared = simulate(plant, short_motion, ctrls, sensing=PER_CANDIDATE[0], **kw)
    for name in shared.metrics:
        assert np.array_equal(same.metrics[name], shared.metrics[name]), name
    assert np.array_equal(same.tau, shared.tau)


@pytest.mark.parametrize(
    "rows, field",
    [
        ((Sensing(velocity="difference"), Sensing()), "velocity"),
        (
            (Sensing(velocity="difference", velocity_cutoff=40.0), Sensing(velocity="difference")),
            "filter_order",
        ),
        ((Sensing(torque_rate_limit=10.0), Sensing()), "torque_rate_limit"),
    ],
)
def test_per_candidate_sensing_must_share_the_loop_structure(arm, short_motion, rows, field):
    ctrls = [ComputedTorquePD(), ComputedTorquePD()]
    with pytest.raises(SimulationError, match=f"share {field}"):
        simulate(arm, short_motion, ctrls, sensing=rows)
    with pytest.raises(SimulationError, match="one per controller"):
        simulate(arm, short_motion, ctrls, sensing=[Sensing()] * 3)


# -- closed forms: a still plant whose encoder reads a chosen signal -------------------------


@pytest.fixture(scope="module")
def still(arm):
    """The xArm6 with 1e12 kg m^2 armature (it does not move, so the encoder reads q0 + n_q), at rest."""
    heavy = arm.replace(armature=np.full(6, 1e12))
    q0 = arm.configurations["ready"]
    ref = via_point_spline(np.array([0.0, 0.2]), np.stack([q0, q0]), dt=DT)
    return heavy, ref, arm


def _probe(still, q_signal, sensing, qd_noise=None):
    """A velocity-only PD (kp 0, kd 1, no model: tau = -v estimate); the encoder reads q0 + q_signal."""
    heavy, ref, _ = still
    T = len(ref.t)
    dist = Disturbance.from_parts(T=T, n=6, dt=DT, q_noise=q_signal, qd_noise=qd_noise)
    ctrl = IndependentJointPD(kp=0.0, kd=1.0, gravity_compensation=False)
    res = simulate(heavy, ref, [ctrl], disturbance=dist, sensing=sensing)
    assert res.status == ("ok",)
    return res, -res.tau[0, :-1]


def test_difference_estimate_is_exact_on_a_ramp_and_ignores_velocity_noise(still):
    T = len(still[1].t)
    slope = np.array([0.5, -0.2, 0.1, 1.0, -1.5, 2.0])
    ramp = np.arange(T)[:, None] * DT * slope
    junk = np.random.default_rng(0).normal(size=(T, 6)) * 10.0
    _, v = _probe(still, ramp, Sensing(velocity="difference"), qd_noise=junk)
    np.testing.assert_allclose(v[0], 0.0, atol=1e-9)  # q_m[-1] = q_m[0] - qd0 dt, qd0 = 0
    np.testing.assert_allclose(v[1:], np.broadcast_to(slope, v[1:].shape), rtol=1e-6, atol=1e-9)


def test_a_start_in_motion_gives_the_estimate_no_kick(still):
    heavy, ref, _ = still
    qd0 = np.array([0.4, -0.3, 0.2, 0.5, -0.6, 0.8])
    ctrl = IndependentJointPD(kp=0.0, kd=1.0, gravity_compensation=False)
    for order in (1, 2):
        sensing = Sensing(velocity="difference", velocity_cutoff=30.0, velocity_order=order)
        res = simulate(heavy, ref, [ctrl], qd0=qd0, sensing=sensing, error_bound=10.0)
        v = -res.tau[0, :-1]  # the heavy arm coasts at qd0, so the estimate must read qd0 from k = 0
        np.testing.assert_allclose(v, np.broadcast_to(qd0, v.shape), rtol=1e-6)


def test_first_order_filter_step_response(still):
    T = len(still[1].t)
    fc, slope = 25.0, 0.8
    ramp = np.arange(T)[:, None] * DT * np.full(6, slope)
    _, v = _probe(still, ramp, Sensing(velocity="difference", velocity_cutoff=fc))
    k = np.arange(T - 1)
    tc = 1.0 / (2 * np.pi * fc)
    expected = slope * (1.0 - np.exp(-k * DT / tc))  # the velocity steps from 0 to slope at k = 1
    np.testing.assert_allclose(v[:, 2], expected, rtol=1e-7, atol=1e-9)


def test_second_order_filter_step_response(still):
    T = len(still[1].t)
    fc, slope = 40.0, -0.6
    ramp = np.arange(T)[:, None] * DT * np.full(6, slope)
    _, v = _probe(still, ramp, Sensing(velocity="difference", velocity_cutoff=fc, velocity_order=2))
    k = np.arange(T - 1)
    a = 1.0 - np.exp(-2 * np.pi * fc * DT)
    p = 1.0 - a
    exact = slope * (1.0 - (1.0 + k * a) * p**k)  # two sections in series, discrete
    np.testing.assert_allclose(v[:, 4], exact, rtol=1e-7, atol=1e-9)
    t, tc = k * DT, 1.0 / (2 * np.pi * fc)
    continuous = slope * (1.0 - (1.0 + t / tc) * np.exp(-t / tc))
    # the continuous critically damped response, to the cascade's sampling error (2 pi fc dt = 0.25)
    np.testing.assert_allclose(v[:, 4], continuous, atol=0.05 * abs(slope))


def test_filtered_difference_on_a_sine_matches_its_transfer_function(still):
    T = len(still[1].t)
    f, amp, fc = 15.0, 1e-3, 30.0
    t = np.arange(T) * DT
    q = amp * np.sin(2 * np.pi * f * t)[:, None] * np.ones(6)
    _, v = _probe(still, q, Sensing(velocity="difference", velocity_cutoff=fc))
    a = 1.0 - np.exp(-2 * np.pi * fc * DT)
    raw = np.diff(q[:, 0], prepend=q[0, 0]) / DT  # q_m[-1] = q_m[0] at rest
    expected = signal.lfilter([a], [1.0, -(1.0 - a)], raw, zi=[0.0])[0]  # v[-1] = qd0 = 0
    np.testing.assert_allclose(v[:, 0], expected[: T - 1], rtol=1e-6, atol=1e-9)
    # steady state: amplitude of the backward difference times the low-pass gain at f
    w = 2 * np.pi * f * DT
    gain = abs(a / (1 - (1 - a) * np.exp(-1j * w))) * abs(1 - np.exp(-1j * w)) / DT
    tail = v[100:, 0]
    tt = t[100 : T - 1]
    basis = np.stack([np.sin(2 * np.pi * f * tt), np.cos(2 * np.pi * f * tt)], axis=1)
    coef = np.linalg.lstsq(basis, tail, rcond=None)[0]
    assert np.hypot(*coef) == pytest.approx(amp * gain, rel=1e-4)


# -- closed forms on the command path: a feed-forward-only controller -------------------------


def _driven(still, ff, sensing):
    """No feedback (kp = kd = 0, no model): the command is exactly the feed-forward ``ff`` (T, 6)."""
    heavy, ref, arm = still
    ctrl = IndependentJointPD(kp=0.0, kd=0.0, gravity_compensation=False)
    res = simulate(heavy, ref, [ctrl], nominal=arm, feedforward=ff, sensing=sensing)
    assert res.status == ("ok",)
    return res, res.tau[0, :-1]


def _ff(T: int) -> np.ndarray:
    rng = np.random.default_rng(4)
    return rng.normal(size=(T, 6)) * np.array([5.0, 5.0, 3.0, 1.0, 1.0, 0.5])


@pytest.mark.parametrize("d", [1, 3])
def test_delay_shifts_the_applied_torque_by_d_samples(still, d):
    T = len(still[1].t)
    ff = _ff(T)
    _, tau = _driven(still, ff, Sensing(delay=d))
    np.testing.assert_array_equal(tau[d:], ff[: T - 1 - d])
    np.testing.assert_array_equal(tau[:d], np.broadcast_to(ff[0], (d, 6)))


def test_actuator_lag_step_response(still):
    T = len(still[1].t)
    tau_a, k0 = 0.004, 20
    ff = np.zeros((T, 6))
    ff[k0:] = [2.0, -1.0, 0.5, 0.2, -0.3, 0.1]
    _, tau = _driven(still, ff, Sensing(actuator_tau=tau_a))
    k = np.arange(T - 1)
    expected = np.where(k[:, None] >= k0, 1.0 - np.exp(-(k[:, None] - k0 + 1) * DT / tau_a), 0.0) * ff[-1]
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-14)


def test_torque_rate_limit_ramps_a_step_at_the_bound(still):
    T = len(still[1].t)
    R, k0 = 500.0, 10
    target = np.array([3.0, -2.0, 1.0, 0.25, -0.1, 0.05])
    ff = np.zeros((T, 6))
    ff[k0:] = target
    _, tau = _driven(still, ff, Sensing(torque_rate_limit=R))
    steps = np.abs(np.diff(tau, axis=0))
    assert np.all(steps <= R * DT * (1 + 1e-12))
    for j in range(6):
        n_ramp = math.ceil(abs(target[j]) / (R * DT) - 1e-9)
        np.testing.assert_allclose(
            tau[k0 : k0 + n_ramp, j],
            np.sign(target[j]) * np.minimum(np.arange(1, n_ramp + 1) * R * DT, abs(target[j])),
            rtol=1e-12,
        )
        np.testing.assert_allclose(tau[k0 + n_ramp :, j], target[j], rtol=1e-12)
        assert np.all(tau[:k0, j] == 0.0)


# -- metrics ----------------------------------------------------------------------------------


def test_torque_rate_and_feedback_effort_of_a_known_torque(still):
    _, ref, arm = still
    T = len(ref.t)
    t = ref.t[: T - 1]
    f, amps = 10.0, np.array([2.0, 1.0, 0.5, 0.25, 0.2, 0.1])
    gravity = pin_ref.gravity(arm, ref.q[0])
    ff = np.zeros((T, 6))
    ff[: T - 1] = gravity + amps * np.sin(2 * np.pi * f * t)[:, None]
    res, tau = _driven(still, ff, None)
    np.testing.assert_array_equal(tau, ff[: T - 1])
    # sum_{k>=1} ((tau_k - tau_{k-1}) / dt)^2 dt, exact for the sampled sine
    dsin = np.diff(np.sin(2 * np.pi * f * t))
    exact_rate = amps**2 * np.sum(dsin**2) / DT
    np.testing.assert_allclose(res.metric("torque_rate_sq", total=False)[0], exact_rate, rtol=1e-9)
    # ... and close to the continuous integral of (A w cos)^2 over the 0.199 s
    w = 2 * np.pi * f
    span = t[-1] - t[0]
    continuous = amps**2 * w**2 * (span / 2 + np.sin(2 * w * span) / (4 * w))
    np.testing.assert_allclose(res.metric("torque_rate_sq", total=False)[0], continuous, rtol=2e-3)
    # the feedback effort leaves the gravity (the model's torque at rest) out
    np.testing.assert_allclose(res.tau_ideal[0], gravity, rtol=1e-9, atol=1e-9)
    exact_fb = amps**2 * np.sum(np.sin(2 * np.pi * f * t) ** 2) * DT
    np.testing.assert_allclose(res.metric("feedback_effort_sq", total=False)[0], exact_fb, rtol=1e-9)
    assert res.metric("feedback_effort_sq")[0] == pytest.approx(exact_fb.sum(), rel=1e-9)
    assert res.metric("effort_sq")[0] > 10 * res.metric("feedback_effort_sq")[0]


def test_failed_candidates_get_infinite_new_metrics(arm, short_motion):
    res = simulate(
        arm, short_motion, [ComputedTorquePD(kp=1e6, kd=0.0)], record=False, sensing=Sensing(delay=2)
    )
    assert res.status[0] != "ok"
    assert np.isinf(res.metric("torque_rate_sq")[0]) and np.isinf(res.metric("feedback_effort_sq")[0])


# -- validation -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(velocity="measured"), "velocity"),
        (dict(velocity_cutoff=-1.0), "velocity_cutoff"),
        (dict(velocity_cutoff=float("nan")), "velocity_cutoff"),
        (dict(velocity_order=3), "velocity_order"),
        (dict(delay=-1), "delay"),
        (dict(delay=1.5), "delay"),
        (dict(actuator_tau=-0.001), "actuator_tau"),
        (dict(actuator_tau=math.inf), "actuator_tau"),
        (dict(torque_rate_limit=0.0), "torque_rate_limit"),
        (dict(torque_rate_limit="fast"), "torque_rate_limit"),
    ],
)
def test_bad_sensing_options_give_one_line_errors(kwargs, field):
    with pytest.raises(SimulationError, match=f"sensing.{field}") as info:
        Sensing(**kwargs)
    assert "\n" not in str(info.value)


def test_sensing_must_be_a_sensing(arm, short_motion):
    with pytest.raises(SimulationError, match="sensing must be a Sensing"):
        simulate(arm, short_motion, [ComputedTorquePD()], sensing={"delay": 1})


def test_sensing_coefficients_and_dict():
    s = Sensing(velocity="difference", velocity_cutoff=50.0, actuator_tau=0.002)
    assert s.filter_order == 1 and not s.is_off
    assert s.filter_coefficient(1e-3) == pytest.approx(1 - math.exp(-2 * math.pi * 50 * 1e-3), rel=1e-15)
    assert s.lag_coefficient(1e-3) == pytest.approx(1 - math.exp(-0.5), rel=1e-15)
    assert Sensing(velocity="difference", velocity_cutoff=math.inf).filter_order == 0
    assert Sensing().to_dict()["torque_rate_limit"] == "inf"
    assert Sensing(delay=np.int64(2)).delay == 2 and type(Sensing(delay=np.int64(2)).delay) is int
