"""Short motions and plants shared by the simulator tests (the reference engine is slow)."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.disturbances import Disturbance, measurement_noise, poisson_bump_wrench
from armtune.robot import xarm6
from armtune.trajectories import via_point_spline


@pytest.fixture(scope="session")
def arm():
    return xarm6()


@pytest.fixture(scope="session")
def short_motion(arm):
    """0.3 s through three via points around the ready pose, 1 ms step (301 samples)."""
    ready = arm.configurations["ready"]
    points = np.stack(
        [ready, ready + [0.2, -0.1, 0.15, 0.3, -0.2, 0.4], ready + [0.3, 0.05, -0.1, 0.5, 0.1, -0.3]]
    )
    return via_point_spline(np.array([0.0, 0.15, 0.3]), points, dt=1e-3)


def rough_disturbance(T: int, n: int, rng: np.random.Generator, batch: int = 1) -> Disturbance:
    """Flange bumps (forces and small moments), encoder noise and quantisation."""
    per = batch if batch > 1 else None
    force = poisson_bump_wrench(rng, T=T, dt=1e-3, rate=20.0, amplitude=(5.0, 15.0), width=0.01, batch=per)
    moment = poisson_bump_wrench(
        rng, T=T, dt=1e-3, rate=20.0, amplitude=(0.05, 0.2), width=0.01, space="moment", batch=per
    )
    wrench = force + moment
    qn, qdn = measurement_noise(rng, T=T, n=n, q_std=1e-4, qd_std=1e-3, batch=per)
    return Disturbance.from_parts(
        T=T,
        n=n,
        dt=1e-3,
        wrench=wrench,
        q_noise=qn,
        qd_noise=qdn,
        q_quantum=1e-5,
        qd_quantum=0.0,
        label="test",
    )
