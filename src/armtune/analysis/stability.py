"""The stability picture: each joint's loop linearised about the motion, as a discrete-time system.

Per joint ``j`` the arm is a double integrator ``m_j q'' + b_j q' = tau`` with the joint's effective
inertia ``m_j`` (the diagonal of M(q), armature included, along the reference path: its minimum,
median and maximum) and viscous friction ``b_j``, sampled at the control period ``dt`` with a
zero-order hold. The measured position goes through the velocity estimator (the ideal velocity, or
the backward difference of the position through a first- or second-order low-pass), the PD law
(multiplied by the nominal inertia ``m0_j`` for the computed-torque laws, by 1 for independent-joint
PD), a delay of ``d`` samples and the first-order actuator lag, exactly as the simulator's sensing
model describes them (:mod:`armtune.sim.sensing`, mirrored in :class:`LoopParameters`). The feedforward and
the reference are exogenous, so the tracking error obeys the same loop.

The open loop ``G`` from the commanded torque to the measured ``(q_m, v)`` is built once per joint and
case with python-control; the PD is then a static gain ``K``, so the closed-loop poles for any gains
are ``eig(A - B K C)``, computed for a whole (Kp, Kd) grid in one batched eigenvalue call. Margins come
from ``control.stability_margins`` on the loop transfer ``L = K G`` broken at the torque command.
python-control is imported on first use (it loads matplotlib), so importing this module stays cheap.

What the model leaves out: torque saturation and the torque-rate limit (nonlinear), Coulomb friction
(zero slope about a moving joint), the coupling through the off-diagonal of M(q) (cancelled by the
computed-torque laws when the model is exact), and the fuzzy scheduler's factors (the analysis uses
the base gains, the factor on track).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from armtune.control.base import Controller
from armtune.errors import ArmtuneError, ControllerError, SimulationError
from armtune.motion import Trajectory
from armtune.robot.model import RobotModel
from armtune.robot.pinocchio import mass_matrix

if TYPE_CHECKING:
    import control

__all__ = [
    "CASES",
    "JointLoop",
    "Linearisation",
    "LoopAnalysis",
    "LoopParameters",
    "StabilityRegion",
    "StabilityReport",
    "analyse",
    "analyse_loop",
    "closed_loop_poles",
    "feedback_gain",
    "gain_axis",
    "linearise",
    "loop_frequency_response",
    "loop_transfer",
    "open_loop",
    "stability_region",
]

#: The inertia cases of each joint along the path.
CASES = ("min", "median", "max")
#: Velocity modes: the ideal (true) velocity, and the simulator's names for it and the estimator.
VELOCITY_MODES = ("ideal", "noisy", "difference")
LAWS = ("parallel", "cascade")
#: A loop is stable when its spectral radius is below ``1 - STABILITY_TOL``.
STABILITY_TOL = 1e-10
_System = tuple[np.ndarray, np.ndarray, np.ndarray, float]
#: The frequency grid of the margins [rad/s, points].
LOWEST_FREQUENCY = 1e-2
FREQUENCY_POINTS = 1500


@dataclass(frozen=True)
class LoopParameters:
    """Sampling, sensing and actuation of the loop (the simulator's ``Sensing`` fields plus ``dt``).

    Attributes
    ----------
    dt : float
        Control period [s].
    delay : int
        Samples from measurement to applied torque (0: none).
    actuator_tau : float
        Time constant of the first-order actuator lag [s] (0: none).
    velocity : {"ideal", "noisy", "difference"}
        The velocity the PD sees: the true joint velocity (``"noisy"``, the simulator's default, is the
        true velocity plus independent noise, the same loop), or the backward difference of the
        measured position through the low-pass below.
    velocity_cutoff : float
        Cutoff of the low-pass on the differenced velocity [Hz] (0 or inf: no filter).
    velocity_order : {1, 2}
        One first-order section, or two in series (critically damped).
    """

    dt: float = 1e-3
    delay: int = 0
    actuator_tau: float = 0.0
    velocity: str = "ideal"
    velocity_cutoff: float = 0.0
    velocity_order: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"loop dt = {self.dt!r} s: give a positive, finite control period")
        if isinstance(self.delay, bool) or int(self.delay) != self.delay or self.delay < 0:
            raise SimulationError(f"loop delay = {self.delay!r}: give a whole number of samples >= 0")
        object.__setattr__(self, "delay", int(self.delay))
        if not (math.isfinite(self.actuator_tau) and self.actuator_tau >= 0):
            raise SimulationError(f"loop actuator_tau = {self.actuator_tau!r} s: give a finite value >= 0")
        if self.velocity not in VELOCITY_MODES:
            raise SimulationError(
                f"loop velocity = {self.velocity!r}: use one of {', '.join(map(repr, VELOCITY_MODES))}"
            )
        if math.isnan(self.velocity_cutoff) or self.velocity_cutoff < 0:
            raise SimulationError(
                f"loop velocity_cutoff = {self.velocity_cutoff!r} Hz: give a value >= 0 (0 or inf: none)"
            )
        if self.velocity_order not in (1, 2):
            raise SimulationError(f"loop velocity_order = {self.velocity_order!r}: use 1 or 2")

    @classmethod
    def from_sensing(cls, sensing: Any, dt: float) -> LoopParameters:
        """The loop of any object with the simulator's sensing attributes, at control period ``dt``.

        Missing attributes take their off values; ``torque_rate_limit`` and the noise are ignored
        (nonlinear, or no part of the linear loop).
        """
        if isinstance(sensing, LoopParameters):
            return cls(
                dt,
                sensing.delay,
                sensing.actuator_tau,
                sensing.velocity,
                sensing.velocity_cutoff,
                sensing.velocity_order,
            )
        return cls(
            dt=float(dt),
            delay=getattr(sensing, "delay", 0),
            actuator_tau=float(getattr(sensing, "actuator_tau", 0.0)),
            velocity=str(getattr(sensing, "velocity", "noisy")),
            velocity_cutoff=float(getattr(sensing, "velocity_cutoff", 0.0)),
            velocity_order=int(getattr(sensing, "velocity_order", 1)),
        )

    @property
    def filtered(self) -> bool:
        """Whether the differenced velocity goes through a low-pass."""
        return self.velocity == "difference" and 0.0 < self.velocity_cutoff < math.inf

    def describe(self) -> str:
        """One line with the loop's settings."""
        vel = self.velocity if self.velocity != "noisy" else "ideal"
        if self.velocity == "difference":
            vel += f" + LP{self.velocity_order} {self.velocity_cutoff:g} Hz" if self.filtered else " (raw)"
        return (
            f"dt = {self.dt * 1e3:g} ms, delay = {self.delay}, "
            f"actuator_tau = {self.actuator_tau * 1e3:g} ms, velocity = {vel}"
        )


@dataclass(frozen=True)
class JointLoop:
    """One joint's linearised plant and the controller's normalisation.

    Attributes
    ----------
    inertia : float
        Effective inertia ``m_j`` [kg m^2].
    viscous : float
        Viscous friction ``b_j`` [N m s/rad].
    scale : float
        The factor on the PD term: the nominal inertia ``m0_j`` [kg m^2] for computed-torque laws, 1
        for independent-joint PD.
    """

    inertia: float
    viscous: float = 0.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.inertia) and self.inertia > 0):
            raise ControllerError(f"joint inertia = {self.inertia!r} kg m^2: give a positive value")
        if not (math.isfinite(self.viscous) and self.viscous >= 0):
            raise ControllerError(f"joint viscous = {self.viscous!r} N m s/rad: give a value >= 0")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ControllerError(f"joint scale = {self.scale!r}: give a positive value")


def _first_order(pole: float, dt: float) -> control.StateSpace:
    """``y[k] = pole y[k-1] + (1 - pole) u[k]``, i.e. ``(1 - pole) z / (z - pole)``."""
    import control

    g = 1.0 - pole
    return control.ss([[pole]], [[g]], [[pole]], [[g]], dt)


def _delay(d: int, dt: float) -> control.StateSpace:
    import control

    if d == 0:
        return control.ss([], [], [], [[1.0]], dt)
    A = np.eye(d, k=-1)
    B = np.zeros((d, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, d))
    C[0, -1] = 1.0
    return control.ss(A, B, C, [[0.0]], dt)


def _plant(joint: JointLoop, dt: float) -> control.StateSpace:
    import control

    Ac = np.array([[0.0, 1.0], [0.0, -joint.viscous / joint.inertia]])
    Bc = np.array([[0.0], [1.0 / joint.inertia]])
    return control.sample_system(control.ss(Ac, Bc, np.eye(2), np.zeros((2, 1))), dt, method="zoh")


def _sensor(loop: LoopParameters) -> control.StateSpace:
    import control

    dt = loop.dt
    if loop.velocity != "difference":
        return control.ss([], np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), dt)
    # state: the previous measured position; v_raw = (q - q_prev) / dt
    diff = control.ss([[0.0]], [[1.0, 0.0]], [[0.0], [-1.0 / dt]], [[1.0, 0.0], [1.0 / dt, 0.0]], dt)
    if not loop.filtered:
        return diff
    pole = math.exp(-2.0 * math.pi * loop.velocity_cutoff * dt)
    lp = _first_order(pole, dt)
    if loop.velocity_order == 2:
        lp = lp * lp
    return control.append(control.ss([], [], [], [[1.0]], dt), lp) * diff


def open_loop(joint: JointLoop, loop: LoopParameters) -> control.StateSpace:
    """The open loop ``G``: commanded torque [N m] -> measured ``(q_m [rad], v [rad/s])``.

    Delay, actuator lag, ZOH plant and velocity estimator in series; one input, two outputs, no
    feedthrough (the plant is strictly proper). The controller closes it as ``u = -K (q_m, v)``.

    Notes
    -----
    The plant is sampled exactly (``expm``) for a torque held over the step; the actuator lag and
    the low-pass are the simulator's recursions ``y[k] = y[k-1] + c (u[k] - y[k-1])`` with
    ``c = 1 - exp(-dt / tau_a)`` and ``c = 1 - exp(-2 pi fc dt)``.
    """
    dt = loop.dt
    chain = _delay(loop.delay, dt)
    if loop.actuator_tau > 0:
        chain = _first_order(math.exp(-dt / loop.actuator_tau), dt) * chain
    return _sensor(loop) * _plant(joint, dt) * chain


def feedback_gain(kp: Any, kd: Any, scale: float = 1.0, law: str = "parallel") -> np.ndarray:
    """The static feedback ``K`` on ``(q_m, v)`` of the PD law, shape ``kp.shape + (2,)``.

    Parallel (eq. 4): ``scale (Kp, Kd)``; cascade (eq. 6-8): ``scale Kd (Kp, 1)``.
    """
    if law not in LAWS:
        raise ControllerError(f"law = {law!r}: use 'parallel' or 'cascade'")
    kp, kd = np.broadcast_arrays(np.asarray(kp, dtype=float), np.asarray(kd, dtype=float))
    if law == "cascade":
        return scale * np.stack([kd * kp, kd], axis=-1)
    return scale * np.stack([kp, kd], axis=-1)


def loop_transfer(
    kp: float, kd: float, joint: JointLoop, loop: LoopParameters, law: str = "parallel"
) -> control.StateSpace:
    """The loop transfer ``L = K G`` broken at the torque command (negative feedback), SISO."""
    import control

    G = open_loop(joint, loop)
    K = feedback_gain(kp, kd, joint.scale, law).reshape(1, 2)
    return control.ss(G.A, G.B, K @ G.C, K @ G.D, loop.dt)


def loop_frequency_response(
    kp: float,
    kd: float,
    joint: JointLoop,
    loop: LoopParameters,
    law: str = "parallel",
    omega: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(magnitude, phase [deg], omega [rad/s])`` of ``L(exp(j omega dt))``.

    The default grid has :data:`FREQUENCY_POINTS` log-spaced points from :data:`LOWEST_FREQUENCY` to
    just below the Nyquist frequency ``pi / dt``; evaluated exactly from the state space, it is what
    ``control.stability_margins`` interpolates (its polynomial method is ill-conditioned for the
    delayed, filtered loops).
    """
    if omega is None:
        omega = np.geomspace(LOWEST_FREQUENCY, (1.0 - 1e-9) * math.pi / loop.dt, FREQUENCY_POINTS)
    L = loop_transfer(kp, kd, joint, loop, law)
    A, B, C = _matrices(L)
    z = np.exp(1j * np.asarray(omega, dtype=float) * loop.dt)
    zI_A = z[:, None, None] * np.eye(A.shape[0]) - A
    resp = (C @ np.linalg.solve(zI_A, np.broadcast_to(B, zI_A.shape[:1] + B.shape)))[:, 0, 0]
    resp = resp + float(np.asarray(L.D)[0, 0])
    return np.abs(resp), np.degrees(np.unwrap(np.angle(resp))), omega


def _matrices(G: control.StateSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.asarray(G.A, float), np.asarray(G.B, float), np.asarray(G.C, float)


def _closed_A(A: np.ndarray, B: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``A - B K C`` for gains ``K`` of shape (..., 2): shape (..., nx, nx)."""
    return A - np.einsum("i,...k,kj->...ij", B[:, 0], K, C)


def closed_loop_poles(
    kp: float, kd: float, joint: JointLoop, loop: LoopParameters, law: str = "parallel"
) -> np.ndarray:
    """Closed-loop poles in z, shape (nx,), sorted by decreasing modulus."""
    A, B, C = _matrices(open_loop(joint, loop))
    poles = np.linalg.eigvals(_closed_A(A, B, C, feedback_gain(kp, kd, joint.scale, law)))
    return poles[np.argsort(-np.abs(poles), kind="stable")]


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """One loop at one gain pair.

    Attributes
    ----------
    poles : ndarray, shape (nx,)
        Closed-loop poles in z, by decreasing modulus.
    spectral_radius : float
        Largest pole modulus; the loop is stable when it is below 1.
    stable : bool
        Whether the spectral radius is below 1.
    gain_margin : float
        Factor by which the loop gain may grow before instability (inf when it never crosses -180 deg
        above the gain crossover) [-].
    phase_margin : float
        [deg].
    gain_crossover : float
        Frequency where ``|L| = 1`` [rad/s] (nan when none).
    phase_crossover : float
        Frequency of the -180 deg crossing that sets the gain margin [rad/s] (nan when none).
    stability_margin : float
        Smallest distance of the Nyquist curve to -1 [-].
    """

    poles: np.ndarray
    spectral_radius: float
    stable: bool
    gain_margin: float
    phase_margin: float
    gain_crossover: float
    phase_crossover: float
    stability_margin: float

    @property
    def gain_margin_db(self) -> float:
        """Gain margin [dB]."""
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf


def _nan_if_none(x: Any) -> float:
    x = float(x)
    return x if math.isfinite(x) else math.nan


def analyse_loop(
    kp: float, kd: float, joint: JointLoop, loop: LoopParameters, law: str = "parallel"
) -> LoopAnalysis:
    """Poles, stability and margins of one joint's loop at gains ``kp, kd``.

    Parameters
    ----------
    kp, kd : float
        PD gains in the law's units ([1/s^2], [1/s] for computed torque; [N m/rad], [N m s/rad] for
        independent-joint PD; [1/s], [1/s] for the cascade).
    joint : JointLoop
    loop : LoopParameters
    law : {"parallel", "cascade"}

    Notes
    -----
    The margins are python-control's ``stability_margins`` of ``L = K G``: of the -180 deg crossings it
    reports the one closest to unity gain, so for a double integrator (phase -180 deg at zero
    frequency) a gain margin above 1 is the factor of gain increase the loop tolerates.
    """
    import control

    poles = closed_loop_poles(kp, kd, joint, loop, law)
    rho = float(np.max(np.abs(poles)))
    mag, phase, omega = loop_frequency_response(kp, kd, joint, loop, law)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins((mag, phase, omega))
    if not math.isfinite(sm):
        sm = float(np.min(np.abs(1.0 + mag * np.exp(1j * np.radians(phase)))))
    return LoopAnalysis(
        poles=poles,
        spectral_radius=rho,
        stable=rho < 1.0 - STABILITY_TOL,
        gain_margin=float(gm),
        phase_margin=float(pm),
        gain_crossover=_nan_if_none(wgc),
        phase_crossover=_nan_if_none(wpc),
        stability_margin=float(sm),
    )


# -- the arm along its path ------------------------------------------------------------------
def _law_of(controller: Controller) -> tuple[str, bool]:
    law = str(controller.law)
    if law not in LAWS:
        raise ControllerError(f"controller law {law!r}: the stability analysis knows {', '.join(LAWS)}")
    return law, str(controller.mode).startswith("ct_")


@dataclass(frozen=True, eq=False)
class Linearisation:
    """Each joint's loop ingredients along a reference path.

    Attributes
    ----------
    joint_names : tuple of str, length n
    inertia : ndarray, shape (n, 3)
        The plant's effective inertia ``M_jj(q_d) (+ armature)`` at the path samples where it is
        minimal, median and maximal (:data:`CASES`) [kg m^2].
    nominal_inertia : ndarray, shape (n, 3)
        The nominal model's ``M0_jj`` at the same samples [kg m^2].
    viscous : ndarray, shape (n,)
        The plant's viscous friction [N m s/rad].
    samples : ndarray of int, shape (n, 3)
        Indices of those samples in the reference.
    law : {"parallel", "cascade"}
    normalised : bool
        Whether the PD term is multiplied by the nominal inertia (computed-torque laws).
    kp, kd : ndarray, shape (n,)
        The controller's base gains.
    """

    joint_names: tuple[str, ...]
    inertia: np.ndarray
    nominal_inertia: np.ndarray
    viscous: np.ndarray
    samples: np.ndarray
    law: str
    normalised: bool
    kp: np.ndarray
    kd: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def joint(self, j: int, case: int | str = "median") -> JointLoop:
        """Joint ``j``'s loop at one inertia case (index or name in :data:`CASES`)."""
        c = CASES.index(case) if isinstance(case, str) else int(case)
        scale = float(self.nominal_inertia[j, c]) if self.normalised else 1.0
        return JointLoop(float(self.inertia[j, c]), float(self.viscous[j]), scale)

    def with_gains(self, kp: Any, kd: Any) -> Linearisation:
        """The same path with other base gains (scalars or per-joint vectors)."""
        kp = np.broadcast_to(np.asarray(kp, dtype=float), (self.n,)).copy()
        kd = np.broadcast_to(np.asarray(kd, dtype=float), (self.n,)).copy()
        return Linearisation(
            self.joint_names,
            self.inertia,
            self.nominal_inertia,
            self.viscous,
            self.samples,
            self.law,
            self.normalised,
            kp,
            kd,
        )

    def to_frame(self) -> pd.DataFrame:
        """One row per joint and case: inertia, nominal inertia, viscous friction, sample."""
        rows = []
        for j, name in enumerate(self.joint_names):
            for c, case in enumerate(CASES):
                rows.append(
                    {
                        "joint": name,
                        "case": case,
                        "inertia": self.inertia[j, c],
                        "nominal_inertia": self.nominal_inertia[j, c],
                        "viscous": self.viscous[j],
                        "sample": int(self.samples[j, c]),
                    }
                )
        return pd.DataFrame(rows)


#: The last few (model, motion) pairs' mass-matrix diagonals along the motion, by their arrays' bytes.
_DIAGONALS: dict[str, np.ndarray] = {}


def _diagonals(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """``diag M(q_k)`` at every sample of ``q``, shape (T, n) [kg m^2] (armature included).

    Remembered for the last 16 (model, motion) pairs, keyed by the bytes of the motion and of every
    array of the model: a tuner models the loops of one arm on one motion in every run, and the
    Python loop over the samples cost about as much as a tenth of a run's simulations."""
    from armtune.analysis.stepcheck import model_motion_key

    key = model_motion_key(robot, q)
    if key not in _DIAGONALS:
        if len(_DIAGONALS) >= 16:
            _DIAGONALS.pop(next(iter(_DIAGONALS)))
        _DIAGONALS[key] = np.array([np.diag(mass_matrix(robot, qk)) for qk in q])
    return _DIAGONALS[key].copy()


def linearise(
    plant: RobotModel,
    reference: Trajectory,
    controller: Controller,
    *,
    nominal: RobotModel | None = None,
) -> Linearisation:
    """Each joint's effective inertia along the reference and the controller's normalisation.

    Parameters
    ----------
    plant : RobotModel
        The true arm (its ``M(q)`` with armature, and its viscous friction, make the plant).
    reference : Trajectory
        The motion; ``M(q)`` is evaluated at every sample ``q_d[k]``.
    controller : Controller
        Its law (parallel or cascade), torque mode (computed torque: the PD is multiplied by
        ``M0_jj``; independent joint: by 1) and base gains.
    nominal : RobotModel, optional
        The controller's model (default: the plant).
    """
    if not isinstance(plant, RobotModel):
        raise ControllerError(
            f"plant must be one RobotModel, got {type(plant).__name__}; pick one of a per-candidate tuple"
        )
    nominal = plant if nominal is None else nominal
    n = plant.n
    if reference.n != n or nominal.n != n:
        raise ControllerError(
            f"reference has {reference.n} joints, plant {n}, nominal {nominal.n}: they must agree"
        )
    law, normalised = _law_of(controller)
    kp, kd = controller.gains(n)
    q = np.asarray(reference.q)
    diag = _diagonals(plant, q)
    diag0 = diag if nominal is plant else _diagonals(nominal, q)
    order = np.argsort(diag, axis=0, kind="stable")
    T = len(q)
    samples = order[[0, T // 2, T - 1], :].T
    cols = np.arange(n)[:, None]
    return Linearisation(
        joint_names=plant.joint_names,
        inertia=diag[samples, cols],
        nominal_inertia=diag0[samples, cols],
        viscous=np.asarray(plant.viscous, dtype=float).copy(),
        samples=samples,
        law=law,
        normalised=normalised,
        kp=kp,
        kd=kd,
    )


@dataclass(frozen=True, eq=False)
class StabilityReport:
    """Every joint's loop at every inertia case, at one set of gains.

    Attributes
    ----------
    linearisation : Linearisation
        The linearised joints and the gains analysed (from :func:`linearise`).
    loop : LoopParameters
        The sampling, sensing and actuation the loops were closed with.
    analyses : tuple of tuple of LoopAnalysis, shape (n, 3)
        One analysis per joint (rows) and inertia case (columns, in the order of :data:`CASES`).
    """

    linearisation: Linearisation
    loop: LoopParameters
    analyses: tuple[tuple[LoopAnalysis, ...], ...]

    @property
    def stable(self) -> bool:
        """Whether every joint is stable at every inertia case."""
        return all(a.stable for row in self.analyses for a in row)

    def _field(self, name: str) -> np.ndarray:
        return np.array([[getattr(a, name) for a in row] for row in self.analyses], dtype=float)

    @property
    def phase_margin(self) -> np.ndarray:
        """Phase margins, shape (n, 3) [deg]."""
        return self._field("phase_margin")

    @property
    def gain_margin(self) -> np.ndarray:
        """Gain margins, shape (n, 3) [-]."""
        return self._field("gain_margin")

    @property
    def spectral_radius(self) -> np.ndarray:
        """Largest closed-loop pole moduli, shape (n, 3)."""
        return self._field("spectral_radius")

    def to_frame(self) -> pd.DataFrame:
        """One row per joint and case: gains, inertia, radius, stable, margins, crossovers."""
        lin = self.linearisation
        rows = []
        for j, name in enumerate(lin.joint_names):
            for c, case in enumerate(CASES):
                a = self.analyses[j][c]
                rows.append(
                    {
                        "joint": name,
                        "case": case,
                        "kp": lin.kp[j],
                        "kd": lin.kd[j],
                        "inertia": lin.inertia[j, c],
                        "spectral_radius": a.spectral_radius,
                        "stable": a.stable,
                        "gain_margin": a.gain_margin,
                        "gain_margin_db": a.gain_margin_db,
                        "phase_margin_deg": a.phase_margin,
                        "gain_crossover_rad_s": a.gain_crossover,
                        "phase_crossover_rad_s": a.phase_crossover,
                        "stability_margin": a.stability_margin,
                    }
                )
        return pd.DataFrame(rows)

    def plot(self, path: str | Path, **kwargs: Any) -> Path:
        """Write the margins plot (:func:`armtune.plotting.stability.plot_margins`)."""
        from armtune.plotting.stability import plot_margins

        return plot_margins(self, path, **kwargs)


def analyse(linearisation: Linearisation, loop: LoopParameters) -> StabilityReport:
    """Analyse every joint and inertia case at the linearisation's gains.

    Identical loops (a joint whose inertia does not change along the path) are analysed once.
    """
    lin = linearisation
    done: dict[tuple[float, float, JointLoop], LoopAnalysis] = {}
    rows = []
    for j in range(lin.n):
        row = []
        for c in range(len(CASES)):
            key = (float(lin.kp[j]), float(lin.kd[j]), lin.joint(j, c))
            if key not in done:
                done[key] = analyse_loop(key[0], key[1], key[2], loop, lin.law)
            row.append(done[key])
        rows.append(tuple(row))
    return StabilityReport(lin, loop, tuple(rows))


# -- the (Kp, Kd) region ---------------------------------------------------------------------
def gain_axis(
    values: Any, name: str, *, at_least: int = 2, error: type[ArmtuneError] = ControllerError
) -> np.ndarray:
    """One axis of a grid of gains: ``at_least`` finite, strictly increasing values, none negative.

    Parameters
    ----------
    values : array_like, shape (a,)
    name : str
        The axis in the message (``"kp"``, ``"landscape kd"``).
    at_least : int
        The fewest values.
    error : type
        The exception raised (that of the caller's layer).

    Returns
    -------
    ndarray, shape (a,)
    """
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < at_least or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise error(f"{name} axis must be at least {at_least} finite, strictly increasing values, got {arr}")
    if arr[0] < 0:
        raise error(f"{name} axis starts at {arr[0]}: gains must be >= 0")
    return arr


@dataclass(frozen=True, eq=False)
class StabilityRegion:
    """Where the loops are stable over a grid of shared gains ``(Kp, Kd)``.

    Attributes
    ----------
    kp, kd : ndarray, shape (a,) and (b,)
        The increasing grid axes of the gains every joint shares (the law's units).
    radius : ndarray, shape (n, 3, a, b)
        Spectral radius of each joint's closed loop at each inertia case and grid point.
    linearisation : Linearisation
        The linearised joints (its own gains are not used).
    loop : LoopParameters
        The sampling, sensing and actuation the loops were closed with.
    """

    kp: np.ndarray
    kd: np.ndarray
    radius: np.ndarray
    linearisation: Linearisation
    loop: LoopParameters

    @property
    def joint_radius(self) -> np.ndarray:
        """The worst inertia case per joint, shape (n, a, b)."""
        return self.radius.max(axis=1)

    @property
    def max_radius(self) -> np.ndarray:
        """The worst joint and case, shape (a, b); the boundary is its level 1."""
        return self.radius.max(axis=(0, 1))

    @property
    def stable_per_joint(self) -> np.ndarray:
        """Stable at all inertia cases, per joint: shape (n, a, b) of bool."""
        return self.joint_radius < 1.0 - STABILITY_TOL

    @property
    def stable(self) -> np.ndarray:
        """Stable for every joint and case: shape (a, b) of bool."""
        return self.max_radius < 1.0 - STABILITY_TOL

    def radius_at(self, kp: float, kd: float) -> float:
        """The worst spectral radius at one gain pair, computed (not interpolated)."""
        return float(_radius(self._systems(), np.array([kp]), np.array([kd]), self.linearisation.law).max())

    def contains(self, kp: float, kd: float) -> bool:
        """Whether every loop is stable at ``(kp, kd)``."""
        return self.radius_at(kp, kd) < 1.0 - STABILITY_TOL

    def _systems(self) -> list[_System]:
        return _systems(self.linearisation, self.loop)

    def _bisect(
        self, systems: list[_System], p0: np.ndarray, p1: np.ndarray, s0: bool, tol: float
    ) -> np.ndarray:
        """The point between ``p0`` (stability ``s0``) and ``p1`` where stability flips."""
        law = self.linearisation.law
        lo, hi = p0, p1
        for _ in range(math.ceil(math.log2(1.0 / tol)) + 1):
            mid = 0.5 * (lo + hi)
            s = _radius(systems, mid[:1], mid[1:], law).max() < 1.0 - STABILITY_TOL
            lo, hi = (mid, hi) if s == s0 else (lo, mid)
        return 0.5 * (lo + hi)

    def boundary(self, tol: float = 1e-6) -> np.ndarray:
        """Points on the boundary of the all-joint region, refined by bisection, shape (m, 2).

        Between every two grid neighbours (along Kp and along Kd) whose stability differs, the
        crossing of the worst spectral radius through 1 is found to a relative ``tol`` of the step.
        Columns: Kp, Kd.
        """
        st = self.stable
        systems = self._systems()
        pts = []
        a, b = st.shape
        for i in range(a):
            for k in range(b):
                p = np.array([self.kp[i], self.kd[k]])
                if i + 1 < a and st[i, k] != st[i + 1, k]:
                    q = np.array([self.kp[i + 1], self.kd[k]])
                    pts.append(self._bisect(systems, p, q, bool(st[i, k]), tol))
                if k + 1 < b and st[i, k] != st[i, k + 1]:
                    q = np.array([self.kp[i], self.kd[k + 1]])
                    pts.append(self._bisect(systems, p, q, bool(st[i, k]), tol))
        return np.array(pts).reshape(-1, 2)

    def limits(self, axis: str = "kd", tol: float = 1e-6) -> np.ndarray:
        """The stable range of one gain at each grid value of the other, shape (len(other), 2).

        Parameters
        ----------
        axis : {"kd", "kp"}
            ``"kd"``: for each ``kp[i]``, the lowest and highest stable Kd; ``"kp"``: the converse.
        tol : float
            Bisection tolerance, relative to the grid step.

        Returns
        -------
        ndarray, shape (a, 2) or (b, 2)
            ``[low, high]`` from the first and last stable cell of each grid line, refined between it
            and its unstable neighbour; ``high = inf`` where the last grid value is stable (the limit
            lies beyond the grid), ``low`` the grid's first value where that is stable; nan where no
            cell is stable. Holes inside the range are not reported.
        """
        if axis not in ("kd", "kp"):
            raise ControllerError(f"limits axis = {axis!r}: use 'kd' or 'kp'")
        st = self.stable if axis == "kd" else self.stable.T
        along, other = (self.kd, self.kp) if axis == "kd" else (self.kp, self.kd)
        systems = self._systems()

        def point(o: float, v: float) -> np.ndarray:
            return np.array([o, v]) if axis == "kd" else np.array([v, o])

        out = np.full((other.size, 2), np.nan)
        for i, o in enumerate(other):
            ks = np.nonzero(st[i])[0]
            if ks.size == 0:
                continue
            lo, hi = int(ks[0]), int(ks[-1])
            low = along[0]
            if lo > 0:
                low = self._bisect(systems, point(o, along[lo]), point(o, along[lo - 1]), True, tol)
                low = low[1] if axis == "kd" else low[0]
            high = np.inf
            if hi < along.size - 1:
                high = self._bisect(systems, point(o, along[hi]), point(o, along[hi + 1]), True, tol)
                high = high[1] if axis == "kd" else high[0]
            out[i] = low, high
        return out

    def to_frame(self) -> pd.DataFrame:
        """One row per grid point: kp, kd, worst radius, stable, and stable per joint."""
        KP, KD = np.meshgrid(self.kp, self.kd, indexing="ij")
        data: dict[str, Any] = {
            "kp": KP.ravel(),
            "kd": KD.ravel(),
            "max_radius": self.max_radius.ravel(),
            "stable": self.stable.ravel(),
        }
        for j, name in enumerate(self.linearisation.joint_names):
            data[f"stable_{name}"] = self.stable_per_joint[j].ravel()
        return pd.DataFrame(data)


def _systems(lin: Linearisation, loop: LoopParameters) -> list[_System]:
    out = []
    for j in range(lin.n):
        for c in range(len(CASES)):
            joint = lin.joint(j, c)
            A, B, C = _matrices(open_loop(joint, loop))
            out.append((A, B, C, joint.scale))
    return out


def _radius(systems: Sequence[_System], kp: np.ndarray, kd: np.ndarray, law: str) -> np.ndarray:
    """Spectral radius per system on the grid ``kp x kd``: shape (len(systems), a, b)."""
    KP, KD = np.meshgrid(kp, kd, indexing="ij")
    out = np.empty((len(systems),) + KP.shape)
    for s, (A, B, C, scale) in enumerate(systems):
        Acl = _closed_A(A, B, C, feedback_gain(KP, KD, scale, law))
        out[s] = np.abs(np.linalg.eigvals(Acl)).max(axis=-1)
    return out


def stability_region(
    linearisation: Linearisation,
    loop: LoopParameters,
    kp: Any,
    kd: Any,
) -> StabilityRegion:
    """The spectral radius of every joint's loop over a grid of shared gains.

    Parameters
    ----------
    linearisation : Linearisation
        From :func:`linearise` (its own gains are not used).
    loop : LoopParameters
    kp, kd : array_like, shape (a,) and (b,)
        Increasing grid axes (the law's units).
    """
    kp = gain_axis(kp, "kp")
    kd = gain_axis(kd, "kd")
    radius = _radius(_systems(linearisation, loop), kp, kd, linearisation.law)
    return StabilityRegion(
        kp, kd, radius.reshape(linearisation.n, len(CASES), kp.size, kd.size), linearisation, loop
    )
