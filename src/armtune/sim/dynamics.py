"""Recursive rigid-body algorithms (RNEA, CRBA) on plain arrays, compiled by Numba.

Pinocchio is the reference, but it cannot be called from inside a Numba kernel, and calling it from
Python costs microseconds of overhead per call (the whole budget of a simulation step). So the kernel
computes the dynamics itself, from the model's arrays, with the classic recursive algorithms written
here; :mod:`armtune.sim.kernel.codegen` emits the same algorithms as straight-line code specialised to one
kinematic chain, which is several times faster. Both are tested against Pinocchio.

Array layout (see :func:`pack_structure`, :func:`pack_inertials`):

* ``S`` : ndarray, shape (n + 1, 15). Row ``i < n``: joint ``i``'s placement rotation (row-major, 9),
  translation [m] (3) and unit axis (3); the base transform is folded into joint 0. Row ``n``: the
  flange translation in the last link frame [m] (3), gravity in the world frame [m/s^2] (3), the
  flange rotation in the last link frame (row-major, 9).
* ``P`` : ndarray, shape (n, 10). Per link: mass [kg], first moment ``m c`` [kg m], and the inertia
  about the link frame's origin ``Ixx, Ixy, Ixz, Iyy, Iyz, Izz`` [kg m^2].
* ``arm`` : ndarray, shape (n,), armature [kg m^2].
* ``W`` : ndarray, shape (6,), a wrench applied to the flange (force [N], moment [N m]) in world axes,
  the moment about the flange origin.

Every function writes into a caller-provided output array and allocates only small fixed scratch.
So each compiled one that allocates is compiled with Numba's runtime (``_nrt=True``) even when the
first to call it is one of the kernel's no-runtime (``_nrt=False``) functions: Numba gives a function
that does not set the flag the flag of the compilation that calls it first, and without the runtime
an allocation does not type. The callers only pass arrays they borrow; nothing allocated here
outlives the call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armtune.robot.model import RobotModel

STRUCT_COLS = 15


def pack_structure(robot: RobotModel) -> np.ndarray:
    """Kinematic structure of ``robot`` as the ``S`` array, shape (n + 1, 15)."""
    n = robot.n
    S = np.zeros((n + 1, STRUCT_COLS))
    for i in range(n):
        T = robot.base @ robot.placements[i] if i == 0 else robot.placements[i]
        S[i, :9] = T[:3, :3].reshape(9)
        S[i, 9:12] = T[:3, 3]
        S[i, 12:15] = robot.axes[i]
    S[n, 0:3] = robot.flange[:3, 3]
    S[n, 3:6] = robot.gravity
    S[n, 6:15] = robot.flange[:3, :3].reshape(9)
    return S


def pack_inertials(robot: RobotModel) -> np.ndarray:
    """Inertial parameters of ``robot`` as the ``P`` array, shape (n, 10)."""
    return np.ascontiguousarray(robot.inertial_parameters())


@njit(cache=True, inline="always")
def _joint_rotation(S, i, qi, R):
    """R = R0_i @ Rot(axis_i, qi) (Rodrigues), shape (3, 3)."""
    ax, ay, az = S[i, 12], S[i, 13], S[i, 14]
    c = np.cos(qi)
    s = np.sin(qi)
    v = 1.0 - c
    Ra = np.empty((3, 3))
    Ra[0, 0] = c + ax * ax * v
    Ra[0, 1] = ax * ay * v - az * s
    Ra[0, 2] = ax * az * v + ay * s
    Ra[1, 0] = ay * ax * v + az * s
    Ra[1, 1] = c + ay * ay * v
    Ra[1, 2] = ay * az * v - ax * s
    Ra[2, 0] = az * ax * v - ay * s
    Ra[2, 1] = az * ay * v + ax * s
    Ra[2, 2] = c + az * az * v
    for r in range(3):
        for k in range(3):
            R[r, k] = S[i, 3 * r] * Ra[0, k] + S[i, 3 * r + 1] * Ra[1, k] + S[i, 3 * r + 2] * Ra[2, k]


@njit(cache=True, inline="always")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def _inertia_times(P, i, w, out):
    """out = I_o,i @ w for the link-origin inertia stored in P[i, 4:10]."""
    out[0] = P[i, 4] * w[0] + P[i, 5] * w[1] + P[i, 6] * w[2]
    out[1] = P[i, 5] * w[0] + P[i, 7] * w[1] + P[i, 8] * w[2]
    out[2] = P[i, 6] * w[0] + P[i, 8] * w[1] + P[i, 9] * w[2]


@njit(cache=True, _nrt=True)
def rnea(q, qd, qdd, S, P, arm, W, tau):
    """Inverse dynamics ``tau = M qdd + C qd + G - J^T W`` (RNEA in link frames), armature included.

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (n,)
    S, P, arm, W : see the module docstring.
    tau : ndarray, shape (n,), output [N m].
    """
    n = q.shape[0]
    Rs = np.empty((n, 3, 3))
    w = np.zeros((n + 1, 3))
    dw = np.zeros((n + 1, 3))
    a = np.zeros((n + 1, 3))
    f = np.zeros((n, 3))
    m = np.zeros((n, 3))
    t1 = np.empty(3)
    t2 = np.empty(3)
    t3 = np.empty(3)
    for k in range(3):
        a[0, k] = -S[n, 3 + k]
    for i in range(n):
        R = Rs[i]
        _joint_rotation(S, i, q[i], R)
        p = S[i, 9:12]
        wp, dwp, ap = w[i], dw[i], a[i]
        # parent frame quantities: acceleration of the new origin
        _cross(wp, p, t1)
        _cross(wp, t1, t2)
        _cross(dwp, p, t3)
        for k in range(3):
            t3[k] = ap[k] + t3[k] + t2[k]
        ax = S[i, 12:15]
        for k in range(3):
            wl = R[0, k] * wp[0] + R[1, k] * wp[1] + R[2, k] * wp[2]
            dwl = R[0, k] * dwp[0] + R[1, k] * dwp[1] + R[2, k] * dwp[2]
            al = R[0, k] * t3[0] + R[1, k] * t3[1] + R[2, k] * t3[2]
            w[i + 1, k] = wl + ax[k] * qd[i]
            dw[i + 1, k] = dwl + ax[k] * qdd[i]
            a[i + 1, k] = al
            t1[k] = wl
        _cross(t1, ax, t2)
        for k in range(3):
            dw[i + 1, k] += t2[k] * qd[i]
    for i in range(n):
        wi, dwi, ai = w[i + 1], dw[i + 1], a[i + 1]
        mass = P[i, 0]
        h = P[i, 1:4]
        _cross(wi, h, t1)
        _cross(wi, t1, t2)
        _cross(dwi, h, t3)
        for k in range(3):
            f[i, k] = mass * ai[k] + t3[k] + t2[k]
        _inertia_times(P, i, wi, t1)
        _cross(wi, t1, t2)
        _inertia_times(P, i, dwi, t1)
        _cross(h, ai, t3)
        for k in range(3):
            m[i, k] = t1[k] + t2[k] + t3[k]
    if W[0] != 0.0 or W[1] != 0.0 or W[2] != 0.0 or W[3] != 0.0 or W[4] != 0.0 or W[5] != 0.0:
        Rw = np.eye(3)
        tmp = np.empty((3, 3))
        for i in range(n):
            for r in range(3):
                for c in range(3):
                    tmp[r, c] = Rw[r, 0] * Rs[i][0, c] + Rw[r, 1] * Rs[i][1, c] + Rw[r, 2] * Rs[i][2, c]
            Rw[:, :] = tmp
        for k in range(3):
            t1[k] = Rw[0, k] * W[0] + Rw[1, k] * W[1] + Rw[2, k] * W[2]
            t2[k] = Rw[0, k] * W[3] + Rw[1, k] * W[4] + Rw[2, k] * W[5]
        _cross(S[n, 0:3], t1, t3)
        for k in range(3):
            f[n - 1, k] -= t1[k]
            m[n - 1, k] -= t2[k] + t3[k]
    for i in range(n - 1, -1, -1):
        ax = S[i, 12:15]
        tau[i] = ax[0] * m[i, 0] + ax[1] * m[i, 1] + ax[2] * m[i, 2] + arm[i] * qdd[i]
        if i > 0:
            R = Rs[i]
            p = S[i, 9:12]
            for k in range(3):
                t1[k] = R[k, 0] * f[i, 0] + R[k, 1] * f[i, 1] + R[k, 2] * f[i, 2]
                t2[k] = R[k, 0] * m[i, 0] + R[k, 1] * m[i, 1] + R[k, 2] * m[i, 2]
            _cross(p, t1, t3)
            for k in range(3):
                f[i - 1, k] += t1[k]
                m[i - 1, k] += t2[k] + t3[k]


@njit(cache=True, _nrt=True)
def bias(q, qd, S, P, arm, W, out):
    """Bias torque ``C(q, qd) qd + G(q) - J^T W``, shape (n,) [N m]."""
    zero = np.zeros(q.shape[0])
    rnea(q, qd, zero, S, P, arm, W, out)


@njit(cache=True, _nrt=True)
def mass_matrix(q, S, P, arm, M):
    """Joint-space inertia ``M(q)`` (CRBA), shape (n, n), armature on the diagonal."""
    n = q.shape[0]
    Rs = np.empty((n, 3, 3))
    for i in range(n):
        _joint_rotation(S, i, q[i], Rs[i])
    C = P.copy()
    t = np.empty(3)
    u = np.empty(3)
    nf = np.empty(3)
    ff = np.empty(3)
    for i in range(n - 1, -1, -1):
        ax = S[i, 12:15]
        # spatial force of a unit rate of joint i on the composite body i: angular I a, linear a x h
        _inertia_times(C, i, ax, nf)
        _cross(ax, C[i, 1:4], ff)
        M[i, i] = ax[0] * nf[0] + ax[1] * nf[1] + ax[2] * nf[2] + arm[i]
        for j in range(i, 0, -1):
            R = Rs[j]
            p = S[j, 9:12]
            for k in range(3):
                t[k] = R[k, 0] * ff[0] + R[k, 1] * ff[1] + R[k, 2] * ff[2]
                u[k] = R[k, 0] * nf[0] + R[k, 1] * nf[1] + R[k, 2] * nf[2]
            _cross(p, t, nf)
            for k in range(3):
                nf[k] += u[k]
                ff[k] = t[k]
            aj = S[j - 1, 12:15]
            M[i, j - 1] = aj[0] * nf[0] + aj[1] * nf[1] + aj[2] * nf[2]
            M[j - 1, i] = M[i, j - 1]
        if i > 0:
            _add_child_inertia(C, i, Rs[i], S[i, 9:12])


@njit(cache=True, _nrt=True)
def _add_child_inertia(C, i, R, p):
    """C[i - 1] += the link-origin parameters of C[i] expressed in frame i - 1 (at p, rotated R)."""
    m = C[i, 0]
    h = C[i, 1:4]
    hr = np.empty(3)
    for k in range(3):
        hr[k] = R[k, 0] * h[0] + R[k, 1] * h[1] + R[k, 2] * h[2]
    Io = np.empty((3, 3))
    Io[0, 0], Io[0, 1], Io[0, 2] = C[i, 4], C[i, 5], C[i, 6]
    Io[1, 0], Io[1, 1], Io[1, 2] = C[i, 5], C[i, 7], C[i, 8]
    Io[2, 0], Io[2, 1], Io[2, 2] = C[i, 6], C[i, 8], C[i, 9]
    RI = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            RI[r, c] = R[r, 0] * Io[0, c] + R[r, 1] * Io[1, c] + R[r, 2] * Io[2, c]
    In = np.empty((3, 3))
    ph = p[0] * hr[0] + p[1] * hr[1] + p[2] * hr[2]
    pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    for r in range(3):
        for c in range(3):
            v = RI[r, 0] * R[c, 0] + RI[r, 1] * R[c, 1] + RI[r, 2] * R[c, 2]
            v -= hr[r] * p[c] + p[r] * hr[c] + m * p[r] * p[c]
            if r == c:
                v += 2.0 * ph + m * pp
            In[r, c] = v
    C[i - 1, 0] += m
    for k in range(3):
        C[i - 1, 1 + k] += hr[k] + m * p[k]
    C[i - 1, 4] += In[0, 0]
    C[i - 1, 5] += In[0, 1]
    C[i - 1, 6] += In[0, 2]
    C[i - 1, 7] += In[1, 1]
    C[i - 1, 8] += In[1, 2]
    C[i - 1, 9] += In[2, 2]


@njit(cache=True, _nrt=True)
def flange_pose(q, S, T):
    """Flange pose in the world frame, ``T`` shape (4, 4) [m]."""
    n = q.shape[0]
    Rw = np.eye(3)
    pw = np.zeros(3)
    R = np.empty((3, 3))
    tmp = np.empty((3, 3))
    for i in range(n):
        _joint_rotation(S, i, q[i], R)
        for k in range(3):
            pw[k] += Rw[k, 0] * S[i, 9] + Rw[k, 1] * S[i, 10] + Rw[k, 2] * S[i, 11]
        for r in range(3):
            for c in range(3):
                tmp[r, c] = Rw[r, 0] * R[0, c] + Rw[r, 1] * R[1, c] + Rw[r, 2] * R[2, c]
        Rw[:, :] = tmp
    for k in range(3):
        pw[k] += Rw[k, 0] * S[n, 0] + Rw[k, 1] * S[n, 1] + Rw[k, 2] * S[n, 2]
    T[:, :] = 0.0
    for r in range(3):
        for c in range(3):
            T[r, c] = Rw[r, 0] * S[n, 6 + c] + Rw[r, 1] * S[n, 9 + c] + Rw[r, 2] * S[n, 12 + c]
    T[:3, 3] = pw
    T[3, 3] = 1.0


@njit(cache=True, _nrt=True)
def cholesky_solve(M, b, x):
    """Solve ``M x = b`` for a symmetric positive definite ``M`` (n, n) by Cholesky; False if not SPD."""
    n = b.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return True
