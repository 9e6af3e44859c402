"""The compiled closed loop: controller, disturbance, plant dynamics, integrator and metrics.

One Numba function, :func:`run_range`, simulates candidates ``lo`` to ``hi - 1`` of a batch, each
for T control samples, without the GIL (the engine runs disjoint ranges on threads). Everything a
tuner needs (the metrics, the status of each candidate) is accumulated on the fly, so a batch needs
no time-series memory unless asked to record it. The loop, the plant step and its RK4 stages are
inlined into one function per candidate, :func:`run_one`, so Numba and LLVM compile them once.

No reference counting in the loop
---------------------------------
Numba counts references to arrays: every view it creates, and every array passed into an inlined
function, costs an atomic increment and decrement. In the loop (plant step, RK4 stages, friction
solves, control law) that was about a quarter of a Table 4 simulation: 23 % of the samples of a
``perf`` profile at the tuned gains fell on ``NRT_incref``/``NRT_decref``. So :func:`run_one`, the
friction solver and every function they call on the hot path are compiled with Numba's
``_nrt=False`` (no runtime: no allocation and no counting), and only borrow arrays that their NRT
callers own: :func:`run_range` allocates one workspace per range and reuses it for each
candidate, :func:`replay_dynamics` likewise. Such a function cannot allocate an array or return
a new one (Numba refuses to compile either). The arithmetic is unchanged, bit for bit.

This file is also a *template*: :mod:`armtune.sim.kernel.loader` writes a copy of it in which the block
between the ``dynamics`` markers is replaced by straight-line code generated for one kinematic
chain (:mod:`armtune.sim.kernel.codegen`), and the ``features`` flags by those a run uses (a feature that
is off is pruned before compilation; with all on, as here, any request runs), and compiles that
copy with the on-disk cache. Used as it is, the block imports the generic recursive algorithms.

Plant step
----------
Friction (viscous ``b v`` plus Coulomb ``F_c tanh(v / v_s)``) on a light joint is stiff: ``b / M_jj``
reaches 7,000 1/s on the xArm6 wrist, beyond explicit RK4's stability limit at 1 ms. So friction is
always treated implicitly. ``"rk4"`` is classical RK4 on the rigid-body dynamics with the friction
split off symmetrically (Strang splitting: half a step of friction ``M(q) v' = -f(v)``, the RK4 step,
half a step again), each friction half-step by backward Euler (L-stable). ``"rk4_sdirk2"`` solves the
friction half-steps with the two-stage L-stable SDIRK of Alexander (1977) instead: second order
where the friction is smooth, twice the implicit solves. Under stick-slip (a joint that sticks and
slips, as the xArm6 wrist does with its URDF friction) both are first order and their errors at
1 ms agree to a few percent, so the default is the cheaper one. ``"semi_implicit_euler"`` solves
``M (v+ - v) + h f(v+) = h (tau - b + J^T W)`` and then moves ``q+ = q + h v+`` (first order). Each
implicit equation is solved by Newton's method with a line search on its convex potential, which
converges for any step. Without friction, ``"rk4"`` is exactly classical RK4.

References
----------
R. Alexander, "Diagonally implicit Runge-Kutta methods for stiff O.D.E.'s", SIAM J. Numer. Anal.
14(6), 1977. G. Strang, "On the construction and comparison of difference schemes", SIAM J. Numer.
Anal. 5(3), 1968.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armtune.control.fuzzy import schedule_factors
from armtune.control.laws import (
    CT_DESIRED,
    CT_MEASURED,
    PD_GRAVITY,
    difference_velocity,
    filter_factors,
    gain_term,
    mode_torque,
    quantize,
    saturate,
    unpack_row,
)

# >>> dynamics
from armtune.sim.dynamics import bias, cholesky_solve, mass_matrix

N_JOINTS = 0  # generic dynamics: the joint count is read from the arrays (see _joints)
# <<< dynamics

# features compiled in (rewritten per run by armtune.sim.kernel.loader; all on: the general kernel)
# >>> features
FRICTION = True
WRENCH = True
NOISE = True
SENSING = True
FUZZY = True
# <<< features

RK4 = 0
SEMI_IMPLICIT_EULER = 1
RK4_SDIRK2 = 2

OK = 0
DIVERGED = 1
LIMIT_VIOLATED = 2
ERROR_BOUND = 3
SOLVER_FAILED = 4

# metric rows, each per joint
M_ISE_SUM, M_IAE_SUM, M_ITSE_SUM, M_ITAE_SUM = 0, 1, 2, 3
M_ISE, M_IAE, M_ITSE, M_ITAE = 4, 5, 6, 7
M_MAX_ABS, M_EFFORT_SQ, M_EFFORT_ABS = 8, 9, 10
M_TORQUE_RATE_SQ, M_FEEDBACK_SQ = 11, 12
N_METRICS = 13


@njit(cache=True, inline="always")
def _joints(a):
    """The number of joints: the constant ``N_JOINTS`` of a kernel generated for one chain, or the
    length of ``a`` (the generic dynamics). As a compile-time constant it lets LLVM unroll the
    per-joint loops of the step (the same operations in the same order: the same numbers bit for
    bit; ``benchmarks/bench_sim.py`` measures the gain)."""
    if N_JOINTS > 0:
        return N_JOINTS
    return a.shape[0]


@njit(cache=True, inline="always")
def friction(visc, coul, vs, v, W, fr, dfr):
    """Joint friction ``f = b v + F_c tanh(v / v_s)`` and its derivative ``df`` at ``v`` (n,), into rows
    ``fr`` and ``dfr`` of ``W`` (rows of one scratch array rather than views of it: a view per
    call costs reference counting in the innermost loop).

    ``tanh`` is ``(1 - e) / (1 + e)`` with ``e = exp(-2 |y|)``; from ``|y| >= 19`` on, ``e < 5.6e-17``
    and both ``1 - e`` and ``1 + e`` round to 1, so ``tanh = 1`` exactly and the ``exp`` is skipped.
    """
    ivs = 1.0 / vs
    for j in range(_joints(v)):
        if coul[j] != 0.0:
            y = v[j] * ivs
            a = abs(y)
            th = 1.0
            if a < 19.0:
                e = np.exp(-2.0 * a)
                th = (1.0 - e) / (1.0 + e)
            if y < 0.0:
                th = -th
            W[fr, j] = visc[j] * v[j] + coul[j] * th
            W[dfr, j] = visc[j] + coul[j] * (1.0 - th * th) * ivs
        else:
            W[fr, j] = visc[j] * v[j]
            W[dfr, j] = visc[j]


@njit(cache=True, inline="always")
def _residual(M, nmax, v, x, c, r, visc, coul, vs, W, fr, dfr, gr):
    """Residual ``g = M (x - v) + c f(x) - r`` of the implicit friction equation, ``f`` and ``df`` at x.

    ``f``, ``df`` and ``g`` go to rows ``fr``, ``dfr`` and ``gr`` of ``W`` (9, n), ``x - v`` to row 8.
    Returns ``(max |g|, a bound on the size of its terms)``; ``nmax`` is ``n max |M_ij|``.
    """
    n = _joints(v)
    friction(visc, coul, vs, x, W, fr, dfr)
    dmax = 0.0
    fmax = 0.0
    rmax = 0.0
    for j in range(n):
        W[8, j] = x[j] - v[j]
        dmax = max(dmax, abs(W[8, j]))
        rmax = max(rmax, abs(r[j]))
        fmax = max(fmax, abs(W[fr, j]))
    gnorm = 0.0
    for i in range(n):
        mi = 0.0
        for j in range(n):
            mi += M[i, j] * W[8, j]
        s = mi + c * W[fr, i] - r[i]
        W[gr, i] = s
        gnorm = max(gnorm, abs(s))
    return gnorm, nmax * dmax + c * fmax + rmax + 1e-300


@njit(cache=True, _nrt=False)
def _residual_guarded(M, nmax, v, x, c, r, visc, coul, vs, W, fr, dfr, gr):
    """:func:`_residual` as a called function, for the guarded line search (rare): one compiled copy
    instead of another inlined one keeps the kernel's compile time down."""
    return _residual(M, nmax, v, x, c, r, visc, coul, vs, W, fr, dfr, gr)


@njit(cache=True, _nrt=False)
def _potential(M, v, x, c, r, visc, coul, vs):
    """``phi = 1/2 (x - v)^T M (x - v) + c sum_j (b_j x_j^2 / 2 + F_j v_s log cosh(x_j / v_s)) - r^T x``.

    Strictly convex with gradient :func:`_residual`'s ``g``: the merit function of the guarded Newton
    iteration (log cosh is evaluated as log1p(2 sinh^2(y/2)) near zero, where the textbook form
    cancels to noise).
    """
    n = _joints(v)
    phi = 0.0
    for j in range(n):
        phi += c * 0.5 * visc[j] * x[j] * x[j]
        if coul[j] != 0.0:
            y = x[j] / vs
            a = abs(y)
            if a < 1.0:
                sh = np.sinh(0.5 * y)
                lc = np.log1p(2.0 * sh * sh)
            else:
                lc = a + np.log1p(np.exp(-2.0 * a)) - 0.6931471805599453
            phi += c * coul[j] * vs * lc
    for i in range(n):
        mi = 0.0
        for j in range(n):
            mi += M[i, j] * (x[j] - v[j])
        phi += 0.5 * (x[i] - v[i]) * mi - r[i] * x[i]
    return phi


@njit(cache=True, _nrt=False)
def implicit_velocity(M, v, c, r, visc, coul, vs, x, work, A):
    """Solve ``M (x - v) + c f(x) = r`` for ``x`` (n,) by damped Newton from the guess in ``x``.

    The left side is the gradient of a strictly convex potential (:func:`_potential`). Full Newton
    steps are taken while each halves the residual (the usual case: quadratic convergence, two or
    three steps, and no potential to evaluate); once one does not, the iteration switches for good
    to Newton with a backtracking (Armijo) line search on the potential, which converges from any
    start. It stops when the residual is at roundoff level relative to its terms, or with a full
    step shorter than 1e-7 [rad/s] relative (at quadratic convergence, with the curvature of the
    tanh friction at v_s = 0.01 rad/s, that leaves an error below 1e-12; the residual after that
    last step is not evaluated). Returns False if it fails.
    ``work`` (9, n) and ``A`` (n, n) are scratch.
    """
    n = _joints(v)
    mmax = 0.0
    for i in range(n):
        for j in range(n):
            mmax = max(mmax, abs(M[i, j]))
    nmax = n * mmax
    gnorm, scale = _residual(M, nmax, v, x, c, r, visc, coul, vs, work, 0, 1, 2)
    phi = 0.0
    guarded = False
    for _it in range(80):
        if gnorm <= 1e-14 * scale:
            return True
        for i in range(n):
            for j in range(n):
                A[i, j] = M[i, j]
            A[i, i] += c * work[1, i]
            work[4, i] = -work[2, i]
        if not cholesky_solve(A, work[4], work[3]):
            return False
        step = 1.0
        accepted = False
        if not guarded:
            small = 0.0
            big = 1.0
            for i in range(n):
                work[4, i] = x[i] + work[3, i]
                small = max(small, abs(work[3, i]))
                big = max(big, abs(x[i]))
            if small <= 1e-7 * big:
                for i in range(n):
                    x[i] = work[4, i]
                return True
            gtn, ts = _residual(M, nmax, v, work[4], c, r, visc, coul, vs, work, 5, 6, 7)
            if gtn <= 0.5 * gnorm:
                accepted = True
            else:
                guarded = True
                phi = _potential(M, v, x, c, r, visc, coul, vs)
        if guarded:
            slope = 0.0
            for i in range(n):
                slope += work[2, i] * work[3, i]
            for _ls in range(40):
                for i in range(n):
                    work[4, i] = x[i] + step * work[3, i]
                gtn, ts = _residual_guarded(M, nmax, v, work[4], c, r, visc, coul, vs, work, 5, 6, 7)
                phit = _potential(M, v, work[4], c, r, visc, coul, vs)
                if phit <= phi + 1e-4 * step * slope + 1e-15 * abs(phi):
                    accepted = True
                    phi = phit
                    break
                step *= 0.5
            big = 1.0
            small = 0.0
            for i in range(n):
                small = max(small, abs(step * work[3, i]))
                big = max(big, abs(x[i]))
            if not accepted:
                return gnorm <= 1e-10 * scale or small <= 1e-12 * big
        for i in range(n):
            x[i], work[0, i], work[1, i], work[2, i] = work[4, i], work[5, i], work[6, i], work[7, i]
        gnorm, scale = gtn, ts
        if guarded and step == 1.0 and small <= 1e-7 * big:
            return True
    return gnorm <= 1e-10 * scale


@njit(cache=True, inline="always")
def warm_solve(M, v, c, r, visc, coul, vs, x, work, A, last):
    """:func:`implicit_velocity` from the guess ``v + last``; leaves the solution's change ``x - v`` in
    ``last`` (n,), the next step's guess: along a run it varies slowly from step to step, so Newton
    needs about two iterations instead of three or four from ``v`` (the same root to the solver's
    tolerance, about 1e-12)."""
    for i in range(_joints(v)):
        x[i] = v[i] + last[i]
    if not implicit_velocity(M, v, c, r, visc, coul, vs, x, work, A):
        return False
    for i in range(_joints(v)):
        last[i] = x[i] - v[i]
    return True


SDIRK_GAMMA = 1.0 - 1.0 / np.sqrt(2.0)


@njit(cache=True, _nrt=False)
def friction_flow(M, v, tau_f, visc, coul, vs, x, w, zero, work, A, second_order, last):
    """Advance ``M v' = -f(v)`` (q frozen) by ``tau_f`` [s]; result in ``v``.

    Backward Euler (one implicit solve, L-stable, first order), or with ``second_order`` the
    two-stage L-stable SDIRK of Alexander (two solves, second order). ``last`` (n,) is the warm
    start of the first solve (:func:`warm_solve`).
    """
    n = _joints(v)
    if not second_order:
        if not warm_solve(M, v, tau_f, zero, visc, coul, vs, x, work, A, last):
            return False
        for i in range(n):
            v[i] = x[i]
        return True
    g = SDIRK_GAMMA
    if not warm_solve(M, v, g * tau_f, zero, visc, coul, vs, x, work, A, last):
        return False
    for i in range(n):
        w[i] = v[i] + (1.0 - g) / g * (x[i] - v[i])
    if not implicit_velocity(M, w, g * tau_f, zero, visc, coul, vs, x, work, A):
        return False
    for i in range(n):
        v[i] = x[i]
    return True


@njit(cache=True, inline="always")
def _accel(q, v, tau, S, P, arm, W, M, h, rhs, out, known):
    """Accelerations ``M(q)^-1 (tau - C qd - G + J^T W)``; ``M`` already holds M(q) when ``known``."""
    if not known:
        mass_matrix(q, S, P, arm, M)
    bias(q, v, S, P, arm, W, h)
    for i in range(_joints(q)):
        rhs[i] = tau[i] - h[i]
    return cholesky_solve(M, rhs, out)


@njit(cache=True, inline="always")
def rk4_stage(n, q, v, x, kq, kv, h, qt, vt):
    """One RK4 stage of the first-order system: ``kq = x`` (the stage velocity), ``qt = q + h kq``,
    ``vt = v + h kv``, joint by joint (``x`` may be ``vt``: each joint reads it before writing)."""
    for i in range(n):
        kq[i] = x[i]
        qt[i] = q[i] + h * kq[i]
        vt[i] = v[i] + h * kv[i]


@njit(cache=True, inline="always")
def plant_step(
    integrator, q, v, tau, W, h_step, S, P, arm, visc, coul, vs, has_friction, scratch, work, M, A, Mq, cached
):
    """Advance ``(q, v)`` in place by one plant step of ``h_step`` [s] under held ``tau`` and ``W``.

    Returns False when a linear solve fails (a non-SPD inertia: the state has gone bad). ``scratch``
    (15, n), ``work`` (9, n), ``M`` and ``A`` (n, n) are preallocated scratch; rows 13 and 14 of
    ``scratch`` carry the warm starts of the opening and closing friction solves (or of the
    semi-implicit step) from one step to the next, zero at the start of a run. ``Mq`` (n, n) holds
    M(q) at the current ``q`` when ``cached[0]`` is set (the closing friction half-step computes it,
    the next step's opening half and first RK4 stage reuse it).
    """
    n = _joints(q)
    h = scratch[0]
    rhs = scratch[1]
    k1q, k1v = scratch[2], scratch[3]
    k2q, k2v = scratch[4], scratch[5]
    k3q, k3v = scratch[6], scratch[7]
    k4v = scratch[8]
    qt, vt = scratch[9], scratch[10]
    xv = scratch[11]
    zero = scratch[12]
    for i in range(n):
        zero[i] = 0.0
    if cached[0] == 0.0:
        mass_matrix(q, S, P, arm, Mq)
        cached[0] = 1.0
    second = integrator == RK4_SDIRK2
    if integrator == SEMI_IMPLICIT_EULER:
        bias(q, v, S, P, arm, W, h)
        for i in range(n):
            rhs[i] = h_step * (tau[i] - h[i])
        if FRICTION and has_friction:
            if not warm_solve(Mq, v, h_step, rhs, visc, coul, vs, xv, work, A, scratch[13]):
                return False
        else:
            if not cholesky_solve(Mq, rhs, xv):
                return False
            for i in range(n):
                xv[i] += v[i]
        for i in range(n):
            v[i] = xv[i]
            q[i] += h_step * v[i]
        cached[0] = 0.0
        return True
    if FRICTION and has_friction:
        if not friction_flow(Mq, v, 0.5 * h_step, visc, coul, vs, xv, qt, zero, work, A, second, scratch[13]):
            return False
    if not _accel(q, v, tau, S, P, arm, W, Mq, h, rhs, k1v, True):
        return False
    rk4_stage(n, q, v, v, k1q, k1v, 0.5 * h_step, qt, vt)
    if not _accel(qt, vt, tau, S, P, arm, W, M, h, rhs, k2v, False):
        return False
    rk4_stage(n, q, v, vt, k2q, k2v, 0.5 * h_step, qt, vt)
    if not _accel(qt, vt, tau, S, P, arm, W, M, h, rhs, k3v, False):
        return False
    rk4_stage(n, q, v, vt, k3q, k3v, h_step, qt, vt)
    if not _accel(qt, vt, tau, S, P, arm, W, M, h, rhs, k4v, False):
        return False
    for i in range(n):
        q[i] += h_step / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + vt[i])
        v[i] += h_step / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
    cached[0] = 0.0
    if FRICTION and has_friction:
        mass_matrix(q, S, P, arm, Mq)
        cached[0] = 1.0
        if not friction_flow(Mq, v, 0.5 * h_step, visc, coul, vs, xv, qt, zero, work, A, second, scratch[14]):
            return False
    return True


@njit(cache=True)
def _row(a, b):
    if a.shape[0] > 1:
        return np.int64(b)
    return np.int64(0)


@njit(cache=True, inline="always")
def _has_friction(visc, coul, pf):
    """Whether row ``pf`` of the friction arrays has any non-zero coefficient."""
    has = False
    for j in range(visc.shape[1]):
        if visc[pf, j] != 0.0 or coul[pf, j] != 0.0:
            has = True
    return has


@njit(cache=True, inline="always")
def plant_rows(plant, b):
    """Candidate ``b``'s plant: its rows of the link parameters ``P``, armature, viscous and Coulomb
    friction (row 0 where an array holds one row for the batch), and whether it has friction."""
    pp, pa, pf = _row(plant.P, b), _row(plant.arm, b), _row(plant.visc, b)
    has_friction = FRICTION and _has_friction(plant.visc, plant.coul, pf)
    return plant.P[pp], plant.arm[pa], plant.visc[pf], plant.coul[pf], has_friction


@njit(cache=True, inline="always")
def control_period(plant, rows, q, v, tau, W, h_step, scratch, work, M, A, Mq, cached):
    """Advance ``(q, v)`` in place over one control period: ``plant.substeps`` plant steps of
    ``h_step`` [s] (:func:`plant_step`, with its workspace) under held ``tau`` and ``W``, for the
    candidate whose ``rows`` :func:`plant_rows` gave. Returns False when a solve fails."""
    P, arm, visc, coul, has_friction = rows
    for _s in range(plant.substeps):
        if not plant_step(
            plant.integrator,
            q,
            v,
            tau,
            W,
            h_step,
            plant.S,
            P,
            arm,
            visc,
            coul,
            plant.vs,
            has_friction,
            scratch,
            work,
            M,
            A,
            Mq,
            cached,
        ):
            return False
    return True


# rows of run_one's workspace (N_ROWS, n), allocated once per range by run_range and reused
(W_Q, W_V, W_QM, W_VM, W_E, W_ED, W_G, W_TAU, W_KPE, W_KDE, W_HN, W_H2, W_ZN) = range(13)
W_RAW, W_FILT, W_QM_PREV, W_VSEC = 13, 15, 17, 18
W_TAU_R, W_TAU_A, W_TAU_PREV = 20, 21, 22
W_FIRST_ABS, W_FIRST_SQ, W_LAST_ABS, W_LAST_SQ, W_CACHED = 23, 24, 25, 26, 27
N_SCRATCH, N_WORK = 15, 9  # rows of plant_step's scratch and of implicit_velocity's work
W_SCRATCH = 28
W_WORK = W_SCRATCH + N_SCRATCH
N_ROWS = W_WORK + N_WORK


@njit(cache=True, _nrt=False)
def run_one(b, ref, plant, ctl, sens, dist, out, F, Msq, hist, memb, sat, zero6):
    """Simulate candidate ``b`` of the batch (see :func:`run_range`) in the workspace ``F``
    (N_ROWS, n), ``Msq`` (4, n, n), ``hist`` (at least this candidate's delay + 1, n), ``memb``
    (2, m), ``sat`` (n,) bool and ``zero6`` (6,) zeros, all re-initialised here. Its sensing row
    (filter coefficient, delay, lag) is row ``b`` of the sensing bundle's arrays, or row 0 when
    they hold one row for the batch.

    Compiled without Numba's reference counting (``_nrt=False``): this function allocates nothing
    and only borrows arrays its caller owns, so every view and every call passing an array is free
    instead of two atomic operations (they took a quarter of a Table 4 simulation).
    """
    qr, qdr, qddr, M0d, h0d, tau_ideal, dt = ref
    S = plant.S
    law, mode, fuzzy, cpar, rules, ff = ctl.law, ctl.mode, ctl.fuzzy, ctl.cpar, ctl.rules, ctl.ff
    Pn, armn, effort = ctl.Pn, ctl.armn, ctl.effort
    Wr, nq, nqd = dist.W, dist.nq, dist.nqd
    status, fail_step, metrics, sat_steps = out.status, out.fail_step, out.metrics, out.sat_steps
    record, Q, QD, TAU, TAUD, AUX = out.record, out.Q, out.QD, out.TAU, out.TAUD, out.AUX
    T = qr.shape[0]
    n = _joints(qr[0])
    rows = plant_rows(plant, b)
    Pb, armb = rows[0], rows[1]
    pw, pn, pc, pt, pfw, pq = (
        _row(Wr, b),
        _row(nq, b),
        _row(cpar, b),
        _row(rules, b),
        _row(ff, b),
        _row(plant.q0, b),
    )
    use_ff = ff.shape[1] == T
    kp, kd, e_max, de_max, alpha, rate = unpack_row(cpar[pc], n)
    for r in range(F.shape[0]):
        for j in range(n):
            F[r, j] = 0.0
    for j in range(n):
        sat[j] = False
        F[W_Q, j] = plant.q0[pq, j]
        F[W_V, j] = plant.qd0[pq, j]
        F[W_KPE, j] = kp[j]
        F[W_KDE, j] = kd[j]
        for o in range(2):
            F[W_RAW + o, j] = 1.0
            F[W_FILT + o, j] = 1.0
    q, v, qm, vm, e, ed, g, tau = F[W_Q], F[W_V], F[W_QM], F[W_VM], F[W_E], F[W_ED], F[W_G], F[W_TAU]
    kpe, kde, hn, h2, zn = F[W_KPE], F[W_KDE], F[W_HN], F[W_H2], F[W_ZN]
    raw, filt = F[W_RAW : W_RAW + 2], F[W_FILT : W_FILT + 2]
    mx, my = memb[0], memb[1]
    Mn, Mp, Ap, Mq = Msq[0], Msq[1], Msq[2], Msq[3]
    scratch, work = F[W_SCRATCH:W_WORK], F[W_WORK:N_ROWS]
    cached = F[W_CACHED, 0:1]
    h_sub = dt / plant.substeps
    # realistic loop: previous measured position, filter sections, command history, lag state
    ps = _row(sens.a, b)
    difference, order, fa = sens.difference, sens.order, sens.a[ps]
    delay, lag, fb, rate_limit = sens.delay[ps], sens.lag[ps], sens.b[ps], sens.rate_limit
    limited = rate_limit < np.inf
    qm_prev = F[W_QM_PREV]
    vsec = F[W_VSEC : W_VSEC + 2]
    for j in range(n):
        vsec[0, j] = plant.qd0[pq, j]
        vsec[1, j] = plant.qd0[pq, j]
    tau_r, tau_a, tau_prev = F[W_TAU_R], F[W_TAU_A], F[W_TAU_PREV]
    acc = metrics[b]
    for j in range(n):
        for r in range(N_METRICS):
            acc[r, j] = 0.0
    first_abs, first_sq, last_abs, last_sq = F[W_FIRST_ABS], F[W_FIRST_SQ], F[W_LAST_ABS], F[W_LAST_SQ]
    for k in range(T):
        t = k * dt
        for j in range(n):
            ej = qr[k, j] - q[j]
            a = abs(ej)
            s2 = ej * ej
            acc[M_ISE_SUM, j] += s2
            acc[M_IAE_SUM, j] += a
            acc[M_ITSE_SUM, j] += t * s2
            acc[M_ITAE_SUM, j] += t * a
            if a > acc[M_MAX_ABS, j]:
                acc[M_MAX_ABS, j] = a
            if k == 0:
                first_abs[j] = a
                first_sq[j] = s2
            last_abs[j] = a
            last_sq[j] = s2
        if k == T - 1:
            break
        for j in range(n):
            if NOISE:
                qm[j] = quantize(q[j] + nq[pn, k, j], dist.quant_q[j])
            else:
                qm[j] = quantize(q[j] + 0.0, dist.quant_q[j])
            if SENSING and difference:
                if k == 0:
                    qm_prev[j] = qm[j] - plant.qd0[pq, j] * dt
                vm[j] = difference_velocity(qm[j], j, qm_prev, vsec, order, fa, dt)
            elif NOISE:
                vm[j] = quantize(v[j] + nqd[pn, k, j], dist.quant_qd[j])
            else:
                vm[j] = quantize(v[j] + 0.0, dist.quant_qd[j])
            e[j] = qr[k, j] - qm[j]
            ed[j] = qdr[k, j] - vm[j]
        if FUZZY and fuzzy:
            schedule_factors(e, ed, e_max, de_max, ctl.centers, ctl.sigma, rules[pt], raw, mx, my)
            filter_factors(k, alpha, rate, dt, raw, filt)
            for j in range(n):
                kpe[j] = kp[j] * filt[0, j]
                kde[j] = kd[j] * filt[1, j]
        gain_term(law, kpe, kde, e, ed, g)
        if mode == CT_DESIRED:
            mode_torque(mode, M0d[k], h0d[k], qddr[k], g, tau)
        elif mode == CT_MEASURED:
            mass_matrix(qm, S, Pn, armn, Mn)
            bias(qm, vm, S, Pn, armn, zero6, hn)
            mode_torque(mode, Mn, hn, qddr[k], g, tau)
        elif mode == PD_GRAVITY:
            bias(qm, zn, S, Pn, armn, zero6, hn)
            mode_torque(mode, Mn, hn, qddr[k], g, tau)
        else:
            mode_torque(mode, Mn, hn, qddr[k], g, tau)
        if use_ff:
            for j in range(n):
                tau[j] += ff[pfw, k, j]
        saturate(tau, effort, sat)
        for j in range(n):
            if sat[j]:
                sat_steps[b, j] += 1
        if SENSING and (limited or delay > 0 or lag):
            for j in range(n):
                if k == 0 or not limited:
                    tau_r[j] = tau[j]
                else:
                    lim = rate_limit * dt
                    tau_r[j] += min(max(tau[j] - tau_r[j], -lim), lim)
                hist[k % (delay + 1), j] = tau_r[j]
                u = hist[(k - delay) % (delay + 1), j] if k >= delay else hist[0, j]
                if lag and k > 0:
                    tau_a[j] += fb * (u - tau_a[j])
                else:
                    tau_a[j] = u
                tau[j] = tau_a[j]
        for j in range(n):
            acc[M_EFFORT_SQ, j] += tau[j] * tau[j] * dt
            acc[M_EFFORT_ABS, j] += abs(tau[j]) * dt
            fe = tau[j] - tau_ideal[k, j]
            acc[M_FEEDBACK_SQ, j] += fe * fe * dt
            if k > 0:
                dtau = (tau[j] - tau_prev[j]) / dt
                acc[M_TORQUE_RATE_SQ, j] += dtau * dtau * dt
            tau_prev[j] = tau[j]
        if WRENCH:
            W = Wr[pw, k]
        else:
            W = zero6
        if record:
            for j in range(n):
                Q[b, k, j] = q[j]
                QD[b, k, j] = v[j]
                TAU[b, k, j] = tau[j]
            bias(q, v, S, Pb, armb, W, hn)
            bias(q, v, S, Pb, armb, zero6, h2)
            for j in range(n):
                TAUD[b, k, j] = h2[j] - hn[j]
            for o in range(2):
                for j in range(n):
                    AUX[b, k, o * n + j] = raw[o, j]
                    AUX[b, k, (2 + o) * n + j] = filt[o, j]
        ok = control_period(plant, rows, q, v, tau, W, h_sub, scratch, work, Mp, Ap, Mq, cached)
        code = OK
        if not ok:
            code = SOLVER_FAILED
        for j in range(n):
            if not (np.isfinite(q[j]) and np.isfinite(v[j])):
                code = DIVERGED
        if code == OK:
            for j in range(n):
                if q[j] < plant.lower[j] - plant.margin or q[j] > plant.upper[j] + plant.margin:
                    code = LIMIT_VIOLATED
        if code == OK:
            for j in range(n):
                if abs(qr[k + 1, j] - q[j]) > plant.err_bound:
                    code = ERROR_BOUND
        if code != OK:
            status[b] = code
            fail_step[b] = k + 1
            for j in range(n):
                for r in range(N_METRICS):
                    acc[r, j] = np.inf
            return
    for j in range(n):
        acc[M_ISE, j] = dt * (acc[M_ISE_SUM, j] - 0.5 * (first_sq[j] + last_sq[j]))
        acc[M_IAE, j] = dt * (acc[M_IAE_SUM, j] - 0.5 * (first_abs[j] + last_abs[j]))
        tl = (T - 1) * dt
        acc[M_ITSE, j] = dt * (acc[M_ITSE_SUM, j] - 0.5 * tl * last_sq[j])
        acc[M_ITAE, j] = dt * (acc[M_ITAE_SUM, j] - 0.5 * tl * last_abs[j])
    if record:
        for j in range(n):
            Q[b, T - 1, j] = q[j]
            QD[b, T - 1, j] = v[j]
            TAU[b, T - 1, j] = tau[j]
            TAUD[b, T - 1, j] = TAUD[b, T - 2, j]
        for c in range(AUX.shape[2]):
            AUX[b, T - 1, c] = AUX[b, T - 2, c]
    status[b] = OK
    fail_step[b] = -1


@njit(cache=True, nogil=True)
def run_range(lo, hi, ref, plant, ctl, sens, dist, out):
    """Simulate candidates ``lo`` to ``hi - 1`` of a batch; all outputs are written in place into ``out``.

    The six bundles are the named tuples of :mod:`armtune.sim.kernel.bundles` (shapes there): the
    reference and the model terms on it, the plant and its integrator, the controllers, the
    realistic loop's sensing and actuation, the disturbance, and the outputs. The GIL is released,
    so threads may run disjoint ranges of one batch at once (:func:`armtune.sim.engine.run_kernel`).
    The workspace of :func:`run_one` is allocated here, once per range (the command history
    sized to the largest delay of the batch).
    """
    n = ref[0].shape[1]
    F = np.zeros((N_ROWS, n))
    Msq = np.zeros((4, n, n))
    dmax = 0
    for i in range(sens.delay.shape[0]):
        dmax = max(dmax, sens.delay[i])
    hist = np.zeros((dmax + 1, n))
    memb = np.zeros((2, ctl.centers.shape[0]))
    sat = np.zeros(n, dtype=np.bool_)
    zero6 = np.zeros(6)
    for b in range(lo, hi):
        run_one(b, ref, plant, ctl, sens, dist, out, F, Msq, hist, memb, sat, zero6)


@njit(cache=True, nogil=True)
def replay_dynamics(ref, plant, Q, QD, TAU, W, b, qn, vn):
    """The plant's steps alone, from recorded states: the kernel loop less control, metrics and checks.

    From each state ``(Q[b, k], QD[b, k])`` of a recorded run (B, T, n), one control period of
    plant steps under the recorded torque ``TAU[b, k]`` and wrench ``W[k]`` (T, 6): the same
    :func:`control_period` as :func:`run_one` runs, with candidate ``b``'s :func:`plant_rows`, compiled
    the same way (without reference counting, the workspace allocated here). The end states go to
    ``qn, vn`` (T - 1, n); for a run that was not stopped they equal ``Q[b, 1:], QD[b, 1:]`` bit
    for bit. Returns False if a solve failed.
    """
    n = qn.shape[1]
    F = np.zeros((N_SCRATCH + N_WORK + 1, n))
    return _replay(ref, plant, Q, QD, TAU, W, b, qn, vn, F, np.zeros((3, n, n)))


@njit(cache=True, _nrt=False)
def _replay(ref, plant, Q, QD, TAU, W, b, qn, vn, F, Msq):
    """:func:`replay_dynamics` in the workspace ``F`` (N_SCRATCH + N_WORK + 1, n) and ``Msq`` (3, n, n)."""
    rows = plant_rows(plant, b)
    w = N_SCRATCH + N_WORK
    scratch, work, cached = F[0:N_SCRATCH], F[N_SCRATCH:w], F[w, 0:1]
    Mp, Ap, Mq = Msq[0], Msq[1], Msq[2]
    h_sub = ref.dt / plant.substeps
    for k in range(qn.shape[0]):
        for j in range(_joints(qn[k])):
            qn[k, j] = Q[b, k, j]
            vn[k, j] = QD[b, k, j]
        cached[0] = 0.0
        if not control_period(
            plant, rows, qn[k], vn[k], TAU[b, k], W[k], h_sub, scratch, work, Mp, Ap, Mq, cached
        ):
            return False
    return True


@njit(cache=True)
def nominal_on_reference(qr, qdr, qddr, S, Pn, armn, M0d, h0d, tau_ideal):
    """The nominal M0(q_d), h0(q_d, qd_d) and ideal torque M0 qdd_d + h0 along the reference (T, ...)."""
    T, n = qr.shape
    zero6 = np.zeros(6)
    for k in range(T):
        mass_matrix(qr[k], S, Pn, armn, M0d[k])
        bias(qr[k], qdr[k], S, Pn, armn, zero6, h0d[k])
        for i in range(n):
            s = h0d[k, i]
            for j in range(n):
                s += M0d[k, i, j] * qddr[k, j]
            tau_ideal[k, i] = s
