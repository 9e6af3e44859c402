"""The velocity filter's cutoff as a design variable: the noise it passes, its own margins, off = today."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

import control
from armtune.analysis.margins import LOWEST_THETA
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.analysis.stability import linearise, loop_transfer
from armtune.control import ComputedTorquePD, IndependentJointPD
from armtune.disturbances import Disturbance, make_disturbance
from armtune.errors import OptimizationError
from armtune.motion import via_point_spline
from armtune.robot import xarm6
from armtune.sim import Sensing, simulate
from armtune.sim.scenario import Scenario
from armtune.tuning import Cost, GainSpace, TuningProblem, tune
from armtune.tuning.robust import Robustness
from armtune.tuning.velocity_filter import FilterDesign, encoder_noise_variance, velocity_noise_gain

from ..helpers import XARM_STEP, out_and_back_motion

DT = 1e-3
SENSING = {
    "velocity": "difference",
    "velocity_cutoff": 40.0,
    "velocity_order": 2,
    "delay": 2,
    "actuator_tau": 0.002,
}
# main before the filter variable existed: IAE + 1e-7 torque rate and the constraints of
# [[500, 40], [900, 70]] on the scenario below, requirements on
TODAY_COST = "0x1.0c70d47ff53e3p-4 0x1.6120c8582c9d2p-5"
TODAY_G = (
    "0x0.0p+0 -0x1.797082db2e16cp-4 -0x1.2419ae6fa3249p+0 0x0.0p+0 0x1.1208a037965aap-1 -0x1.4c140dc416698p-2"
)


@pytest.fixture(scope="module")
def scenario():
    arm = xarm6(armature=0.05)
    motion = out_and_back_motion(arm.configurations["ready"], XARM_STEP, 0.5, dt=DT)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=DT, rng=np.random.default_rng(0))
    plant = xarm6(armature=0.05, friction=True).replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 0.05))
    sc = Scenario(plant=plant, nominal=arm, reference=motion, disturbance=dist, seeds={"disturbance": 0})
    return sc.with_options(sensing=SENSING)


def _hex(text: str) -> np.ndarray:
    return np.array([float.fromhex(x) for x in text.split()])


def test_first_order_gain_is_the_closed_form():
    for fc in (5.0, 40.0, 150.0):
        p = math.exp(-2 * math.pi * fc * DT)
        a = 1.0 - p
        assert velocity_noise_gain(fc, 1, DT) == pytest.approx(2 * a * a / ((1 + p) * DT * DT), rel=1e-12)
    assert velocity_noise_gain(0.0, 2, DT) == 2.0 / DT**2
    assert velocity_noise_gain(40.0, 0, DT) == 2.0 / DT**2


def test_velocity_noise_variance_is_a_long_monte_carlo_of_the_simulated_estimate():
    """A still arm (huge armature) whose encoder reads white noise plus quantisation: the kernel's
    velocity estimate, read off a velocity-only PD's torque, has the closed-form variance."""
    arm = xarm6()
    heavy = arm.replace(armature=np.full(6, 1e12))
    q0 = arm.configurations["ready"]
    T = 40001
    ref = via_point_spline(np.array([0.0, (T - 1) * DT]), np.stack([q0, q0]), dt=DT)
    sigma, quantum = 2e-4, 3e-4
    noise = np.random.default_rng(1).normal(scale=sigma, size=(T, 6))
    dist = Disturbance.from_parts(T=T, n=6, dt=DT, q_noise=noise, q_quantum=np.full(6, quantum))
    var_q = encoder_noise_variance(dist, 6)
    np.testing.assert_allclose(var_q, noise.var(axis=0) + quantum**2 / 12, rtol=1e-12)
    ctrl = IndependentJointPD(kp=0.0, kd=1.0, gravity_compensation=False)
    for k, cutoffs in ((1, (10.0, 150.0)), (2, (40.0, 120.0))):
        sensing = [Sensing(velocity="difference", velocity_cutoff=fc, velocity_order=k) for fc in cutoffs]
        res = simulate(heavy, ref, [ctrl] * 2, disturbance=dist, sensing=sensing, record=True)
        assert res.status == ("ok",) * 2
        for b, fc in enumerate(cutoffs):
            v = -res.tau[b, 200:-1]  # past the filter's start-up
            expected = var_q * velocity_noise_gain(fc, k, DT)
            np.testing.assert_allclose(v.var(axis=0).mean(), expected.mean(), rtol=0.03)
    design = FilterDesign(order=2, noise_weight=0.5)
    kd = np.array([[1.0, 2, 3, 4, 5, 6]])
    by_hand = 0.5 * velocity_noise_gain(40.0, 2, DT) * np.sum(kd**2 * var_q)
    assert design.noise(kd, np.array([40.0]), var_q, DT)[0] == pytest.approx(by_hand, rel=1e-14)


def test_without_the_filter_every_number_is_todays(scenario):
    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    problem = TuningProblem(
        scenario, space, Cost("IAE", torque_rate_weight=1e-7), requirements=Requirements()
    )
    f, g = problem.evaluate(np.array([[500.0, 40.0], [900.0, 70.0]]))
    np.testing.assert_array_equal(f, _hex(TODAY_COST))
    np.testing.assert_array_equal(g.ravel(), _hex(TODAY_G))
    assert space.dim(6) == 2 and space.names(6) == ("kp", "kd") and problem.encoder_variance is None


def _python_control(L: control.StateSpace, dt: float) -> tuple[float, float]:
    om = np.geomspace(LOWEST_THETA / dt, (1.0 - 1e-9) * math.pi / dt, 3000)
    mag, phase, _ = control.frequency_response(L, om)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, _, _ = control.stability_margins((mag, np.degrees(phase), om))
    return float(gm), float(pm)


@pytest.mark.parametrize("robust", [None, Robustness(draws=2, mass_spread=0.1, seed=1, delay=(1, 3))])
def test_each_candidate_is_simulated_and_checked_with_its_own_filter(scenario, robust):
    design = FilterDesign(cutoff_bounds=(5.0, 150.0), order=1, noise_weight=1e-2)
    space = GainSpace(
        ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0), velocity_filter=design
    )
    assert space.dim(6) == 3 and space.names(6) == ("kp", "kd", "f_c")
    np.testing.assert_array_equal(space.bounds(6)[0], [0.0, 0.0, 5.0])
    cost = Cost("IAE", torque_rate_weight=1e-7)
    problem = TuningProblem(scenario, space, cost, robust=robust, requirements=Requirements())
    X = np.array([[500.0, 40.0, 20.0], [500.0, 40.0, 120.0]])
    f, G = problem.evaluate(X)
    var_q = encoder_noise_variance(scenario.disturbance if robust is None else problem.robust.disturbance, 6)
    for i, x in enumerate(X):
        own = Sensing(**{**SENSING, "velocity_cutoff": x[2], "velocity_order": 1})
        alone = scenario.with_options(sensing=own)
        ctrl = ComputedTorquePD(kp=x[0], kd=x[1])
        noise = 1e-2 * velocity_noise_gain(x[2], 1, DT) * np.sum(x[1] ** 2 * var_q)
        if robust is None:
            plain = cost(alone.simulate([ctrl]))[0]
            checks = LoopRequirements(Requirements(), alone, ctrl)
        else:
            plain = TuningProblem(alone, GainSpace(ComputedTorquePD()), cost, robust=robust).evaluate(
                x[None, :2]
            )
            plain = plain[0][0]
            loops = [replace(lp, velocity_cutoff=x[2], velocity_order=1) for lp in problem.robust.loops]
            checks = LoopRequirements(Requirements(), alone, ctrl, problem.robust.plants, loops)
        assert noise > 0.0
        assert f[i] == pytest.approx(plain + noise, rel=1e-13)
        np.testing.assert_allclose(G[i], checks.violations([ctrl])[0], rtol=1e-12, atol=1e-15)
    assert not np.allclose(G[0], G[1])  # the cutoff moves the margins
    if robust is None:
        m = problem.checks.margins(problem.controllers(X), [(x[2], 1) for x in X])
        ctrl = ComputedTorquePD(kp=500.0, kd=40.0)
        lin = linearise(scenario.plants[0], scenario.reference, ctrl, nominal=scenario.nominal)
        for i, x in enumerate(X):
            loop = replace(problem.checks.loop, velocity_cutoff=x[2], velocity_order=1)
            for j in (0, 3):
                gm, pm = _python_control(loop_transfer(500.0, 40.0, lin.joint(j, "median"), loop), DT)
                assert abs(m.phase_margin[i, 0, 0, j, 1] - pm) <= 1e-6 * abs(pm)
                assert abs(m.gain_margin[i, 0, 0, j, 1] - gm) <= 1e-6 * abs(gm)


def test_tune_with_the_filter_returns_its_cutoff_and_meets_the_requirements(scenario):
    design = FilterDesign(cutoff_bounds=(10.0, 150.0), order=2)
    space = GainSpace(
        ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0), velocity_filter=design
    )
    res = tune(scenario, space, rng=np.random.default_rng(3), population=8, iterations=3, seed=3)
    assert res.names[-1] == "f_c" and 10.0 <= res.x[-1] <= 150.0
    assert res.sensing.velocity_cutoff == res.x[-1] and res.sensing.velocity_order == 2
    assert res.as_dict()["sensing"]["velocity_cutoff"] == res.x[-1]
    assert res.feasible
    m = LoopRequirements(Requirements(), scenario.with_options(sensing=res.sensing), res.controller).margins(
        [res.controller]
    )
    assert m.phase_margin.min() >= 45.0 - 1e-9 and np.abs(m.gain_margin_db).min() >= 6.0 - 1e-9


def test_bad_filter_designs_and_loops_are_refused(scenario):
    for kwargs, match in (
        ({"cutoff_bounds": (0.0, 10.0)}, "need finite 0 < low < high"),
        ({"cutoff_bounds": (50.0, 10.0)}, "need finite 0 < low < high"),
        ({"order": 3}, "order = 3: use 1 or 2"),
        ({"noise_weight": -1.0}, "noise_weight = -1.0"),
    ):
        with pytest.raises(OptimizationError, match=match):
            FilterDesign(**kwargs)
    space = GainSpace(ComputedTorquePD(), velocity_filter=FilterDesign())
    noisy = scenario.with_options(sensing={"delay": 1})
    with pytest.raises(OptimizationError, match="velocity = 'difference'"):
        TuningProblem(noisy, space, requirements=None)
