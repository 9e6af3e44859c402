"""The CLI of the deploy path: ``armtune tune FILE``, ``armtune validate``, ``armtune export``."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from armtune.cli import app

from .conftest import vendor_file

runner = CliRunner()


@pytest.fixture(scope="module")
def ur5_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    path = vendor_file(folder, "ur5", 'controller = "pd"\npopulation = 4\nbudget = 8\n')
    out = folder / "out"
    ran = runner.invoke(app, ["tune", str(path), "--out", str(out)])
    return path, out, ran


def test_tune_file_prints_the_arms_gains_and_writes_the_folder(ur5_run):
    _, out, ran = ur5_run
    assert ran.exit_code == 0, ran.output
    gains = json.loads((out / "gains.json").read_text())
    for joint in gains["robot"]["joints"]:
        assert joint in ran.output
    assert "paper" not in ran.output.lower()
    assert "not used from" in ran.output and "optimizer" in ran.output
    assert (out / "report.html").is_file()


def test_tune_file_with_a_flag_of_the_file_fails_in_one_line(ur5_run):
    path, out, _ = ur5_run
    ran = runner.invoke(app, ["tune", str(path), "--controller", "pd", "--out", str(out / "x")])
    assert ran.exit_code == 2
    assert "--controller is set by the file's [tuning] section" in ran.output
    assert len(ran.output.strip().splitlines()) == 1


def test_tune_file_with_a_bad_value_fails_in_one_line(tmp_path):
    path = vendor_file(tmp_path, "ur5", "budget = 2\n")
    ran = runner.invoke(app, ["tune", str(path), "--out", str(tmp_path / "out")])
    assert ran.exit_code == 2
    assert "tuning.budget = 2: must be an integer >= 4" in ran.output
    assert "Traceback" not in ran.output


def test_validate_and_export_the_tuned_folder(ur5_run):
    _, out, _ = ur5_run
    ran = runner.invoke(app, ["validate", str(out)])
    assert ran.exit_code == 0, ran.output
    assert "agree within 2 %" in ran.output and "shoulder_pan_joint" in ran.output
    for fmt, suffix in (("ros2-control", "_controller.yaml"), ("mujoco", ".xml"), ("json", ".json")):
        ran = runner.invoke(app, ["export", str(out), "--format", fmt])
        assert ran.exit_code == 0, ran.output
        assert (out / "export" / f"tuned{suffix}").is_file()
    import mujoco
    import yaml

    model = mujoco.MjModel.from_xml_path(str(out / "export" / "tuned.xml"))
    assert model.nu == 3 * 6 and model.nv == 6
    params = yaml.safe_load((out / "export" / "tuned_controller.yaml").read_text())
    assert params["joint_trajectory_controller"]["ros__parameters"]["joints"][0] == "shoulder_pan_joint"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["export", "{out}", "--format", "urdf"], "--format 'urdf': must be one of"),
        (["validate", "{out}/missing"], "does not exist"),
        (["validate", "{out}", "--friction", "none"], "friction = 'none': must be"),
    ],
)
def test_bad_validate_and_export_input_fails_in_one_line(ur5_run, args, message):
    _, out, _ = ur5_run
    ran = runner.invoke(app, [a.format(out=out) for a in args])
    assert ran.exit_code == 2
    assert message in ran.output
    assert len(ran.output.strip().splitlines()) == 1
