"""The PD-family control laws as compiled functions of already computed terms.

The simulation kernel and the reference engine both call these functions (the reference engine
through their pure-Python ``py_func``), so a controller is the same code in both. They take the
nominal dynamics terms as arguments rather than computing them, which keeps them independent of
which dynamics implementation (generated, generic, Pinocchio) supplies M0 and h0.

Notation: ``e = q_d - q_m`` and ``ed = qd_d - qd_m`` [rad, rad/s], with ``q_m, qd_m`` the measured
state. The *gain term* ``g`` is

* parallel (paper eq. 4): ``g = Kd ed + Kp e``;
* cascade (eq. 6-8): the outer loop commands ``v = qd_d + Kp e``, the inner loop
  ``g = Kd (v - qd_m) = Kd (ed + Kp e)``.

The *torque mode* turns ``g`` into a torque:

* ``CT_DESIRED`` (eq. 4 and 9 as the authors' code evaluates them):
  ``tau = M0(q_d)(qdd_d + g) + h0(q_d, qd_d)``;
* ``CT_MEASURED`` (the textbook computed torque): ``tau = M0(q_m)(qdd_d + g) + h0(q_m, qd_m)``;
* ``PD_GRAVITY`` (independent joints): ``tau = g + G0(q_m)``, gains in N m/rad and N m s/rad;
* ``PD_PLAIN`` (independent joints, no model): ``tau = g``.

A feed-forward torque (iterative learning) may be added on top by the caller.

A controller reaches the loop as one *parameter row* (:func:`pack_row`, read back by
:func:`unpack_row`), and a gain scheduler's factors pass the low-pass of eq. 29
(:func:`filter_factors`) before they scale the gains.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the sensor's rounding, one copy, re-exported for the kernel and the reference engine
from armtune.disturbances import quantize_value as quantize  # noqa: F401

LAW_PARALLEL = 0
LAW_CASCADE = 1

CT_DESIRED = 0
CT_MEASURED = 1
PD_GRAVITY = 2
PD_PLAIN = 3

LAWS = {"parallel": LAW_PARALLEL, "cascade": LAW_CASCADE}
MODES = {"ct_desired": CT_DESIRED, "ct_measured": CT_MEASURED, "pd_gravity": PD_GRAVITY, "pd_plain": PD_PLAIN}


@njit(_nrt=False)
def gain_term(law, kp, kd, e, ed, g):
    """Fill ``g`` (n,) with the parallel or cascade PD term for per-joint gains ``kp, kd`` (n,)."""
    n = e.shape[0]
    if law == LAW_CASCADE:
        for j in range(n):
            g[j] = kd[j] * (ed[j] + kp[j] * e[j])
    else:
        for j in range(n):
            g[j] = kd[j] * ed[j] + kp[j] * e[j]


@njit(_nrt=False)
def mode_torque(mode, M, h, qdd_d, g, tau):
    """Fill ``tau`` (n,) from the gain term ``g``.

    ``M`` (n, n) and ``h`` (n,) are the nominal inertia and bias at the state the mode names (for
    ``PD_GRAVITY``, ``h`` is the gravity torque; for ``PD_PLAIN`` both are ignored).
    """
    n = g.shape[0]
    if mode == CT_DESIRED or mode == CT_MEASURED:
        for i in range(n):
            s = h[i]
            for j in range(n):
                s += M[i, j] * (qdd_d[j] + g[j])
            tau[i] = s
    elif mode == PD_GRAVITY:
        for i in range(n):
            tau[i] = g[i] + h[i]
    else:
        for i in range(n):
            tau[i] = g[i]


@njit(_nrt=False)
def saturate(tau, limit, saturated):
    """Clip ``tau`` to ``[-limit, limit]`` in place; ``saturated[j]`` says whether joint j was clipped."""
    for j in range(tau.shape[0]):
        if tau[j] > limit[j]:
            tau[j] = limit[j]
            saturated[j] = True
        elif tau[j] < -limit[j]:
            tau[j] = -limit[j]
            saturated[j] = True
        else:
            saturated[j] = False


def row_length(n: int) -> int:
    """Length of a controller parameter row for ``n`` joints: ``4 n + 2``."""
    return 4 * n + 2


def pack_row(kp, kd, e_max, de_max, alpha, rate):
    """The parameter row ``kp (n), kd (n), e_max (n), de_max (n), alpha, rate``, shape (4n + 2,)."""
    n = len(kp)
    row = np.zeros(row_length(n))
    row[:n], row[n : 2 * n] = kp, kd
    row[2 * n : 3 * n], row[3 * n : 4 * n] = e_max, de_max
    row[4 * n], row[4 * n + 1] = alpha, rate
    return row


@njit(inline="always")
def unpack_row(row, n):
    """``(kp, kd, e_max, de_max, alpha, rate)`` of a parameter row (views of ``row``, shape (n,) each)."""
    return row[0:n], row[n : 2 * n], row[2 * n : 3 * n], row[3 * n : 4 * n], row[4 * n], row[4 * n + 1]


@njit(_nrt=False, inline="always")
def difference_velocity(qm_j, j, qm_prev, sections, order, fa, dt):
    """Joint ``j``'s velocity estimate from its measured position ``qm_j`` [rad]: the backward
    difference over ``dt`` [s] through ``order`` first-order low-passes of coefficient ``fa``, in place
    on ``qm_prev`` (n,) (the last measured positions) and ``sections`` (>= order, n) (the low-passes)."""
    x = (qm_j - qm_prev[j]) / dt
    qm_prev[j] = qm_j
    for s in range(order):
        sections[s, j] += fa * (x - sections[s, j])
        x = sections[s, j]
    return x


@njit(_nrt=False)
def filter_factors(k, alpha, rate, dt, raw, filt):
    """Low-pass the scheduler's factors in place (eq. 29): ``filt`` (2, n) from ``raw`` (2, n) at step k.

    ``F(0) = f(0)``, then ``F(k) = F(k-1) + d`` with ``d = alpha (f(k) - F(k-1))`` clipped to
    ``[-rate dt, rate dt]`` when ``rate > 0`` [1/s].
    """
    for o in range(2):
        for j in range(raw.shape[1]):
            if k == 0:
                filt[o, j] = raw[o, j]
            else:
                d = alpha * (raw[o, j] - filt[o, j])
                if rate > 0.0:
                    lim = rate * dt
                    d = min(max(d, -lim), lim)
                filt[o, j] += d
