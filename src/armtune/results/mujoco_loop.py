"""The tuned controller on a second simulator: a MuJoCo plant from the same URDF, armtune's law each period.

:func:`mujoco_plant` hands the arm's URDF file to MuJoCo's own URDF compiler (meshes dropped, joints
off armtune's chain welded at their locked positions), then sets each chain joint's armature,
damping (viscous friction) and friction loss (Coulomb friction) from the plant model, the gravity,
and MuJoCo's RK4 integrator at the control period (or its substeps); contacts and joint-limit
constraints are off, as in armtune's loop. :func:`run_mujoco` steps that plant with the controller's
law computed once per control period and held over the step as a generalised force: the same
sensing (noise-free encoder, velocity estimate and its filter, delay, actuator lag, torque-rate
limit), gain scheduling, torque mode and saturation as armtune's kernel, in two compiled functions
(:func:`measure` and :func:`command`, Numba) around MuJoCo's ``mj_step``; the nominal model's terms
come from armtune's dynamics (the controller's model is armtune's, the plant is MuJoCo's). The
metrics are computed from the recorded series by :func:`armtune.sim.pinocchio_loop.series_metrics`, the
same definitions as the kernel's.

The run is disturbance-free: no flange wrench and no sensor noise (those are realisations of
armtune's, not of the plant). MuJoCo's friction loss is its dry-friction constraint, not armtune's
``tanh``-smoothed Coulomb law, so the two engines model the same friction only when the Coulomb
friction is zero (``friction="viscous"`` of :func:`armtune.results.validate.validate_results`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from armtune.control.base import Controller
from armtune.control.fuzzy import schedule_factors
from armtune.control.laws import (
    CT_MEASURED,
    PD_GRAVITY,
    difference_velocity,
    filter_factors,
    gain_term,
    mode_torque,
    saturate,
    unpack_row,
)
from armtune.errors import ResultsError
from armtune.robot.model import RobotModel
from armtune.sim.dynamics import bias as nominal_bias
from armtune.sim.dynamics import mass_matrix as nominal_mass_matrix
from armtune.sim.dynamics import pack_inertials, pack_structure
from armtune.sim.scenario import Scenario


@dataclass(frozen=True, eq=False)
class MujocoPlant:
    """A compiled MuJoCo model of the arm and where armtune's joints sit in it.

    Attributes
    ----------
    model : mujoco.MjModel
    qadr, vadr : ndarray of int, shape (n,)
        ``qpos`` and ``qvel`` addresses of armtune's chain joints, in armtune's order.
    substeps : int
        MuJoCo steps per control period.
    source : str
        The URDF file compiled.
    """

    model: Any
    qadr: np.ndarray
    vadr: np.ndarray
    substeps: int
    source: str


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", rpy).as_matrix()


def _weld(joint: ET.Element, value: float) -> None:
    """Turn a movable URDF joint into a fixed one at position ``value`` [rad or m]."""
    from scipy.spatial.transform import Rotation

    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
    axis_el = joint.find("axis")
    axis = np.array([float(v) for v in axis_el.get("xyz", "1 0 0").split()]) if axis_el is not None else None
    if axis is None:
        axis = np.array([1.0, 0.0, 0.0])
    axis = axis / np.linalg.norm(axis)
    R = _rpy_matrix(rpy)
    if value != 0.0:
        if joint.get("type") == "prismatic":
            xyz = xyz + R @ axis * value
        else:
            R = R @ Rotation.from_rotvec(axis * value).as_matrix()
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(float(v)) for v in Rotation.from_matrix(R).as_euler("xyz")))
    joint.set("type", "fixed")
    for tag in ("mimic", "limit", "dynamics", "axis", "safety_controller", "calibration"):
        for el in joint.findall(tag):
            joint.remove(el)


def urdf_for_mujoco(urdf: str | Path, robot: RobotModel) -> str:
    """The URDF text MuJoCo compiles: no visual or collision elements, every joint that is not one of
    ``robot``'s chain joints welded at its locked position (``robot.locked``, else 0)."""
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ResultsError(f"{urdf}: cannot read the URDF for MuJoCo ({exc})") from None
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for elem in link.findall(tag):
                link.remove(elem)
    names = [j.get("name") for j in root.findall("joint")]
    missing = [j for j in robot.joint_names if j not in names]
    if missing:
        raise ResultsError(f"{urdf}: has no joint {missing[0]!r} of {robot.name}'s chain")
    for joint in root.findall("joint"):
        if joint.get("type") != "fixed" and joint.get("name") not in robot.joint_names:
            _weld(joint, float(robot.locked.get(joint.get("name"), 0.0)))
    for old in root.findall("mujoco"):
        root.remove(old)
    extra = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extra,
        "compiler",
        {"fusestatic": "false", "inertiafromgeom": "false", "discardvisual": "true", "angle": "radian"},
    )
    return ET.tostring(root, encoding="unicode")


def mujoco_plant(
    urdf: str | Path, plant: RobotModel, *, dt: float, substeps: int = 1, frictionloss: bool = True
) -> MujocoPlant:
    """Compile ``urdf`` with MuJoCo and set it up as ``plant``: armature, damping, friction loss,
    gravity, RK4 at ``dt / substeps`` [s], no contacts, no joint-limit constraints.

    Parameters
    ----------
    urdf : str or Path
        The URDF file ``plant`` was read from (the xArm6: :func:`armtune.robot.xarm6_urdf_path`).
    plant : RobotModel
        armtune's plant: its chain joints, locked joints, armature [kg m^2], viscous [N m s/rad]
        and Coulomb [N m] friction, gravity [m/s^2].
    frictionloss : bool
        Set MuJoCo's friction loss from the Coulomb friction (False: none).
    """
    import mujoco

    text = urdf_for_mujoco(urdf, plant)
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise ResultsError(f"{urdf}: MuJoCo's URDF compiler refused it: {exc}") from None
    return configure_plant(
        model, plant, dt=dt, substeps=substeps, frictionloss=frictionloss, source=str(urdf)
    )


def configure_plant(
    model: Any, plant: RobotModel, *, dt: float, substeps: int, frictionloss: bool, source: str
) -> MujocoPlant:
    """Set a compiled MuJoCo ``model`` of ``plant``'s URDF up as :func:`mujoco_plant` does (armature,
    damping, friction loss, gravity, RK4 at ``dt / substeps`` [s], contacts and limits off)."""
    import mujoco

    if model.nv != plant.n:
        raise ResultsError(f"{source}: MuJoCo sees {model.nv} degrees of freedom, armtune's chain {plant.n}")
    qadr = np.array([model.joint(name).qposadr[0] for name in plant.joint_names])
    vadr = np.array([model.joint(name).dofadr[0] for name in plant.joint_names])
    model.dof_armature[vadr] = plant.armature
    model.dof_damping[vadr] = plant.viscous
    model.dof_frictionloss[vadr] = plant.coulomb if frictionloss else 0.0
    model.opt.gravity[:] = plant.gravity
    model.opt.timestep = dt / substeps
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT
    )
    return MujocoPlant(model, qadr, vadr, int(substeps), source)


# --- the compiled law -------------------------------------------------------------------------
@njit(cache=True)
def measure(k, q, v, qd0, dt, difference, fa, n_sections, qm_prev, sections, qm, vm):
    """The measured state at step ``k`` (noise-free encoder): ``qm = q``; ``vm`` the true velocity,
    or the backward difference through ``n_sections`` first-order low-passes of coefficient ``fa``
    (``qm_prev`` (n,) and ``sections`` (2, n) carry the estimator's state)."""
    n = q.shape[0]
    for j in range(n):
        qm[j] = q[j]
    if not difference:
        for j in range(n):
            vm[j] = v[j]
        return
    if k == 0:
        for j in range(n):
            qm_prev[j] = qm[j] - qd0[j] * dt
            for s in range(2):
                sections[s, j] = qd0[j]
    for j in range(n):
        vm[j] = difference_velocity(qm[j], j, qm_prev, sections, n_sections, fa, dt)


@njit(cache=True)
def command(
    k,
    qm,
    vm,
    qr,
    qdr,
    qddr,
    M,
    h,
    ff,
    law,
    mode,
    fuzzy,
    row,
    centers,
    sigma,
    rules,
    dt,
    effort,
    sensing_on,
    rate_limit,
    delay,
    fb,
    lag,
    raw,
    filt,
    mx,
    my,
    g,
    tau,
    sat,
    tau_r,
    ring,
    tau_a,
):
    """The torque applied over step ``k`` [N m], in ``tau_a`` (n,).

    armtune's gain term, torque mode, the feed-forward ``ff`` (n,) and saturation, then
    (``sensing_on``) the torque-rate limit, ``delay`` samples of delay (``ring``, shape
    (delay + 1, n)) and the actuator lag of coefficient ``fb`` (``lag``: whether there is one).
    """
    n = qm.shape[0]
    kp, kd, e_max, de_max, alpha, rate = unpack_row(row, n)
    e = qr - qm
    ed = qdr - vm
    kpe = kp.copy()
    kde = kd.copy()
    if fuzzy:
        schedule_factors(e, ed, e_max, de_max, centers, sigma, rules, raw, mx, my)
        filter_factors(k, alpha, rate, dt, raw, filt)
        for j in range(n):
            kpe[j] = kp[j] * filt[0, j]
            kde[j] = kd[j] * filt[1, j]
    gain_term(law, kpe, kde, e, ed, g)
    mode_torque(mode, M, h, qddr, g, tau)
    for j in range(n):
        tau[j] += ff[j]
    saturate(tau, effort, sat)
    if not sensing_on:
        for j in range(n):
            tau_a[j] = tau[j]
        return
    slot = k % (delay + 1)
    for j in range(n):
        if k == 0:
            tau_r[j] = tau[j]
        else:
            tau_r[j] += min(max(tau[j] - tau_r[j], -rate_limit * dt), rate_limit * dt)
        ring[slot, j] = tau_r[j]
    src = (k - delay) % (delay + 1) if k >= delay else 0
    for j in range(n):
        u = ring[src, j]
        if k == 0 or not lag:
            tau_a[j] = u
        else:
            tau_a[j] += fb * (u - tau_a[j])


#: The flange wrench of the nominal model's bias terms (none).
NO_WRENCH = np.zeros(6)


@njit(cache=True)
def nominal_terms(qr, qdr, S, P, arm, M0d, h0d):
    """The nominal ``M0(q_d)`` (T, n, n) and ``h0(q_d, qd_d)`` (T, n) along the reference, by armtune's
    compiled CRBA and RNEA (:mod:`armtune.sim.dynamics`)."""
    W = np.zeros(6)
    for k in range(qr.shape[0]):
        nominal_mass_matrix(qr[k], S, P, arm, M0d[k])
        nominal_bias(qr[k], qdr[k], S, P, arm, W, h0d[k])


@dataclass(frozen=True)
class MujocoRun:
    """A closed-loop run on MuJoCo.

    Attributes
    ----------
    t : ndarray, shape (T,)
    q : ndarray, shape (T, n)
        Joint angles [rad].
    tau : ndarray, shape (T, n)
        Applied torques [N m] (the last row repeats the one before).
    metrics : dict of str to ndarray, shape (n,)
        The kernel's metrics (:data:`armtune.sim.result.METRIC_NAMES`), per joint.
    status : str
        ``"ok"``, ``"diverged"`` or ``"error_bound"``.
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    metrics: dict[str, np.ndarray]
    status: str

    def metric(self, name: str) -> np.ndarray:
        """Per-joint metric, shape (n,)."""
        return self.metrics[name]


def run_mujoco(
    scenario: Scenario,
    controller: Controller,
    plant: MujocoPlant,
    *,
    feedforward: np.ndarray | None = None,
) -> MujocoRun:
    """Run ``controller`` on the MuJoCo ``plant`` along ``scenario``'s reference, disturbance-free.

    Parameters
    ----------
    scenario : Scenario
        Its reference, nominal model, sensing, error bound and control period are used; its
        disturbance is not.
    controller : Controller
        Any PD-family controller, fuzzy-scheduled or not.
    plant : MujocoPlant
    feedforward : ndarray, shape (T, n), optional
        A torque added to the law's before saturation [N m].
    """
    import mujoco

    from armtune.sim.pinocchio_loop import series_metrics
    from armtune.sim.result import METRIC_NAMES, metrics_rows

    ref, nom = scenario.reference, scenario.nominal
    T, n, dt = len(ref.t), nom.n, scenario.dt
    law, mode, fuzzy = controller.structure()
    row = controller.param_row(n)
    sched = controller.scheduling(n)
    if sched is None:
        centers, sigma, rules = np.zeros(1), np.ones(1), np.ones((2, 1, 1))
    else:
        centers, sigma, rules = sched.centers, sched.sigma, np.ascontiguousarray(sched.rules)
    qr, qdr, qddr = (np.ascontiguousarray(a, dtype=float) for a in (ref.q, ref.qd, ref.qdd))
    S, P, arm = pack_structure(nom), pack_inertials(nom), np.ascontiguousarray(nom.armature, dtype=float)
    M0d, h0d = np.empty((T, n, n)), np.empty((T, n))
    nominal_terms(qr, qdr, S, P, arm, M0d, h0d)
    tau_ideal = np.einsum("kij,kj->ki", M0d, qddr) + h0d
    zero, M_m, h_m = np.zeros(n), np.empty((n, n)), np.empty(n)
    ff = np.zeros((T, n)) if feedforward is None else np.asarray(feedforward, dtype=float)
    sens = scenario.options.sensing
    fa, fb, delay = sens.filter_coefficient(dt), sens.lag_coefficient(dt), sens.delay
    rate_limit = sens.torque_rate_limit if math.isfinite(sens.torque_rate_limit) else 1e300
    effort = np.asarray(nom.effort_limit, dtype=float)
    m = len(centers)
    qm_prev, sections = np.zeros(n), np.zeros((2, n))
    qm, vm = np.zeros(n), np.zeros(n)
    raw, filt, mx, my = np.ones((2, n)), np.ones((2, n)), np.zeros(m), np.zeros(m)
    g, tau, sat = np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.bool_)
    tau_r, ring, tau_a = np.zeros(n), np.zeros((delay + 1, n)), np.zeros(n)
    Q, TAU = np.zeros((T, n)), np.zeros((T, n))
    model = plant.model
    data = mujoco.MjData(model)
    data.qpos[plant.qadr], data.qvel[plant.vadr] = qr[0], qdr[0]
    qd0 = qdr[0].copy()
    status = "ok"
    difference, n_sections, sensing_on, lag = (
        sens.difference,
        sens.filter_order,
        not sens.is_off,
        sens.actuator_tau > 0.0,
    )
    qadr, vadr = plant.qadr, plant.vadr
    for k in range(T - 1):
        q, v = data.qpos[qadr], data.qvel[vadr]
        Q[k] = q
        measure(k, q, v, qd0, dt, difference, fa, n_sections, qm_prev, sections, qm, vm)
        if mode == CT_MEASURED:
            nominal_mass_matrix(qm, S, P, arm, M_m)
            nominal_bias(qm, vm, S, P, arm, NO_WRENCH, h_m)
            M, h = M_m, h_m
        elif mode == PD_GRAVITY:
            nominal_bias(qm, zero, S, P, arm, NO_WRENCH, h_m)
            M, h = M0d[k], h_m
        else:
            M, h = M0d[k], h0d[k]
        command(
            k, qm, vm, qr[k], qdr[k], qddr[k], M, h, ff[k], law, mode, fuzzy, row, centers, sigma, rules,
            dt, effort, sensing_on, rate_limit, delay, fb, lag,
            raw, filt, mx, my, g, tau, sat, tau_r, ring, tau_a,
        )  # fmt: skip
        TAU[k] = tau_a
        data.qfrc_applied[vadr] = tau_a
        mujoco.mj_step(model, data, plant.substeps)
        qn = data.qpos[qadr]
        if not np.all(np.isfinite(qn)):
            status = "diverged"
            break
        if np.any(np.abs(qr[k + 1] - qn) > scenario.error_bound):
            status = "error_bound"
            break
    if status != "ok":
        inf = {name: np.full(n, np.inf) for name in METRIC_NAMES}
        return MujocoRun(ref.t, Q, TAU, inf, status)
    Q[T - 1], TAU[T - 1] = data.qpos[plant.qadr], TAU[T - 2]
    rows = series_metrics(ref.t - ref.t[0], qr - Q, TAU[: T - 1], tau_ideal)
    metrics = {k: v[0] for k, v in metrics_rows(rows[None]).items()}
    return MujocoRun(ref.t, Q, TAU, metrics, status)


__all__ = [
    "MujocoPlant",
    "MujocoRun",
    "command",
    "configure_plant",
    "measure",
    "mujoco_plant",
    "run_mujoco",
    "urdf_for_mujoco",
]
