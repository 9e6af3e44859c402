"""``simulate``: validate a closed-loop request, run it on the compiled kernel or the reference engine.

The compiled kernel (:mod:`armtune.sim.kernel`) is the workhorse; the reference engine
(:mod:`armtune.sim.reference`) runs the same controllers in a plain Python loop on Pinocchio and
exists to prove the kernel right. Both return a :class:`~armtune.sim.result.SimulationResult`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from armtune.controllers.base import Controller, Scheduling
from armtune.disturbances import Disturbance
from armtune.errors import SimulationError
from armtune.robot.model import RobotModel
from armtune.sim.dynamics import pack_inertials, pack_structure
from armtune.sim.loader import load_kernel
from armtune.sim.result import SimulationResult, metrics_rows
from armtune.trajectories import Trajectory

INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1, "rk4_sdirk2": 2}


@dataclass(frozen=True)
class Request:
    """A validated simulation request, as the arrays both engines read."""

    plants: tuple[RobotModel, ...]
    nominal: RobotModel
    reference: Trajectory
    controllers: tuple[Controller, ...]
    structure: tuple[int, int, bool]
    cpar: np.ndarray
    rules: np.ndarray
    centers: np.ndarray
    sigma: np.ndarray
    disturbance: Disturbance
    feedforward: np.ndarray
    q0: np.ndarray
    qd0: np.ndarray
    integrator: str
    substeps: int
    record: bool
    limit_margin: float
    error_bound: float
    friction_velocity: float
    seed: int | None

    @property
    def batch(self) -> int:
        return len(self.controllers)

    @property
    def dt(self) -> float:
        return float(self.reference.dt)


def _as_tuple(value: Any, kind: type, name: str) -> tuple:
    items = (value,) if isinstance(value, kind) else tuple(value)
    if not items:
        raise SimulationError(f"{name} must not be empty")
    for item in items:
        if not isinstance(item, kind):
            raise SimulationError(f"{name} must hold {kind.__name__} objects, got {type(item).__name__}")
    return items


def _rows(value: Any, B: int, shape: tuple[int, ...], name: str, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default[None]
    arr = np.asarray(value, dtype=float)
    if arr.shape == shape:
        arr = arr[None]
    if arr.shape[1:] != shape or arr.shape[0] not in (1, B):
        raise SimulationError(f"{name} must have shape {shape} or ({B}, *{shape}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{name} must be finite")
    return np.ascontiguousarray(arr)


def prepare(
    plant: RobotModel | Sequence[RobotModel],
    reference: Trajectory,
    controllers: Controller | Sequence[Controller],
    *,
    nominal: RobotModel | None = None,
    disturbance: Disturbance | None = None,
    integrator: str = "rk4",
    substeps: int = 1,
    record: bool = True,
    feedforward: np.ndarray | None = None,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
    limit_margin: float = 0.1,
    error_bound: float = np.pi,
    friction_velocity: float = 0.01,
    seed: int | None = None,
) -> Request:
    """Validate a request (see :func:`simulate` for the parameters)."""
    ctrls = _as_tuple(controllers, Controller, "controllers")
    plants = _as_tuple(plant, RobotModel, "plant")
    B = len(ctrls)
    if len(plants) not in (1, B):
        raise SimulationError(f"give one plant or one per controller ({B}), got {len(plants)}")
    if nominal is None:
        if len(plants) > 1:
            raise SimulationError("several plants need an explicit nominal model (the controller's)")
        nominal = plants[0]
    key = nominal.structure_key()
    n = nominal.n
    for p in plants:
        if p.n != n or p.structure_key() != key:
            raise SimulationError(
                f"plant {p.name!r} and nominal model {nominal.name!r} must share their kinematics "
                "(placements, axes, flange, gravity); model mismatch is inertial, friction and armature"
            )
    if not isinstance(reference, Trajectory):
        raise SimulationError(f"reference must be a Trajectory, got {type(reference).__name__}")
    if reference.n != n:
        raise SimulationError(f"the reference has {reference.n} joints, the robot {n}")
    if len(reference.t) < 2:
        raise SimulationError("the reference needs at least two samples")
    if integrator not in INTEGRATORS:
        raise SimulationError(f"unknown integrator {integrator!r}; use one of {sorted(INTEGRATORS)}")
    if not isinstance(substeps, int | np.integer) or substeps < 1:
        raise SimulationError(f"substeps must be a positive integer, got {substeps!r}")
    for name, value in (
        ("limit_margin", limit_margin),
        ("error_bound", error_bound),
        ("friction_velocity", friction_velocity),
    ):
        if not (np.isfinite(value) and value > 0):
            raise SimulationError(f"{name} must be a positive finite number, got {value!r}")
    structures = {c.structure() for c in ctrls}
    if len(structures) != 1:
        raise SimulationError(
            "a batch must share one control structure (law, torque mode, scheduling); "
            f"got {sorted(structures)}: simulate them in separate calls"
        )
    structure = structures.pop()
    cpar = np.stack([c.param_row(n) for c in ctrls])
    scheds = [c.scheduling(n) for c in ctrls]
    rules, centers, sigma = _scheduling_arrays(scheds)
    T = len(reference.t)
    if disturbance is None:
        disturbance = Disturbance.none(T, n, reference.dt)
    if not isinstance(disturbance, Disturbance):
        raise SimulationError(f"disturbance must be a Disturbance, got {type(disturbance).__name__}")
    disturbance.check(T=T, n=n, dt=reference.dt)
    disturbance.check_batch(B)
    if feedforward is None:
        ff = np.zeros((1, 0, n))
    else:
        ff = _rows(feedforward, B, (T, n), "feedforward", np.zeros((T, n)))
    q0a = _rows(q0, B, (n,), "q0", reference.q[0])
    qd0a = _rows(qd0, B, (n,), "qd0", reference.qd[0])
    return Request(
        plants=plants,
        nominal=nominal,
        reference=reference,
        controllers=ctrls,
        structure=structure,
        cpar=cpar,
        rules=rules,
        centers=centers,
        sigma=sigma,
        disturbance=disturbance,
        feedforward=ff,
        q0=q0a,
        qd0=qd0a,
        integrator=integrator,
        substeps=int(substeps),
        record=bool(record),
        limit_margin=float(limit_margin),
        error_bound=float(error_bound),
        friction_velocity=float(friction_velocity),
        seed=seed,
    )


def _scheduling_arrays(scheds: list[Scheduling | None]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if scheds[0] is None:
        return np.ones((1, 2, 1, 1)), np.zeros(1), np.ones(1)
    first = scheds[0]
    for s in scheds:
        assert s is not None
        if not (np.array_equal(s.centers, first.centers) and np.array_equal(s.sigma, first.sigma)):
            raise SimulationError("a batch of scheduled controllers must share the membership functions")
    rules = np.stack([s.rules for s in scheds if s is not None])
    if all(np.array_equal(r, rules[0]) for r in rules):
        rules = rules[:1]
    return np.ascontiguousarray(rules), np.asarray(first.centers, float), np.asarray(first.sigma, float)


def _plant_arrays(req: Request) -> tuple[np.ndarray, ...]:
    plants = req.plants
    P = np.stack([pack_inertials(p) for p in plants])
    arm = np.stack([p.armature for p in plants])
    visc = np.stack([p.viscous for p in plants])
    coul = np.stack([p.coulomb for p in plants])
    return P, arm, visc, coul


def _kernel_array(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """A writable C-contiguous copy if needed: Numba compiles a separate specialisation for
    read-only or non-contiguous arrays (tens of seconds), so every kernel argument is normalised."""
    a = np.asarray(a, dtype=dtype)
    if a.flags.writeable and a.flags.c_contiguous:
        return a
    return np.array(a, dtype=dtype, order="C", copy=True)


def run_kernel(req: Request, dynamics: str = "generated") -> SimulationResult:
    """Run a validated request on the compiled kernel."""
    kernel = load_kernel(req.nominal, dynamics)
    ref, nom, dist = req.reference, req.nominal, req.disturbance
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
    status = np.zeros(B, dtype=np.int64)
    fail = np.full(B, -1, dtype=np.int64)
    metrics = np.zeros((B, kernel.N_METRICS, n))
    sat = np.zeros((B, n), dtype=np.int64)
    shape = (B, T, n) if req.record else (1, 1, n)
    Q, QD, TAU, TAUD = (np.zeros(shape) for _ in range(4))
    AUX = np.zeros((B, T, 4 * n) if req.record else (1, 1, 4 * n))
    law, mode, fuzzy = (int(x) for x in req.structure)
    lower = np.where(np.isfinite(nom.lower), nom.lower, -1e300)
    upper = np.where(np.isfinite(nom.upper), nom.upper, 1e300)
    kernel.run_batch(
        qr,
        qdr,
        qddr,
        M0d,
        h0d,
        S,
        Pp,
        armp,
        visc,
        coul,
        float(req.friction_velocity),
        Pn,
        armn,
        law,
        mode,
        bool(fuzzy),
        A(req.cpar),
        A(req.centers),
        A(req.sigma),
        A(req.rules),
        A(req.feedforward),
        A(dist.wrench),
        A(dist.q_noise),
        A(dist.qd_noise),
        A(dist.q_quantum),
        A(dist.qd_quantum),
        A(req.q0),
        A(req.qd0),
        A(lower),
        A(upper),
        A(nom.effort_limit),
        float(req.limit_margin),
        float(req.error_bound),
        float(req.dt),
        int(req.substeps),
        INTEGRATORS[req.integrator],
        status,
        fail,
        metrics,
        sat,
        req.record,
        Q,
        QD,
        TAU,
        TAUD,
        AUX,
    )
    return SimulationResult.build(
        req,
        engine=f"kernel/{dynamics}",
        tau_ideal=tau_ideal,
        status=status,
        fail_step=fail,
        metrics=metrics_rows(metrics),
        sat_steps=sat,
        q=Q if req.record else None,
        qd=QD if req.record else None,
        tau=TAU if req.record else None,
        tau_disturbance=TAUD if req.record else None,
        aux=AUX if req.record else None,
    )


def simulate(
    plant: RobotModel | Sequence[RobotModel],
    reference: Trajectory,
    controllers: Controller | Sequence[Controller],
    *,
    nominal: RobotModel | None = None,
    disturbance: Disturbance | None = None,
    integrator: str = "rk4",
    substeps: int = 1,
    record: bool = True,
    engine: str = "kernel",
    dynamics: str = "generated",
    feedforward: np.ndarray | None = None,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
    limit_margin: float = 0.1,
    error_bound: float = np.pi,
    friction_velocity: float = 0.01,
    seed: int | None = None,
) -> SimulationResult:
    """Simulate a batch of closed loops following ``reference`` at its sampling step.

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
    integrator : {"rk4", "rk4_sdirk2", "semi_implicit_euler"}
        Plant integrator; friction is treated implicitly by all (see :mod:`armtune.sim.kernel`):
        RK4 with backward-Euler friction half-steps, with second-order SDIRK friction half-steps, or
        semi-implicit Euler.
    substeps : int
        Plant steps per control period.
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
    limit_margin : float
        A candidate is stopped and flagged when a joint leaves its limits by more than this [rad].
    error_bound : float
        ... or when a joint's tracking error exceeds this [rad].
    friction_velocity : float
        Speed scale of the smoothed Coulomb friction [rad/s].
    seed : int, optional
        The seed the disturbance was drawn with, recorded in the result.

    Returns
    -------
    SimulationResult
    """
    req = prepare(
        plant,
        reference,
        controllers,
        nominal=nominal,
        disturbance=disturbance,
        integrator=integrator,
        substeps=substeps,
        record=record,
        feedforward=feedforward,
        q0=q0,
        qd0=qd0,
        limit_margin=limit_margin,
        error_bound=error_bound,
        friction_velocity=friction_velocity,
        seed=seed,
    )
    if engine == "kernel":
        return run_kernel(req, dynamics)
    if engine == "reference":
        from armtune.sim.reference import run_reference

        return run_reference(req)
    raise SimulationError(f"engine must be 'kernel' or 'reference', got {engine!r}")
