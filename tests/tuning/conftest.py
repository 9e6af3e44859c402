"""Fixtures shared by the tuning tests."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.robot import xarm6

from ..helpers import XARM_STEP, out_and_back_scenario


@pytest.fixture(scope="module")
def scenario():
    """A 0.5 s there-and-back via-point move of the xArm6 with unmodelled friction and a rough disturbance."""
    arm = xarm6(armature=0.05)
    plant = xarm6(armature=0.05, friction=True).replace(viscous=np.full(6, 0.1), coulomb=np.full(6, 0.05))
    return out_and_back_scenario(arm, plant, arm.configurations["ready"], XARM_STEP)
