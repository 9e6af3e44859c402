"""The compiled joint-PD law evaluated at every RK4 stage, the law a physics engine's actuators run.

armtune's closed loop (:mod:`armtune.sim.kernel.template`) computes the controller's torque once per
control period and holds it over the plant step, as a digital controller does. A physics engine's
actuators are part of the model instead: MuJoCo's RK4 evaluates a position/velocity actuator's force
at each of its four stages. To run the same work as such an engine, :func:`stage_range` integrates

    M(q) qdd + C(q, qd) qd + G(q) = kp (qr_k - q) + kd (qdr_k - qd) + G_n(q) + ff_k

by classical RK4 at the control period ``dt``, the right-hand side re-evaluated at each stage's
``(q, qd)`` with the set points ``qr_k, qdr_k`` and the feed-forward torque ``ff_k`` held over step
``k``. ``G_n`` is the gravity torque of a nominal model (the plant's own for MuJoCo's body gravity
compensation). No friction, no contacts, no saturation. The IAE of each joint is accumulated as the
kernel's (:data:`armtune.sim.kernel.template.M_IAE`: the trapezoid rule over the samples).

Like the closed-loop kernel this file is a template: :func:`armtune.sim.kernel.loader.load_stage_pd`
writes a copy with dynamics generated for one chain between the ``dynamics`` markers and compiles it
with Numba's on-disk cache; used as it is, it imports the generic recursive algorithms.
:mod:`armtune.sim.stage` runs it on threads and beside Pinocchio, :mod:`armtune.results.mujoco_stage`
on MuJoCo.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# >>> dynamics
from armtune.sim.dynamics import bias, cholesky_solve, mass_matrix

N_JOINTS = 0  # generic dynamics: the joint count is read from the arrays (see _joints)
# <<< dynamics

# >>> features
FRICTION = False
WRENCH = False
NOISE = False
SENSING = False
FUZZY = False
# <<< features

# rows of the workspace (N_ROWS, n)
R_H, R_G, R_RHS, R_ZERO = 0, 1, 2, 3
R_K1Q, R_K1V, R_K2Q, R_K2V, R_K3Q, R_K3V, R_K4V, R_QT, R_VT = 4, 5, 6, 7, 8, 9, 10, 11, 12
R_Q, R_V, R_ACC = 13, 14, 15
N_ROWS = 16


@njit(cache=True, inline="always")
def _joints(a):
    if N_JOINTS > 0:
        return N_JOINTS
    return a.shape[0]


@njit(cache=True, inline="always")
def stage_accel(q, v, k, qr, qdr, ff, kp, kd, S, P, arm, Pn, armn, W0, M, F, out):
    """Accelerations (n,) into ``out`` at stage state ``(q, v)`` under the law's torque for step ``k``.

    Returns False when the inertia is not positive definite (the state has gone bad).
    """
    h, g, rhs, zero = F[R_H], F[R_G], F[R_RHS], F[R_ZERO]
    mass_matrix(q, S, P, arm, M)
    bias(q, v, S, P, arm, W0, h)
    bias(q, zero, S, Pn, armn, W0, g)
    for i in range(_joints(q)):
        tau = kp[i] * (qr[k, i] - q[i]) + kd[i] * (qdr[k, i] - v[i]) + g[i] + ff[k, i]
        rhs[i] = tau - h[i]
    return cholesky_solve(M, rhs, out)


@njit(cache=True, inline="always")
def rk4_stage(n, q, v, x, kq, kv, h, qt, vt):
    """One RK4 stage: ``kq = x``, ``qt = q + h kq``, ``vt = v + h kv`` (``x`` may be ``vt``)."""
    for i in range(n):
        kq[i] = x[i]
        qt[i] = q[i] + h * kq[i]
        vt[i] = v[i] + h * kv[i]


@njit(cache=True, _nrt=False)
def stage_one(b, qr, qdr, ff, kp, kd, q0, qd0, S, P, arm, Pn, armn, dt, iae, status, F, M, W0):
    """Run candidate ``b`` (its initial state ``q0[b], qd0[b]``) in the workspace ``F`` (N_ROWS, n) and
    ``M`` (n, n); its per-joint IAE [rad s] goes to ``iae[b]`` and its status (0 ok, 1 diverged,
    4 solver failed) to ``status[b]``."""
    T = qr.shape[0]
    n = _joints(qr[0])
    for r in range(N_ROWS):
        for j in range(n):
            F[r, j] = 0.0
    q, v = F[R_Q], F[R_V]
    k1q, k1v, k2q, k2v = F[R_K1Q], F[R_K1V], F[R_K2Q], F[R_K2V]
    k3q, k3v, k4v, qt, vt = F[R_K3Q], F[R_K3V], F[R_K4V], F[R_QT], F[R_VT]
    acc = F[R_ACC]
    for j in range(n):
        q[j] = q0[b, j]
        v[j] = qd0[b, j]
        e = abs(qr[0, j] - q[j])
        acc[j] = 0.5 * e
    status[b] = 0
    for k in range(T - 1):
        if not stage_accel(q, v, k, qr, qdr, ff, kp, kd, S, P, arm, Pn, armn, W0, M, F, k1v):
            status[b] = 4
            break
        rk4_stage(n, q, v, v, k1q, k1v, 0.5 * dt, qt, vt)
        if not stage_accel(qt, vt, k, qr, qdr, ff, kp, kd, S, P, arm, Pn, armn, W0, M, F, k2v):
            status[b] = 4
            break
        rk4_stage(n, q, v, vt, k2q, k2v, 0.5 * dt, qt, vt)
        if not stage_accel(qt, vt, k, qr, qdr, ff, kp, kd, S, P, arm, Pn, armn, W0, M, F, k3v):
            status[b] = 4
            break
        rk4_stage(n, q, v, vt, k3q, k3v, dt, qt, vt)
        if not stage_accel(qt, vt, k, qr, qdr, ff, kp, kd, S, P, arm, Pn, armn, W0, M, F, k4v):
            status[b] = 4
            break
        finite = True
        for i in range(n):
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + vt[i])
            v[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
            finite = finite and np.isfinite(q[i]) and np.isfinite(v[i])
        if not finite:
            status[b] = 1
            break
        w = 0.5 if k == T - 2 else 1.0
        for j in range(n):
            acc[j] += w * abs(qr[k + 1, j] - q[j])
    for j in range(n):
        iae[b, j] = dt * acc[j] if status[b] == 0 else np.inf


@njit(cache=True, nogil=True)
def stage_range(lo, hi, qr, qdr, ff, kp, kd, q0, qd0, S, P, arm, Pn, armn, dt, iae, status):
    """Run candidates ``lo`` to ``hi - 1``; the GIL is released, so threads may run disjoint ranges.

    Parameters
    ----------
    qr, qdr, ff, kp, kd, q0, qd0
        The arrays of :class:`armtune.sim.stage.StageJob` (shapes (T, n), (n,) and (B, n)).
    S, P, arm : ndarray
        The plant's packed structure, inertials (n, 10) and armature (n,)
        (:func:`armtune.sim.dynamics.pack_inertials`).
    Pn, armn : ndarray
        The nominal model of the gravity compensation.
    dt : float
        The step [s].
    iae : ndarray, shape (B, n)
        Output: IAE per joint [rad s] (inf for a candidate that failed).
    status : ndarray of int64, shape (B,)
        Output: 0 ok, 1 diverged, 4 solver failed.
    """
    n = qr.shape[1]
    F = np.zeros((N_ROWS, n))
    M = np.zeros((n, n))
    W0 = np.zeros(6)
    for b in range(lo, hi):
        stage_one(b, qr, qdr, ff, kp, kd, q0, qd0, S, P, arm, Pn, armn, dt, iae, status, F, M, W0)
