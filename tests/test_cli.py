"""The console script: --help, --version, info."""

from __future__ import annotations

from typer.testing import CliRunner

from armtune import __version__
from armtune.cli import app

runner = CliRunner()


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"armtune {__version__}"


def test_help_lists_commands():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "info" in result.stdout


def test_info_prints_robot_and_backends():
    result = runner.invoke(app, ["info"])
    assert result.exit_code == 0, result.stdout
    assert "xArm6" in result.stdout
    assert "(0.2070, 0.0000, 0.1120)" in result.stdout
    for name in ("pin", "numba", "mujoco", "numpy"):
        assert name in result.stdout
