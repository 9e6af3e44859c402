"""``validate_results``: tuned controllers on MuJoCo (its own URDF compiler) beside armtune's kernel.

The disturbance-free scenario with the same friction model in both engines (viscous damping; the
Coulomb friction set to zero): the per-joint IAE must agree within 2 %.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.errors import ResultsError
from armtune.results.mujoco_loop import mujoco_plant, run_mujoco
from armtune.results.tunefile import read_tune_file, tune_file
from armtune.results.validate import (
    AGREEMENT,
    tuned_controllers,
    urdf_of,
    validate_results,
    validation_config,
)

from .conftest import vendor_file

#: The realistic loop of table4-v2: difference velocity through a 40 Hz second-order filter, 2 samples
#: of delay, 2 ms actuator lag.
SENSING = (
    '[simulation.sensing]\nvelocity = "difference"\nvelocity_cutoff = 40.0\nvelocity_order = 2\n'
    "delay = 2\nactuator_tau = 0.002\n\n"
)


@pytest.fixture(scope="module")
def xarm6_folder(tmp_path_factory):
    """An xArm6 tuned on the paper circle (10 s, the paper disturbance, the realistic loop)."""
    folder = tmp_path_factory.mktemp("xarm6")
    path = folder / "xarm6.toml"
    path.write_text(
        '[robot]\nname = "xarm6"\n\n[disturbance]\npreset = "paper"\n\n'
        + SENSING
        + '[tuning]\ncontroller = "fuzzy-pd"\nper_joint = false\npopulation = 4\nbudget = 8\n'
    )
    out = folder / "out"
    tune_file(path, out, figures=False)
    return out


@pytest.fixture(scope="module")
def panda_folder(tmp_path_factory):
    """A Panda (7 joints, fingers welded) tuned on a joint-space motion with the realistic loop."""
    folder = tmp_path_factory.mktemp("panda")
    path = vendor_file(folder, "panda", 'controller = "pd"\npopulation = 4\nbudget = 8\n', extra=SENSING)
    out = folder / "out"
    tune_file(path, out, figures=False)
    return out


@pytest.mark.parametrize("which", ["xarm6_folder", "panda_folder"])
def test_mujoco_agrees_with_armtune_within_two_percent(request, which):
    folder = request.getfixturevalue(which)
    res = validate_results(folder)
    n = 6 if which == "xarm6_folder" else 7
    assert res.joints == tuple(json.loads((folder / "gains.json").read_text())["robot"]["joints"])
    for row in res.armtune:
        assert res.armtune[row].shape == (n,) and np.all(res.armtune[row] > 0)
        np.testing.assert_array_less(np.abs(res.relative_difference(row)), AGREEMENT)
    assert res.agree
    page = (folder / "report.html").read_text()
    assert "Second simulator" in page and "IAE MuJoCo" in page
    rows = (folder / "validation.csv").read_text().splitlines()
    assert len(rows) == 1 + n + 1


def test_coulomb_friction_as_frictionloss_is_a_different_model(xarm6_folder):
    """With the Coulomb friction kept, MuJoCo's friction-loss constraint and armtune's smoothed law
    differ, and the validation says so instead of agreeing by construction."""
    res = validate_results(xarm6_folder, friction="coulomb", report=False)
    viscous = validate_results(xarm6_folder, report=False)
    assert res.worst > viscous.worst


def test_a_folder_whose_recorded_numbers_do_not_match_is_refused(tmp_path, xarm6_folder):
    import shutil

    copy = tmp_path / "edited"
    shutil.copytree(xarm6_folder, copy)
    gains = json.loads((copy / "gains.json").read_text())
    base = gains["controller"]["base"]  # a fuzzy-PD: its base gains
    base["kp"] = [v * 1.5 for v in base["kp"]]
    (copy / "gains.json").write_text(json.dumps(gains))
    with pytest.raises(ResultsError, match="rebuilt 'tuned' controller gives IAE"):
        validate_results(copy)


def test_folders_without_tuned_controllers_fail_in_one_line(tmp_path):
    with pytest.raises(ResultsError, match="does not exist"):
        tuned_controllers(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ResultsError, match=r"no config\.toml"):
        tuned_controllers(tmp_path / "empty")


def test_a_table4_v2_folder_validates(table4_v2_folder):
    res = validate_results(table4_v2_folder, report=False)
    assert set(res.armtune) == {"best fixed PD", "DBO-fuzzy-PD"}
    assert res.agree, res.markdown()


@pytest.mark.parametrize(
    "controller",
    [
        IndependentJointPD(kp=400.0, kd=20.0),
        IndependentJointPD(kp=400.0, kd=20.0, gravity_compensation=False),
        ComputedTorquePD(kp=400.0, kd=40.0, model_state="measured"),
        CascadePD(kp=20.0, kd=40.0),
    ],
    ids=["ij-pd-gravity", "ij-pd-plain", "ct-measured", "cascade"],
)
def test_every_torque_mode_agrees_on_the_panda(tmp_path, controller):
    """The compiled law's other branches (measured-state model, gravity compensation, none, cascade)
    on MuJoCo against armtune's kernel, the realistic loop on."""
    path = vendor_file(tmp_path, "panda", "", extra=SENSING)
    cfg, _ = read_tune_file(path)
    scenario = validation_config(cfg).build()
    plant = mujoco_plant(urdf_of(cfg), scenario.plants[0], dt=scenario.dt, frictionloss=False)
    ours = scenario.simulate([controller]).metric("IAE", total=False)[0]
    theirs = run_mujoco(scenario, controller, plant).metric("IAE")
    np.testing.assert_allclose(theirs, ours, rtol=AGREEMENT)


def test_a_table4_v1_folder_validates(tmp_path):
    from armtune.experiments.registry import shipped_config
    from armtune.results.runner import run_config

    cfg = shipped_config("table4").override(
        {
            "optimizer": {"population": 4, "iterations": 1},
            "robustness": {"seeds": 0},
            "output": {"figures": False},
        }
    )
    run_config(cfg, tmp_path / "t4")
    res = validate_results(tmp_path / "t4", report=False)
    assert list(res.armtune) == ["DBO-fuzzy-PD"]
    assert res.agree, res.markdown()
