"""Iterative learning control: the paper's eq. (17) over repeated trials of the same motion.

Trial ``j`` applies ``tau^j = Kp^j e^j + Kd^j de^j + Q[tau^{j-1}]``: an independent-joint PD on the
current error (no model, no gravity compensation) plus, as a feed-forward, the zero-phase filtered
torque the arm received in the previous trial. ``tau^0`` is zero or the nominal computed torque along
the reference. This module holds the law and its update step (:meth:`IterativeLearningPD.update`:
the previous trial's torque in, the next trial's controller and feed-forward out); the trials
themselves, one simulation each from the same initial state under the same (repeating) disturbance
realisation, are run by :func:`armtune.sim.trials.run_trials`.

Why the trials converge (and when they do not)
----------------------------------------------
For one joint with inertia ``M`` and a torque ``tau*`` that would track exactly, the torque deficit
``d^j = tau* - tau^j`` obeys ``d^j = (1 - K P) d^{j-1}`` with ``K P = (Kd s + Kp) / (M s^2 + Kd s + Kp)``,
so in the trial domain ``|d^j(iw)| / |d^{j-1}(iw)| = M w^2 / |Kp - M w^2 + i Kd w|``. It is below 1 at
every frequency, a monotone decrease of the error trial after trial, when ``Kd^2 > 2 Kp M``;
it tends to 1 at high frequency, where nothing is learned but noise and rounding accumulate, hence
the Q-filter. At a 1 kHz control rate the velocity feedback itself is stable only for
``Kd dt / M < 2``: with gains growing by ``beta(j)``, ``beta Kd dt / M_jj < 2`` for every joint. Both
conditions tie the gains to each joint's inertia, which on the xArm6 spans two orders of magnitude
(the wrist's M66 is about 1.4e-4 kg m^2 without armature): the paper's gains as one scalar pair for
all joints give ``Kd dt / M66`` of about 1100 (3.2 with 0.05 kg m^2 armature), and the wrist
diverges at once (or, with armature, its error grows trial after trial). A moderate shared pair can
satisfy both conditions only where armature makes the wrist heavy. :func:`ilc_gains` sizes
per-joint gains from M(q) along the motion; its default ``omega = 20 rad/s`` was the best of 20, 25
and 30 on a 2 s xArm6 motion under the repeating 'paper' disturbance: a stiffer loop reaches the
floor set by the (repeating) encoder noise sooner, but the floor is higher.

Measured (2 s, four via points, xArm6 with 0.05 kg m^2 armature, the 'paper' disturbance repeated
in every trial, defaults: per-joint gains, beta up to 3, 20 Hz Q-filter): from ``tau^0 = 0`` IAE,
ISE, RMS and V fall strictly over 10 trials, IAE to 0.07 % of trial 1, max |e| to 1.0 %. From the
nominal computed torque the error reaches about 1 % of trial 1 by trial 7 and then creeps up: the
learning tracks the repeating encoder noise, so the paper's claim of a fall in every trial fails
there. Without the Q-filter on the armature-free arm the error is least near trial 15 and grows
after it. Constant gains still converge here (0.44 % after 10 trials), only slower.

The paper's Lyapunov function (eq. 20) is not in our reference. We record an energy-like trial
functional instead (our reading): ``V^j = integral of (1/2 de^T M(q_d) de + 1/2 e^T Kp^1 e) dt``,
kinetic energy of the error motion plus the potential of the first trial's PD spring (fixed over the
trials so that the gain growth does not change V by itself).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armtune.control.base import per_joint
from armtune.control.pd import IndependentJointPD
from armtune.errors import ControllerError
from armtune.motion import Trajectory
from armtune.robot.model import RobotModel

INITIAL = ("zero", "nominal")


@dataclass(frozen=True)
class GainSchedule:
    """The gain growth ``beta(j)`` over trials ``j = 1, 2, ...`` (``beta(1) = 1``), capped.

    Parameters
    ----------
    growth : float
        ``"linear"``: ``beta(j) = 1 + growth (j - 1)``; ``"geometric"``: ``(1 + growth)^(j - 1)``.
        0 keeps the gains constant.
    cap : float
        Upper bound on beta (>= 1).
    kind : {"linear", "geometric"}
        The growth law (see ``growth``).
    """

    growth: float = 0.25
    cap: float = 3.0
    kind: str = "linear"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.growth) and self.growth >= 0.0):
            raise ControllerError(f"growth must be a non-negative finite number, got {self.growth!r}")
        if not (math.isfinite(self.cap) and self.cap >= 1.0):
            raise ControllerError(f"cap must be a finite number >= 1, got {self.cap!r}")
        if self.kind not in ("linear", "geometric"):
            raise ControllerError(f"kind must be 'linear' or 'geometric', got {self.kind!r}")

    def __call__(self, j: int) -> float:
        if j < 1:
            raise ControllerError(f"trials count from 1, got {j}")
        grown = 1.0 + self.growth * (j - 1) if self.kind == "linear" else (1.0 + self.growth) ** (j - 1)
        return float(min(self.cap, grown))

    @property
    def peak(self) -> float:
        """The largest beta the schedule reaches (its cap, or 1 without growth)."""
        return self.cap if self.growth > 0.0 else 1.0


@dataclass(frozen=True)
class QFilter:
    """Zero-phase low-pass Q-filter of the learned torque: Butterworth run forward and backward.

    Parameters
    ----------
    cutoff : float
        Cutoff frequency [Hz] of the single-pass filter (filtfilt squares its magnitude response).
    order : int
        Butterworth order of the single pass.
    """

    cutoff: float = 20.0
    order: int = 2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cutoff) and self.cutoff > 0.0):
            raise ControllerError(f"cutoff must be a positive frequency in Hz, got {self.cutoff!r}")
        if not (isinstance(self.order, int) and 1 <= self.order <= 8):
            raise ControllerError(f"order must be an integer from 1 to 8, got {self.order!r}")

    def __call__(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """``tau`` (T, n) filtered along time with :func:`scipy.signal.filtfilt` [N m]."""
        from scipy.signal import butter, filtfilt

        nyquist = 0.5 / dt
        if self.cutoff >= nyquist:
            raise ControllerError(
                f"cutoff {self.cutoff} Hz is not below the Nyquist frequency {nyquist:g} Hz of dt = {dt}"
            )
        b, a = butter(self.order, self.cutoff / nyquist)
        pad = 3 * max(len(a), len(b))
        if tau.shape[0] <= pad:
            raise ControllerError(f"the Q-filter needs more than {pad} samples, got {tau.shape[0]}")
        return filtfilt(b, a, tau, axis=0)


@dataclass(frozen=True)
class ILCGains:
    """Per-joint learning gains sized to the inertia along a motion (see :func:`ilc_gains`).

    Attributes
    ----------
    kp, kd : ndarray, shape (n,)
        First-trial stiffness [N m/rad] and damping [N m s/rad].
    m_min, m_max : ndarray, shape (n,)
        Range of the diagonal inertia ``M_jj(q_d(t))`` along the motion [kg m^2].
    """

    kp: np.ndarray
    kd: np.ndarray
    m_min: np.ndarray
    m_max: np.ndarray

    def monotone_margin(self) -> np.ndarray:
        """``Kd^2 / (2 Kp M_max)`` per joint: above 1 means monotone convergence (per-joint model)."""
        with np.errstate(divide="ignore"):
            return self.kd**2 / (2.0 * self.kp * self.m_max)

    def stability_number(self, beta: float, dt: float) -> np.ndarray:
        """``beta Kd dt / M_min`` per joint: the velocity loop at step ``dt`` is stable below 2."""
        return beta * self.kd * dt / self.m_min


def inertia_along(robot: RobotModel, reference: Trajectory) -> np.ndarray:
    """The inertia matrix ``M(q_d(t))`` at every reference sample, shape (T, n, n) [kg m^2]."""
    from armtune.robot.pinocchio import mass_matrix

    return np.stack([mass_matrix(robot, q) for q in reference.q])


def ilc_gains(
    robot: RobotModel,
    reference: Trajectory,
    *,
    omega: float = 20.0,
    zeta: float = 1.0,
    beta_max: float = 3.0,
    loop_bound: float = 1.0,
) -> ILCGains:
    """Per-joint learning gains from the diagonal inertia along the motion.

    ``Kp_j = omega^2 M_max,j`` and ``Kd_j = 2 zeta omega M_max,j``: each joint's PD behaves like a
    second-order loop of natural frequency ``omega`` and damping ``zeta`` at its heaviest. Where the
    damping would break the sampled-loop condition ``beta_max Kd_j dt / M_min,j <= loop_bound`` (< 2),
    Kd is lowered to meet it and Kp to keep ``Kd^2 >= 2 Kp M_max`` (monotone convergence).

    Parameters
    ----------
    robot : RobotModel
        The model whose inertia sizes the gains (the controller's nominal model).
    reference : Trajectory
        The repeated motion; its step ``dt`` is the control period.
    omega : float
        Natural frequency of each joint's loop at the first trial [rad/s].
    zeta : float
        Damping ratio; ``zeta > 1/sqrt(2)`` gives ``Kd^2 > 2 Kp M``.
    beta_max : float
        The largest gain factor the schedule will reach.
    loop_bound : float
        Bound on ``beta_max Kd dt / M_min`` (below the limit 2, for margin).

    Returns
    -------
    ILCGains
    """
    for name, val in (("omega", omega), ("zeta", zeta), ("beta_max", beta_max), ("loop_bound", loop_bound)):
        if not (math.isfinite(val) and val > 0.0):
            raise ControllerError(f"{name} must be positive and finite, got {val!r}")
    if beta_max < 1.0 or loop_bound >= 2.0:
        raise ControllerError(f"need beta_max >= 1 and loop_bound < 2, got {beta_max} and {loop_bound}")
    M = inertia_along(robot, reference)
    diag = np.diagonal(M, axis1=1, axis2=2)
    m_min, m_max = diag.min(axis=0), diag.max(axis=0)
    kp = omega**2 * m_max
    kd = 2.0 * zeta * omega * m_max
    kd_cap = loop_bound * m_min / (beta_max * reference.dt)
    capped = kd > kd_cap
    kd = np.where(capped, kd_cap, kd)
    kp = np.where(capped, np.minimum(kp, kd**2 / (2.0 * m_max)), kp)
    return ILCGains(kp=kp, kd=kd, m_min=m_min, m_max=m_max)


@dataclass(frozen=True)
class IterativeLearningPD:
    """The eq. (17) learning controller: PD on the current trial's error plus last trial's torque.

    Parameters
    ----------
    kp, kd : float or array_like, shape (n,)
        First-trial stiffness [N m/rad] and damping [N m s/rad], per joint (see :func:`ilc_gains`)
        or shared scalars (which diverge on a light wrist: see the module docstring).
    schedule : GainSchedule or callable, optional
        ``beta(j)``: trial j uses ``beta(j) kp`` and ``beta(j) kd`` (default :class:`GainSchedule`,
        linear growth 0.25 per trial up to 3).
    q_filter : QFilter or None
        Applied to the learned torque before it is fed forward (default 20 Hz, order 2); None
        feeds it forward unfiltered.
    initial : {"zero", "nominal"}
        tau^0: zero, or the nominal computed torque ``M0(q_d) qdd_d + C0 qd_d + G0(q_d)``.

    Notes
    -----
    The paper's eq. (17), ``tau^j = Kp^j e^j + Kd^j de^j + tau^{j-1}``, with ``e = q_d - q``: each trial
    is an :class:`~armtune.control.pd.IndependentJointPD` without gravity compensation and with
    ``feedforward = Q[tau^{j-1}]``, where ``tau^{j-1}`` is trial j-1's applied (saturated) torque.
    """

    kp: Any
    kd: Any
    schedule: Callable[[int], float] | None = None
    q_filter: QFilter | None = field(default_factory=QFilter)
    initial: str = "zero"

    def __post_init__(self) -> None:
        if self.initial not in INITIAL:
            raise ControllerError(f"initial must be one of {INITIAL}, got {self.initial!r}")
        if self.schedule is not None and not callable(self.schedule):
            raise ControllerError(
                f"schedule must be callable (j -> beta), got {type(self.schedule).__name__}"
            )
        if self.q_filter is not None and not isinstance(self.q_filter, QFilter):
            raise ControllerError(f"q_filter must be a QFilter or None, got {type(self.q_filter).__name__}")

    @classmethod
    def from_inertia(
        cls,
        robot: RobotModel,
        reference: Trajectory,
        *,
        omega: float = 20.0,
        zeta: float = 1.0,
        schedule: GainSchedule = GainSchedule(),
        q_filter: QFilter | None = QFilter(),
        initial: str = "zero",
        loop_bound: float = 1.0,
    ) -> IterativeLearningPD:
        """Per-joint gains from :func:`ilc_gains` for this motion, sized for the schedule's peak.

        ``q_filter=None`` feeds the learned torque forward unfiltered.
        """
        if not isinstance(schedule, GainSchedule):
            raise ControllerError(f"schedule must be a GainSchedule here, got {type(schedule).__name__}")
        g = ilc_gains(robot, reference, omega=omega, zeta=zeta, beta_max=schedule.peak, loop_bound=loop_bound)
        return cls(g.kp, g.kd, schedule, q_filter, initial)

    def beta(self, j: int) -> float:
        """The gain factor of trial ``j`` (1-based)."""
        beta = float((self.schedule if self.schedule is not None else GainSchedule())(j))
        if not (math.isfinite(beta) and beta > 0.0):
            raise ControllerError(f"the schedule gave beta({j}) = {beta!r}; it must be positive and finite")
        return beta

    def gains(self, j: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Trial ``j``'s per-joint gains ``(beta(j) kp, beta(j) kd)``, shape (n,) each."""
        kp = per_joint(self.kp, n, "kp")
        kd = per_joint(self.kd, n, "kd")
        if np.any(kp < 0.0) or np.any(kd < 0.0):
            raise ControllerError(f"learning gains must be non-negative, got kp={kp}, kd={kd}")
        b = self.beta(j)
        return b * kp, b * kd

    def controller(self, j: int, n: int) -> IndependentJointPD:
        """The feedback part of trial ``j``: independent-joint PD without gravity compensation."""
        kp, kd = self.gains(j, n)
        return IndependentJointPD(kp=kp, kd=kd, gravity_compensation=False)

    def filter(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """Q[tau]: the feed-forward made from a learned torque (T, n) [N m]."""
        return tau.copy() if self.q_filter is None else self.q_filter(tau, dt)

    def initial_feedforward(
        self, reference: Trajectory, nominal: RobotModel, feedforward: np.ndarray | None = None
    ) -> np.ndarray:
        """tau^0 (T, n) [N m]: ``feedforward`` if given (checked), else zero or the nominal torque.

        Parameters
        ----------
        reference : Trajectory
            The repeated motion.
        nominal : RobotModel
            The controller's model (for ``initial="nominal"``).
        feedforward : ndarray, shape (T, n), optional
            A tau^0 of one's own (e.g. the learned torque of an earlier run); overrides ``initial``.
        """
        T, n = len(reference.t), reference.n
        if feedforward is not None:
            tau0 = np.array(feedforward, dtype=float)
            if tau0.shape != (T, n) or not np.all(np.isfinite(tau0)):
                raise ControllerError(
                    f"feedforward must be a finite (T, n) = ({T}, {n}) array, got {tau0.shape}"
                )
            return tau0
        if self.initial == "nominal":
            return _nominal_torque(nominal, reference)
        return np.zeros((T, n))

    def update(self, j: int, applied: np.ndarray, dt: float) -> tuple[IndependentJointPD, np.ndarray]:
        """The learning step of eq. (17): trial ``j``'s feedback law and feed-forward.

        Parameters
        ----------
        j : int
            The trial to run next (1-based).
        applied : ndarray, shape (T, n)
            The torque of trial ``j - 1`` [N m]: the arm's applied (saturated) torque, or tau^0 for
            ``j = 1``.
        dt : float
            Sample step of ``applied`` [s].

        Returns
        -------
        controller : IndependentJointPD
            ``beta(j) Kp``, ``beta(j) Kd``, no gravity compensation.
        feedforward : ndarray, shape (T, n)
            ``Q[applied]`` [N m].
        """
        return self.controller(j, np.shape(applied)[1]), self.filter(applied, dt)


def _nominal_torque(robot: RobotModel, reference: Trajectory) -> np.ndarray:
    from armtune.robot.pinocchio import inverse_dynamics

    return np.stack(
        [
            inverse_dynamics(robot, q, qd, qdd)
            for q, qd, qdd in zip(reference.q, reference.qd, reference.qdd, strict=True)
        ]
    )


__all__ = [
    "GainSchedule",
    "ILCGains",
    "IterativeLearningPD",
    "QFilter",
    "ilc_gains",
    "inertia_along",
]
