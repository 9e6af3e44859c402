"""The stage-evaluated joint-PD job (:mod:`armtune.sim.stage`) on MuJoCo, rolled out by ``mujoco.rollout``.

:func:`mujoco_stage` builds MuJoCo's model of the job's arm from its URDF with the law as actuators: one
general actuator per joint, force ``ctrl - kp q - kd qd`` with ``ctrl = kp qr_k + kd qdr_k + ff_k`` held
over the step, and body gravity compensation; MuJoCo's RK4 evaluates both at every stage.
:func:`run_stage_mujoco` rolls a batch out on MuJoCo's thread pool and returns the per-joint IAE, to be
compared with :func:`armtune.sim.stage.run_stage_kernel`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtune.results.mujoco_loop import configure_plant, urdf_for_mujoco
from armtune.sim.stage import StageJob, trapezoid_iae


@dataclass(frozen=True, eq=False)
class MujocoStage:
    """MuJoCo's model of a stage job's arm and law, and a rollout's state layout.

    Attributes
    ----------
    model : mujoco.MjModel
        RK4 at the job's step, one general actuator per chain joint, gravity compensation on.
    qadr, vadr : ndarray of int, shape (n,)
        ``qpos`` and ``qvel`` addresses of the chain joints, in armtune's order.
    qpos_offset : int
        Where ``qpos`` starts in a full-physics state vector.
    """

    model: Any
    qadr: np.ndarray
    vadr: np.ndarray
    qpos_offset: int


def mujoco_stage(urdf: str | Path, job: StageJob) -> MujocoStage:
    """MuJoCo's model of ``job`` from the arm's URDF (:func:`armtune.results.mujoco_loop.mujoco_plant`'s
    plant settings, friction off), with a general actuator per joint (gain 1, bias ``-kp q - kd qd``,
    no control or force limits, and none on the joints: MuJoCo's URDF compiler turns a joint's effort
    limit into a clamp of its actuator force, which the law has not) and gravity compensation on every
    body."""
    import mujoco

    robot = job.robot.without_friction()
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf, robot))
    for body in spec.bodies:
        body.gravcomp = 1.0
    for joint in spec.joints:
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for j, name in enumerate(robot.joint_names):
        act = spec.add_actuator()
        act.name = f"pd_{name}"
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[:3] = [1.0, 0.0, 0.0]
        act.biasprm[:3] = [0.0, -float(job.kp[j]), -float(job.kd[j])]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    model = spec.compile()
    plant = configure_plant(model, robot, dt=job.dt, substeps=1, frictionloss=False, source=str(urdf))
    offset = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
    return MujocoStage(model, plant.qadr, plant.vadr, int(offset))


def mujoco_inputs(stage: MujocoStage, job: StageJob) -> tuple[np.ndarray, np.ndarray]:
    """A rollout's initial states (B, nstate) and controls (1, T - 1, n) for ``job``."""
    import mujoco

    model = stage.model
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.empty((job.batch, mujoco.mj_stateSize(model, spec)))
    for b in range(job.batch):
        mujoco.mj_resetData(model, data)
        data.qpos[stage.qadr] = job.q0[b]
        data.qvel[stage.vadr] = job.qd0[b]
        mujoco.mj_getState(model, data, states[b], spec)
    ctrl = job.kp * job.qr[:-1] + job.kd * job.qdr[:-1] + job.ff[:-1]
    return states, np.ascontiguousarray(ctrl[None])


def run_stage_mujoco(
    stage: MujocoStage, job: StageJob, datas: list[Any], inputs: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Per-joint IAE (B, n) [rad s] of the job's runs by ``mujoco.rollout`` on its persistent thread
    pool, one ``MjData`` of ``datas`` per thread."""
    from mujoco import rollout

    states, ctrl = mujoco_inputs(stage, job) if inputs is None else inputs
    state, _ = rollout.rollout(stage.model, datas, states, ctrl, persistent_pool=len(datas) > 1)
    q = np.empty((job.batch, job.qr.shape[0], job.robot.n))
    q[:, 0] = job.q0
    q[:, 1:] = state[:, :, stage.qpos_offset + stage.qadr]
    return trapezoid_iae(job.qr, q, job.dt)


__all__ = ["MujocoStage", "mujoco_inputs", "mujoco_stage", "run_stage_mujoco"]
