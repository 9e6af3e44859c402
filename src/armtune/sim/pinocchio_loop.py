"""The reference engine: the closed loop as a plain Python loop on Pinocchio.

It runs the same controllers (the compiled laws' pure-Python functions) against Pinocchio's ABA and
CRBA with NumPy linear algebra, integrates with the same schemes written out again here, and computes
the metrics from the recorded time series afterwards. It is slow (about 1.4 ten-second runs per
second) and exists to check the kernel: the two must agree to 1e-9 on final state and metrics.
"""

from __future__ import annotations

import numpy as np

from armtune.analysis.metrics import feedback_effort_sq, torque_rate_sq, tracking_metrics
from armtune.control.fuzzy import schedule_factors
from armtune.control.laws import (
    CT_DESIRED,
    CT_MEASURED,
    PD_GRAVITY,
    filter_factors,
    gain_term,
    mode_torque,
    quantize,
    saturate,
    unpack_row,
)
from armtune.robot import pinocchio as pin_ref
from armtune.robot.model import RobotModel
from armtune.sim.request import Request
from armtune.sim.result import METRIC_NAMES, SimulationResult

_gain_term = gain_term.py_func
_mode_torque = mode_torque.py_func
_saturate = saturate.py_func
_quantize = quantize.py_func
_schedule = schedule_factors.py_func
_filter_factors = filter_factors.py_func
_unpack_row = unpack_row.py_func


def _friction(robot: RobotModel, vs: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    th = np.tanh(x / vs)
    return robot.viscous * x + robot.coulomb * th, robot.viscous + robot.coulomb * (1.0 - th * th) / vs


def _solve_implicit(
    robot: RobotModel, M: np.ndarray, v: np.ndarray, c: float, r: np.ndarray, vs: float
) -> np.ndarray:
    """x with ``M (x - v) + c f(x) = r``: Newton's method with a line search on the convex potential."""

    def potential(x: np.ndarray) -> float:
        d = x - v
        a = np.abs(x / vs)
        near = np.minimum(a, 1.0)
        logcosh = np.where(
            a < 1.0, np.log1p(2.0 * np.sinh(0.5 * near) ** 2), a + np.log1p(np.exp(-2.0 * a)) - np.log(2.0)
        )
        return float(
            0.5 * d @ M @ d - r @ x + c * np.sum(0.5 * robot.viscous * x**2 + robot.coulomb * vs * logcosh)
        )

    x = v.copy()
    for _ in range(50):
        f, df = _friction(robot, vs, x)
        g = M @ (x - v) + c * f - r
        if np.max(np.abs(g)) <= 1e-13 * (1.0 + np.max(np.abs(r))):
            return x
        dx = np.linalg.solve(M + c * np.diag(df), -g)
        phi0, slope, step = potential(x), float(g @ dx), 1.0
        for _ls in range(40):
            if potential(x + step * dx) <= phi0 + 1e-4 * step * slope + 1e-15 * abs(phi0):
                break
            step *= 0.5
        x = x + step * dx
        if np.max(np.abs(step * dx)) <= 1e-14 * (1.0 + np.max(np.abs(x))):
            return x
    raise FloatingPointError("implicit friction solve did not converge")


_GAMMA = 1.0 - 1.0 / np.sqrt(2.0)


def _friction_flow(
    robot: RobotModel, M: np.ndarray, v: np.ndarray, tau_f: float, vs: float, second_order: bool
) -> np.ndarray:
    """``M v' = -f(v)`` over ``tau_f`` [s]: backward Euler, or Alexander's 2-stage SDIRK (order 2)."""
    zero = np.zeros_like(v)
    if not second_order:
        return _solve_implicit(robot, M, v, tau_f, zero, vs)
    v1 = _solve_implicit(robot, M, v, _GAMMA * tau_f, zero, vs)
    k1 = (v1 - v) / (_GAMMA * tau_f)
    return _solve_implicit(robot, M, v + (1.0 - _GAMMA) * tau_f * k1, _GAMMA * tau_f, zero, vs)


def _step(
    req: Request, robot: RobotModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray, W: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    vs = req.options.friction_velocity
    wrench = W if np.any(W != 0.0) else None
    has_friction = bool(np.any(robot.viscous != 0.0) or np.any(robot.coulomb != 0.0))
    second = req.options.integrator == "rk4_sdirk2"
    if req.options.integrator == "semi_implicit_euler":
        rhs = h * (tau - pin_ref.inverse_dynamics(robot, q, v, np.zeros(robot.n), wrench))
        M = pin_ref.mass_matrix(robot, q)
        v = _solve_implicit(robot, M, v, h, rhs, vs) if has_friction else v + np.linalg.solve(M, rhs)
        return q + h * v, v
    if has_friction:
        v = _friction_flow(robot, pin_ref.mass_matrix(robot, q), v, 0.5 * h, vs, second)

    def acc(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        return pin_ref.forward_dynamics(robot, qq, vv, tau, wrench)

    k1q, k1v = v, acc(q, v)
    k2q, k2v = v + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, v + 0.5 * h * k1v)
    k3q, k3v = v + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, v + 0.5 * h * k2v)
    k4q, k4v = v + h * k3v, acc(q + h * k3q, v + h * k3v)
    q = q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    if has_friction:
        v = _friction_flow(robot, pin_ref.mass_matrix(robot, q), v, 0.5 * h, vs, second)
    return q, v


def series_metrics(t: np.ndarray, e: np.ndarray, tau: np.ndarray, tau_ideal: np.ndarray) -> np.ndarray:
    """The kernel's metric rows (:data:`METRIC_NAMES`) from series, by :mod:`armtune.analysis.metrics`.

    ``e`` (T, n) errors [rad], ``tau`` (T - 1, n) held (applied) torques [N m], ``t`` (T,) times
    [s], ``tau_ideal`` (T, n) the model's torque on the reference [N m] (feedback effort).
    """
    sums = tracking_metrics(t, e, kind="sum", tau=tau)
    ints = tracking_metrics(t, e, kind="integral", tau=tau)
    rows = [
        sums.ISE,
        sums.IAE,
        sums.ITSE,
        sums.ITAE,
        ints.ISE,
        ints.IAE,
        ints.ITSE,
        ints.ITAE,
        ints.max_abs,
        ints.effort_sq,
        ints.effort_abs,
        torque_rate_sq(t, tau),
        feedback_effort_sq(t, tau, tau_ideal),
    ]
    return np.stack([np.asarray(r, dtype=float) for r in rows])


def run_reference(req: Request) -> SimulationResult:
    """Run a validated request in the plain Python reference loop (see the module docstring)."""
    ref, nom, dist = req.reference, req.nominal, req.disturbance
    T, n, B, dt = len(ref.t), nom.n, req.batch, req.dt
    law, mode, fuzzy = req.structure
    qr, qdr, qddr = ref.q, ref.qd, ref.qdd
    M0d = np.stack([pin_ref.mass_matrix(nom, qr[k]) for k in range(T)])
    h0d = np.stack([pin_ref.bias(nom, qr[k], qdr[k]) for k in range(T)])
    tau_ideal = np.einsum("kij,kj->ki", M0d, qddr) + h0d
    effort = nom.effort_limit
    status = np.zeros(B, dtype=np.int64)
    fail = np.full(B, -1, dtype=np.int64)
    metrics = np.zeros((B, len(METRIC_NAMES), n))
    sat_steps = np.zeros((B, n), dtype=np.int64)
    Q, QD, TAU, TAUD = (np.zeros((B, T, n)) for _ in range(4))
    AUX = np.zeros((B, T, 4 * n))
    for b in range(B):
        sens = req.sensing_of(b)
        fa, fb, d = sens.filter_coefficient(dt), sens.lag_coefficient(dt), sens.delay
        R = sens.torque_rate_limit
        plant = req.plants[b if len(req.plants) > 1 else 0]
        kp, kd, e_max, de_max, alpha, rate = _unpack_row(req.cpar[b], n)
        rules = req.rules[b if req.rules.shape[0] > 1 else 0]

        def pick(arr: np.ndarray, b: int = b) -> np.ndarray:
            return arr[b if arr.shape[0] > 1 else 0]

        q, v = pick(req.q0).copy(), pick(req.qd0).copy()
        wr, nq, nqd = pick(dist.wrench), pick(dist.q_noise), pick(dist.qd_noise)
        ff = pick(req.feedforward) if req.feedforward.shape[1] == T else None
        raw, filt = np.ones((2, n)), np.ones((2, n))
        mx, my = np.empty(len(req.centers)), np.empty(len(req.centers))
        g, tau, sat = np.empty(n), np.empty(n), np.zeros(n, dtype=np.bool_)
        qm_prev, sections = q - v * dt, [v.copy() for _ in range(sens.filter_order)]
        commands: list[np.ndarray] = []
        tau_r = tau_a = np.zeros(n)
        code, last = 0, T - 1
        for k in range(T - 1):
            Q[b, k], QD[b, k] = q, v
            qm = np.array([_quantize(q[j] + nq[k, j], dist.q_quantum[j]) for j in range(n)])
            if sens.difference:
                if k == 0:
                    qm_prev = qm - pick(req.qd0) * dt
                vm, qm_prev = (qm - qm_prev) / dt, qm
                for i, sec in enumerate(sections):
                    sections[i] = sec + fa * (vm - sec)
                    vm = sections[i]
            else:
                vm = np.array([_quantize(v[j] + nqd[k, j], dist.qd_quantum[j]) for j in range(n)])
            e, ed = qr[k] - qm, qdr[k] - vm
            kpe, kde = kp, kd
            if fuzzy:
                _schedule(e, ed, e_max, de_max, req.centers, req.sigma, rules, raw, mx, my)
                _filter_factors(k, alpha, rate, dt, raw, filt)
                kpe, kde = kp * filt[0], kd * filt[1]
            _gain_term(law, kpe, kde, e, ed, g)
            if mode == CT_DESIRED:
                _mode_torque(mode, M0d[k], h0d[k], qddr[k], g, tau)
            elif mode == CT_MEASURED:
                _mode_torque(mode, pin_ref.mass_matrix(nom, qm), pin_ref.bias(nom, qm, vm), qddr[k], g, tau)
            elif mode == PD_GRAVITY:
                _mode_torque(mode, M0d[k], pin_ref.gravity(nom, qm), qddr[k], g, tau)
            else:
                _mode_torque(mode, M0d[k], h0d[k], qddr[k], g, tau)
            if ff is not None:
                tau += ff[k]
            _saturate(tau, effort, sat)
            sat_steps[b] += sat
            if not sens.is_off:
                tau_r = tau.copy() if k == 0 else tau_r + np.clip(tau - tau_r, -R * dt, R * dt)
                commands.append(tau_r)
                u = commands[k - d] if k >= d else commands[0]
                tau_a = u if k == 0 or sens.actuator_tau == 0.0 else tau_a + fb * (u - tau_a)
                tau = tau_a.copy()
            TAU[b, k] = tau
            TAUD[b, k] = pin_ref.jacobian(plant, q).T @ wr[k]
            AUX[b, k] = np.concatenate([raw[0], raw[1], filt[0], filt[1]])
            try:
                for _s in range(req.options.substeps):
                    q, v = _step(req, plant, q, v, tau, wr[k], dt / req.options.substeps)
            except (np.linalg.LinAlgError, FloatingPointError):
                code = 4
            if code == 0 and not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                code = 1
            if code == 0:
                if np.any(q < nom.lower - req.options.limit_margin) or np.any(
                    q > nom.upper + req.options.limit_margin
                ):
                    code = 2
                elif np.any(np.abs(qr[k + 1] - q) > req.options.error_bound):
                    code = 3
            if code:
                last = k + 1
                break
        if code:
            status[b], fail[b] = code, last
            metrics[b] = np.inf
            continue
        Q[b, T - 1], QD[b, T - 1], TAU[b, T - 1] = q, v, tau
        TAUD[b, T - 1], AUX[b, T - 1] = TAUD[b, T - 2], AUX[b, T - 2]
        metrics[b] = series_metrics(ref.t - ref.t[0], qr - Q[b], TAU[b, : T - 1], tau_ideal)
    from armtune.sim.kernel.bundles import Outputs

    out = Outputs(status, fail, metrics, sat_steps, req.record, Q, QD, TAU, TAUD, AUX)
    return SimulationResult.build(req, out, engine="reference", tau_ideal=tau_ideal)
