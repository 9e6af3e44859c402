"""Does the step resolve the arm's fastest closed-loop mode? An estimate made before simulating.

A fixed-step closed loop with the torque held over each control period (zero-order hold) and RK4
between samples has an error that grows like ``(|lambda| dt)^p`` with the fastest eigenvalue
``lambda`` of the loop. Far from the stability limit the numbers are right; near it they are
confidently wrong (the xArm6 of Table 4 at dt = 0.1 s reports status ok). :func:`fastest_modes`
estimates, per joint ``j``, from the smallest diagonal inertia along the motion
``m_j = min_t (M(q_d(t)) + armature)_jj`` of the plant (and of the nominal model):

* the **loop mode**: the fastest root of ``s^2 + a s + k`` with
  - computed torque (the gains act on accelerations, normalised by the nominal inertia, so
    ``r = m0_j / m_j`` scales them): parallel (eq. 4) ``a = r Kd + b_j / m_j``, ``k = r Kp``;
    cascade (eq. 6-8) ``a = r Kd + b_j / m_j``, ``k = r Kd Kp``;
  - independent-joint PD (the gains are torques per rad): ``a = (Kd + b_j) / m_j``,
    ``k = Kp / m_j`` (cascade: ``k = Kd Kp / m_j``);
  with the gains multiplied by the largest factor a fuzzy scheduler can apply, ``b_j`` the plant's
  viscous friction; integrated at the control period ``dt``;
* the **friction mode** ``(b_j + c_j / v0) / m_j``: the viscous friction plus the slope at rest of
  the smoothed Coulomb friction ``c_j tanh(v / v0)``. The kernel treats friction implicitly, so
  this mode is stable at any step, but it smears the stick-slip; integrated at ``dt / substeps``.

:func:`check_step` refuses (:class:`~armtune.errors.SimulationError`), or warns, when
``|lambda_loop| dt > LOOP_LIMIT`` or ``|lambda_friction| h > FRICTION_LIMIT``.

With the realistic loop (:class:`~armtune.sim.sensing.Sensing` with a delay of ``d`` samples, an
actuator lag ``tau_a`` or the differenced, low-passed velocity; the torque-rate limit is nonlinear
and left out) two rules are added, and without it nothing changes:

* **stability**: each joint's discrete closed loop at ``dt`` (:func:`closed_loop_matrix`: ZOH plant
  ``m_j q'' + b_j q' = tau`` at the smallest inertia and the plants' smallest viscous friction,
  backward difference, low-pass sections, ``z^-d``, exact lag, closed by the PD times ``m0_j``, at
  every rule output of a fuzzy scheduler) must have spectral radius below 1; a free integrator pole
  at ``z = 1`` (``Kp = 0``) is not counted. The same loop as :func:`armtune.analysis.stability.open_loop`,
  built with NumPy so that ``Scenario.simulate`` does not import python-control;
* **lag and filter modes**: ``max(1 / tau_a, 2 pi f_c) dt <= SENSOR_LIMIT``: one step per time
  constant, so the applied torque and the velocity estimate are resolved.

The delay itself needs no resolving: it is ``d`` whole samples, exact in the discrete loop, and what it
does to the loop (phase, instability) is judged by the stability rule.

The policy: every simulation checks that its step resolves the fastest mode (:func:`check_step`, run
by :func:`armtune.simulate` and :meth:`armtune.sim.scenario.Scenario.simulate` in the
``[simulation] step_check`` mode); the stability rule runs once, in an experiment's or a command's
explicit :func:`preflight` of the controllers it will run. A tuner's candidate whose loop is unstable
costs what its simulation says (the simulator stops diverging runs).

Notes
-----
Calibration (xArm6, Table 4 scenario without disturbance so that every step sees the same loop,
relative IAE error against dt = 0.1 ms; ``tests/analysis/test_stepcheck.py`` re-measures the key
points): the friction mode of the wrist is 2014 rad/s (b = c = 1, v0 = 0.01 rad/s, m = 0.050
kg m^2), and the PD row (Kp = 100, Kd = 20, loop mode 37 rad/s) is off by 0.60 % at 1 ms
(lambda_f dt = 2.0), 1.3 % at 2 ms (4.0), 3.4 % at 5 ms (10) and 6.8 % at 10 ms (20): about 0.3 %
per unit of ``lambda_f dt``, so 1 % at :data:`FRICTION_LIMIT` = 3.3. The loop mode adds to that
once ``lambda dt`` nears 1: Kp = Kd = 200 (loop mode 219 rad/s) is off by 0.54 % at 1 ms, 4.3 %
at 5 ms (lambda dt = 1.1, 0.9 % more than the PD row at the same step) and 25 % at 10 ms (2.2);
hence :data:`LOOP_LIMIT` = 1. The shipped 1 ms passes with the tuner's whole box and the fuzzy
scheduler's factors (loop mode 323 rad/s); 2 ms, 10 ms and 0.1 s are refused.

Realistic loop (same scenario, computed-torque PD at (Kp, Kd) = (100, 20), (200, 100), (200, 200);
reference dt = 0.1 ms at equal dead time in seconds, i.e. ``10 d dt / 1 ms`` samples, same lag and
filter; ``substeps = dt / 0.1 ms`` so that friction is resolved and only the sampling of the loop
differs): every passing row is within 0.04 % (within 0.6 % at 1 ms with one substep, the friction
error above); every row off by more than 0.2 % is refused as unstable: delay 2, lag 5 ms,
difference + 40 Hz LP2 at (200, 200) is off by 2.5 % at 0.5 ms (spectral radius 1.0016), 12 % at
1 ms (1.0075), 21 % at 2 ms; at (200, 100) by 2.1 % at 4 ms (1.0059). The lag and filter modes are
conservative for the IAE: lag 2 ms alone is off by 0.01 % at 4 ms (``dt / tau_a = 2``, refused)
and 0.3 % at 20 ms; delay 1, lag 2 ms, 100 Hz LP1 by 0.11 % at 4 ms (2.5). The shipped 1 ms with
delay 1, lag 2 ms, difference + 100 Hz LP2 passes the Table 4 preflight (tuner corner and the
scheduler's rules: spectral radius 0.9994); with 40 Hz, or delay 2 and lag 5 ms, it is unstable at
the box corner (Kd = 200 and its 1.52 factor are above the loop's Kd limit, about 183).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.control.base import Controller
from armtune.errors import SimulationError
from armtune.robot.model import ARRAY_FIELDS, RobotModel

if TYPE_CHECKING:
    from armtune.motion import Trajectory
    from armtune.sim.request import Request
    from armtune.sim.scenario import Scenario
    from armtune.sim.sensing import Sensing

#: Largest ``|lambda_loop| dt`` accepted (about 1 % on the IAE, see the Notes).
LOOP_LIMIT = 1.0
#: Largest ``|lambda_friction| dt / substeps`` accepted (about 1 % on the IAE, see the Notes).
FRICTION_LIMIT = 3.3
#: Largest ``dt / tau_a`` and ``2 pi f_c dt`` accepted (the lag's and the velocity filter's modes).
SENSOR_LIMIT = 1.0
#: A loop whose discrete closed-loop spectral radius reaches ``1 - STABILITY_TOL`` is unstable.
STABILITY_TOL = 1e-10
#: A pole this close to ``z = 1`` is the free integrator of a ``Kp = 0`` loop, not counted.
INTEGRATOR_TOL = 1e-9
#: At most this many samples of the motion are used for the inertia along it.
INERTIA_SAMPLES = 500
MODES = ("error", "warn", "off")


def model_motion_key(robot: RobotModel, q: np.ndarray) -> str:
    """A key of a (model, motion) pair: the SHA-256 of the motion's samples and of every array of the
    model, for the caches of what is computed along one motion of one arm."""
    h = hashlib.sha256(np.ascontiguousarray(q, dtype=float).tobytes())
    for key in ARRAY_FIELDS:
        h.update(np.ascontiguousarray(getattr(robot, key), dtype=float).tobytes())
    return h.hexdigest()


def path_inertia(robot: RobotModel, reference: Trajectory) -> np.ndarray:
    """Smallest diagonal of ``M(q_d(t))`` (armature included) along the motion, shape (n,) [kg m^2].

    At most :data:`INERTIA_SAMPLES` samples, evenly spread and including both ends. The last few
    (model, motion) pairs are remembered by the bytes of their arrays, so that repeated simulations of
    one motion (learning trials, a benchmark's loop) compute it once.
    """
    from armtune.robot.pinocchio import mass_matrix

    T = len(reference.t)
    idx = np.unique(np.linspace(0, T - 1, min(T, INERTIA_SAMPLES)).round().astype(int))
    key = model_motion_key(robot, reference.q[idx])
    if key not in _INERTIA:
        if len(_INERTIA) >= 16:
            _INERTIA.pop(next(iter(_INERTIA)))
        _INERTIA[key] = np.min([np.diag(mass_matrix(robot, reference.q[k])) for k in idx], axis=0)
    return _INERTIA[key].copy()


_INERTIA: dict[str, np.ndarray] = {}


def _fastest_root(a: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Largest ``|s|`` of ``s^2 + a s + k = 0`` (a, k >= 0), elementwise."""
    disc = a * a - 4.0 * k
    over = 0.5 * (a + np.sqrt(np.maximum(disc, 0.0)))
    return np.where(disc >= 0.0, over, np.sqrt(k))


def _factors(ctrl: Controller, n: int) -> tuple[float, float]:
    sched = ctrl.scheduling(n)
    if sched is None:
        return 1.0, 1.0
    return float(np.max(sched.rules[0])), float(np.max(sched.rules[1]))


def loop_modes(ctrl: Controller, m: np.ndarray, m0: np.ndarray, viscous: np.ndarray) -> np.ndarray:
    """Fastest closed-loop eigenvalue magnitude per joint of one controller, shape (n,) [1/s].

    Parameters
    ----------
    ctrl : Controller
    m, m0 : ndarray, shape (n,)
        Smallest diagonal inertia along the motion of the plant and of the nominal model [kg m^2].
    viscous : ndarray, shape (n,)
        The plant's viscous friction [N m s/rad].
    """
    n = len(m)
    kp, kd = ctrl.gains(n)
    fp, fd = _factors(ctrl, n)
    kp, kd = kp * fp, kd * fd
    stiff = kd * kp if ctrl.law == "cascade" else kp
    if ctrl.mode in ("ct_desired", "ct_measured"):
        r = m0 / m
        return _fastest_root(r * kd + viscous / m, r * stiff)
    return _fastest_root((kd + viscous) / m, stiff / m)


def realistic(sensing: Sensing | None) -> bool:
    """Whether the linear part of the realistic loop is on (delay, actuator lag or differenced velocity).

    The torque-rate limit is nonlinear and does not change the check.
    """
    return sensing is not None and (sensing.delay > 0 or sensing.actuator_tau > 0 or sensing.difference)


def _zoh(m: float, b: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH sampling of ``m q'' + b q' = tau``: ``Ad`` (2, 2), ``Bd`` (2,) on ``(q, qd)``."""
    beta = b / m
    if beta * dt < 1e-6:
        g, h = dt - 0.5 * beta * dt * dt, dt * dt * (0.5 - beta * dt / 6.0)
    else:
        g = -math.expm1(-beta * dt) / beta
        h = (dt - g) / beta
    return np.array([[1.0, g], [0.0, math.exp(-beta * dt)]]), np.array([h, g]) / m


def closed_loop_matrix(gain: np.ndarray, m: float, b: float, dt: float, sensing: Sensing) -> np.ndarray:
    """One joint's discrete closed loop ``s[k+1] = Phi s[k]`` under ``tau_c = -gain . (q_m, v)``.

    Parameters
    ----------
    gain : ndarray, shape (..., 2)
        Feedback on the measured position and the velocity estimate (the PD law times the nominal
        inertia for computed-torque laws; cascade: ``Kd (Kp, 1)``).
    m, b : float
        Effective inertia [kg m^2] and viscous friction [N m s/rad] of the joint.
    dt : float
        Control period [s].
    sensing : Sensing

    Returns
    -------
    ndarray, shape (..., nx, nx)
        State ``(q, qd, q_m[k-1], filter sections, commands tau_c[k-1..k-d], lag output)``: the
        kernel's recursions of :mod:`armtune.sim.sensing` (backward difference, low-pass sections,
        delay, exact lag, ZOH plant), the same loop as :func:`armtune.analysis.stability.open_loop`
        closed by the PD.
    """
    Ad, Bd = _zoh(m, b, dt)
    order, d, diff = sensing.filter_order, sensing.delay, sensing.difference
    lag = sensing.actuator_tau > 0
    nx = 2 + int(diff) + order + d + int(lag)
    i_prev, i_filt, i_del, i_lag = 2, 2 + int(diff), 2 + int(diff) + order, nx - 1
    eye = np.eye(nx)
    q = eye[0]
    if diff:
        v = (eye[0] - eye[i_prev]) / dt
        a = sensing.filter_coefficient(dt)
        sections = []
        for i in range(order):
            v = eye[i_filt + i] + a * (v - eye[i_filt + i])
            sections.append(v)
    else:
        v, sections = eye[1], []
    gain = np.asarray(gain, dtype=float)
    tau_c = -(gain[..., 0, None] * q + gain[..., 1, None] * v)  # (..., nx)
    applied = np.broadcast_to(eye[i_del + d - 1], tau_c.shape) if d else tau_c
    if lag:
        c = sensing.lag_coefficient(dt)
        torque = eye[i_lag] + c * (applied - eye[i_lag])
    else:
        torque = applied
    rows = np.zeros(tau_c.shape[:-1] + (nx, nx))
    rows[..., 0, :] = Ad[0, 0] * eye[0] + Ad[0, 1] * eye[1] + Bd[0] * torque
    rows[..., 1, :] = Ad[1, 1] * eye[1] + Bd[1] * torque
    if diff:
        rows[..., i_prev, :] = eye[0]
    for i, sec in enumerate(sections):
        rows[..., i_filt + i, :] = sec
    if d:
        rows[..., i_del, :] = tau_c
        for i in range(1, d):
            rows[..., i_del + i, :] = eye[i_del + i - 1]
    if lag:
        rows[..., i_lag, :] = torque
    return rows


def _feedback(ctrl: Controller, n: int, m0: np.ndarray, fp: float, fd: float) -> np.ndarray:
    """The PD's feedback on ``(q_m, v)`` per joint with the gain factors ``fp, fd``, shape (n, 2)."""
    kp, kd = ctrl.gains(n)
    kp, kd = kp * fp, kd * fd
    k = np.stack([kd * kp, kd], axis=-1) if ctrl.law == "cascade" else np.stack([kp, kd], axis=-1)
    scale = m0 if ctrl.mode in ("ct_desired", "ct_measured") else np.ones(n)
    return scale[:, None] * k


def _factor_pairs(ctrl: Controller, n: int) -> list[tuple[float, float]]:
    """The scheduler's distinct rule outputs ``(Kp factor, Kd factor)`` ((1, 1) without one).

    Both factors are the same centre average of the rule levels (eq. 10), so every scheduled pair
    lies in the convex hull of these points; the filter and rate limit keep it there.
    """
    sched = ctrl.scheduling(n)
    if sched is None:
        return [(1.0, 1.0)]
    p, d = np.asarray(sched.rules[0], float).ravel(), np.asarray(sched.rules[1], float).ravel()
    return sorted({(float(x), float(y)) for x, y in zip(p, d, strict=True)})


@dataclass(frozen=True)
class Instability:
    """The least stable loop of a batch under the realistic-loop options.

    Attributes
    ----------
    joint : int
        0-based joint index.
    radius : float
        Spectral radius of its discrete closed loop (>= 1: unstable).
    kp, kd : float
        The gains (the scheduler's factors included) at which it is reached.
    inertia : float
        The joint's smallest inertia along the motion [kg m^2].
    scheduled : bool
        Whether the gains include a fuzzy scheduler's factors.
    """

    joint: int
    radius: float
    kp: float
    kd: float
    inertia: float
    scheduled: bool = False


def spectral_radii(
    controllers: Sequence[Controller],
    m: np.ndarray,
    m0: np.ndarray,
    viscous: np.ndarray,
    dt: float,
    sensing: Sensing,
) -> tuple[np.ndarray, Instability]:
    """Largest closed-loop pole modulus per joint over the batch and the scheduler's rule outputs,
    shape (n,).

    Returns the radii and the worst joint's :class:`Instability` record.
    """
    n = len(m)
    cases = [(c, fp, fd) for c in controllers for fp, fd in _factor_pairs(c, n)]
    gains = np.array([_feedback(c, n, m0, fp, fd) for c, fp, fd in cases])  # (cases, n, 2)
    radius = np.zeros(n)
    where = [0] * n
    for j in range(n):
        Phi = closed_loop_matrix(gains[:, j], m[j], viscous[j], dt, sensing)
        z = np.linalg.eigvals(Phi)
        z = np.where(np.abs(z - 1.0) < INTEGRATOR_TOL, 0.0, z)  # Kp = 0: a free integrator, bounded
        rho = np.abs(z).max(axis=1)
        where[j] = int(np.argmax(rho))
        radius[j] = rho[where[j]]
    j = int(np.argmax(radius))
    c, fp, fd = cases[where[j]]
    kp, kd = c.gains(n)
    scheduled = c.scheduling(n) is not None
    return radius, Instability(
        j, float(radius[j]), float(kp[j] * fp), float(kd[j] * fd), float(m[j]), scheduled
    )


def sensor_modes(sensing: Sensing | None) -> float:
    """Fastest mode of the actuator lag and the velocity filter, ``max(1 / tau_a, 2 pi f_c)`` [1/s]."""
    if not realistic(sensing):
        return 0.0
    assert sensing is not None
    lam = 1.0 / sensing.actuator_tau if sensing.actuator_tau > 0 else 0.0
    if sensing.filter_order:
        lam = max(lam, 2.0 * math.pi * sensing.velocity_cutoff)
    return lam


def describe_sensing(sensing: Sensing, dt: float) -> str:
    """The realistic-loop options in the config's names, one phrase."""
    parts = [
        f"delay = {sensing.delay} ({sensing.delay * dt * 1e3:g} ms)",
        f"actuator_tau = {sensing.actuator_tau:g} s",
    ]
    parts.append(f"velocity = {sensing.velocity!r}")
    if sensing.difference:
        parts.append(f"velocity_cutoff = {sensing.velocity_cutoff:g} Hz")
        parts.append(f"velocity_order = {sensing.velocity_order}")
    return ", ".join(parts)


@dataclass(frozen=True)
class StepReport:
    """The step check of one batch.

    Attributes
    ----------
    dt : float
        Control period [s].
    substeps : int
        Plant integration steps per control period.
    loop : ndarray, shape (n,)
        Fastest loop mode per joint over the batch [1/s].
    friction : ndarray, shape (n,)
        Friction mode per joint [1/s].
    ok : bool
        Every mode within its limit and (with the realistic loop) every joint's loop stable.
    dt_max : float
        Largest control period that passes the mode limits [s] (with a delay in samples, the dead
        time shrinks with it).
    delay : int
        Control delay [samples] (judged by the stability rule, exact in samples).
    sensor : float
        Fastest mode of the actuator lag and the velocity filter [1/s] (0: none).
    radius : ndarray, shape (n,) or None
        Spectral radius of each joint's discrete closed loop (realistic loop only).
    instability : Instability or None
        The least stable joint's record (realistic loop only).
    sensing : Sensing or None
        The realistic-loop options checked (None: off).
    """

    dt: float
    substeps: int
    loop: np.ndarray
    friction: np.ndarray
    ok: bool
    dt_max: float
    delay: int = 0
    sensor: float = 0.0
    radius: np.ndarray | None = None
    instability: Instability | None = None
    sensing: Sensing | None = None

    @property
    def stable(self) -> bool:
        """Whether every joint's discrete loop is stable (True without the realistic loop)."""
        return self.instability is None or self.instability.radius < 1.0 - STABILITY_TOL

    def worst(self) -> tuple[str, int | None, float, float]:
        """(mode kind, joint index or None for every joint, ``|lambda|`` [1/s], lambda times its step) of
        the worst offender."""
        jl, jf = int(np.argmax(self.loop)), int(np.argmax(self.friction))
        rl = self.loop[jl] * self.dt / LOOP_LIMIT
        rf = self.friction[jf] * self.dt / self.substeps / FRICTION_LIMIT
        rs = self.sensor * self.dt / SENSOR_LIMIT
        if rs > max(rl, rf):
            return "actuator lag / velocity filter", None, float(self.sensor), rs * SENSOR_LIMIT
        if rl >= rf:
            return "closed loop (gains, inertia, viscous friction)", jl, float(self.loop[jl]), rl * LOOP_LIMIT
        return (
            "friction (viscous + smoothed Coulomb slope over the inertia)",
            jf,
            float(self.friction[jf]),
            rf * FRICTION_LIMIT,
        )

    def reason(self) -> str:
        """Why the step is too coarse: dt and the mode."""
        kind, j, lam, x = self.worst()
        if kind.startswith("actuator"):
            limit, product = SENSOR_LIMIT, "|lambda| dt"
        elif kind.startswith("closed"):
            limit, product = LOOP_LIMIT, "|lambda| dt"
        else:
            limit, product = FRICTION_LIMIT, "|lambda| dt"
        where = "every joint" if j is None else f"joint {j + 1}"
        return (
            f"dt = {self.dt:g} s does not resolve the fastest mode of the closed loop: {where}, "
            f"{kind}, |lambda| = {lam:.4g} 1/s ({product} = {x:.3g} > {limit:g}: results would be off "
            "by more than about 1 %)"
        )

    def message(self) -> str:
        """One line: what is wrong (an unstable loop first, else dt and the mode) and what to change."""
        if not self.stable:
            assert self.instability is not None and self.sensing is not None
            u = self.instability
            factors = ", the scheduler's factors included" if u.scheduled else ""
            return (
                f"dt = {self.dt:g} s with sensing {describe_sensing(self.sensing, self.dt)}: joint "
                f"{u.joint + 1}'s loop is unstable at its smallest inertia {u.inertia:.4g} kg m^2 "
                f"(discrete closed-loop spectral radius {u.radius:.4f} >= 1 at Kp = {u.kp:.4g}, "
                f"Kd = {u.kd:.4g}{factors}); lower the gains, the delay or "
                "actuator_tau, raise velocity_cutoff or shorten dt (the delay is in samples), "
                "or step_check = 'warn' to run anyway"
            )
        return f"{self.reason()}; use dt <= {self.dt_max:.3g} s, or step_check = 'warn' to run anyway"

    def to_dict(self) -> dict[str, Any]:
        kind, j, lam, x = self.worst()
        out = {
            "ok": self.ok,
            "dt": self.dt,
            "dt_max": self.dt_max,
            "mode": kind,
            "joint": None if j is None else j + 1,
            "lambda": lam,
            "lambda_dt": x,
            "message": self.message(),
        }
        if self.instability is not None:
            out["stable"] = self.stable
            out["spectral_radius"] = self.instability.radius
            out["unstable_joint"] = None if self.stable else self.instability.joint + 1
        return out


def estimate(
    plants: Sequence[RobotModel],
    nominal: RobotModel,
    reference: Trajectory,
    controllers: Sequence[Controller],
    *,
    friction_velocity: float,
    substeps: int = 1,
    inertia: tuple[np.ndarray, np.ndarray] | None = None,
    sensing: Sensing | None = None,
) -> StepReport:
    """The step check of a batch: the modes (see the module docstring), without the stability rule.

    Parameters
    ----------
    plants : sequence of RobotModel
    nominal : RobotModel
    reference : Trajectory
        Its step is the control period.
    controllers : sequence of Controller
    friction_velocity : float
        Coulomb smoothing speed v0 [rad/s].
    substeps : int
    inertia : (ndarray, ndarray), optional
        Precomputed ``(plant, nominal)`` :func:`path_inertia` (the plant's: minimum over plants).
    sensing : Sensing, optional
        The realistic loop (None or its linear options off: the check without it, bit for bit).
    """
    if inertia is None:
        m = np.min([path_inertia(p, reference) for p in plants], axis=0)
        m0 = path_inertia(nominal, reference)
    else:
        m, m0 = inertia
    viscous = np.max([p.viscous for p in plants], axis=0)
    coulomb = np.max([p.coulomb for p in plants], axis=0)
    with np.errstate(over="ignore", invalid="ignore"):  # gains or frictions near 1e308: an infinite mode
        loop = np.max([loop_modes(c, m, m0, viscous) for c in controllers], axis=0)
        friction = (viscous + coulomb / friction_velocity) / m
    loop = np.where(np.isnan(loop), np.inf, loop)
    friction = np.where(np.isnan(friction), np.inf, friction)
    dt = float(reference.dt)
    limits = [LOOP_LIMIT / loop.max() if loop.max() > 0 else np.inf]
    if friction.max() > 0:
        limits.append(FRICTION_LIMIT * substeps / friction.max())
    if not realistic(sensing):
        dt_max = float(min(limits))
        return StepReport(dt, int(substeps), loop, friction, bool(dt <= dt_max), dt_max)
    assert sensing is not None
    d = sensing.delay
    sensor = sensor_modes(sensing)
    if sensor > 0:
        limits.append(SENSOR_LIMIT / sensor)
    dt_max = float(min(limits))
    return StepReport(
        dt, int(substeps), loop, friction, bool(dt <= dt_max), dt_max, d, sensor, None, None, sensing
    )


def with_stability(
    report: StepReport,
    plants: Sequence[RobotModel],
    controllers: Sequence[Controller],
    inertia: tuple[np.ndarray, np.ndarray],
) -> StepReport:
    """``report`` (of :func:`estimate`) with the stability rule applied (itself without the realistic
    loop): each joint's discrete closed loop must have a spectral radius below 1."""
    if not realistic(report.sensing):
        return report
    assert report.sensing is not None
    least = np.min([p.viscous for p in plants], axis=0)
    radius, worst = spectral_radii(list(controllers), *inertia, least, report.dt, report.sensing)
    ok = bool(report.ok and worst.radius < 1.0 - STABILITY_TOL)
    return dataclasses.replace(report, ok=ok, radius=radius, instability=worst)


def check_step(
    run: Scenario | Request,
    controllers: Sequence[Controller],
    mode: str = "error",
    *,
    inertia: tuple[np.ndarray, np.ndarray] | None = None,
    sensing: Sequence[Sensing] | None = None,
) -> StepReport | None:
    """The step check of every simulation: estimate it for ``controllers`` on ``run`` (a scenario or a
    validated request: its plants, nominal model, reference and options) and act on it.

    ``mode``: ``"error"`` raises :class:`SimulationError` with :meth:`StepReport.message`,
    ``"warn"`` issues a :class:`UserWarning` and returns the report (the caller marks the result),
    ``"off"`` skips the estimate (returns None). ``inertia``: :func:`path_inertia` of the plants and
    the nominal model, if known. ``sensing``: one per controller instead of the options' (each group
    of controllers sharing one is checked with it; the report is the first failing group's).
    """
    if sensing is None:
        return _act(_estimate(run, controllers, mode, inertia), mode)
    groups: dict[Sensing, list[Controller]] = {}
    for c, s in zip(controllers, sensing, strict=True):
        groups.setdefault(s, []).append(c)
    reports = [_act(_estimate(run, cs, mode, inertia, s), mode) for s, cs in groups.items()]
    return next((r for r in reports if r is not None and not r.ok), reports[0])


def preflight(
    run: Scenario | Request,
    controllers: Sequence[Controller],
    mode: str = "error",
    *,
    inertia: tuple[np.ndarray, np.ndarray] | None = None,
) -> StepReport | None:
    """:func:`check_step` with the stability rule (:func:`with_stability`): the one check an experiment
    or a command makes of the controllers it will run, before running them."""
    report = _estimate(run, controllers, mode, inertia)
    if report is not None:
        if inertia is None:
            inertia = _inertia(run)
        report = with_stability(report, run.plants, list(controllers), inertia)
    return _act(report, mode)


def _inertia(run: Scenario | Request) -> tuple[np.ndarray, np.ndarray]:
    m = np.min([path_inertia(p, run.reference) for p in run.plants], axis=0)
    return m, path_inertia(run.nominal, run.reference)


def _estimate(
    run: Scenario | Request,
    controllers: Sequence[Controller],
    mode: str,
    inertia: tuple[np.ndarray, np.ndarray] | None,
    sensing: Sensing | None = None,
) -> StepReport | None:
    if mode not in MODES:
        raise SimulationError(f"step_check must be one of {', '.join(MODES)}, got {mode!r}")
    if mode == "off":
        return None
    options = run.options
    return estimate(
        run.plants,
        run.nominal,
        run.reference,
        list(controllers),
        friction_velocity=options.friction_velocity,
        substeps=options.substeps,
        inertia=inertia if inertia is not None else _inertia(run),
        sensing=options.sensing if sensing is None else sensing,
    )


def _act(report: StepReport | None, mode: str) -> StepReport | None:
    if report is not None and not report.ok:
        if mode == "error":
            raise SimulationError(report.message())
        warnings.warn(report.message(), UserWarning, stacklevel=4)
    return report


__all__ = [
    "FRICTION_LIMIT",
    "LOOP_LIMIT",
    "MODES",
    "SENSOR_LIMIT",
    "Instability",
    "StepReport",
    "check_step",
    "closed_loop_matrix",
    "estimate",
    "loop_modes",
    "path_inertia",
    "preflight",
    "realistic",
    "sensor_modes",
    "spectral_radii",
    "with_stability",
]
