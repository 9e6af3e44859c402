"""Fuzzy-PD in the compiled kernel: base reproduction, reference agreement, the gain filter, benefit."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD, FuzzyPD, IndependentJointPD, scaling_from_errors
from armtune.control.fuzzy import default_sets, schedule_factors
from armtune.control.rules import SchedulerRules
from armtune.disturbances import make_disturbance
from armtune.errors import ControllerError, FuzzyError, SimulationError
from armtune.robot.mismatch import ModelMismatch
from armtune.sim import simulate

PAPER_KP, PAPER_KD = 120.2798, 157.9241
BASES = {
    "ct_desired": lambda: ComputedTorquePD(kp=100.0, kd=20.0),
    "ct_measured": lambda: ComputedTorquePD(
        kp=[150.0, 120, 100, 90, 80, 60], kd=25.0, model_state="measured"
    ),
    "cascade": lambda: CascadePD(kp=40.0, kd=60.0),
    "pd_gravity": lambda: IndependentJointPD(kp=[300.0, 300, 150, 60, 60, 30], kd=[20.0, 20, 10, 4, 4, 2]),
}


def _worst(a, b) -> float:
    """Largest relative difference of two results over states, torques, gains and metrics."""
    worst = 0.0
    for key in ("q", "qd", "tau", "tau_disturbance", "gains"):
        x, y = getattr(a, key), getattr(b, key)
        worst = max(worst, float(np.max(np.abs(x - y) / np.maximum(1.0, np.abs(y)))))
    for name, values in a.metrics.items():
        worst = max(
            worst, float(np.max(np.abs(values - b.metrics[name]) / np.maximum(1.0, np.abs(b.metrics[name]))))
        )
    return worst


@pytest.mark.parametrize("name", sorted(BASES))
def test_all_ones_table_reproduces_the_base(arm, motion, rng, name):
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=rng)
    base = BASES[name]()
    plain = simulate(arm, motion, [base], disturbance=dist)
    fuzzy = simulate(arm, motion, [FuzzyPD(base, SchedulerRules.ones(), 0.01, 0.1)], disturbance=dist)
    assert plain.status == fuzzy.status == ("ok",)
    # the centre average of a constant table is 1 only to rounding (sum_i mu_i s / (sum_i mu_i * s)):
    # within 4 ulp, so the runs agree to rounding, not bit for bit
    assert np.max(np.abs(fuzzy.gains - 1.0)) <= 4 * np.finfo(float).eps
    for key in ("q", "qd"):
        np.testing.assert_allclose(getattr(fuzzy, key), getattr(plain, key), rtol=0, atol=1e-13)
    np.testing.assert_allclose(fuzzy.tau, plain.tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fuzzy.metric("IAE"), plain.metric("IAE"), rtol=1e-11)


def test_constant_table_factor_is_one_to_rounding_only():
    # why the test above cannot ask for bit equality: the compiled scheduler's arithmetic
    sets = default_sets()
    raw = np.empty((2, 6))
    rng = np.random.default_rng(3)
    off = 0
    for _ in range(200):
        schedule_factors(
            rng.normal(0, 0.02, 6),
            rng.normal(0, 0.2, 6),
            np.full(6, 0.02),
            np.full(6, 0.2),
            sets.centers,
            sets.sigma,
            np.ones((2, 5, 5)),
            raw,
            np.empty(5),
            np.empty(5),
        )
        assert np.all(np.abs(raw - 1.0) <= 4 * np.finfo(float).eps)
        off += int(np.sum(raw != 1.0))
    assert off > 0


@pytest.mark.parametrize(
    ("name", "friction", "rate"),
    [
        ("ct_desired", True, 0.0),
        ("ct_measured", False, 5.0),
        ("cascade", True, 0.0),
        ("pd_gravity", False, 0.0),
    ],
)
def test_kernel_agrees_with_reference_engine(arm, short_motion, rng, name, friction, rate):
    T = len(short_motion.t)
    dist = make_disturbance("paper", T=T, n=6, dt=1e-3, rng=rng, scale=20.0)
    plant = ModelMismatch(
        mass_scale=[1.08, 0.95, 1.05, 0.9, 1.1, 1.2],
        viscous=0.5 if friction else 0.0,
        coulomb=0.5 if friction else 0.0,
    ).apply(arm)
    ctrl = FuzzyPD(BASES[name](), "critical", e_max=0.004, de_max=0.05, alpha=0.2, rate=rate)
    kwargs = dict(nominal=arm, disturbance=dist, q0=short_motion.q[0] + 0.005)
    k = simulate(plant, short_motion, [ctrl], **kwargs)
    r = simulate(plant, short_motion, [ctrl], engine="reference", **kwargs)
    assert k.status == r.status == ("ok",)
    # the scheduler really acts: factors leave 1 by more than 10 % on some joint
    assert np.max(np.abs(k.gains[0] - 1.0)) > 0.1
    assert _worst(k, r) < 1e-9


def test_recorded_gains_are_the_first_order_filter_of_the_raw_factors(arm, motion, rng):
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=rng, scale=3.0)
    base = ComputedTorquePD(kp=100.0, kd=20.0)
    alphas, rates = (0.05, 0.3, 1.0, 0.3), (0.0, 0.0, 0.0, 2.0)
    ctrls = [
        FuzzyPD(base, "critical", 0.003, 0.03, alpha=a, rate=r) for a, r in zip(alphas, rates, strict=True)
    ]
    res = simulate(arm, motion, ctrls, disturbance=dist)
    assert res.status == ("ok",) * 4
    n, dt = 6, res.dt
    for b, (alpha, rate) in enumerate(zip(alphas, rates, strict=True)):
        raw, filt = res.gains[b, :, : 2 * n], res.gains[b, :, 2 * n :]
        np.testing.assert_array_equal(filt[0], raw[0])
        prev = filt[:-2]
        step = alpha * (raw[1:-1] - prev)
        if rate > 0.0:
            step = np.clip(step, -rate * dt, rate * dt)
        np.testing.assert_allclose(filt[1:-1], prev + step, rtol=0, atol=1e-15)
        assert np.ptp(raw) > 0.5
        if alpha == 1.0 and rate == 0.0:
            np.testing.assert_array_equal(filt, raw)
        elif rate > 0.0:
            assert np.max(np.abs(np.diff(filt[:-1], axis=0))) <= rate * dt * (1 + 1e-12)
            assert np.any(np.abs(alpha * (raw[1:-1] - prev)) > rate * dt)
        else:
            assert np.max(np.abs(np.diff(filt[:-1], axis=0))) < np.max(np.abs(np.diff(raw[:-1], axis=0)))
    # the effective gains are the base gains times the filtered factors: a smaller filtered factor
    # through a disturbance means less torque correction, visible in the recorded torque
    assert res.metric("IAE")[0] != res.metric("IAE")[2]


@pytest.mark.parametrize(
    ("base", "table", "limit"),
    [
        (ComputedTorquePD(kp=100.0, kd=20.0), "critical", 0.9),
        (ComputedTorquePD(kp=PAPER_KP, kd=PAPER_KD), "overdamped", 0.9),
        (CascadePD(kp=40.0, kd=60.0), "critical", 0.9),
    ],
)
def test_a_sensible_table_improves_iae_over_the_same_base_gains(arm, motion, base, table, limit):
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))
    plain = simulate(arm, motion, [base], disturbance=dist)
    fuzzy = FuzzyPD.from_errors(base, *plain.tracking_errors(), table, quantile=0.9)
    runs = simulate(
        arm, motion, [fuzzy, fuzzy.with_rules(SchedulerRules.ones())], disturbance=dist, record=False
    )
    assert runs.status == ("ok", "ok")
    iae = runs.metric("IAE")
    np.testing.assert_allclose(iae[1], plain.metric("IAE")[0], rtol=1e-10)
    ratio = iae[0] / iae[1]
    assert 0.5 < ratio < limit, f"{table} on {base.describe()}: IAE ratio {ratio:.3f}"


def test_overdamped_table_speeds_the_slow_mode_after_an_offset(arm, motion):
    # the paper's gains on eq. 4: a 0.02 rad start offset decays with the -0.77 rad/s pole
    base = ComputedTorquePD(kp=PAPER_KP, kd=PAPER_KD)
    q0 = motion.q[0] + 0.02
    plain = simulate(arm, motion, [base], q0=q0)
    fuzzy = FuzzyPD.from_errors(base, *plain.tracking_errors(), "overdamped", quantile=0.9)
    res = simulate(arm, motion, [fuzzy], q0=q0)
    assert res.metric("IAE")[0] < 0.85 * plain.metric("IAE")[0]
    # the Kp factor is up and the Kd factor down while the offset is large
    early = res.gains[0, 10, 12:]
    assert np.all(early[:6] > 1.3) and np.all(early[6:] < 0.95)


def test_scaling_from_errors(arm, motion, rng):
    base = ComputedTorquePD(kp=100.0, kd=20.0)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=rng)
    plain = simulate(arm, motion, [base], disturbance=dist)
    e, de = plain.tracking_errors()
    np.testing.assert_array_equal(e, plain.error[0])
    np.testing.assert_array_equal(de, plain.qd_ref - plain.qd[0])
    e_max, de_max = scaling_from_errors(e, de, e_floor=1e-9, de_floor=1e-9)
    np.testing.assert_array_equal(e_max, plain.metrics["max_abs_error"][0])
    np.testing.assert_array_equal(de_max, np.max(np.abs(plain.qd_ref - plain.qd[0]), axis=0))
    e90, _ = scaling_from_errors(e, de, quantile=0.9)
    assert np.all(e90 < e_max)
    e_fl, de_fl = scaling_from_errors(e, de, e_floor=0.05, de_floor=1.0)
    np.testing.assert_array_equal(e_fl, np.maximum(e_max, 0.05))
    np.testing.assert_array_equal(de_fl, 1.0)
    ctrl = FuzzyPD.from_errors(
        base, e, de, "overdamped", quantile=1.0, e_floor=1e-9, de_floor=1e-9, alpha=0.1
    )
    sched = ctrl.scheduling(6)
    np.testing.assert_array_equal(sched.e_max, e_max)
    assert sched.alpha == 0.1 and ctrl.rules.name == "overdamped"
    with pytest.raises(ControllerError, match=r"one shape, got \(2001, 6\) and \(2001, 5\)"):
        scaling_from_errors(e, de[:, :5])
    with pytest.raises(ControllerError, match="quantile"):
        scaling_from_errors(e, de, quantile=0.0)
    unrecorded = simulate(arm, motion, [base], disturbance=dist, record=False)
    with pytest.raises(SimulationError, match="record=True"):
        unrecorded.tracking_errors()
    with pytest.raises(SimulationError, match="out of range"):
        plain.tracking_errors(1)


def test_controller_interface(arm):
    base = CascadePD(kp=40.0, kd=60.0, model_state="measured")
    ctrl = FuzzyPD(base, "critical", e_max=[0.01] * 6, de_max=0.2, alpha=0.1, rate=3.0)
    assert (ctrl.law, ctrl.mode, ctrl.kp, ctrl.kd) == ("cascade", "ct_measured", 40.0, 60.0)
    assert ctrl.structure() == (*base.structure()[:2], True)
    row = ctrl.param_row(6)
    np.testing.assert_array_equal(row, [40.0] * 6 + [60.0] * 6 + [0.01] * 6 + [0.2] * 6 + [0.1, 3.0])
    sched = ctrl.scheduling(6)
    np.testing.assert_array_equal(sched.rules, SchedulerRules.load("critical").levels)
    assert sched.centers.flags.writeable and sched.sigma.flags.writeable
    moved = ctrl.with_gains(80.0, [50.0] * 6)
    assert moved.base.kp == 80.0 and moved.rules is ctrl.rules and isinstance(moved.base, CascadePD)
    assert "FuzzyPD(CascadePD" in ctrl.describe() and "rules=critical" in ctrl.describe()


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"base": "pd"}, ControllerError, "PD-family Controller"),
        ({"alpha": 0.0}, ControllerError, r"alpha must lie in \(0, 1\]"),
        ({"alpha": 1.5}, ControllerError, "alpha"),
        ({"rate": -1.0}, ControllerError, "rate must be a non-negative"),
        ({"e_max": 0.0}, ControllerError, "e_max must be a positive finite"),
        ({"de_max": [0.1, np.nan]}, ControllerError, "de_max"),
        ({"rules": "nope"}, FuzzyError, "unknown rule table 'nope'"),
        ({"rules": 3}, ControllerError, "rules must be SchedulerRules"),
    ],
)
def test_bad_parameters_name_the_fix(kwargs, error, match):
    args = {"base": ComputedTorquePD(), "rules": "critical", "e_max": 0.01, "de_max": 0.1, **kwargs}
    with pytest.raises(error, match=match):
        FuzzyPD(**args)


def test_bad_per_joint_scaling_and_nested_scheduling():
    ctrl = FuzzyPD(ComputedTorquePD(), "critical", e_max=[0.01, 0.02], de_max=0.1)
    with pytest.raises(ControllerError, match="one entry per joint"):
        ctrl.scheduling(6)
    with pytest.raises(ControllerError, match="fixed-gain"):
        FuzzyPD(ctrl, "critical")
