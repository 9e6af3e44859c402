"""Robust draws that break margins (payload, delay, actuator lag, friction) and margins on every draw."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

import control
from armtune.analysis.margins import LOWEST_THETA
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.analysis.stability import linearise, loop_transfer
from armtune.cli import app
from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.errors import OptimizationError
from armtune.robot import mass_matrix, xarm6
from armtune.robot.mismatch import mass_mismatch_models
from armtune.robot.pinocchio import build_pinocchio
from armtune.sim.scenario import Scenario
from armtune.tuning import Cost, GainSpace, TuningProblem
from armtune.tuning.robust import Robustness, RobustScenario

from ..helpers import XARM_STEP, out_and_back_motion

SENSING = {
    "velocity": "difference",
    "velocity_cutoff": 40.0,
    "velocity_order": 2,
    "delay": 2,
    "actuator_tau": 0.002,
}
RANGES = {
    "payload_mass": (0.5, 2.0),
    "payload_offset": (0.02, 0.15),
    "delay": (1, 4),
    "actuator_tau": (0.001, 0.006),
    "friction_scale": (0.5, 2.0),
}
# main before the ranges existed: the CVaR_0.5 cost and the constraints of [[500, 40], [900, 70]] on
# Robustness(draws=3, mass_spread=0.2, seed=4, risk="cvar", alpha=0.5), IAE + 1e-7 torque rate
TODAY_COST = "0x1.08a8db9bab031p-4 0x1.5d979633ab2a5p-5"
TODAY_G = (
    "0x0.0p+0 -0x1.af92f97e33cfap-4 -0x1.3240ea943263bp+0 0x0.0p+0 0x1.ce687425abb06p-2 -0x1.84b65f6866cd0p-2"
)
runner = CliRunner()


@pytest.fixture(scope="module")
def scenario():
    arm = xarm6(armature=0.05)
    motion = out_and_back_motion(arm.configurations["ready"], XARM_STEP, 0.5)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))
    plant = xarm6(armature=0.05, friction=True).replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 0.05))
    sc = Scenario(plant=plant, nominal=arm, reference=motion, disturbance=dist, seeds={"disturbance": 0})
    return sc.with_options(sensing=SENSING)


def _hex(text: str) -> np.ndarray:
    return np.array([float.fromhex(x) for x in text.split()])


def test_without_ranges_the_robust_cost_and_constraints_are_todays_bit_for_bit(scenario):
    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    rob = Robustness(draws=3, mass_spread=0.2, seed=4, risk="cvar", alpha=0.5)
    problem = TuningProblem(
        scenario, space, Cost("IAE", torque_rate_weight=1e-7), robust=rob, requirements=Requirements()
    )
    f, g = problem.evaluate(np.array([[500.0, 40.0], [900.0, 70.0]]))
    np.testing.assert_array_equal(f, _hex(TODAY_COST))
    np.testing.assert_array_equal(g.ravel(), _hex(TODAY_G))
    assert problem.robust.sensing is None and rob.to_dict() == {
        "draws": 3,
        "mass_spread": 0.2,
        "preset": "paper",
        "seed": 4,
        "risk": "cvar",
        "alpha": 0.5,
    }


def test_each_draw_takes_the_documented_values_and_the_batch_is_each_draw_alone(scenario):
    K, seed, spread = 3, 7, 0.1
    rob = Robustness(draws=K, mass_spread=spread, seed=seed, **RANGES)
    rs = RobustScenario(scenario, rob)
    masses = mass_mismatch_models(scenario.plant, np.random.SeedSequence(seed).spawn(K), spread=spread)
    for k in range(K):
        u = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k, 0))).random(5)
        expect = {
            "payload_mass": 0.5 + 1.5 * u[0],
            "payload_offset": 0.02 + 0.13 * u[1],
            "delay": 1 + int(np.floor(4 * u[2])),
            "actuator_tau": 0.001 + 0.005 * u[3],
            "friction_scale": 0.5 + 1.5 * u[4],
        }
        assert rs.samples[k] == pytest.approx(expect, rel=1e-15)
        p = rs.plants[k]
        assert p.masses[-1] == pytest.approx(masses[k].masses[-1] + expect["payload_mass"], rel=1e-14)
        np.testing.assert_array_equal(p.masses[:-1], masses[k].masses[:-1])
        np.testing.assert_allclose(p.viscous, scenario.plant.viscous * expect["friction_scale"], rtol=1e-15)
        np.testing.assert_allclose(p.coulomb, scenario.plant.coulomb * expect["friction_scale"], rtol=1e-15)
        s = rs.sensing[k]
        assert (s.delay, s.actuator_tau) == (expect["delay"], expect["actuator_tau"])
        assert (s.velocity_cutoff, s.velocity_order) == (40.0, 2)
        assert (rs.loops[k].delay, rs.loops[k].actuator_tau) == (s.delay, s.actuator_tau)
    assert len({s.delay for s in rs.sensing}) > 1  # the draws differ in delay
    one = RobustScenario(scenario, Robustness(draws=1, mass_spread=spread, seed=seed, **RANGES))
    assert one.samples[0] == rs.samples[0]  # a draw does not depend on K
    ctrls = [ComputedTorquePD(kp=500.0, kd=40.0), ComputedTorquePD(kp=300.0, kd=30.0)]
    res = rs.simulate(ctrls)
    iae = res.metric("IAE").reshape(2, K)
    for k in range(K):
        alone = rs.draw(k).simulate(ctrls)
        assert alone.sensing == rs.sensing[k]
        np.testing.assert_array_equal(iae[:, k], alone.metric("IAE"))
    assert np.ptp(iae, axis=1).min() > 1e-3 * iae.min()


def test_a_payload_draws_mass_matrix_is_pinocchios_with_the_payload_body_added(scenario):
    K, seed = 3, 2
    rs = RobustScenario(
        scenario,
        Robustness(draws=K, mass_spread=0.1, seed=seed, payload_mass=(1.0, 3.0), payload_offset=(0.05, 0.2)),
    )
    masses = mass_mismatch_models(scenario.plant, np.random.SeedSequence(seed).spawn(K), spread=0.1)
    rng = np.random.default_rng(0)
    for k in range(K):
        robot = masses[k]
        model = build_pinocchio(robot)
        flange = pin.SE3(robot.flange[:3, :3].copy(), robot.flange[:3, 3].copy())
        m, off = rs.samples[k]["payload_mass"], rs.samples[k]["payload_offset"]
        model.appendBodyToJoint(
            model.njoints - 1, pin.Inertia(m, np.array([0.0, 0.0, off]), np.zeros((3, 3))), flange
        )
        data = model.createData()
        for _ in range(4):
            q = rng.uniform(-2.0, 2.0, 6)
            np.testing.assert_allclose(
                mass_matrix(rs.plants[k], q), pin.crba(model, data, q), rtol=1e-12, atol=1e-12
            )
        assert not np.allclose(mass_matrix(rs.plants[k], q), mass_matrix(robot, q), rtol=1e-3)


def _python_control(L: control.StateSpace, dt: float) -> tuple[float, float]:
    """python-control's (GM, PM) of the exact response on a dense grid (as tests/analysis/test_margins)."""
    om = np.geomspace(LOWEST_THETA / dt, (1.0 - 1e-9) * math.pi / dt, 3000)
    mag, phase, _ = control.frequency_response(L, om)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, _, _ = control.stability_margins((mag, np.degrees(phase), om))
    return float(gm), float(pm)


def _close(mine: float, ref: float, rtol: float = 1e-6) -> bool:
    if math.isinf(ref) or math.isinf(mine):
        return mine == ref
    return abs(mine - ref) <= rtol * max(abs(ref), 1e-12)


def test_each_draws_margins_are_python_controls_of_that_draws_loop_and_the_worst_draw_binds(scenario):
    K = 4
    rob = Robustness(draws=K, mass_spread=0.1, seed=3, preset="none", **RANGES)
    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    problem = TuningProblem(scenario, space, robust=rob, requirements=Requirements())
    rs, checks = problem.robust, problem.checks
    kp, kd = 400.0, 35.0
    ctrl = ComputedTorquePD(kp=kp, kd=kd)
    m = checks.margins([ctrl])
    assert m.phase_margin.shape == (1, 1, K, 6, 3)
    for k in range(K):
        lin = linearise(rs.plants[k], scenario.reference, ctrl, nominal=scenario.nominal)
        for j in (0, 2, 5):
            for c, case in ((0, "min"), (2, "max")):
                gm, pm = _python_control(loop_transfer(kp, kd, lin.joint(j, case), rs.loops[k]), scenario.dt)
                assert _close(float(m.phase_margin[0, 0, k, j, c]), pm), (k, j, case)
                assert _close(float(m.gain_margin[0, 0, k, j, c]), gm), (k, j, case)
    pm_draw = m.phase_margin[0, 0].min(axis=(1, 2))
    assert np.ptp(pm_draw) > 1.0  # the draws' delays and lags move the margins by degrees
    _, G = problem.evaluate(np.array([[kp, kd]]))
    np.testing.assert_array_equal(G, Requirements().violations(m, joint_axis=3))
    nominal = LoopRequirements(Requirements(), scenario, space.template).violations([ctrl])
    assert G[0, 1] > nominal[0, 1]  # the worst draw is worse than the nominal loop


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"delay": (1.5, 2)}, "robust delay = .*whole samples from 0 to 100"),
        ({"delay": (0, 101)}, "whole samples from 0 to 100"),
        (
            {"payload_mass": (2.0, 1.0)},
            r"robust payload_mass = \(2.0, 1.0\): need finite 0 <= low <= high \[kg\]",
        ),
        ({"actuator_tau": (-1e-3, 1e-3)}, r"need finite 0 <= low <= high \[s\]"),
        ({"friction_scale": 3.0}, r"robust friction_scale = 3.0: give a range \(low, high\)"),
        ({"payload_offset": (0.0, 0.1)}, "payload_offset needs a payload_mass range"),
    ],
)
def test_bad_ranges_are_refused_in_one_line(kwargs, match):
    with pytest.raises(OptimizationError, match=match):
        Robustness(**kwargs)


def test_cli_range_flags_are_checked_in_one_line(tmp_path):
    args = ["tune", "--controller", "pd", "--budget", "8", "--population", "4", "--out", str(tmp_path)]
    bad = runner.invoke(app, [*args, "--robust", "2", "--delay-range", "1,x"])
    assert bad.exit_code == 2 and "robust delay = '1,x': give two numbers 'low,high'" in bad.output
    bad = runner.invoke(app, [*args, "--robust", "2", "--lag-range", "0.004,0.001"])
    assert bad.exit_code == 2 and "robust actuator_tau = (0.004, 0.001)" in " ".join(bad.output.split())
    assert "Traceback" not in bad.output
