"""The stage-evaluated joint-PD job on three engines: armtune's kernel, MuJoCo's rollout, Pinocchio.

A :class:`StageJob` is a batch of B runs of one arm along one motion under the law a physics engine's
actuators run natively: joint PD on held set points, gravity compensation and a held feed-forward
torque, all re-evaluated at each RK4 stage (:mod:`armtune.sim.kernel.stage_pd`); the runs differ in
their initial state. :func:`run_stage_kernel` runs it on the compiled kernel, :func:`run_stage_mujoco`
with ``mujoco.rollout`` on MuJoCo's model of the same URDF (one general actuator per joint, force
``ctrl - kp q - kd qd`` with ``ctrl = kp qr_k + kd qdr_k + ff_k``, and body gravity compensation),
:func:`run_stage_pinocchio` as a plain Python loop on Pinocchio's ABA. Each returns the per-joint
IAE of every run, so that the three can be checked to do the same work.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from armtune.errors import SimulationError
from armtune.robot.model import RobotModel
from armtune.sim.dynamics import pack_inertials, pack_structure


@dataclass(frozen=True, eq=False)
class StageJob:
    """B runs of the stage-evaluated joint-PD law.

    Attributes
    ----------
    robot : RobotModel
        The plant, and the model of its gravity compensation; friction is ignored.
    qr, qdr : ndarray, shape (T, n)
        Set points [rad, rad/s], held over each step.
    ff : ndarray, shape (T, n)
        Feed-forward torque [N m], held over each step.
    kp, kd : ndarray, shape (n,)
        Joint gains [N m/rad, N m s/rad].
    q0, qd0 : ndarray, shape (B, n)
        Initial states [rad, rad/s].
    dt : float
        Step [s].
    """

    robot: RobotModel
    qr: np.ndarray
    qdr: np.ndarray
    ff: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    q0: np.ndarray
    qd0: np.ndarray
    dt: float

    @property
    def batch(self) -> int:
        """B, the number of runs."""
        return int(self.q0.shape[0])

    def head(self, count: int) -> StageJob:
        """The job's first ``count`` runs."""
        return StageJob(
            self.robot,
            self.qr,
            self.qdr,
            self.ff,
            self.kp,
            self.kd,
            self.q0[:count],
            self.qd0[:count],
            self.dt,
        )


def stage_job(
    robot: RobotModel,
    qr: np.ndarray,
    qdr: np.ndarray,
    qddr: np.ndarray,
    dt: float,
    *,
    batch: int,
    spread: float,
    rng: np.random.Generator,
    wn: float = 20.0,
    zeta: float = 1.0,
) -> StageJob:
    """A job along the reference ``qr, qdr, qddr`` (T, n) at step ``dt`` [s].

    The gains put every joint's closed loop at natural frequency ``wn`` [rad/s] and damping ratio
    ``zeta`` on the diagonal of the inertia at the start, ``kp = wn^2 M_jj``, ``kd = 2 zeta wn M_jj``.
    The feed-forward is the rigid-body torque of the reference less its gravity part (the gravity
    compensation supplies that), by Pinocchio's RNEA. The B initial states are the reference's start
    displaced uniformly by up to ``spread`` [rad] per joint, drawn from ``rng``.
    """
    from armtune.robot import pinocchio as pin_ref

    qr, qdr, qddr = (np.ascontiguousarray(a, dtype=float) for a in (qr, qdr, qddr))
    T, n = qr.shape
    if qdr.shape != (T, n) or qddr.shape != (T, n) or n != robot.n:
        raise SimulationError(f"the reference must be (T, {robot.n}) in q, qd and qdd; got {qr.shape}")
    if T < 2 or batch < 1 or not dt > 0.0:
        raise SimulationError(f"a stage job needs T >= 2, batch >= 1 and dt > 0; got {T}, {batch}, {dt}")
    Mjj = np.diag(pin_ref.mass_matrix(robot, qr[0]))
    ff = np.stack(
        [
            pin_ref.inverse_dynamics(robot, qr[k], qdr[k], qddr[k]) - pin_ref.gravity(robot, qr[k])
            for k in range(T)
        ]
    )
    q0 = qr[0] + rng.uniform(-spread, spread, size=(batch, n))
    qd0 = np.tile(qdr[0], (batch, 1))
    return StageJob(robot, qr, qdr, ff, wn * wn * Mjj, 2.0 * zeta * wn * Mjj, q0, qd0, float(dt))


def trapezoid_iae(qr: np.ndarray, q: np.ndarray, dt: float) -> np.ndarray:
    """Per-joint IAE [rad s] of runs ``q`` (B, T, n) against ``qr`` (T, n) by the trapezoid rule (the
    kernel's definition)."""
    a = np.abs(qr[None] - q)
    return dt * (a.sum(axis=1) - 0.5 * (a[:, 0] + a[:, -1]))


def run_stage_kernel(job: StageJob, threads: int = 1, dynamics: str = "generated") -> np.ndarray:
    """Per-joint IAE (B, n) [rad s] of the job's runs on armtune's compiled kernel, on ``threads``
    threads (disjoint ranges of the batch, the GIL released)."""
    from armtune.sim.kernel.loader import load_stage_pd

    kernel = load_stage_pd(job.robot, dynamics)
    robot = job.robot
    S, P = pack_structure(robot), pack_inertials(robot)
    arm = np.ascontiguousarray(robot.armature, dtype=float)
    B, n = job.batch, robot.n
    iae = np.zeros((B, n))
    status = np.zeros(B, dtype=np.int64)
    args = (job.qr, job.qdr, job.ff, job.kp, job.kd, job.q0, job.qd0, S, P, arm, P, arm, job.dt, iae, status)
    threads = max(1, min(int(threads), B))
    if threads == 1:
        kernel.stage_range(0, B, *args)
    else:
        chunk = -(-B // threads)
        with ThreadPoolExecutor(threads) as pool:
            for f in [
                pool.submit(kernel.stage_range, lo, min(lo + chunk, B), *args) for lo in range(0, B, chunk)
            ]:
                f.result()
    return iae


def run_stage_pinocchio(job: StageJob) -> np.ndarray:
    """Per-joint IAE (B, n) [rad s] of the job's runs as a plain Python loop: NumPy arithmetic and
    Pinocchio's ABA and gravity at each RK4 stage."""
    import pinocchio as pin

    from armtune.robot.pinocchio import pinocchio_model

    model, data = pinocchio_model(job.robot)
    T, dt = job.qr.shape[0], job.dt
    out = np.zeros((job.batch, T, job.robot.n))
    kp, kd = job.kp, job.kd
    for b in range(job.batch):
        q, v = job.q0[b].copy(), job.qd0[b].copy()
        out[b, 0] = q
        for k in range(T - 1):
            qr, qdr, ff = job.qr[k], job.qdr[k], job.ff[k]

            def acc(qq: np.ndarray, vv: np.ndarray, qr=qr, qdr=qdr, ff=ff) -> np.ndarray:
                tau = kp * (qr - qq) + kd * (qdr - vv) + pin.computeGeneralizedGravity(model, data, qq) + ff
                return pin.aba(model, data, qq, vv, tau).copy()

            k1v = acc(q, v)
            k2q, k2v = v + 0.5 * dt * k1v, acc(q + 0.5 * dt * v, v + 0.5 * dt * k1v)
            k3q, k3v = v + 0.5 * dt * k2v, acc(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v)
            k4q, k4v = v + dt * k3v, acc(q + dt * k3q, v + dt * k3v)
            q = q + dt / 6.0 * (v + 2.0 * k2q + 2.0 * k3q + k4q)
            v = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            out[b, k + 1] = q
    return trapezoid_iae(job.qr, out, dt)


__all__ = [
    "StageJob",
    "run_stage_kernel",
    "run_stage_pinocchio",
    "stage_job",
    "trapezoid_iae",
]
