"""The Scenario: built from one ScenarioConfig, equal to the hand-built Table 4 scenario, fingerprinted."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from armtune.config_files import validate
from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.errors import ConfigError
from armtune.motion import paper_circle
from armtune.motion.kinds import DEFAULT_KIND, MotionSpec, PaperCircleMotion, kinds
from armtune.robot import load_robot
from armtune.sim import simulate
from armtune.sim.scenario import (
    Scenario,
    ScenarioConfig,
    SimulationSection,
    digest,
    identity_difference,
)
from armtune.sim.sensing import Sensing


@pytest.fixture(scope="module")
def built():
    return ScenarioConfig().build()


def test_default_config_is_the_hand_built_table4_scenario(built):
    nominal = load_robot("xarm6", armature=0.05)
    plant = nominal.replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 1.0))
    motion = paper_circle(nominal, duration=10.0, n_via=11, dt=1e-3)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))
    by_hand = Scenario(plant, nominal, motion, dist, seeds={"disturbance": 0})
    assert by_hand.identity() == built.identity()
    np.testing.assert_array_equal(built.reference.q, motion.q)
    np.testing.assert_array_equal(built.disturbance.wrench, dist.wrench)
    pd = ComputedTorquePD(kp=100.0, kd=20.0)
    direct = simulate(plant, motion, [pd], nominal=nominal, disturbance=dist, record=False)
    res = built.simulate([pd])
    assert res.metric("IAE")[0] == direct.metric("IAE")[0]  # bit for bit
    assert res.seed == 0 and direct.seed is None  # the scenario passes its seed through


def test_fingerprint_is_stable_and_each_part_changes_it(built):
    again = ScenarioConfig().build()
    assert again.fingerprint == built.fingerprint and len(built.fingerprint) == 64
    cases = {
        "disturbance seed 0 -> 4": {"disturbance": {"seed": 4}},
        "disturbance": {"disturbance": {"preset": "none"}},
        "plant": {"plant": {"viscous": 0.5}},
        "plant, nominal": {"robot": {"armature": 0.06}},
        "motion": {"motion": {"n_via": 9}},
        "simulation": {"simulation": {"friction_velocity": 0.02}},
    }
    for what, change in cases.items():
        other = ScenarioConfig.model_validate(change).build()
        assert other.fingerprint != built.fingerprint
        assert identity_difference(built.identity(), other.identity()) == what
    assert identity_difference(built.identity(), again.identity()) == ""
    # a step change moves motion, disturbance and simulation options alike
    coarse = ScenarioConfig.model_validate({"simulation": {"dt": 2e-3}}).build()
    assert identity_difference(built.identity(), coarse.identity()) == "motion, disturbance"


def test_digest_sees_every_bit():
    a = np.linspace(0.0, 1.0, 7)
    b = a.copy()
    b[3] = np.nextafter(b[3], 2.0)
    assert digest(a) == digest(a.copy()) != digest(b)
    assert digest(a) != digest(a.astype(np.float32)) and digest((1, 2)) != digest((2, 1))
    assert digest(ComputedTorquePD(kp=1.0)) != digest(ComputedTorquePD(kp=1.0, model_state="measured"))
    with pytest.raises(TypeError, match="cannot fingerprint"):
        digest(object())


def test_every_simulation_option_is_declared_once_and_reaches_the_request(built):
    """A simulator option is one field of [simulation]: simulate repeats none of them as a parameter
    (no second default) and takes each as a keyword, validated by the section itself."""
    from armtune.sim.request import prepare

    params = inspect.signature(simulate).parameters
    options = set(SimulationSection.model_fields) - {"dt"}
    assert not options & set(params)
    changed = {
        "integrator": "rk4_sdirk2",
        "substeps": 3,
        "friction_velocity": 0.02,
        "error_bound": 1.5,
        "limit_margin": 0.2,
        "sensing": Sensing(delay=1),
        "step_check": "warn",
    }
    assert set(changed) == options
    req = prepare(built.plant, built.reference, [ComputedTorquePD()], **changed)
    assert {k: getattr(req.options, k) for k in changed} == changed
    assert req.options.dt == built.dt
    defaults = prepare(built.plant, built.reference, [ComputedTorquePD()]).options
    assert defaults == SimulationSection(dt=built.dt)


def test_options_reach_the_simulation(built):
    strict = built.with_options(error_bound=1e-4)
    res = strict.simulate([ComputedTorquePD(kp=100.0, kd=20.0)])
    assert res.status == ("error_bound",)
    assert built.simulate([ComputedTorquePD(kp=100.0, kd=20.0)]).status == ("ok",)
    euler = built.with_options(integrator="semi_implicit_euler")
    assert euler.simulate([ComputedTorquePD()]).integrator == "semi_implicit_euler"


def test_motion_kinds_and_the_default_kind():
    assert DEFAULT_KIND in kinds() and kinds()[DEFAULT_KIND] is PaperCircleMotion
    assert all(issubclass(c, MotionSpec) for c in kinds().values())
    cfg = ScenarioConfig.model_validate({"motion": {"n_via": 9}})
    assert cfg.motion == PaperCircleMotion(n_via=9)
    with pytest.raises(
        ConfigError, match=r"^config x: motion\.kind = \"spiral\": must be one of 'paper_circle'"
    ):
        validate(ScenarioConfig, {"motion": {"kind": "spiral"}}, "x", None)
    with pytest.raises(
        ConfigError, match=r"^config x: motion\.n_vias = 3: unknown field; allowed: kind, duration"
    ):
        validate(ScenarioConfig, {"motion": {"n_vias": 3}}, "x", None)
    with pytest.raises(ConfigError, match=r"^config x: motion\.n_via = 2: must be an integer >= 3$"):
        validate(ScenarioConfig, {"motion": {"n_via": 2}}, "x", None)
    with pytest.raises(ConfigError, match=r"^config x: motion\.dt = 0\.01: moved to \[simulation\] dt$"):
        validate(ScenarioConfig, {"motion": {"dt": 0.01}}, "x", None)


def test_impossible_motion_is_one_config_error():
    cfg = ScenarioConfig.model_validate({"motion": {"duration": 2.0}})
    with pytest.raises(
        ConfigError, match=r'^robot\.name = "xarm6", motion\.duration = 2\.0, motion\.n_via = 11: no'
    ):
        cfg.build()


def test_step_of_the_options_must_match_the_reference(built):
    with pytest.raises(
        ConfigError, match=r"simulation\.dt = 0\.002 but the reference is sampled every 0\.001"
    ):
        Scenario(built.plant, built.nominal, built.reference, simulation=SimulationSection(dt=2e-3))
    assert Scenario(built.plant, built.nominal, built.reference).options.dt == 1e-3


def test_limit_margin_is_one_declaration_that_reaches_the_kernel(built):
    """[simulation] limit_margin was added as one field of SimulationSection and nothing else."""
    weak = [ComputedTorquePD(kp=5.0, kd=1.0)]
    tight = built.simulate(weak)
    loose = built.with_options(limit_margin=1.0).simulate(weak)
    assert tight.status == ("limit_violated",) and loose.status == ("error_bound",)
    assert tight.fail_step[0] < loose.fail_step[0]
    cfg = ScenarioConfig.model_validate({"simulation": {"limit_margin": 1.0}})
    assert identity_difference(built.identity(), cfg.build().identity()) == "simulation"
    with pytest.raises(ConfigError, match=r"simulation\.limit_margin = -1\.0: must be a number > 0"):
        validate(ScenarioConfig, {"simulation": {"limit_margin": -1.0}}, "x", None)


def test_sensing_is_a_simulation_option_from_the_file_to_the_kernel(built, tmp_path):
    from armtune.experiments.registry import load_config, to_toml
    from armtune.experiments.table4 import Table4Config

    cfg = Table4Config().override({"simulation": {"sensing": {"delay": 2, "velocity": "difference"}}})
    assert cfg.simulation.sensing == Sensing(velocity="difference", delay=2)
    path = tmp_path / "s.toml"
    path.write_text(to_toml(cfg))
    assert "[simulation.sensing]" in path.read_text() and load_config(path) == cfg
    delayed = cfg.build()
    assert identity_difference(built.identity(), delayed.identity()) == "simulation"
    pd = [ComputedTorquePD(kp=100.0, kd=20.0)]
    a, b = built.simulate(pd), delayed.simulate(pd)
    assert b.metric("IAE")[0] != a.metric("IAE")[0]
    direct = simulate(
        delayed.plant,
        delayed.reference,
        pd,
        record=False,
        sensing=Sensing(velocity="difference", delay=2),
        nominal=delayed.nominal,
        disturbance=delayed.disturbance,
        seed=0,
    )
    assert direct.metric("IAE")[0] == b.metric("IAE")[0]
    for bad, message in (
        (
            {"delay": -1},
            "simulation.sensing = a table: sensing.delay must be an integer from 0 to 100 [samples]",
        ),
        ({"dealy": 1}, "simulation.sensing = a table: unknown field 'dealy'; allowed: velocity"),
        (3, "simulation.sensing = 3: must be a table ([simulation.sensing] with keys velocity"),
    ):
        with pytest.raises(ConfigError, match=re.escape(message)):
            validate(ScenarioConfig, {"simulation": {"sensing": bad}}, "x", None)
