"""Compiled kernels of the DBO / I-DBO and GWO update rules (Numba, ``cache=True``).

The public update rules (:func:`armtune.optim.dbo.ball_rolling`, :func:`armtune.optim.gwo.gwo_positions`,
...) are thin wrappers around these kernels, and the algorithm classes call one fused kernel per batch
that runs the same row kernels, so the tested rules and the production path share their arithmetic.

Why compiled: the rules act on a population of 30, so their NumPy formulation was bound by the cost of a
NumPy call, not by arithmetic; a DBO iteration made about 70 of them. A fused kernel is one call
(argument unboxing) whatever the population; ``benchmarks/bench_optim.py`` measures the cost per
evaluation against niapy's. What is left is mostly the evaluator (two batches per DBO iteration), the
objective and the random draws. The kernels are pure functions of arrays and the random draws; the draws
themselves stay NumPy ``Generator`` calls in the classes, in the same order and shapes as before.

Bit-identity with the NumPy formulation. Every kernel performs the same IEEE operations in the same
order as the NumPy expressions it replaced (no ``fastmath``, so no reassociation or fused multiply-add),
``maximum`` / ``minimum`` reproduce ``numpy.maximum`` / ``numpy.minimum`` exactly (NaN propagates, the second
operand wins ties, which decides the sign of a zero), the arg-min/max helpers reproduce NumPy's
first-occurrence and NaN rules, and ``tan`` is left to NumPy (its vectorised ``tan`` need not round like
libm). Seeded runs are therefore bit-identical to the NumPy implementation.

All kernels live in this one module on purpose: Numba's cache is invalidated per source file, so a
kernel cached in one file would not see a change to a helper in another.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


# --- scalar and row helpers ---------------------------------------------------------------------
@njit(cache=True)
def maximum(a: float, b: float) -> float:
    """``numpy.maximum`` on scalars: NaN propagates, ``b`` on ties (so signed zeros match too)."""
    return a if (a > b or a != a) else b


@njit(cache=True)
def minimum(a: float, b: float) -> float:
    """``numpy.minimum`` on scalars: NaN propagates, ``b`` on ties."""
    return a if (a < b or a != a) else b


@njit(cache=True)
def clip_row(x: FloatArray, lower: FloatArray, upper: FloatArray) -> None:
    """``x = minimum(maximum(x, lower), upper)`` in place, as :func:`armtune.optim.base.clip`."""
    for j in range(x.shape[0]):
        x[j] = minimum(maximum(x[j], lower[j]), upper[j])


@njit(cache=True)
def arg_extreme(a: FloatArray, largest: bool) -> int:
    """``numpy.argmax`` (``largest``) or ``numpy.argmin``: the first extreme, or the first NaN."""
    best, bi = a[0], 0
    if best != best:
        return 0
    for i in range(1, a.shape[0]):
        v = a[i]
        if v != v:
            return i
        if (v > best) if largest else (v < best):
            best, bi = v, i
    return bi


@njit(cache=True)
def argmax(a: FloatArray) -> int:
    """``numpy.argmax``: the first maximum, or the first NaN."""
    return arg_extreme(a, True)


@njit(cache=True)
def argmin(a: FloatArray) -> int:
    """``numpy.argmin``: the first minimum, or the first NaN."""
    return arg_extreme(a, False)


@njit(cache=True)
def _key_pick(cv: FloatArray, fk: FloatArray, m: float, largest: bool) -> int:
    """Among the rows with violation ``m``, the first of the largest (or smallest) key, NaN first."""
    bi, best = -1, 0.0
    for i in range(cv.shape[0]):
        if cv[i] == m:
            v = fk[i]
            if bi < 0 or (best == best and (((v > best) if largest else (v < best)) or v != v)):
                bi, best = i, v
    return bi


@njit(cache=True)
def key_argworst(cv: FloatArray, fk: FloatArray) -> int:
    """:func:`armtune.optim.problem.argworst`."""
    m = cv[argmax(cv)]
    if m == 0.0:
        return argmax(fk)
    return _key_pick(cv, fk, m, True)


@njit(cache=True)
def key_argbest(cv: FloatArray, fk: FloatArray) -> int:
    """:func:`armtune.optim.problem.argbest`."""
    if cv[argmax(cv)] == 0.0:
        return argmin(fk)
    m = cv[0]
    for i in range(1, cv.shape[0]):  # cv.min(), NaN-propagating
        v = cv[i]
        if v < m or v != v:
            m = v
        if m != m:
            break
    return _key_pick(cv, fk, m, False)


# --- DBO ----------------------------------------------------------------------------------------
@njit(cache=True)
def ball_rolling_row(
    p: FloatArray, q: FloatArray, worst: FloatArray, ak: float, b: float, out: FloatArray
) -> None:
    for j in range(p.shape[0]):
        out[j] = (abs(p[j] - worst[j]) * b + p[j]) + ak * q[j]


@njit(cache=True)
def dance_row(p: FloatArray, q: FloatArray, tan_theta: float, still: bool, out: FloatArray) -> None:
    if still:
        out[:] = p
    else:
        for j in range(p.shape[0]):
            out[j] = abs(p[j] - q[j]) * tan_theta + p[j]


@njit(cache=True)
def is_degenerate(theta: float) -> bool:
    return theta == 0.0 or theta == 0.5 * math.pi or theta == math.pi


@njit(cache=True)
def area_row(
    center: FloatArray, R: float, lower: FloatArray, upper: FloatArray, lo: FloatArray, hi: FloatArray
) -> None:
    a, c = 1.0 - R, 1.0 + R
    for j in range(center.shape[0]):
        lo[j] = minimum(maximum(center[j] * a, lower[j]), upper[j])
        hi[j] = minimum(maximum(center[j] * c, lower[j]), upper[j])


@njit(cache=True)
def area_box_row(
    center: FloatArray, R: float, lower: FloatArray, upper: FloatArray, lo: FloatArray, hi: FloatArray
) -> None:
    """Translation-invariant area ``[c - R (ub - lb) / 2, c + R (ub - lb) / 2]``, not clipped to the box
    (the rules' results are): a clipped area is one-sided at a bound and holds a coordinate there."""
    for j in range(center.shape[0]):
        h = R * 0.5 * (upper[j] - lower[j])
        lo[j] = center[j] - h
        hi[j] = center[j] + h


@njit(cache=True)
def breeding_row(
    x_star: FloatArray,
    p: FloatArray,
    lb_star: FloatArray,
    ub_star: FloatArray,
    b1: FloatArray,
    b2: FloatArray,
    out: FloatArray,
) -> None:
    for j in range(p.shape[0]):
        v = ((p[j] - lb_star[j]) * b1[j] + (p[j] - ub_star[j]) * b2[j]) + x_star[j]
        out[j] = minimum(maximum(v, lb_star[j]), ub_star[j])


@njit(cache=True)
def foraging_row(
    p: FloatArray, lb_b: FloatArray, ub_b: FloatArray, c1: float, c2: FloatArray, out: FloatArray
) -> None:
    for j in range(p.shape[0]):
        out[j] = ((p[j] - lb_b[j]) * c1 + (p[j] - ub_b[j]) * c2[j]) + p[j]


@njit(cache=True)
def stealing_row(
    p: FloatArray, x_star: FloatArray, x_best: FloatArray, g: FloatArray, S: float, out: FloatArray
) -> None:
    for j in range(p.shape[0]):
        out[j] = ((abs(p[j] - x_star[j]) + abs(p[j] - x_best[j])) * g[j]) * S + x_best[j]


@njit(cache=True)
def ball_rolling(
    p: FloatArray, q: FloatArray, worst: FloatArray, alpha: FloatArray, k: float, b: float, out: FloatArray
) -> None:
    for i in range(p.shape[0]):
        ball_rolling_row(p[i], q[i], worst, alpha[i] * k, b, out[i])


@njit(cache=True)
def dance(
    p: FloatArray, q: FloatArray, theta: FloatArray, tan_theta: FloatArray, skip: bool, out: FloatArray
) -> None:
    for i in range(p.shape[0]):
        dance_row(p[i], q[i], tan_theta[i], skip and is_degenerate(theta[i]), out[i])


@njit(cache=True)
def area(
    center: FloatArray,
    R: float,
    lower: FloatArray,
    upper: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    box_regions: bool = False,
) -> None:
    for i in range(center.shape[0]):
        if box_regions:
            area_box_row(center[i], R, lower[i], upper[i], lo[i], hi[i])
        else:
            area_row(center[i], R, lower[i], upper[i], lo[i], hi[i])


@njit(cache=True)
def breeding(
    x_star: FloatArray,
    p: FloatArray,
    lb_star: FloatArray,
    ub_star: FloatArray,
    b1: FloatArray,
    b2: FloatArray,
    out: FloatArray,
) -> None:
    for i in range(p.shape[0]):
        breeding_row(x_star, p[i], lb_star, ub_star, b1[i], b2[i], out[i])


@njit(cache=True)
def foraging(
    p: FloatArray, lb_b: FloatArray, ub_b: FloatArray, c1: FloatArray, c2: FloatArray, out: FloatArray
) -> None:
    for i in range(p.shape[0]):
        foraging_row(p[i], lb_b, ub_b, c1[i], c2[i], out[i])


@njit(cache=True)
def stealing(
    p: FloatArray, x_star: FloatArray, x_best: FloatArray, g: FloatArray, S: float, out: FloatArray
) -> None:
    for i in range(p.shape[0]):
        stealing_row(p[i], x_star, x_best, g[i], S, out[i])


@njit(cache=True)
def roll_batch(
    x: FloatArray,
    keys_x: FloatArray,
    p: FloatArray,
    q: FloatArray,
    u: FloatArray,
    shared: bool,
    roll_prob: float,
    angles: FloatArray,
    skip: bool,
    k: float,
    b: float,
    lam: float,
    box: FloatArray,
    out: FloatArray,
) -> None:
    """Ball-rollers (steps 0-1): the worst trial, then rolling or dancing per beetle, clipped to the box.

    ``keys_x = (cv_x, f_x)``, ``u`` the draws (obstacle, eta), ``angles = (theta, tan theta)``,
    ``box = (lower, upper)``; ``skip`` applies the paper's no-move rule at 0, pi/2, pi.
    """
    worst = x[key_argworst(keys_x[0], keys_x[1])]
    lower, upper = box[0], box[1]
    for i in range(out.shape[0]):
        r = u[0, 0] if shared else u[0, i]
        if r < roll_prob:
            ball_rolling_row(p[i], q[i], worst, (1.0 if u[1, i] > lam else -1.0) * k, b, out[i])
        else:
            dance_row(p[i], q[i], angles[1, i], skip and is_degenerate(angles[0, i]), out[i])
        clip_row(out[i], lower, upper)


@njit(cache=True)
def rest_batch(
    x: FloatArray,
    keys_x: FloatArray,
    p: FloatArray,
    x_best: FloatArray,
    R: float,
    box: FloatArray,
    u: FloatArray,
    z: FloatArray,
    n_roll: int,
    n_brood: int,
    S: float,
    areas: FloatArray,
    out: FloatArray,
    box_regions: bool = False,
) -> None:
    """Brood balls, small beetles and thieves (steps 2-6) around ``X*`` (over the trials) and ``X^b``.

    ``u`` holds the rows ``b1, b2, C2``, ``z`` the normals ``C1`` then ``g``; ``areas`` (4, d) receives
    ``Lb*, Ub*, Lb^b, Ub^b`` (multiplicative, or with ``box_regions`` the translation-invariant ones).
    """
    d = x.shape[1]
    lower, upper = box[0], box[1]
    x_star = x[key_argbest(keys_x[0], keys_x[1])]
    if box_regions:
        area_box_row(x_star, R, lower, upper, areas[0], areas[1])
        area_box_row(x_best, R, lower, upper, areas[2], areas[3])
    else:
        area_row(x_star, R, lower, upper, areas[0], areas[1])
        area_row(x_best, R, lower, upper, areas[2], areas[3])
    n_small = u.shape[0] - 2 * n_brood
    for i in range(out.shape[0]):
        row = out[i]
        pi = p[n_roll + i]
        if i < n_brood:
            breeding_row(x_star, pi, areas[0], areas[1], u[i], u[n_brood + i], row)
        elif i < n_brood + n_small:
            s = i - n_brood
            foraging_row(pi, areas[2], areas[3], z[s], u[2 * n_brood + s], row)
        else:
            t = i - n_brood - n_small
            stealing_row(pi, x_star, x_best, z[n_small + t * d : n_small + (t + 1) * d], S, row)
        clip_row(row, lower, upper)


@njit(cache=True)
def store(
    x: FloatArray, keys_x: FloatArray, start: int, X: FloatArray, cv: FloatArray, fk: FloatArray
) -> None:
    """``x[start:], keys_x[:, start:] = X, (cv, fk)`` (the rows of one batch)."""
    for i in range(X.shape[0]):
        x[start + i] = X[i]
        keys_x[0, start + i] = cv[i]
        keys_x[1, start + i] = fk[i]


@njit(cache=True)
def select(
    x: FloatArray, keys_x: FloatArray, p: FloatArray, keys_p: FloatArray, greedy: bool, p_new: FloatArray
) -> None:
    """Greedy selection (step 7): ``p_new_i = x_i`` where the trial is better, else ``p_i`` (every trial
    without ``greedy``); ``keys_p`` is updated in place."""
    for i in range(x.shape[0]):
        c, f = keys_x[0, i], keys_x[1, i]
        if not greedy or c < keys_p[0, i] or (c == keys_p[0, i] and f < keys_p[1, i]):
            p_new[i] = x[i]
            keys_p[0, i], keys_p[1, i] = c, f
        else:
            p_new[i] = p[i]


@njit(cache=True)
def store_select(
    x: FloatArray,
    keys_x: FloatArray,
    start: int,
    X: FloatArray,
    cv: FloatArray,
    fk: FloatArray,
    p: FloatArray,
    keys_p: FloatArray,
    greedy: bool,
    cv_b: float,
    f_b: float,
    p_new: FloatArray,
) -> int:
    """:func:`store` then :func:`select`; returns the index of the best trial if it improves the global
    best ``(cv_b, f_b)``, else -1."""
    store(x, keys_x, start, X, cv, fk)
    select(x, keys_x, p, keys_p, greedy, p_new)
    i = key_argbest(keys_x[0], keys_x[1])
    c, f = keys_x[0, i], keys_x[1, i]
    if c < cv_b or (c == cv_b and f < f_b):
        return i
    return -1


# --- GWO ----------------------------------------------------------------------------------------
@njit(cache=True)
def gwo_positions(
    X: FloatArray, leaders: FloatArray, a: float, r1: FloatArray, r2: FloatArray, out: FloatArray
) -> None:
    """``out = (X1 + X2 + X3) / 3`` with ``X_k = L_k - (2 a r1 - a) |2 r2 L_k - X|`` (eq. 3.5-3.7)."""
    a2 = 2.0 * a
    for i in range(X.shape[0]):
        for j in range(X.shape[1]):
            x = X[i, j]
            s = 0.0
            for k in range(3):
                L = leaders[k, j]
                v = L - abs(r2[k, i, j] * 2.0 * L - x) * (r1[k, i, j] * a2 - a)
                s = v if k == 0 else s + v
            out[i, j] = s / 3.0


@njit(cache=True)
def gwo_step(
    X: FloatArray,
    leaders: FloatArray,
    a: float,
    r: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    out: FloatArray,
) -> None:
    """GWO's move with ``r = (r1, r2)`` of shape ``(2, 3, n, d)``, clipped to the box."""
    gwo_positions(X, leaders, a, r[0], r[1], out)
    for i in range(out.shape[0]):
        clip_row(out[i], lower, upper)


@njit(cache=True)
def gwo_leaders_reference(
    X: FloatArray,
    cv: FloatArray,
    fk: FloatArray,
    lead_x: FloatArray,
    lead_cv: FloatArray,
    lead_fk: FloatArray,
) -> None:
    """``GWO.m``'s sequential leader update, in place (``lead_cv``, ``lead_fk`` of shape (3,))."""
    dcv, dfk = lead_cv[2], lead_fk[2]
    for i in range(X.shape[0]):
        c, k = cv[i], fk[i]
        if not (c < dcv or (c == dcv and k < dfk)):
            continue
        ac, ak, bc, bk, dc, dk = lead_cv[0], lead_fk[0], lead_cv[1], lead_fk[1], lead_cv[2], lead_fk[2]
        if c < ac or (c == ac and k < ak):
            m = 0
        elif (ac < c or (ac == c and ak < k)) and (c < bc or (c == bc and k < bk)):
            m = 1
        elif (bc < c or (bc == c and bk < k)) and (c < dc or (c == dc and k < dk)):
            m = 2
        else:
            continue
        lead_x[m] = X[i]
        lead_cv[m], lead_fk[m] = c, k
