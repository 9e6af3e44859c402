"""Fixtures shared by the tuning tests."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.motion import via_point_spline
from armtune.robot import xarm6
from armtune.sim.scenario import Scenario

from ..helpers import rough_disturbance


@pytest.fixture(scope="module")
def scenario():
    """A 0.5 s there-and-back via-point move of the xArm6 with unmodelled friction and a rough disturbance."""
    arm = xarm6(armature=0.05)
    ready = arm.configurations["ready"]
    points = np.stack([ready, ready + [0.3, -0.2, 0.25, 0.4, -0.3, 0.5], ready])
    motion = via_point_spline(np.array([0.0, 0.25, 0.5]), points, dt=1e-3)
    dist = rough_disturbance(len(motion.t), 6, np.random.default_rng(5))
    plant = xarm6(armature=0.05, friction=True).replace(viscous=np.full(6, 0.1), coulomb=np.full(6, 0.05))
    return Scenario(plant=plant, nominal=arm, reference=motion, disturbance=dist)
