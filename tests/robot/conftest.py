"""Fixtures of the robot tests."""

from __future__ import annotations

import pytest

from armtune.robot import RobotModel, xarm6


@pytest.fixture(scope="module")
def arm() -> RobotModel:
    return xarm6()
