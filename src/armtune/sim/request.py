"""``Request`` and ``prepare``: a closed-loop simulation request, validated, as the arrays both engines read.

:func:`prepare` checks every argument of :func:`armtune.sim.simulate` once and packs the controllers
into parameter rows and scheduling tables; the compiled kernel (:mod:`armtune.sim.engine`) and the
reference engine (:mod:`armtune.sim.pinocchio_loop`) both run the :class:`Request` it returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from armtune._forward import Forwarded
from armtune.control.base import Controller, Scheduling
from armtune.disturbances import Disturbance
from armtune.errors import SimulationError
from armtune.motion import Trajectory
from armtune.robot.model import RobotModel
from armtune.sim.options import SimulationSection
from armtune.sim.sensing import Sensing, batch_sensing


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
    record: bool
    seed: int | None
    options: SimulationSection
    candidate_sensing: tuple[Sensing, ...] = ()

    @property
    def batch(self) -> int:
        return len(self.controllers)

    def sensing_of(self, b: int) -> Sensing:
        """Candidate ``b``'s sensing: its own where the batch has one per candidate, else the shared one."""
        rows = self.candidate_sensing
        return rows[b] if len(rows) > 1 else self.sensing

    @property
    def dt(self) -> float:
        return float(self.reference.dt)

    sensing = Forwarded[Sensing]("options")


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
    record: bool = True,
    feedforward: np.ndarray | None = None,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
    seed: int | None = None,
    options: SimulationSection | None = None,
    **changes: Any,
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
    sensings = None
    if "sensing" in changes:  # one for the batch or one per candidate; the section holds the first
        sensings = batch_sensing(changes["sensing"], B)
        changes = {**changes, "sensing": sensings[0]}
    opts = SimulationSection.resolve(reference.dt, options, changes)
    if not np.isclose(opts.dt, reference.dt, rtol=1e-12, atol=0.0):
        raise SimulationError(
            f"simulation.dt = {opts.dt!r} but the reference is sampled every {reference.dt!r} s; "
            "build the motion at the simulation step"
        )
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
        record=bool(record),
        seed=seed,
        options=opts,
        candidate_sensing=sensings or (opts.sensing,),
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
