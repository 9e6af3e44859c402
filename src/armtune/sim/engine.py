"""``simulate``: validate a closed-loop request, run it on the compiled kernel or the reference engine.

The compiled kernel (:mod:`armtune.sim.kernel.template`) is the workhorse; the reference engine
(:mod:`armtune.sim.pinocchio_loop`) runs the same controllers in a plain Python loop on Pinocchio and
exists to prove the kernel right. Both return a :class:`~armtune.sim.result.SimulationResult`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from types import ModuleType
from typing import Any

import numba
import numpy as np

from armtune.control.base import Controller
from armtune.errors import SimulationError
from armtune.motion import Trajectory
from armtune.robot.model import RobotModel
from armtune.sim.dynamics import pack_inertials, pack_structure
from armtune.sim.kernel.bundles import (
    ControlData,
    DisturbanceData,
    Outputs,
    PlantData,
    ReferenceData,
    SensingData,
)
from armtune.sim.kernel.loader import ALL_FEATURES, load_kernel
from armtune.sim.options import INTEGRATORS
from armtune.sim.request import Request, prepare
from armtune.sim.result import SimulationResult

__all__ = [
    "INTEGRATORS",
    "Request",
    "kernel_features",
    "kernel_variant",
    "prepare",
    "run",
    "run_kernel",
    "simulate",
]


def _plant_arrays(req: Request) -> tuple[np.ndarray, ...]:
    plants = req.plants
    P = np.stack([pack_inertials(p) for p in plants])
    arm = np.stack([p.armature for p in plants])
    visc = np.stack([p.viscous for p in plants])
    coul = np.stack([p.coulomb for p in plants])
    return P, arm, visc, coul


SOLVER_REVISION = 2
"""Revision of the simulated numbers' method, recorded in every :meth:`Scenario.identity`.

Raised when a change to the integrator or its implicit solves moves results beyond bit identity,
so that a checkpoint written before it refuses to resume instead of mixing two revisions: 1 is the
first wave (each friction solve started from the velocity it corrects), 2 the warm-started friction
solve (the same roots to the solver's tolerance, about 1e-12, other last digits).
"""


def _kernel_array(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """A writable C-contiguous copy if needed: Numba compiles a separate specialisation for
    read-only or non-contiguous arrays (tens of seconds), so every kernel argument is normalised."""
    a = np.asarray(a, dtype=dtype)
    if a.flags.writeable and a.flags.c_contiguous:
        return a
    return np.array(a, dtype=dtype, order="C", copy=True)


def kernel_bundles(req: Request, kernel: ModuleType) -> tuple[tuple, ...]:
    """The six argument bundles of ``kernel.run_range`` (:mod:`armtune.sim.kernel.bundles`) for a request.

    Also allocates the outputs; the reference bundle's ``tau_ideal`` is the model torque on the
    reference the kernel computes here first.
    """
    ref, nom, dist, sens = req.reference, req.nominal, req.disturbance, req.sensing
    T, n, B = len(ref.t), nom.n, req.batch
    A = _kernel_array
    S = A(pack_structure(nom))
    Pn = A(pack_inertials(nom))
    armn = A(nom.armature)
    qr, qdr, qddr = (A(a) for a in (ref.q, ref.qd, ref.qdd))
    M0d = np.empty((T, n, n))
    h0d = np.empty((T, n))
    tau_ideal = np.empty((T, n))
    kernel.nominal_on_reference(qr, qdr, qddr, S, Pn, armn, M0d, h0d, tau_ideal)
    Pp, armp, visc, coul = (A(a) for a in _plant_arrays(req))
    law, mode, fuzzy = (int(x) for x in req.structure)
    lower = np.where(np.isfinite(nom.lower), nom.lower, -1e300)
    upper = np.where(np.isfinite(nom.upper), nom.upper, 1e300)
    dt = float(req.dt)
    reference = ReferenceData(qr, qdr, qddr, M0d, h0d, tau_ideal, dt)
    plant = PlantData(
        S,
        Pp,
        armp,
        visc,
        coul,
        float(req.options.friction_velocity),
        INTEGRATORS[req.options.integrator],
        int(req.options.substeps),
        A(req.q0),
        A(req.qd0),
        A(lower),
        A(upper),
        float(req.options.limit_margin),
        float(req.options.error_bound),
    )
    control = ControlData(
        law,
        mode,
        bool(fuzzy),
        A(req.cpar),
        A(req.centers),
        A(req.sigma),
        A(req.rules),
        A(req.feedforward),
        Pn,
        armn,
        A(nom.effort_limit),
    )
    rows = req.candidate_sensing or (sens,)
    sensing = SensingData(
        bool(sens.difference),
        int(sens.filter_order),
        np.array([s.filter_coefficient(dt) for s in rows], dtype=np.float64),
        np.array([s.delay for s in rows], dtype=np.int64),
        np.array([s.actuator_tau > 0.0 for s in rows], dtype=np.bool_),
        np.array([s.lag_coefficient(dt) for s in rows], dtype=np.float64),
        float(sens.torque_rate_limit),
    )
    disturbance = DisturbanceData(
        A(dist.wrench), A(dist.q_noise), A(dist.qd_noise), A(dist.q_quantum), A(dist.qd_quantum)
    )
    shape = (B, T, n) if req.record else (1, 1, n)
    outputs = Outputs(
        np.zeros(B, dtype=np.int64),
        np.full(B, -1, dtype=np.int64),
        np.zeros((B, kernel.N_METRICS, n)),
        np.zeros((B, n), dtype=np.int64),
        bool(req.record),
        *(np.zeros(shape) for _ in range(4)),
        np.zeros((B, T, 4 * n) if req.record else (1, 1, 4 * n)),
    )
    return reference, plant, control, sensing, disturbance, outputs


def _zeros(a: np.ndarray) -> bool:
    """All entries exactly +0.0 (a -0.0 counts as used: it could flip the sign of a zero result)."""
    return not np.any(a) and not np.any(np.signbit(a))


def kernel_features(req: Request) -> frozenset[str]:
    """The kernel features (:data:`armtune.sim.kernel.loader.FEATURES`) a request uses.

    A feature is left out only where its inputs are exactly off: friction coefficients all zero,
    wrench and sensor noise all +0.0, every sensing option at its off value, no gain scheduling.
    """
    dist, used = req.disturbance, set()
    if any(np.any(p.viscous) or np.any(p.coulomb) for p in req.plants):
        used.add("friction")
    if not _zeros(dist.wrench):
        used.add("wrench")
    if not (_zeros(dist.q_noise) and _zeros(dist.qd_noise)):
        used.add("noise")
    if not all(s.is_off for s in req.candidate_sensing or (req.sensing,)):
        used.add("sensing")
    if int(req.structure[2]):
        used.add("fuzzy")
    return frozenset(used)


def kernel_variant(req: Request) -> frozenset[str]:
    """The feature set of the kernel variant a request runs on by default.

    The request's own features (:func:`kernel_features`): each structure and feature set compiles
    once. With ``ARMTUNE_KERNEL_FEATURES=all`` in the environment, the general kernel instead (one
    compile per structure serves every request, the same numbers bit for bit: for a test suite or a
    campaign that mixes many feature sets). Any other value is an error.
    """
    mode = os.environ.get("ARMTUNE_KERNEL_FEATURES", "")
    if mode == "all":
        return ALL_FEATURES
    if mode not in ("", "used"):
        raise SimulationError(f"ARMTUNE_KERNEL_FEATURES must be 'all' or 'used' (the default), got {mode!r}")
    return kernel_features(req)


def _launch(kernel: ModuleType, bundles: tuple[tuple, ...], B: int) -> None:
    """Run the batch on ``numba.get_num_threads()`` threads (``NUMBA_NUM_THREADS``), in chunks taken
    as threads free up (a candidate stopped early frees its thread), or in this thread for one.

    A chunk is about ``B / (16 threads)`` candidates: a tuner's population of 30 goes one candidate
    at a time, so the threads finish within one simulation of each other (with chunks of 4 on two
    threads, one ran 16 simulations while the other ran 14); a chunk costs one call.
    """
    threads = min(numba.get_num_threads(), B)
    if threads <= 1:
        kernel.run_range(0, B, *bundles)
        return
    chunk = max(1, -(-B // (16 * threads)))
    with ThreadPoolExecutor(threads) as pool:
        futures = [
            pool.submit(kernel.run_range, lo, min(lo + chunk, B), *bundles) for lo in range(0, B, chunk)
        ]
        for f in futures:
            f.result()


def run_kernel(
    req: Request, dynamics: str = "generated", features: frozenset[str] | None = None
) -> SimulationResult:
    """Run a validated request on the compiled kernel.

    ``features`` picks the compiled variant: None (default) :func:`kernel_variant`, the one
    specialised to the request; a superset of its features runs the same numbers bit for bit (all
    of :data:`armtune.sim.kernel.loader.FEATURES`: the general kernel).
    """
    need = kernel_features(req)
    if features is None:
        features = kernel_variant(req)
    elif not need <= frozenset(features):
        raise SimulationError(
            f"kernel features {sorted(features)} lack {sorted(need - frozenset(features))}, "
            "which the request uses"
        )
    kernel = load_kernel(req.nominal, dynamics, frozenset(features))
    bundles = kernel_bundles(req, kernel)
    _launch(kernel, bundles, req.batch)
    return SimulationResult.build(
        req, bundles[-1], engine=f"kernel/{dynamics}", tau_ideal=bundles[0].tau_ideal
    )


def simulate(
    plant: RobotModel | Sequence[RobotModel],
    reference: Trajectory,
    controllers: Controller | Sequence[Controller],
    *,
    engine: str = "kernel",
    dynamics: str = "generated",
    **request: Any,
) -> SimulationResult:
    """Simulate a batch of closed loops following ``reference`` at its sampling step.

    ``plant``, ``reference``, ``controllers`` and ``request`` (every keyword below but ``engine`` and
    ``dynamics``) are validated by :func:`~armtune.sim.request.prepare`.

    The step check (:func:`armtune.analysis.stepcheck.check_step`) runs first: in the default
    ``step_check = "error"`` a step that does not resolve the loop's fastest mode is refused
    (:class:`~armtune.errors.SimulationError`); under ``"warn"`` the run goes ahead with a
    :class:`UserWarning` and the result carries the check in ``extra["step_check"]``.

    Parameters
    ----------
    plant : RobotModel or sequence of RobotModel
        The "true" arm, one for all candidates or one per candidate (Monte-Carlo mismatch); its
        friction (viscous, Coulomb smoothed by ``tanh(v / friction_velocity)``) and armature act.
    reference : Trajectory
        The desired motion; its step ``dt`` is the control period (torque held over each step).
    controllers : Controller or sequence of Controller, length B
        One per candidate, sharing one structure (law, torque mode, scheduling).
    nominal : RobotModel, optional
        The controller's model (default: the plant). Must share the plant's kinematics.
    disturbance : Disturbance, optional
        Pre-sampled flange wrench and sensor noise (default: none), shared or per candidate.
    record : bool
        Keep the time series (B, T, n) of q, qd, tau and the disturbance torque; without it only
        metrics and status come back (what a tuner needs).
    engine : {"kernel", "reference"}
        The compiled kernel, or the plain Python loop on Pinocchio that checks it.
    dynamics : {"generated", "generic"}
        The kernel's dynamics: code generated for the chain, or the generic recursive algorithms.
    feedforward : ndarray, shape (T, n) or (B, T, n), optional
        Torque added to the controller's output at each step [N m] (iterative learning).
    q0, qd0 : ndarray, shape (n,) or (B, n), optional
        Initial state (default: the reference's start) [rad, rad/s].
    seed : int, optional
        The seed the disturbance was drawn with, recorded in the result.
    options : SimulationSection, optional
        The simulator's options (default: those of a ``[simulation]`` section left empty).
    **changes
        Any option of :class:`~armtune.sim.options.SimulationSection` but ``dt`` (the integrator, its
        substeps, the friction smoothing, the stopping bounds, the realistic loop, the step check),
        over ``options``. ``sensing`` may also be one per candidate, sharing the velocity mode,
        filter order and rate limit (:func:`armtune.sim.sensing.batch_sensing`), their cutoffs, delays
        and lags free.

    Returns
    -------
    SimulationResult
    """
    return run(prepare(plant, reference, controllers, **request), engine, dynamics)


def run(
    req: Request,
    engine: str = "kernel",
    dynamics: str = "generated",
    inertia: tuple[np.ndarray, np.ndarray] | None = None,
) -> SimulationResult:
    """The step check of a validated request in its ``step_check`` mode, then the run on ``engine``.

    ``inertia``: the plants' and the nominal model's smallest inertia along the motion, if known
    (:attr:`armtune.sim.scenario.Scenario.path_inertia`).
    """
    from armtune.analysis.stepcheck import check_step

    if engine not in ("kernel", "reference"):
        raise SimulationError(f"engine must be 'kernel' or 'reference', got {engine!r}")
    per = req.candidate_sensing if len(req.candidate_sensing) > 1 else None
    report = check_step(req, req.controllers, req.options.step_check, inertia=inertia, sensing=per)
    if engine == "kernel":
        res = run_kernel(req, dynamics)
    else:
        from armtune.sim.pinocchio_loop import run_reference

        res = run_reference(req)
    if report is not None and not report.ok:
        res = dataclasses.replace(res, extra={**res.extra, "step_check": report.to_dict()})
    return res
