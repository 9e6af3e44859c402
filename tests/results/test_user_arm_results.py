"""Results about the user's arm: a 7-joint xArm7 run prints no paper column anywhere and names its
joint count and motion; the paper's scenario is told by its config sections, not the robot's name."""

from __future__ import annotations

import json
import re
from importlib import metadata

import pytest
from typer.testing import CliRunner

from armtune.cli import app
from armtune.experiments.paper import is_paper_scenario
from armtune.experiments.registry import load_config, shipped_config
from tests.robot._vendor import robots_dir

try:
    metadata.distribution("example-robot-data")
except metadata.PackageNotFoundError:  # pragma: no cover - the dev extra installs it
    pytest.skip("the xArm7 comes from example-robot-data", allow_module_level=True)

runner = CliRunner()

MOTION = (
    '[motion]\nkind = "sinusoid"\nduration = 1.0\namplitude = 0.15\n'
    "frequency = [0.5, 0.5, 0.4, 0.6, 0.5, 0.7, 0.6]\nphase = 0.3\n"
)


def _xarm7_config(tmp_path) -> str:
    shown = runner.invoke(app, ["config", "show", "table4"])
    assert shown.exit_code == 0, shown.output
    urdf = robots_dir() / "xarm_description/urdf/xarm7.urdf"
    text = shown.output.replace('name = "xarm6"', f'name = "{urdf}"')
    text = re.sub(r"^# tip_link =.*$", 'tip_link = "link7"', text, flags=re.M)
    text = re.sub(r"^# ready =.*$", "ready = [0.0, 0.0, 0.0, 0.5, 0.0, 0.5, 0.0]", text, flags=re.M)
    text = re.sub(r"\[motion\]\n(?:.*\n)*?\n", MOTION + "\n", text)
    for key, value in (("population", 4), ("iterations", 1), ("seeds", 0)):
        text = re.sub(rf"^{key} = \d+", f"{key} = {value}", text, count=1, flags=re.M)
    text = text.replace("figures = true", "figures = false")
    path = tmp_path / "xarm7.toml"
    path.write_text(text)
    return str(path)


def _table_headers(markdown: str) -> list[str]:
    """The header row of every pipe table of a Markdown text."""
    lines = markdown.splitlines()
    return [
        lines[i]
        for i in range(len(lines) - 1)
        if lines[i].startswith("|") and lines[i + 1].startswith("|---")
    ]


@pytest.mark.slow
def test_a_seven_joint_run_prints_no_paper_column(tmp_path):
    path = _xarm7_config(tmp_path)
    assert not is_paper_scenario(load_config(path))
    out = tmp_path / "results"
    ran = runner.invoke(app, ["run", path, "--out", str(out), "-q"])
    assert ran.exit_code == 0, ran.output

    summary = json.loads((out / "summary.json").read_text())
    for table in summary["tables"]:
        assert not any("paper" in c.lower() for c in table["columns"]), table["columns"]
        assert not any("paper" in cell.lower() for row in table["rows"] for cell in row), table["rows"]
        assert "paper" not in table["title"].lower() and "six" not in table["title"]
    assert any("7 joints" in t["title"] for t in summary["tables"])
    assert "paper" not in json.dumps(summary["numbers"]).lower()

    for name in ("summary.md", "table4.md"):
        text = (out / name).read_text()
        assert "7 joints" in text, name
        assert "six joints" not in text and "paper" not in text.split("\n", 1)[0].lower(), name
        for header in _table_headers(text):
            assert "paper" not in header.lower(), (name, header)
        assert "(paper)" not in text and "paper 73 %" not in text and "paper circle" not in text, name
    table4 = (out / "table4.md").read_text()
    assert "sinusoid" in table4  # the motion that ran is named
    assert "| joint 7 |" in table4 and "Joint 7's share of the PD row's IAE: " in table4

    metrics = json.loads((out / "metrics.json").read_text())
    assert "paper" not in metrics
    assert len(metrics["paper_scenario"]["PD"]["IAE"]["joints"]) == 7

    html = (out / "report.html").read_text()
    assert "7 joints" in html
    for th in re.findall(r"<th>(.*?)</th>", html):
        assert "paper" not in th.lower(), th


def test_the_papers_scenario_is_told_by_its_sections(tmp_path):
    shipped = shipped_config("table4", "quick")
    assert is_paper_scenario(shipped)
    assert is_paper_scenario(shipped_config("table4-v2", "full"))
    # the same robot name on another motion, or another disturbance draw, is not the paper's
    other = shipped.model_copy(update={"disturbance": shipped.disturbance.model_copy(update={"seed": 3})})
    assert not is_paper_scenario(other)
    moved = shipped.model_copy(update={"motion": shipped.motion.model_copy(update={"duration": 5.0})})
    assert not is_paper_scenario(moved)
    # a user's file with the shipped sections is the paper's scenario, whatever else it changes
    shown = runner.invoke(app, ["config", "show", "table4"]).output
    path = tmp_path / "mine.toml"
    path.write_text(re.sub(r"^population = \d+", "population = 4", shown, count=1, flags=re.M))
    assert is_paper_scenario(load_config(path))
