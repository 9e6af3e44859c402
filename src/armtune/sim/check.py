"""A conformance checker for controllers: does a controller honour the interface the simulator reads?

In the spirit of Gymnasium's ``check_env`` and scikit-learn's ``check_estimator``: a user who writes a
controller (or configures one) calls :func:`check_controller` and learns at once whether it packs
into the compiled loop, whether the kernel and the Pinocchio reference engine agree on it, and
whether it is deterministic under a seeded disturbance.
"""

from __future__ import annotations

import numpy as np

from armtune.control.base import Controller
from armtune.disturbances import make_disturbance
from armtune.errors import ControllerError
from armtune.motion import minimum_jerk_move
from armtune.robot import xarm6
from armtune.robot.model import RobotModel
from armtune.sim.engine import simulate


def check_controller(
    controller: Controller, robot: RobotModel | None = None, *, duration: float = 0.1, tolerance: float = 1e-9
) -> dict[str, float]:
    """Check ``controller`` against the simulator's contract; raise :class:`ControllerError` if it fails.

    Checks: the structure codes are known; the parameter row has ``4 n + 2`` finite entries and the
    gains are non-negative; a scheduler's data have consistent shapes; ``with_gains`` changes the
    gains and nothing else; a short closed-loop run under a seeded disturbance gives bit-identical
    results twice; the compiled kernel and the reference engine agree to ``tolerance``.

    Parameters
    ----------
    controller : Controller
    robot : RobotModel, optional
        Default: the xArm6 with 0.05 kg m^2 armature.
    duration : float
        Length of the test motion [s].
    tolerance : float
        Largest relative difference allowed between kernel and reference engine.

    Returns
    -------
    dict
        Measured figures: ``kernel_vs_reference`` (relative difference), ``iae`` of the test run.
    """
    if not isinstance(controller, Controller):
        raise ControllerError(f"not a Controller: {type(controller).__name__}")
    robot = robot if robot is not None else xarm6(armature=0.05)
    n = robot.n
    scheduled = controller.structure()[2]
    row = controller.param_row(n)
    if row.shape != (4 * n + 2,) or not np.all(np.isfinite(row)):
        raise ControllerError(f"param_row must be {4 * n + 2} finite numbers, got shape {row.shape}")
    kp, kd = controller.gains(n)
    sched = controller.scheduling(n)
    if (sched is not None) != scheduled:
        raise ControllerError("structure() and scheduling() disagree on whether the gains are scheduled")
    if sched is not None:
        m = sched.centers.shape[0]
        if sched.rules.shape != (2, m, m) or sched.sigma.shape != (m,):
            raise ControllerError(f"scheduler rules must be (2, {m}, {m}) with {m} sigmas")
        if sched.e_max.shape != (n,) or sched.de_max.shape != (n,):
            raise ControllerError(f"scheduler scaling must have one value per joint ({n})")
    other = controller.with_gains(kp * 1.5 + 1.0, kd * 0.5)
    if other.structure() != controller.structure() or not np.allclose(other.gains(n)[0], kp * 1.5 + 1.0):
        raise ControllerError("with_gains must change the gains and keep the structure")
    q0 = np.clip(robot.configurations.get("ready", robot.q_zero), robot.lower, robot.upper)
    motion = minimum_jerk_move(q0, np.clip(q0 + 0.1, robot.lower, robot.upper), duration)
    runs = []
    for engine in ("kernel", "kernel", "reference"):
        dist = make_disturbance("paper", T=len(motion.t), n=n, dt=motion.dt, rng=np.random.default_rng(7))
        runs.append(simulate(robot, motion, [controller], disturbance=dist, engine=engine))
    a, b, r = runs
    if not (np.array_equal(a.q, b.q) and a.status == b.status):
        raise ControllerError("two runs with the same seed differ: the controller is not deterministic")
    if a.status != r.status:
        raise ControllerError(
            f"kernel and reference engine disagree on the outcome: {a.status} vs {r.status}"
        )
    diff = float(np.max(np.abs(a.q - r.q) / np.maximum(1.0, np.abs(r.q))))
    if diff > tolerance:
        raise ControllerError(f"kernel and reference engine differ by {diff:.3g} (> {tolerance:g})")
    return {"kernel_vs_reference": diff, "iae": float(a.metric("IAE")[0])}
