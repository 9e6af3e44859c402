"""Plants and short motions shared by the controller tests (each simulate call is a few ms once compiled)."""

from __future__ import annotations

import pytest

from armtune.robot import xarm6

from ..helpers import short_via_motion, via_motion


@pytest.fixture(scope="session")
def arm():
    """The xArm6 with 0.05 kg m^2 armature per joint, which makes the wrist controllable."""
    return xarm6(armature=0.05)


@pytest.fixture(scope="session")
def motion(arm):
    """2 s through four via points around the ready pose and back, 1 ms step (2001 samples)."""
    return via_motion(arm)


@pytest.fixture(scope="session")
def short_motion(arm):
    """0.3 s through three via points around the ready pose (301 samples), for the reference engine."""
    return short_via_motion(arm)
