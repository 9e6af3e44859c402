"""The step-size check: closed-form modes, the xArm6 Table 4 scenario refused at 0.1 s and 10 ms and
accepted at 1 ms, and the threshold justified by measured IAE errors against a fine step."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from armtune.analysis.stepcheck import (
    FRICTION_LIMIT,
    LOOP_LIMIT,
    _fastest_root,
    closed_loop_matrix,
    estimate,
    loop_modes,
)
from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ConfigError, SimulationError
from armtune.experiments.table4 import Table4Config, preflight
from armtune.sim.scenario import ScenarioConfig
from armtune.sim.sensing import Sensing

PD = ComputedTorquePD(kp=100.0, kd=20.0)


def _scenario(dt, **sections):
    return ScenarioConfig.model_validate({"simulation": {"dt": dt}, **sections}).build()


def test_fastest_root_is_the_largest_root_magnitude():
    rng = np.random.default_rng(0)
    a, k = rng.uniform(0, 300, 50), rng.uniform(0, 3e4, 50)
    expected = [max(abs(np.roots([1.0, ai, ki]))) for ai, ki in zip(a, k, strict=True)]
    np.testing.assert_allclose(_fastest_root(a, k), expected, rtol=1e-9)


def test_loop_modes_in_closed_form():
    m, m0, b = np.array([0.5, 0.05]), np.array([0.5, 0.05]), np.zeros(2)
    np.testing.assert_allclose(loop_modes(PD, m, m0, b), [10.0, 10.0])  # critically damped at 10 rad/s
    # cascade: s^2 + Kd s + Kd Kp
    np.testing.assert_allclose(loop_modes(CascadePD(kp=4.0, kd=20.0), m, m0, b), 10 + np.sqrt(20.0))
    # independent joints: the gains are torques, so the light joint is fast; viscous friction adds damping
    ij = loop_modes(IndependentJointPD(kp=0.0, kd=5.0), m, m0, np.array([1.0, 1.0]))
    np.testing.assert_allclose(ij, [12.0, 120.0])
    # a fuzzy scheduler's largest factors (critical: 2.0 on Kp, 1.52 on Kd) scale the gains
    fz = FuzzyPD(ComputedTorquePD(kp=0.0, kd=100.0), rules="critical", e_max=1.0, de_max=1.0)
    np.testing.assert_allclose(loop_modes(fz, m, m0, b), 152.0)


@pytest.mark.parametrize("dt", [0.1, 0.01])
def test_coarse_steps_are_refused_on_the_xarm6(dt):
    scn = _scenario(dt)
    with pytest.raises(SimulationError) as err:
        scn.simulate([PD])
    text = str(err.value)
    assert text.startswith(f"dt = {dt:g} s does not resolve the fastest mode") and "joint 6" in text
    assert "use dt <= 0.00164 s" in text and "\n" not in text
    cfg = Table4Config().override({"simulation": {"dt": dt}, "optimizer": {"population": 4}})
    with pytest.raises(ConfigError, match=rf"^simulation\.dt = {dt:g} s does not resolve"):
        preflight(cfg)


def test_the_shipped_step_passes_for_every_controller_the_experiment_runs():
    cfg = Table4Config()
    scn = preflight(cfg)  # PD, the scheduler's factors on the PD gains and on the tuner's corner, readings
    report = scn.check_step(
        [FuzzyPD(ComputedTorquePD(kp=200.0, kd=200.0), rules="critical", e_max=1, de_max=1)]
    )
    assert report.ok and report.dt_max > 1.5e-3
    assert report.loop.max() * 1e-3 < LOOP_LIMIT and report.friction.max() * 1e-3 < FRICTION_LIMIT


def test_threshold_matches_the_measured_one_percent():
    """Relative IAE error against dt = 0.1 ms (no disturbance, so each step runs the same loop):
    below 1 % where the check passes (1 ms), above it where it refuses (2 ms, 10 ms)."""
    ctrls = [PD, ComputedTorquePD(kp=200.0, kd=200.0)]
    none = {"disturbance": {"preset": "none"}}
    fine = _scenario(1e-4, **none).simulate(ctrls, step_check="off").metric("IAE")
    errors = {}
    for dt in (1e-3, 2e-3, 1e-2):
        scn = _scenario(dt, **none)
        iae = scn.simulate(ctrls, step_check="off").metric("IAE")
        errors[dt] = np.abs(iae / fine - 1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            assert scn.check_step(ctrls, mode="warn").ok == (dt == 1e-3)
    assert np.all(errors[1e-3] < 0.008)  # measured 0.60 %, 0.54 %
    assert np.all(errors[2e-3] > 0.01)  # 1.3 %, 1.3 %
    assert np.all(errors[1e-2] > 0.05)  # 6.8 %, 25 %


def test_warn_runs_and_marks_the_result_off_skips():
    scn = _scenario(0.01)
    with pytest.warns(UserWarning, match="dt = 0.01 s does not resolve"):
        res = scn.simulate([PD], step_check="warn")
    flag = res.extra["step_check"]
    assert flag["ok"] is False and flag["joint"] == 6 and flag["dt_max"] == pytest.approx(1.638e-3, rel=1e-3)
    assert "step_check" not in scn.simulate([PD], step_check="off").extra
    assert "step_check" not in _scenario(1e-3).simulate([PD]).extra
    warned = ScenarioConfig.model_validate({"simulation": {"dt": 0.01, "step_check": "warn"}}).build()
    with pytest.warns(UserWarning):
        assert "step_check" in warned.simulate([PD]).extra


def test_the_low_level_simulate_refuses_or_warns_a_coarse_step_like_the_scenario():
    from armtune.sim import simulate

    coarse = _scenario(0.02)
    args = (coarse.plant, coarse.reference, [PD])
    kw = {"nominal": coarse.nominal, "disturbance": coarse.disturbance}
    with pytest.raises(SimulationError, match=r"^dt = 0.02 s does not resolve the fastest mode") as err:
        simulate(*args, **kw, record=False)
    assert "use dt <= 0.00164 s" in str(err.value) and "\n" not in str(err.value)
    with pytest.warns(UserWarning, match="dt = 0.02 s does not resolve"):
        res = simulate(*args, **kw, record=False, step_check="warn")
    with pytest.warns(UserWarning, match="dt = 0.02 s does not resolve"):
        same = coarse.simulate([PD], step_check="warn")
    flag = res.extra["step_check"]
    assert flag == same.extra["step_check"]
    assert flag["ok"] is False and flag["dt_max"] == pytest.approx(1.638e-3, rel=1e-3)
    fine = _scenario(1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        ok = simulate(fine.plant, fine.reference, [PD], nominal=fine.nominal, disturbance=fine.disturbance)
    assert "step_check" not in ok.extra and ok.status == ("ok",)
    assert ok.metric("IAE")[0] == fine.simulate([PD]).metric("IAE")[0]


# --- the realistic loop: delay, actuator lag, differenced and filtered velocity --------------
REALISTIC = {  # the documented values: pass at the shipped 1 ms with the Table 4 box
    "velocity": "difference",
    "velocity_cutoff": 100.0,
    "velocity_order": 2,
    "delay": 1,
    "actuator_tau": 2e-3,
}
SLOW = {
    "velocity": "difference",
    "velocity_cutoff": 40.0,
    "velocity_order": 2,
    "delay": 2,
    "actuator_tau": 5e-3,
}


def _char_poly_roots(k1, k2, m, dt, sensing):
    """Closed-loop poles of one joint from its transfer functions in z (armtune.sim.sensing), b = 0:
    1 + z^-d Lag(z) (k1 Gq(z) + k2 V(z)) = 0 with the ZOH double integrator
    Gq = dt^2 (z + 1) / (2 m (z - 1)^2), Gv = dt / (m (z - 1)), a first-order section
    c z / (z - (1 - c)), the backward difference (z - 1) / (z dt)."""
    P = np.polynomial.polynomial
    num_q, den_q = np.array([1.0, 1.0]) * dt * dt / (2 * m), P.polypow([-1.0, 1.0], 2)
    if sensing.difference:  # v = H(z) q: (z - 1) / (z dt) times the low-pass sections
        hn, hd = np.array([-1.0, 1.0]) / dt, np.array([0.0, 1.0])
        a = sensing.filter_coefficient(dt)
        for _ in range(sensing.filter_order):
            hn, hd = P.polymul(hn, [0.0, a]), P.polymul(hd, [-(1 - a), 1.0])
        ln = P.polymul(num_q, P.polyadd(k1 * hd, k2 * hn))
        ld = P.polymul(den_q, hd)
    else:  # Gv = dt (z - 1) / (m (z - 1)^2)
        ln = P.polyadd(k1 * num_q, k2 * dt / m * np.array([-1.0, 1.0]))
        ld = den_q
    ld = P.polymul(ld, P.polypow([0.0, 1.0], sensing.delay))
    if sensing.actuator_tau > 0:
        c = sensing.lag_coefficient(dt)
        ln, ld = P.polymul(ln, [0.0, c]), P.polymul(ld, [-(1 - c), 1.0])
    return P.polyroots(P.polyadd(ld, ln))


@pytest.mark.parametrize(
    "options",
    [
        {"delay": 2},
        {"actuator_tau": 3e-3, "delay": 1},
        {"velocity": "difference"},
        {
            "velocity": "difference",
            "velocity_cutoff": 60.0,
            "velocity_order": 2,
            "delay": 3,
            "actuator_tau": 2e-3,
        },
    ],
)
def test_closed_loop_matrix_has_the_poles_of_the_transfer_functions(options):
    sensing = Sensing(**options)
    m, dt = 0.05, 1e-3
    K = 0.07 * np.array([[100.0, 20.0], [400.0, 304.0], [40000.0, 200.0]])
    for k in K:
        ours = np.linalg.eigvals(closed_loop_matrix(k, m, 0.0, dt, sensing))
        ref = _char_poly_roots(k[0], k[1], m, dt, sensing)
        np.testing.assert_allclose(np.max(np.abs(ours)), np.max(np.abs(ref)), rtol=1e-7)
        nz = np.sort_complex(ours[np.abs(ours) > 1e-6])
        np.testing.assert_allclose(nz, np.sort_complex(ref[np.abs(ref) > 1e-6]), atol=1e-6)


def test_closed_loop_matrix_agrees_with_the_stability_module():
    from armtune.analysis import stability

    for options in ({"delay": 2, "actuator_tau": 5e-3}, SLOW, REALISTIC):
        s = Sensing(**options)
        loop = stability.LoopParameters.from_sensing(s, 1e-3)
        for kp, kd, law in [(100.0, 20.0, "parallel"), (200.0, 304.0, "parallel"), (50.0, 30.0, "cascade")]:
            joint = stability.JointLoop(0.05, 1.0, 0.07)
            ref = np.abs(stability.closed_loop_poles(kp, kd, joint, loop, law)).max()
            gain = stability.feedback_gain(kp, kd, 0.07, law)
            ours = np.abs(np.linalg.eigvals(closed_loop_matrix(gain, 0.05, 1.0, 1e-3, s))).max()
            assert ours == pytest.approx(ref, abs=1e-12)


def test_an_unstable_delayed_loop_is_refused_with_the_message():
    scn = _scenario(1e-3, simulation={"dt": 1e-3, "sensing": SLOW})
    pd = ComputedTorquePD(kp=200.0, kd=200.0)
    with pytest.raises(SimulationError) as err:
        scn.preflight([pd])
    text = str(err.value)
    assert text.startswith("dt = 0.001 s with sensing delay = 2 (2 ms), actuator_tau = 0.005 s, velocity = ")
    assert "velocity_cutoff = 40 Hz, velocity_order = 2: joint " in text and "loop is unstable" in text
    assert "Kp = 200, Kd = 200" in text and "lower the gains, the delay or actuator_tau" in text
    assert "\n" not in text
    with pytest.warns(UserWarning, match="loop is unstable"):
        flag = scn.preflight([pd], mode="warn").to_dict()
    assert flag["stable"] is False and flag["spectral_radius"] == pytest.approx(1.0075, abs=2e-4)
    cfg = Table4Config().override({"simulation": {"sensing": SLOW}, "optimizer": {"population": 4}})
    with pytest.raises(ConfigError, match=r"^simulation\.dt = 0\.001 s with sensing delay = 2"):
        preflight(cfg)


def test_the_stability_rule_keeps_results_within_one_percent():
    """Relative IAE error against dt = 0.1 ms at equal dead time (delay 10 d samples), friction
    resolved by substeps: the documented loop passes at 1 ms and is within 0.1 %; the slow one at
    (200, 200) is refused as unstable and is off by 12 % (measured)."""
    none = {"preset": "none"}
    errors = {}
    for name, sens, ctrls in [
        ("doc", REALISTIC, [PD, ComputedTorquePD(kp=200.0, kd=200.0)]),
        ("slow", SLOW, [ComputedTorquePD(kp=200.0, kd=200.0)]),
    ]:
        fine = _scenario(
            1e-4, disturbance=none, simulation={"dt": 1e-4, "sensing": {**sens, "delay": 10 * sens["delay"]}}
        )
        coarse = _scenario(1e-3, disturbance=none, simulation={"dt": 1e-3, "substeps": 10, "sensing": sens})
        ref = fine.simulate(ctrls, step_check="off").metric("IAE")
        errors[name] = np.abs(coarse.simulate(ctrls, step_check="off").metric("IAE") / ref - 1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            assert coarse.preflight(ctrls, mode="warn").ok == (name == "doc")
    assert np.all(errors["doc"] < 1e-3)  # measured 0.002 %, 0.005 % (lag 2 ms, 100 Hz LP2: same order)
    assert np.all(errors["slow"] > 0.05)  # 12 %


def test_a_coarse_step_with_a_2ms_lag_is_refused():
    sim = {"dt": 4e-3, "substeps": 40}
    assert _scenario(4e-3, simulation=sim).check_step([PD]).ok  # friction and the loop are resolved
    scn = _scenario(4e-3, simulation={**sim, "sensing": {"actuator_tau": 2e-3}})
    with pytest.raises(SimulationError) as err:
        scn.simulate([PD])
    text = str(err.value)
    assert text.startswith("dt = 0.004 s does not resolve the fastest mode of the closed loop: every joint, ")
    assert "actuator lag / velocity filter, |lambda| = 500 1/s (|lambda| dt = 2 > 1" in text
    assert "use dt <= 0.002 s" in text
    assert (
        _scenario(2e-3, simulation={**sim, "dt": 2e-3, "sensing": {"actuator_tau": 2e-3}}).preflight([PD]).ok
    )


def test_the_delay_is_judged_by_the_loops_stability_not_a_shorter_mode_limit():
    ctrls = [ComputedTorquePD(kp=200.0, kd=200.0)]  # loop mode 219 1/s on the wrist
    base = {"dt": 2e-3, "substeps": 40}
    plain = _scenario(2e-3, simulation=base).check_step(ctrls)
    assert plain.ok  # 219 * 2 ms = 0.44
    stable = _scenario(2e-3, simulation={**base, "sensing": {"delay": 3}}).preflight(ctrls)
    assert stable.ok and stable.stable and stable.dt_max == pytest.approx(plain.dt_max, rel=1e-12)
    scn = _scenario(2e-3, simulation={**base, "sensing": {"delay": 4}})
    report = scn.check_step(ctrls)  # every simulation's check: the modes, the simulation prices the rest
    assert report.ok and report.instability is None
    with pytest.raises(SimulationError, match=r"joint \d's loop is unstable") as err:
        scn.preflight(ctrls)
    assert "delay = 4 (8 ms)" in str(err.value) and "spectral radius 1.022" in str(err.value)


def test_the_shipped_step_passes_with_the_documented_realistic_loop():
    cfg = Table4Config().override({"simulation": {"sensing": REALISTIC}})
    scn = preflight(cfg)  # PD, scheduler, the tuner's corner with the scheduler's rules, readings
    report = scn.preflight(
        [FuzzyPD(ComputedTorquePD(kp=200.0, kd=200.0), rules="critical", e_max=1, de_max=1)]
    )
    assert report.ok and report.stable and report.radius.max() == pytest.approx(0.99938, abs=1e-5)
    # the 100 Hz filter binds: one step per its time constant, dt_max = 1 / (2 pi 100 Hz)
    assert report.sensor == pytest.approx(2 * np.pi * 100)
    assert report.dt_max == pytest.approx(1 / (2 * np.pi * 100), rel=1e-12)


@pytest.mark.parametrize("dt", [1e-3, 2e-3, 1e-2])
def test_sensing_off_leaves_every_decision_unchanged(dt):
    scn = _scenario(dt)
    ctrls = [PD, FuzzyPD(ComputedTorquePD(kp=200.0, kd=200.0), rules="critical", e_max=1, de_max=1)]
    args = (scn.plants, scn.nominal, scn.reference, ctrls)
    kw = {"friction_velocity": scn.friction_velocity, "inertia": scn.path_inertia}
    old = estimate(*args, **kw)
    for sensing in (None, Sensing(), Sensing(torque_rate_limit=50.0), Sensing(velocity_cutoff=40.0)):
        new = estimate(*args, **kw, sensing=sensing)
        assert (new.ok, new.dt_max, new.message(), new.to_dict()) == (
            old.ok,
            old.dt_max,
            old.message(),
            old.to_dict(),
        )
        assert new.instability is None and new.radius is None and new.delay == 0 and new.sensor == 0.0
    rate = _scenario(dt, simulation={"dt": dt, "sensing": {"torque_rate_limit": 50.0}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert rate.check_step(ctrls, mode="warn").to_dict() == scn.check_step(ctrls, mode="warn").to_dict()
