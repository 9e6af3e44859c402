"""``tune_file``: a vendor arm's scenario file tuned at a tiny budget, written as gains.json and a report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtune.errors import ConfigError
from armtune.results.controllers import controller_from_record
from armtune.results.tunefile import read_tune_file, tune_file
from armtune.sim.scenario import ScenarioConfig

from .conftest import vendor_file


def _no_constants(name: str) -> None:
    raise AssertionError(f"gains.json holds {name}, which strict JSON does not allow")


KEYS = {"robot", "controller", "gains", "margins", "requirements", "tracking", "scenario", "seed", "versions"}


@pytest.mark.parametrize(("arm", "controller"), [("ur5", "pd"), ("panda", "fuzzy-pd")])
def test_tune_file_writes_gains_and_a_report_of_the_arm(tmp_path, arm, controller):
    path = vendor_file(tmp_path, arm, f'controller = "{controller}"\npopulation = 4\nbudget = 8\nseed = 3\n')
    out = tmp_path / "out"
    res = tune_file(path, out, figures=False)
    gains = json.loads((out / "gains.json").read_text(), parse_constant=_no_constants)  # strict JSON
    assert KEYS <= set(gains)
    robot = res.scenario.nominal
    n = robot.n
    assert n == (7 if arm == "panda" else 6)
    assert gains["robot"]["joints"] == list(robot.joint_names)
    assert list(gains["gains"]) == list(robot.joint_names)
    assert gains["seed"] == 3 and gains["scenario"]["fingerprint"] == res.scenario.fingerprint
    assert {v["kp"]["unit"] for v in gains["gains"].values()} == {"1/s^2"}
    assert len(gains["margins"]) == 3 * n
    assert gains["requirements"]["phase_margin_min_deg"] == 45.0
    # the recorded controller is the tuned one: rebuilt, it simulates to the recorded IAE
    ctrl = controller_from_record(gains["controller"])
    np.testing.assert_array_equal(ctrl.param_row(n), res.tuning.controller.param_row(n))
    iae = res.scenario.simulate([ctrl]).metric("IAE", total=False)[0]
    recorded = [r["IAE"] for r in gains["tracking"]["joints"]]
    np.testing.assert_allclose(iae, recorded, rtol=1e-12)
    # the folder speaks of this arm: its joint names, no paper columns
    for name in ("tune.md", "gains.csv", "margins.csv", "tracking.csv", "report.html"):
        text = (out / name).read_text()
        assert "paper" not in text.lower(), name
    md = (out / "tune.md").read_text()
    assert all(j in md for j in robot.joint_names)
    assert f"({n} joints)" in md
    assert res.ignored == ("experiment", "optimizer")


def test_the_resolved_config_reads_back_to_the_same_scenario(tmp_path):
    path = vendor_file(tmp_path, "ur5", "budget = 8\n")
    cfg, _ = read_tune_file(path)
    from armtune.results.tunefile import config_toml

    again = tmp_path / "again.toml"
    again.write_text(config_toml(cfg))
    cfg2, ignored = read_tune_file(again)
    assert ignored == ()
    assert cfg2.tuning == cfg.tuning
    assert ScenarioConfig.model_validate(cfg2.scenario_config().model_dump()) == cfg.scenario_config()


@pytest.mark.parametrize(
    ("tuning", "message"),
    [
        ('controller = "lqr"\n', 'tuning.controller = "lqr": must be one of'),
        ("budget = 2\n", "tuning.budget = 2: must be an integer >= 4"),
        ("kp_bounds = [5.0, 1.0]\n", "tuning.kp_bounds = [5.0, 1.0]: must be [lower, upper]"),
        ("populaton = 4\n", "tuning.populaton = 4: unknown field"),
    ],
)
def test_bad_tuning_sections_fail_in_one_line(tmp_path, tuning, message):
    path = vendor_file(tmp_path, "ur5", tuning)
    with pytest.raises(ConfigError) as err:
        read_tune_file(path)
    text = str(err.value)
    assert message in text and str(path) in text and "\n" not in text


def test_a_table4_v3_file_tunes_its_arm_with_its_requirements_and_names_what_it_does_not_use(tmp_path):
    """Any experiment file's scenario sections tune the arm: a table4-v3 file's [requirements] and
    [robust] are the tuner's (and gains.json's); its [optimizer] is named as not used."""
    extra = "[requirements]\nphase_margin_min = 50.0\n\n[robust]\ndraws = 2\n\n"
    path = vendor_file(tmp_path, "ur5", "population = 4\nbudget = 8\n", extra=extra)
    path.write_text(path.read_text().replace('experiment = "table4-v2"', 'experiment = "table4-v3"'))
    out = tmp_path / "out"
    res = tune_file(path, out, figures=False)
    assert set(res.ignored) == {"experiment", "optimizer"}
    assert res.tuning.robustness.draws == 2 and res.gains["robust"]["spec"]["draws"] == 2
    assert res.tuning.requirements.phase_margin_min == 50.0
    gains = json.loads((out / "gains.json").read_text(), parse_constant=_no_constants)
    req = gains["requirements"]
    assert req["phase_margin_min_deg"] == 50.0 and req["tuner"]["phase_margin_min"] == 50.0
    assert req["met"] == all(r["phase_margin_deg"] >= 50.0 and r["meets"] for r in gains["margins"])
    assert list(gains["gains"]) == list(res.scenario.nominal.joint_names)
    md = (out / "tune.md").read_text()
    assert "paper" not in md.lower() and "robust" in md


def test_requirements_off_is_recorded(tmp_path):
    path = vendor_file(
        tmp_path, "ur5", "population = 4\nbudget = 8\n", extra="[requirements]\nenabled = false\n\n"
    )
    res = tune_file(path, tmp_path / "out", figures=False)
    assert res.tuning.requirements is None
    req = json.loads((tmp_path / "out" / "gains.json").read_text(), parse_constant=_no_constants)[
        "requirements"
    ]
    assert req["enforced_by_tuner"] is False and req["phase_margin_min_deg"] == 45.0


def test_a_fuzzy_pds_margins_are_the_worst_over_its_scheduler(tmp_path):
    """The margins table of a fuzzy-PD is the worst over the factors its scheduler reaches: never
    better than the loop at its base gains (python-control's margins of that loop, independently)."""
    from armtune.analysis.stability import CASES, LoopParameters, analyse_loop, linearise

    path = vendor_file(tmp_path, "panda", 'controller = "fuzzy-pd"\npopulation = 4\nbudget = 8\nseed = 3\n')
    res = tune_file(path, tmp_path / "out", figures=False)
    sc, ctrl = res.scenario, res.tuning.controller
    lin = linearise(sc.plants[0], sc.reference, ctrl, nominal=sc.nominal)
    loop = LoopParameters.from_sensing(sc.options.sensing, sc.dt)
    kp, kd = ctrl.gains(lin.n)
    rows = {(r["joint"], r["case"]): r for r in res.gains["margins"]}
    lower = 0
    for j, name in enumerate(lin.joint_names):
        for c, case in enumerate(CASES):
            base = analyse_loop(float(kp[j]), float(kd[j]), lin.joint(j, c), loop, lin.law).phase_margin
            assert rows[name, case]["phase_margin_deg"] <= base + 1e-3
            lower += rows[name, case]["phase_margin_deg"] < base - 1e-3
    assert lower > 0  # the scheduler's corners are worse than its base gains somewhere


SENSING = (
    '[simulation.sensing]\nvelocity = "difference"\nvelocity_cutoff = 40.0\nvelocity_order = 2\n'
    "delay = 1\nactuator_tau = 0.001\n\n"
)
ROBUST = "[robust]\ndraws = 2\nmass_spread = 0.1\ndelay = [1, 2]\nfriction_scale = [0.5, 1.5]\nseed = 4\n\n"
FILTER = "[filter]\ncutoff_bounds = [20.0, 120.0]\n\n"


def _independent_margins(draw, ctrl, sensing):
    """Each joint and inertia case's (PM [deg], GM [dB]) by python-control on one draw's loop."""
    from armtune.analysis.stability import CASES, LoopParameters, analyse_loop, linearise

    sc = draw.scenario
    lin = linearise(draw.plant, sc.reference, ctrl, nominal=sc.nominal)
    loop = LoopParameters.from_sensing(sensing, sc.dt)
    kp, kd = ctrl.gains(lin.n)
    out = {}
    for j, name in enumerate(lin.joint_names):
        for c, case in enumerate(CASES):
            a = analyse_loop(float(kp[j]), float(kd[j]), lin.joint(j, c), loop, lin.law)
            out[name, case] = (a.stable, a.phase_margin, 20 * np.log10(a.gain_margin))
    return out


def test_a_tune_file_with_robust_draws_and_a_tuned_filter(tmp_path):
    """[robust] draws = 2 and [filter]: the cutoff is tuned inside its bounds, gains.json records it
    (in Hz) and the draws, and the margins hold on every draw by python-control's margins of each
    draw's own loop (its plant, its delay, the tuned filter), independently of the tuner's."""
    from types import SimpleNamespace

    from armtune.tuning.robust import RobustScenario

    path = vendor_file(
        tmp_path,
        "ur5",
        'controller = "pd"\nper_joint = false\npopulation = 6\nbudget = 18\nseed = 2\n',
        extra=SENSING + ROBUST + FILTER,
    )
    out = tmp_path / "out"
    res = tune_file(path, out, figures=False)
    assert res.ignored == ("experiment", "optimizer")
    gains = json.loads((out / "gains.json").read_text(), parse_constant=_no_constants)
    f = gains["velocity_filter"]
    assert f["tuned"] is True and f["cutoff"]["unit"] == "Hz" and f["order"] == 2
    assert f["cutoff_bounds"]["value"] == [20.0, 120.0]
    assert 20.0 <= f["cutoff"]["value"] <= 120.0
    assert f["cutoff"]["value"] == res.tuning.x[-1] == res.tuning.sensing.velocity_cutoff
    rob = gains["robust"]
    assert rob["spec"]["draws"] == 2 and rob["spec"]["delay"] == [1, 2] and len(rob["draws"]) == 2
    assert all(d["delay"] in (1, 2) and 0.5 <= d["friction_scale"] <= 1.5 for d in rob["draws"])
    assert res.tuning.robustness.draws == 2
    assert gains["requirements"]["met"] and gains["requirements"]["tuner_feasible"]
    # the margins on every draw, independently
    ctrl = controller_from_record(gains["controller"])
    tuned = res.scenario.with_options(sensing=res.tuning.sensing)
    draws = RobustScenario(tuned, res.tuning.robustness)
    recorded = {(r["draw"], r["joint"], r["case"]): r for r in rob["margins"]}
    assert len(recorded) == 2 * 6 * 3
    for k in range(2):
        s = tuned.options.sensing if draws.sensing is None else draws.sensing[k]
        assert s.delay == rob["draws"][k]["delay"] and s.velocity_cutoff == f["cutoff"]["value"]
        draw = SimpleNamespace(scenario=tuned, plant=draws.plants[k])
        for (name, case), (stable, pm, gm) in _independent_margins(draw, ctrl, s).items():
            r = recorded[k, name, case]
            assert stable and r["stable"]
            assert pm >= 45.0 - 0.05 and gm >= 6.0 - 0.05, (k, name, case, pm, gm)
            assert r["phase_margin_deg"] == pytest.approx(pm, abs=0.05)
            assert r["gain_margin_db"] == pytest.approx(gm, abs=0.05)
    # the worst over the draws is the margins table
    for r in gains["margins"]:
        per = [recorded[k, r["joint"], r["case"]]["phase_margin_deg"] for k in range(2)]
        assert r["phase_margin_deg"] == pytest.approx(min(per), abs=1e-9)
    # the tables say the cutoff and the draws
    md = (out / "tune.md").read_text()
    assert f"cutoff {f['cutoff']['value']:.4g} Hz (order 2), tuned within [20, 120] Hz" in md
    assert "## Robust draws" in md
    assert (out / "draws.csv").read_text().count("\n") == 3
    assert "Velocity filter: cutoff" in (out / "report.html").read_text()
    # what limits the gains is judged with the tuned filter: no requirement reported unmet
    assert not any("not met" in line for line in gains["requirements"]["active"])


def test_a_fixed_filter_is_recorded_as_the_scenarios(tmp_path):
    path = vendor_file(
        tmp_path,
        "ur5",
        'controller = "pd"\npopulation = 4\nbudget = 8\n',
        extra=SENSING + "[filter]\nenabled = false\n\n[requirements]\nenabled = false\n\n",
    )
    res = tune_file(path, tmp_path / "out", figures=False)
    f = res.gains["velocity_filter"]
    assert f == {
        "velocity": "difference",
        "tuned": False,
        "cutoff": {"value": 40.0, "unit": "Hz"},
        "order": 2,
    }
    assert res.gains["robust"] is None and res.tuning.sensing is None
    assert "cutoff 40 Hz (order 2), the scenario's (fixed)" in (tmp_path / "out" / "tune.md").read_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("[robust]\ndraws = 0\n\n", "robust.draws = 0: must be a number >= 1"),
        ('[robust]\nrisk = "worst"\n\n', 'robust.risk = "worst": must be one of'),
        ("[robust]\ndelay = [1]\n\n", "robust.delay = [1]"),
        ("[robust]\nmass_spread = 1.5\n\n", "robust.mass_spread = 1.5"),
        ("[filter]\ncutoff_bounds = [-1.0, 50.0]\n\n", "filter.cutoff_bounds"),
        ("[filter]\nnoise_weight = -1\n\n", "filter.noise_weight = -1"),
        ("[filter]\ncutof_bounds = [1, 2]\n\n", "filter.cutof_bounds = [1, 2]: unknown field"),
    ],
)
def test_bad_robust_and_filter_sections_fail_in_one_line(tmp_path, extra, message):
    path = vendor_file(tmp_path, "ur5", "budget = 8\n", extra=extra)
    with pytest.raises(ConfigError) as err:
        read_tune_file(path)
    text = str(err.value)
    assert message in text and str(path) in text and "\n" not in text


def test_a_tuned_filter_needs_a_differenced_velocity(tmp_path):
    path = vendor_file(tmp_path, "ur5", "budget = 8\n", extra=FILTER)
    with pytest.raises(ConfigError) as err:
        tune_file(path, tmp_path / "out", figures=False)
    text = str(err.value)
    assert "filter.enabled = true" in text and "simulation.sensing.velocity = 'difference'" in text
    assert "'noisy'" in text and str(path) in text and "\n" not in text
