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
    """Any experiment file's scenario sections tune the arm: a table4-v3 file's [requirements] are the
    tuner's requirements (and gains.json's), its [robust] is named as not used."""
    extra = "[requirements]\nphase_margin_min = 50.0\n\n[robust]\ndraws = 2\n\n"
    path = vendor_file(tmp_path, "ur5", "population = 4\nbudget = 8\n", extra=extra)
    path.write_text(path.read_text().replace('experiment = "table4-v2"', 'experiment = "table4-v3"'))
    out = tmp_path / "out"
    res = tune_file(path, out, figures=False)
    assert set(res.ignored) == {"experiment", "optimizer", "robust"}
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
