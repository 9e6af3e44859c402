"""Your own arm from the CLI: ``config show table4``, a vendor URDF, a motion of its own, ``check``, ``run``.

A 6-joint (UR5) and a 7-joint (Franka Panda with its fingers locked) arm from example-robot-data,
each with a joint-space and a Cartesian motion, on a tiny budget, to a results folder with a report.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune.cli import app

from ._vendor import ARMS

runner = CliRunner()

MOTIONS = {
    ("ur5", "joint"): '[motion]\nkind = "sinusoid"\nduration = 2.0\namplitude = 0.2\n'
    "frequency = [0.5, 0.5, 0.4, 0.6, 0.5, 0.7]\nphase = 0.3\n",
    (
        "ur5",
        "cartesian",
    ): '[motion]\nkind = "cartesian"\nshape = "circle"\nsize = 0.08\nduration = 2.0\nplane = "yz"\n',
    ("panda", "joint"): '[motion]\nkind = "joint_via"\ntimes = [0.0, 1.0, 2.0]\nrelative = true\n'
    "points = [[0, 0, 0, 0, 0, 0, 0], [0.2, -0.1, 0.1, 0.2, 0.1, -0.1, 0.3], [0, 0, 0, 0, 0, 0, 0]]\n"
    "start_velocity = [0.1, 0, 0, 0, 0, 0, 0]\n",
    (
        "panda",
        "cartesian",
    ): '[motion]\nkind = "cartesian"\nshape = "figure_eight"\nsize = 0.06\nduration = 2.0\nplane = "xy"\n',
}


def _config(tmp_path, arm: str, motion: str) -> str:
    shown = runner.invoke(app, ["config", "show", "table4"])
    assert shown.exit_code == 0, shown.output
    spec = ARMS[arm]
    text = shown.output.replace('name = "xarm6"', f'name = "{spec.file}"')
    text = re.sub(r"^# tip_link =.*$", f'tip_link = "{spec.tip_link}"', text, flags=re.M)
    text = re.sub(r"^# ready =.*$", f"ready = {list(spec.ready)}", text, flags=re.M)
    text = re.sub(r"\[motion\]\n(?:.*\n)*?\n", MOTIONS[(arm, motion)] + "\n", text)
    for key, value in (("population", 4), ("iterations", 1), ("seeds", 0)):
        text = re.sub(rf"^{key} = \d+", f"{key} = {value}", text, count=1, flags=re.M)
    if (arm, motion) != ("panda", "cartesian"):
        text = text.replace("figures = true", "figures = false")
    path = tmp_path / "my.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.slow
@pytest.mark.parametrize(("arm", "motion"), list(MOTIONS))
def test_config_check_and_run_on_a_vendor_arm(tmp_path, arm, motion):
    path = _config(tmp_path, arm, motion)
    checked = runner.invoke(app, ["config", "check", path])
    assert checked.exit_code == 0, checked.output
    assert "a valid table4-v1 config" in checked.output
    out = tmp_path / "results"
    ran = runner.invoke(app, ["run", path, "--out", str(out), "-q"])
    assert ran.exit_code == 0, ran.output
    assert (out / "report.html").stat().st_size > 10_000
    scenario = json.loads((out / "metrics.json").read_text())["paper_scenario"]
    for row in ("PD", "fuzzy-PD", "DBO-fuzzy-PD"):
        iae = scenario[row]["IAE"]
        assert len(iae["joints"]) == len(ARMS[arm].ready)
        assert np.isfinite(iae["total"]) and iae["total"] > 0
    saved = (out / "config.toml").read_text()
    assert MOTIONS[(arm, motion)].splitlines()[1] in saved  # the motion kind was run as given
    if (arm, motion) == ("panda", "cartesian"):
        assert (out / "fig8_reference.png").is_file()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("size = 0.08", "size = 2.5"), "no reference motion: circle at t = 0 s: inverse kinematics failed"),
        (('tip_link = "tool0"', 'tip_link = "nowhere"'), "ur5_robot.urdf: tip_link 'nowhere' is not a link"),
    ],
)
def test_check_rejects_a_vendor_arm_what_run_would(tmp_path, edit, message):
    path = _config(tmp_path, "ur5", "cartesian")
    with open(path) as fh:
        text = fh.read()
    assert edit[0] in text
    with open(path, "w") as fh:
        fh.write(text.replace(*edit))
    checked = runner.invoke(app, ["config", "check", path])
    assert checked.exit_code == 2
    assert message in checked.output
    assert len(checked.output.strip().splitlines()) == 1
