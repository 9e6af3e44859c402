"""The stage-evaluated joint-PD kernel against MuJoCo's rollout and a Python loop on Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.errors import SimulationError
from armtune.motion import minimum_jerk_move
from armtune.results.mujoco_stage import mujoco_stage, run_stage_mujoco
from armtune.robot import xarm6
from armtune.robot.library import xarm6_urdf_path
from armtune.sim.stage import run_stage_kernel, run_stage_pinocchio, stage_job, trapezoid_iae

mujoco = pytest.importorskip("mujoco")


def _arm(name: str):
    if name == "xarm6":
        return xarm6(), xarm6_urdf_path()
    from armtune.robot.zoo import ZOO

    return ZOO["panda"].load(), ZOO["panda"].file


def _job(robot, batch: int = 3):
    start = robot.configurations["ready"]
    motion = minimum_jerk_move(start, start + 0.3, 0.2)
    return stage_job(
        robot, motion.q, motion.qd, motion.qdd, 1e-3, batch=batch, spread=0.05, rng=np.random.default_rng(3)
    )


@pytest.mark.parametrize("arm", ["xarm6", "panda"])
def test_iae_agrees_with_mujoco_and_pinocchio(arm: str) -> None:
    robot, urdf = _arm(arm)
    job = _job(robot)
    ours = run_stage_kernel(job, threads=2)
    stage = mujoco_stage(urdf, job)
    theirs = run_stage_mujoco(stage, job, [mujoco.MjData(stage.model) for _ in range(2)])
    ref = run_stage_pinocchio(job.head(2))
    assert np.all(ours > 1e-5)
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=0.0)
    np.testing.assert_allclose(ours[:2], ref, rtol=1e-6, atol=0.0)
    assert np.array_equal(run_stage_kernel(job, threads=1), ours)


def test_stage_law_is_not_the_held_law() -> None:
    """Holding the stage-start torque over the step (the closed-loop kernel's law) changes the IAE by far
    more than the tolerance, so the agreement above tests the law's timing."""
    import pinocchio as pin

    from armtune.robot.pinocchio import pinocchio_model

    robot, _ = _arm("xarm6")
    job = _job(robot, batch=1)
    model, data = pinocchio_model(robot)
    q, v, dt = job.q0[0].copy(), job.qd0[0].copy(), job.dt
    Q = [q]
    for k in range(job.qr.shape[0] - 1):
        tau = (
            job.kp * (job.qr[k] - q)
            + job.kd * (job.qdr[k] - v)
            + pin.computeGeneralizedGravity(model, data, q)
        )
        tau = tau + job.ff[k]

        def acc(qq, vv, tau=tau):
            return pin.aba(model, data, qq, vv, tau).copy()

        k1 = acc(q, v)
        k2 = acc(q + 0.5 * dt * v, v + 0.5 * dt * k1)
        k3 = acc(q + 0.5 * dt * (v + 0.5 * dt * k1), v + 0.5 * dt * k2)
        k4 = acc(q + dt * (v + 0.5 * dt * k2), v + dt * k3)
        q = q + dt / 6.0 * (v + 2 * (v + 0.5 * dt * k1) + 2 * (v + 0.5 * dt * k2) + (v + dt * k3))
        v = v + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        Q.append(q)
    held = trapezoid_iae(job.qr, np.array(Q)[None], dt)
    stage = run_stage_kernel(job)
    assert np.max(np.abs(held - stage) / stage) > 1e-4


def test_bad_reference_is_refused() -> None:
    robot = xarm6()
    q = np.zeros((10, 5))
    with pytest.raises(SimulationError, match=r"\(T, 6\)"):
        stage_job(robot, q, q, q, 1e-3, batch=2, spread=0.0, rng=np.random.default_rng(0))
    q = np.zeros((10, 6))
    with pytest.raises(SimulationError, match="batch >= 1"):
        stage_job(robot, q, q, q, 1e-3, batch=0, spread=0.0, rng=np.random.default_rng(0))


def test_generic_dynamics_give_the_generated_numbers() -> None:
    job = _job(xarm6(), batch=2)
    np.testing.assert_allclose(run_stage_kernel(job, dynamics="generic"), run_stage_kernel(job), rtol=1e-12)
    with pytest.raises(SimulationError, match="dynamics must be"):
        run_stage_kernel(job, dynamics="symbolic")
