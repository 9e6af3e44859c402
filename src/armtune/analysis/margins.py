"""Phase, gain and disk margins of many joint loops at once, from their frequency response in closed form.

Each joint's loop of :mod:`armtune.analysis.stability` (the ZOH-sampled plant ``m q'' + b q' = tau``,
the delay of ``d`` samples, the first-order actuator lag and the velocity estimator) maps the
commanded torque to the measured position and velocity through two rational functions of ``z``,

    G_q(z) = T(z) P_q(z),   G_v(z) = T(z) P_v(z) (ideal velocity) or T(z) (1 - 1/z) / dt F(z)^k P_q(z),

with ``T(z) = z^-d (1 - p) z / (z - p)`` (delay and lag, ``p = exp(-dt / tau_a)``), the plant's
``P_q = (beta_1 z + alpha beta_2 - e beta_1) / ((z - 1)(z - e))`` and ``P_v = beta_2 / (z - e)``
(``e = exp(-b dt / m)``; ``alpha``, ``beta`` from the exact ZOH of the plant) and the low-pass
``F(z) = (1 - p_f) z / (z - p_f)`` of order ``k``. A PD law closes the loop with
``L = a G_q + c G_v``: ``a = s Kp``, ``c = s Kd`` for the parallel law and ``a = s Kd Kp``, ``c = s Kd``
for the cascade (``s`` the inertia scale of the computed-torque laws). The responses ``G_q``, ``G_v`` on a
frequency grid are computed once per loop (:class:`LoopBank`); the loop transfer of any number of gain
pairs is then one broadcast multiply-add, and every crossing is refined on the exact response.

Definitions (python-control's, so that ``control.stability_margins`` and ``control.disk_margins`` are
the reference):

* phase margin [deg]: ``angle(L) mod 360 - 180`` at the gain crossover ``|L| = 1`` with the smallest
  magnitude of that value; ``inf`` when ``|L|`` never crosses 1;
* gain margin [ratio, and dB]: ``1 / |L|`` at the phase crossover (``L`` real and negative) whose
  value is nearest to 1 in ratio (smallest ``|log|``); below 1 it is the factor of gain *decrease* that
  destabilises; ``inf`` when the phase never crosses -180 deg. The Nyquist frequency ``pi / dt``, where
  ``L`` is always real, counts as a crossover when ``L(-1) < 0`` (python-control's discrete-time search
  stops short of it; ``nyquist=False`` reproduces that);
* sensitivity peak ``Ms = max |1 / (1 + L)|``;
* disk margin (skew 0): ``alpha = 1 / max |S - 1/2|``, with the disk-based gain margin
  ``20 log10((1 + alpha/2) / (1 - alpha/2))`` [dB] (``inf`` for ``alpha >= 2``) and phase margin
  ``arccos((1 + g_min g_max) / (g_min + g_max))`` [deg] of ``control.disk_margins``.

The margins say nothing by themselves about closed-loop stability (a loop with an unstable closed loop
can show positive ones): :class:`Margins` also says whether the closed loop is stable, by the
Schur-Cohn test of its characteristic polynomial ``den + a num_q + c num_v``, and on request gives its
spectral radius (the largest root modulus, from batched companion-matrix eigenvalues).

The frequency grid is log-spaced from ``LOWEST_THETA / dt`` to the Nyquist frequency, joined with an
evenly spaced one; crossings closer together than its spacing, or below its first frequency, are not
seen.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from armtune.analysis.stability import CASES, LAWS, STABILITY_TOL, JointLoop, Linearisation, LoopParameters
from armtune.errors import ControllerError

__all__ = [
    "LOWEST_THETA",
    "LoopBank",
    "Margins",
    "loop_gains",
    "margins",
    "margins_of",
]

#: Lowest normalised frequency ``omega dt`` of the search grid [rad].
LOWEST_THETA = 1e-7
#: Log-spaced grid points per decade, and evenly spaced points on ``(0, pi]``.
POINTS_PER_DECADE = 40
LINEAR_POINTS = 96
#: Relative tolerance of a refined crossing frequency.
CROSSING_TOL = 1e-12
_F_TOL = 1e-14
_MAX_ITER = 80
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_GOLDEN_ITER = 60


def _grid() -> np.ndarray:
    decades = math.log10(math.pi / LOWEST_THETA)
    log = np.geomspace(LOWEST_THETA, math.pi, math.ceil(decades * POINTS_PER_DECADE) + 1)
    lin = np.linspace(math.pi / LINEAR_POINTS, math.pi, LINEAR_POINTS)
    theta = np.unique(np.concatenate([log, lin]))
    theta[-1] = math.pi
    return theta


_THETA = _grid()


@dataclass(frozen=True, eq=False)
class LoopBank:
    """The open loops of ``S`` joint loops, arranged in an array of shape ``shape``.

    Build with :meth:`build` or :meth:`from_linearisation`. Every attribute but ``shape`` and the
    grid responses is a flat array of shape (S,).

    Attributes
    ----------
    shape : tuple of int
        The loops' arrangement (``(n, 3)`` for joints x inertia cases).
    dt : ndarray
        Control period [s].
    pole : ndarray
        The plant's pole ``e = exp(-b dt / m)``.
    alpha, beta1, beta2 : ndarray
        ZOH plant ``x+ = [[1, alpha], [0, e]] x + [beta1, beta2] u``.
    delay : ndarray of int
        Samples of delay.
    lag : ndarray
        Actuator lag pole ``p`` (0: none).
    filter_pole : ndarray
        Velocity low-pass pole ``p_f`` (0: none).
    filter_order : ndarray of int
        1 or 2.
    difference : ndarray of bool
        Whether the velocity is the filtered backward difference of the position.
    scale : ndarray
        The factor on the PD term.
    gq, gv : ndarray, complex, shape (S, W)
        ``G_q``, ``G_v`` on the search grid ``theta``.
    """

    shape: tuple[int, ...]
    dt: np.ndarray
    pole: np.ndarray
    alpha: np.ndarray
    beta1: np.ndarray
    beta2: np.ndarray
    delay: np.ndarray
    lag: np.ndarray
    filter_pole: np.ndarray
    filter_order: np.ndarray
    difference: np.ndarray
    scale: np.ndarray
    gq: np.ndarray
    gv: np.ndarray

    @property
    def size(self) -> int:
        """Number of loops ``S``."""
        return int(self.dt.size)

    @property
    def theta(self) -> np.ndarray:
        """The search grid of normalised frequencies ``omega dt`` [rad], shape (W,)."""
        return _THETA

    @classmethod
    def build(
        cls,
        joints: Sequence[JointLoop],
        loops: LoopParameters | Sequence[LoopParameters],
        shape: tuple[int, ...] | None = None,
    ) -> LoopBank:
        """The bank of ``joints`` (S,), each with its loop (one for all, or one per joint).

        Parameters
        ----------
        joints : sequence of JointLoop
        loops : LoopParameters or sequence of them, length S
        shape : tuple of int, optional
            Arrangement of the S loops (default ``(S,)``).
        """
        joints = list(joints)
        S = len(joints)
        if S == 0:
            raise ControllerError("a loop bank needs at least one joint loop")
        if isinstance(loops, LoopParameters):
            loops = [loops] * S
        loops = list(loops)
        if len(loops) != S:
            raise ControllerError(f"{S} joint loops but {len(loops)} loop parameters: give one or one each")
        shape = (S,) if shape is None else tuple(int(s) for s in shape)
        if math.prod(shape) != S:
            raise ControllerError(f"shape {shape} does not hold {S} loops")
        dt = np.array([lp.dt for lp in loops], dtype=float)
        m = np.array([j.inertia for j in joints], dtype=float)
        b = np.array([j.viscous for j in joints], dtype=float)
        aug = np.zeros((S, 3, 3))
        aug[:, 0, 1] = dt
        aug[:, 1, 1] = -b / m * dt
        aug[:, 1, 2] = dt / m
        zoh = scipy.linalg.expm(aug)
        lag = np.array([math.exp(-lp.dt / lp.actuator_tau) if lp.actuator_tau > 0 else 0.0 for lp in loops])
        fpole = np.array(
            [math.exp(-2.0 * math.pi * lp.velocity_cutoff * lp.dt) if lp.filtered else 0.0 for lp in loops]
        )
        bank = cls(
            shape=shape,
            dt=dt,
            pole=zoh[:, 1, 1].copy(),
            alpha=zoh[:, 0, 1].copy(),
            beta1=zoh[:, 0, 2].copy(),
            beta2=zoh[:, 1, 2].copy(),
            delay=np.array([lp.delay for lp in loops], dtype=np.int64),
            lag=lag,
            filter_pole=fpole,
            filter_order=np.array([lp.velocity_order for lp in loops], dtype=np.int64),
            difference=np.array([lp.velocity == "difference" for lp in loops], dtype=bool),
            scale=np.array([j.scale for j in joints], dtype=float),
            gq=np.empty((0, 0), complex),
            gv=np.empty((0, 0), complex),
        )
        gq, gv = bank.response(_THETA[None, :], np.arange(S)[:, None])
        object.__setattr__(bank, "gq", gq)
        object.__setattr__(bank, "gv", gv)
        return bank

    @classmethod
    def from_linearisation(cls, linearisation: Linearisation, loop: LoopParameters) -> LoopBank:
        """Every joint of ``linearisation`` at every inertia case: shape ``(n, 3)``."""
        lin = linearisation
        joints = [lin.joint(j, c) for j in range(lin.n) for c in range(len(CASES))]
        return cls.build(joints, loop, (lin.n, len(CASES)))

    def response(self, theta: Any, index: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """``G_q``, ``G_v`` at ``z = exp(j theta)`` of the loops ``index`` (broadcast together).

        Parameters
        ----------
        theta : array_like
            Normalised frequencies ``omega dt`` [rad].
        index : array_like of int, optional
            Flat loop indices (default: all, ``theta`` broadcast against shape (S,)).
        """
        theta = np.asarray(theta, dtype=float)
        idx = np.arange(self.size) if index is None else np.asarray(index)
        e, alpha, b1, b2 = self.pole[idx], self.alpha[idx], self.beta1[idx], self.beta2[idx]
        p, pf = self.lag[idx], self.filter_pole[idx]
        z = np.exp(1j * theta)
        zm1 = np.expm1(1j * theta)  # z - 1 without cancellation at low frequency
        z_e = zm1 + (1.0 - e)
        pq = (b1 * zm1 + (b1 * (1.0 - e) + alpha * b2)) / (zm1 * z_e)
        pv = b2 / z_e
        t = np.exp(-1j * self.delay[idx] * theta) * (1.0 - p) / (1.0 - p / z)
        lp = ((1.0 - pf) / (1.0 - pf / z)) ** self.filter_order[idx]
        vdiff = (zm1 / z) / self.dt[idx] * lp * pq
        return t * pq, t * np.where(self.difference[idx], vdiff, pv)

    def polynomials(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Open-loop denominator and the two numerators, coefficients in falling powers of ``z``.

        Returns
        -------
        den, num_q, num_v : ndarray, shape (S, deg + 1)
            ``G_q = num_q / den``, ``G_v = num_v / den``; ``den`` is monic, of the loop's state
            dimension times ``z`` to a power (roots at 0 added to share one degree).
        """
        rows = []
        for s in range(self.size):
            e, p, pf, k = self.pole[s], self.lag[s], self.filter_pole[s], int(self.filter_order[s])
            num_t = np.array([1.0 - p, 0.0])
            den_t = np.polymul([1.0, -p], np.r_[1.0, np.zeros(int(self.delay[s]))])
            den_p = np.polymul([1.0, -1.0], [1.0, -e])
            num_pq = np.array([self.beta1[s], self.alpha[s] * self.beta2[s] - e * self.beta1[s]])
            if self.difference[s]:
                lp_den = np.array([1.0])
                for _ in range(k):
                    lp_den = np.polymul(lp_den, [1.0, -pf])
                den = np.polymul(np.polymul(den_t, den_p), np.polymul([1.0, 0.0], lp_den))
                nq = np.polymul(np.polymul(num_t, num_pq), np.polymul([1.0, 0.0], lp_den))
                lp_num = (1.0 - pf) ** k * np.r_[1.0, np.zeros(k)]
                nv = np.polymul(np.polymul(num_t, num_pq), np.polymul([1.0, -1.0], lp_num)) / self.dt[s]
            else:
                den = np.polymul(den_t, den_p)
                nq = np.polymul(num_t, num_pq)
                nv = np.polymul(num_t, self.beta2[s] * np.array([1.0, -1.0]))
            rows.append((den, nq, nv))
        deg = max(len(r[0]) for r in rows) - 1
        out = np.zeros((3, self.size, deg + 1))
        for s, (den, nq, nv) in enumerate(rows):
            shift = deg - (len(den) - 1)  # times z**shift
            for i, poly in enumerate((den, nq, nv)):
                end = deg + 1 - shift
                out[i, s, end - len(poly) : end] = poly
        return out[0], out[1], out[2]


def loop_gains(kp: Any, kd: Any, scale: Any, law: str = "parallel") -> tuple[np.ndarray, np.ndarray]:
    """The loop's gains ``(a, c)`` on ``G_q`` and ``G_v`` of the PD law (broadcast together).

    Parallel: ``(s Kp, s Kd)``; cascade: ``(s Kd Kp, s Kd)``.
    """
    if law not in LAWS:
        raise ControllerError(f"law = {law!r}: use one of {', '.join(LAWS)}")
    kp, kd, scale = np.broadcast_arrays(
        np.asarray(kp, dtype=float), np.asarray(kd, dtype=float), np.asarray(scale, dtype=float)
    )
    if law == "cascade":
        return scale * kd * kp, scale * kd
    return scale * kp, scale * kd


@dataclass(frozen=True, eq=False)
class Margins:
    """Margins and closed-loop stability of a batch of loops, each field of the batch's shape.

    Attributes
    ----------
    phase_margin : ndarray
        [deg]; ``inf`` without a gain crossover.
    gain_margin : ndarray
        Ratio [-]; ``inf`` without a phase crossover.
    gain_crossover, phase_crossover : ndarray
        Frequencies of the crossovers that set them [rad/s]; nan where none.
    stable : ndarray of bool
        Every closed-loop pole inside ``|z| < 1 - STABILITY_TOL``.
    spectral_radius : ndarray or None
        Largest closed-loop pole modulus (with ``radius=True``).
    sensitivity_peak : ndarray or None
        ``Ms = max |S|`` (with ``sensitivity=True``).
    disk_margin : ndarray or None
        ``alpha`` of the balanced disk margin (with ``disk=True``).
    """

    phase_margin: np.ndarray
    gain_margin: np.ndarray
    gain_crossover: np.ndarray
    phase_crossover: np.ndarray
    stable: np.ndarray
    spectral_radius: np.ndarray | None = None
    sensitivity_peak: np.ndarray | None = None
    disk_margin: np.ndarray | None = None

    @property
    def gain_margin_db(self) -> np.ndarray:
        """Gain margin [dB] (negative for a gain-decrease margin)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.gain_margin)

    @property
    def disk_gain_margin(self) -> np.ndarray:
        """Disk-based gain margin [dB], ``control.disk_margins``'s DGM (skew 0)."""
        a = self._disk()
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(a < 2.0, 20.0 * np.log10((1.0 + a / 2.0) / (1.0 - a / 2.0)), np.inf)
        return g

    @property
    def disk_phase_margin(self) -> np.ndarray:
        """Disk-based phase margin [deg], ``control.disk_margins``'s DPM (skew 0)."""
        a = self._disk()
        with np.errstate(divide="ignore", invalid="ignore"):
            gmin, gmax = (1.0 - a / 2.0) / (1.0 + a / 2.0), (1.0 + a / 2.0) / (1.0 - a / 2.0)
            c = (1.0 + gmin * gmax) / (gmin + gmax)
            dpm = np.where(np.abs(c) >= 1.0, np.inf, np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
        return np.where(a == 2.0, 90.0, dpm)

    def _disk(self) -> np.ndarray:
        if self.disk_margin is None:
            raise ControllerError("disk margins were not computed: call margins(..., disk=True)")
        return self.disk_margin


def margins(
    bank: LoopBank,
    kp: Any,
    kd: Any,
    law: str = "parallel",
    *,
    sensitivity: bool = False,
    disk: bool = False,
    radius: bool = False,
    nyquist: bool = True,
) -> Margins:
    """Margins of the loops of ``bank`` closed by PD gains, for any batch of gains at once.

    Parameters
    ----------
    bank : LoopBank
        ``S`` loops of shape ``bank.shape``.
    kp, kd : array_like
        Gains in the law's units, broadcastable to ``batch + bank.shape`` (e.g. (B, n, 1) for
        per-joint gains of B candidates over the three inertia cases).
    law : {"parallel", "cascade"}
    sensitivity : bool
        Also the sensitivity peak ``Ms``.
    disk : bool
        Also the balanced disk margin.
    radius : bool
        Also the closed loop's spectral radius (eigenvalues; stability alone comes from the
        Schur-Cohn test of the characteristic polynomial, always).
    nyquist : bool
        Count the Nyquist frequency as a phase crossover where ``L(-1) < 0``.

    Returns
    -------
    Margins
        Every field of shape ``batch + bank.shape``.
    """
    kp, kd = np.broadcast_arrays(np.asarray(kp, dtype=float), np.asarray(kd, dtype=float))
    nd = len(bank.shape)
    try:
        full = np.broadcast_shapes(kp.shape, bank.shape)
    except ValueError:
        full = ()
    if full[len(full) - nd :] != bank.shape:
        raise ControllerError(f"gains of shape {kp.shape} do not broadcast to the loops' shape {bank.shape}")
    batch = full[: len(full) - nd]
    a, c = loop_gains(
        np.broadcast_to(kp, full).reshape(-1, bank.size),
        np.broadcast_to(kd, full).reshape(-1, bank.size),
        bank.scale,
        law,
    )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(c))):
        raise ControllerError("gains must be finite")
    N, S = a.shape
    sys = np.tile(np.arange(S), N)
    af, cf = a.ravel(), c.ravel()

    def loop_at(theta: np.ndarray, k: np.ndarray) -> np.ndarray:
        gq, gv = bank.response(theta, sys[k])
        return af[k] * gq + cf[k] * gv

    grid = _Grid(bank, a, c)
    pm, wgc = _phase_margins(grid, loop_at)
    gm, wpc = _gain_margins(grid, loop_at, nyquist)
    den, nq, nv = _polys(bank)
    char = den[None] + a[..., None] * nq[None] + c[..., None] * nv[None]
    dt = np.tile(bank.dt, N)
    out: dict[str, Any] = {
        "phase_margin": pm,
        "gain_margin": gm,
        "gain_crossover": wgc / dt,
        "phase_crossover": wpc / dt,
        "stable": schur_stable(char, 1.0 - STABILITY_TOL),
    }
    if radius:
        out["spectral_radius"] = spectral_radius(char)
    if sensitivity or disk:
        L = grid.complex()
        theta = bank.theta
        if sensitivity:
            out["sensitivity_peak"] = 1.0 / _minimum(
                np.abs(1.0 + L), theta, lambda t, k: np.abs(1.0 + loop_at(t, k))
            )
        if disk:

            def ratio(lk: np.ndarray) -> np.ndarray:
                with np.errstate(divide="ignore", invalid="ignore"):
                    return np.nan_to_num(np.abs(1.0 + lk) / np.abs(1.0 - lk), nan=np.inf)

            out["disk_margin"] = 2.0 * _minimum(ratio(L), theta, lambda t, k: ratio(loop_at(t, k)))
    shape = batch + bank.shape
    return Margins(**{k: np.asarray(v).reshape(shape) for k, v in out.items()})


def margins_of(
    linearisation: Linearisation,
    loop: LoopParameters,
    kp: Any = None,
    kd: Any = None,
    **kwargs: Any,
) -> Margins:
    """Margins of every joint and inertia case of ``linearisation``, fields of shape (n, 3).

    ``kp``, ``kd`` (default: the linearisation's gains) are per joint, shape (n,) or ``batch + (n,)``
    (fields then ``batch + (n, 3)``); ``kwargs`` go to :func:`margins`.
    """
    kp = linearisation.kp if kp is None else np.asarray(kp, dtype=float)
    kd = linearisation.kd if kd is None else np.asarray(kd, dtype=float)
    bank = LoopBank.from_linearisation(linearisation, loop)
    return margins(bank, np.asarray(kp)[..., None], np.asarray(kd)[..., None], linearisation.law, **kwargs)


# -- closed-loop stability -------------------------------------------------------------------
def schur_stable(poly: np.ndarray, r: float = 1.0) -> np.ndarray:
    """Whether every root of each polynomial lies inside the circle ``|z| < r`` (Schur-Cohn test).

    Parameters
    ----------
    poly : ndarray, shape (..., n + 1)
        Real coefficients in falling powers, the leading one nonzero.
    r : float
        Radius of the circle.

    Notes
    -----
    The step-down recursion: with ``k = a_n / a_0`` the polynomial is Schur stable iff ``|k| < 1`` and
    the degree-``n - 1`` polynomial ``(a_i - k a_(n-i)) / (1 - k^2)`` is; the roots of ``p(r z)`` are
    those of ``p`` over ``r``.
    """
    p = np.asarray(poly, dtype=float)
    n = p.shape[-1] - 1
    p = p / p[..., :1] * r ** -np.arange(n + 1)
    ok = np.ones(p.shape[:-1], dtype=bool)
    for m in range(n, 0, -1):
        k = p[..., m] / p[..., 0]
        ok &= np.abs(k) < 1.0
        k = np.where(ok, k, 0.0)
        p = (p[..., :m] - k[..., None] * p[..., m:0:-1]) / (1.0 - k * k)[..., None]
    return ok


def spectral_radius(poly: np.ndarray) -> np.ndarray:
    """Largest root modulus of each polynomial, shape ``poly.shape[:-1]`` (companion eigenvalues)."""
    p = np.asarray(poly, dtype=float)
    deg = p.shape[-1] - 1
    comp = np.zeros(p.shape[:-1] + (deg, deg))
    comp[..., 0, :] = -p[..., 1:] / p[..., :1]
    comp[..., np.arange(1, deg), np.arange(deg - 1)] = 1.0
    return np.abs(np.linalg.eigvals(comp)).max(axis=-1)


def _polys(bank: LoopBank) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cached = bank.__dict__.get("_polys")
    if cached is None:
        cached = bank.polynomials()
        object.__setattr__(bank, "_polys", cached)
    return cached


# -- crossings -------------------------------------------------------------------------------
class _Grid:
    """``L`` of M = N x S loops on the search grid, as real and imaginary parts, shape (M, W)."""

    def __init__(self, bank: LoopBank, a: np.ndarray, c: np.ndarray) -> None:
        N, S = a.shape
        parts = bank.__dict__.get("_parts")
        if parts is None:
            parts = tuple(
                np.ascontiguousarray(x) for x in (bank.gq.real, bank.gv.real, bank.gq.imag, bank.gv.imag)
            )
            object.__setattr__(bank, "_parts", parts)
        a3, c3 = a[..., None], c[..., None]
        re = a3 * parts[0]
        re += c3 * parts[1]
        im = a3 * parts[2]
        im += c3 * parts[3]
        self.re = re.reshape(N * S, -1)
        self.im = im.reshape(N * S, -1)
        self.theta = bank.theta

    def complex(self) -> np.ndarray:
        return self.re + 1j * self.im


def _sign_changes(positive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Loop and grid index ``(k, i)`` of each change of ``positive`` between ``i`` and ``i + 1``."""
    return np.nonzero(positive[:, :-1] != positive[:, 1:])


def _illinois(
    fun: Callable[[np.ndarray, np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    flo: np.ndarray,
    fhi: np.ndarray,
) -> np.ndarray:
    """Roots of ``fun(x, j)`` bracketed by ``[lo_j, hi_j]`` (vectorised Illinois false position)."""
    a, b, fa, fb = lo.copy(), hi.copy(), flo.copy(), fhi.copy()
    idx = np.arange(a.size)
    for _ in range(_MAX_ITER):
        if idx.size == 0:
            break
        ai, bi, fai, fbi = a[idx], b[idx], fa[idx], fb[idx]
        x = bi - fbi * (bi - ai) / (fbi - fai)
        inside = np.isfinite(x) & (x > np.minimum(ai, bi)) & (x < np.maximum(ai, bi))
        x = np.where(inside, x, 0.5 * (ai + bi))
        fx = fun(x, idx)
        flip = np.signbit(fx) != np.signbit(fbi)
        a[idx] = np.where(flip, bi, ai)
        fa[idx] = np.where(flip, fbi, 0.5 * fai)
        b[idx], fb[idx] = x, fx
        done = (np.abs(fx) <= _F_TOL) | (np.abs(x - a[idx]) <= CROSSING_TOL * x)
        idx = idx[~done]
    return b


def _phase_margins(
    grid: _Grid, loop_at: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    M = grid.re.shape[0]
    mag2 = grid.re * grid.re + grid.im * grid.im
    k, i = _sign_changes(mag2 > 1.0)
    pm = np.full(M, np.inf)
    w = np.full(M, np.nan)
    if k.size:
        with np.errstate(divide="ignore"):
            f0, f1 = 0.5 * np.log(mag2[k, i]), 0.5 * np.log(mag2[k, i + 1])
        t = _illinois(lambda x, j: np.log(np.abs(loop_at(x, k[j]))), grid.theta[i], grid.theta[i + 1], f0, f1)
        value = np.remainder(np.angle(loop_at(t, k), deg=True), 360.0) - 180.0
        _pick(k, np.abs(value), value, t, pm, w)
    return pm, w


def _gain_margins(
    grid: _Grid,
    loop_at: Callable[[np.ndarray, np.ndarray], np.ndarray],
    nyquist: bool,
) -> tuple[np.ndarray, np.ndarray]:
    M = grid.re.shape[0]
    k, i = _sign_changes(grid.im[:, :-1] > 0.0)  # L(-1) is real: the last point is no sign
    t = np.empty(0)
    resp = np.empty(0, complex)
    if k.size:
        mag = np.hypot(grid.re[k, i], grid.im[k, i]), np.hypot(grid.re[k, i + 1], grid.im[k, i + 1])
        t = _illinois(
            lambda x, j: _sin_phase(loop_at(x, k[j])),
            grid.theta[i],
            grid.theta[i + 1],
            grid.im[k, i] / mag[0],
            grid.im[k, i + 1] / mag[1],
        )
        resp = loop_at(t, k)
        keep = resp.real < 0
        k, t, resp = k[keep], t[keep], resp[keep]
    if nyquist:
        end = grid.re[:, -1]
        ny = np.nonzero(end < 0)[0]
        k = np.r_[k, ny]
        t = np.r_[t, np.full(ny.size, grid.theta[-1])]
        resp = np.r_[resp, end[ny]]
    gm = np.full(M, np.inf)
    w = np.full(M, np.nan)
    if k.size:
        with np.errstate(divide="ignore"):
            value = 1.0 / np.abs(resp)
            key = np.abs(np.log(value))
        _pick(k, key, value, t, gm, w)
    return gm, w


def _sin_phase(L: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.nan_to_num(L.imag / np.abs(L))


def _pick(
    k: np.ndarray, key: np.ndarray, value: np.ndarray, t: np.ndarray, out: np.ndarray, w: np.ndarray
) -> None:
    """Per loop ``k``, the ``value`` (and frequency) of the smallest ``key``."""
    order = np.lexsort((key, k))
    ks, first = np.unique(k[order], return_index=True)
    sel = order[first]
    out[ks] = value[sel]
    w[ks] = t[sel]


def _minimum(
    grid: np.ndarray, theta: np.ndarray, fun: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> np.ndarray:
    """Per loop, the minimum over frequency of ``fun``, refined by golden section about the grid's."""
    M, W = grid.shape
    i = np.argmin(grid, axis=1)
    k = np.arange(M)
    a = theta[np.maximum(i - 1, 0)]
    b = theta[np.minimum(i + 1, W - 1)]
    best = grid[k, i]
    x1, x2 = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    f1, f2 = fun(x1, k), fun(x2, k)
    for _ in range(_GOLDEN_ITER):
        left = f1 < f2
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        x1, x2 = np.where(left, b - _GOLDEN * (b - a), x2), np.where(left, x1, a + _GOLDEN * (b - a))
        fnew = fun(np.where(left, x1, x2), k)
        f1, f2 = np.where(left, fnew, f2), np.where(left, f1, fnew)
    return np.minimum(best, np.minimum(f1, f2))
