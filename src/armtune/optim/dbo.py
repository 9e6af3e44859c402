"""Dung beetle optimizer (DBO, Xue & Shen 2023) and the improved DBO of the paper (I-DBO).

The update rules are pure functions of arrays and the random draws (tested with injected draws); the
:class:`DBO` class orchestrates them: role split, draws, clipping, greedy selection.

State per beetle ``i`` (as in the reference ``DBO.m``): the trial position ``x_i`` with its key, the
personal best ``p_i`` and the previous personal best ``q_i``. In every rule, ``x_i(t)`` is ``p_i`` and
``x_i(t-1)`` is ``q_i``; the worst position ``X^w`` and the local best ``X*`` are taken over the trial
array. Greedy selection keeps ``p_i`` unless the trial is better (the paper's "if the newly generated
position is better than before, update it").

Paper vs reference code, exposed as named options (defaults follow the paper):

======================  ===============================  ==========================================
option                  paper (default)                  reference code
======================  ===============================  ==========================================
``obstacle_draw``       ``"per-beetle"``: delta per       ``"shared"``: one r2 for all ball-rollers
                        ball-roller                      in an iteration
``angle``               ``"continuous"``: theta in        ``"integer-degree"``: theta in 1..180
                        [0, pi], no move at 0, pi/2, pi   degrees, the no-move rule is dead code
                                                         (theta = 90 deg throws the beetle to a bound)
``memory``              ``"personal-best"``: greedy       same; ``"current"`` is the literal reading
                        selection, rules read p and q     with no selection (x always replaced,
                                                         x(t-1) the previous trial)
======================  ===============================  ==========================================

Beyond both readings, for tuning (``regions`` and the good point set's ``gps_shift``): the spawning
and foraging areas ``[c (1 - R), c (1 + R)]`` are multiplicative about the origin, so a coordinate at
0 in ``X*`` and ``X^b`` has an area of width 0 there and brood balls and small beetles cannot leave it
(with the paper's good point set, coordinate 7 starts at ``lb`` for every beetle, and on a box with
``lb = 0`` it stays there). ``regions="box"`` takes the translation-invariant areas
``[c - R (ub - lb) / 2, c + R (ub - lb) / 2]`` instead (the same width as the paper's for a centre in
the middle of a box ``[0, ub]``), not clipped to the box: an area clipped at a bound is one-sided
(``p - Lb* = 0`` for a beetle on it), so eq. 4 and 6 would only push a coordinate on a bound into it
and the clipping would put it back; unclipped, they move it both ways, and the results are clipped to
the box as always. ``regions="multiplicative"`` (default) is
the paper's reading. The registered ``"idbo-tuning"`` combines ``regions="box"``, the classical prime
and a shifted good point set: no coordinate starts pinned or tied, and none can be held at a bound by
the areas.

``variant="reference"`` (or :meth:`DBO.reference_code`) selects the reference code's choices at once.
The role split is proportional to the population, 20 % : 20 % : 23.3 % : 36.7 % (6:6:7:11 at
``N = 30``, the reference code's hard-coded split), by largest remainders.

I-DBO (:class:`IDBO`) is DBO with the good-point-set initialisation (eq. 12-13) and the sine
convergence factor ``R = (1 + cos(pi (t/T)^k)) / 2`` with ``k = 1.2`` (eq. 15), each switchable.

Implementation. The arithmetic of every rule is compiled with Numba (:mod:`armtune.optim._kernels`): the
public rules below wrap it, and the class runs one fused kernel per batch (worst / local best, the rule of
each role, clipping) and one for storing a batch with the greedy selection. With a population of 30 the
NumPy formulation was bound by per-call overhead (about 70 NumPy calls per iteration;
``benchmarks/bench_optim.py`` measures the cost per evaluation against niapy's), most of what remains being
the evaluator, the two evaluation batches per iteration and the random draws. The draws are unchanged NumPy
``Generator`` calls in the order documented in :class:`DBO`, and the kernels repeat the NumPy operations in
order, so seeded results are bit-identical to the NumPy formulation of the rules
(``tests/optim/test_kernels.py``). The first use in a process loads the kernels from Numba's cache (they are
compiled once after a change).

References
----------
J. Xue and B. Shen, "Dung beetle optimizer: a new meta-heuristic algorithm for global optimization",
J. Supercomputing 79 (2023) 7305-7336 (eq. 1-7 below are theirs).
"Improved DBO algorithm tunes fuzzy-PD controller for robot manipulator trajectory tracking",
doi:10.1177/17483026251331506 (eq. 12, 13, 15).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armtune.errors import OptimizationError, PopulationSizeError
from armtune.optim import _kernels as K
from armtune.optim.base import Algorithm, check_choices, check_positive, check_unit_interval
from armtune.optim.init import gps_prime as _gps_prime
from armtune.optim.init import initial_population
from armtune.optim.problem import Problem, argbest
from armtune.optim.termination import Horizon

FloatArray = NDArray[np.float64]

#: Fractions of ball-rolling, brood, small and thief beetles (6:6:7:11 of 30).
DBO_ROLE_FRACTIONS = (6 / 30, 6 / 30, 7 / 30, 11 / 30)
#: Spawning and foraging areas: the paper's multiplicative ones, or translation-invariant ones.
REGIONS = ("multiplicative", "box")


# --- schedules ------------------------------------------------------------------------------
def linear_factor(frac: float | FloatArray) -> float | FloatArray:
    """DBO's convergence factor ``R = 1 - t/T`` for ``frac = t/T`` (Xue & Shen, eq. 3)."""
    if np.ndim(frac):
        return 1.0 - np.asarray(frac, dtype=float)
    return 1.0 - float(frac)


def sine_factor(frac: float | FloatArray, k: float = 1.2) -> float | FloatArray:
    """I-DBO's convergence factor ``R = (1 + sin(pi/2 + pi (t/T)^k)) / 2`` (paper eq. 15).

    Equal to ``(1 + cos(pi (t/T)^k)) / 2``: 1 at ``t = 0``, 0 at ``t = T``, above the linear factor
    early on for ``k >= 1``.
    """
    if isinstance(frac, float) or np.ndim(frac) == 0:
        return 0.5 * (1.0 + math.sin(0.5 * math.pi + math.pi * float(frac) ** k))
    return 0.5 * (1.0 + np.sin(0.5 * np.pi + np.pi * np.asarray(frac, dtype=float) ** k))


# --- role split -----------------------------------------------------------------------------
def role_counts(n: int, fractions: ArrayLike = DBO_ROLE_FRACTIONS) -> tuple[int, int, int, int]:
    """Numbers of ball-rolling, brood, small and thief beetles for a population of ``n``.

    Largest-remainder apportionment of ``n * fractions``; ``(6, 6, 7, 11)`` for ``n = 30``.

    Raises
    ------
    PopulationSizeError
        If a role would get no beetle; the message gives the smallest population that works.
    """
    fr = np.asarray(fractions, dtype=float)
    if fr.shape != (4,) or np.any(fr <= 0) or not np.isfinite(fr).all():
        raise OptimizationError(f"role fractions must be four positive numbers, got {fractions!r}")
    fr = fr / fr.sum()

    def split(m: int) -> NDArray[np.int64]:
        raw = m * fr
        c = np.floor(raw).astype(np.int64)
        rest = m - int(c.sum())
        if rest:
            c[np.argsort(-(raw - c), kind="stable")[:rest]] += 1
        return c

    counts = split(int(n))
    if np.any(counts == 0):
        m = int(n) + 1
        while np.any(split(m) == 0):
            m += 1
        raise PopulationSizeError(
            f"population of {n} is too small for the DBO role split (ball-rolling : brood : small : thief "
            f"= {fr[0]:.3f} : {fr[1]:.3f} : {fr[2]:.3f} : {fr[3]:.3f}): every role needs at least one "
            f"beetle; use pop_size >= {m}"
        )
    return int(counts[0]), int(counts[1]), int(counts[2]), int(counts[3])


# --- update rules (pure; the arithmetic is compiled, see armtune.optim._kernels) ---------------
def _f64(a: ArrayLike, shape: tuple[int, ...] | None = None) -> FloatArray:
    """``a`` as a C-contiguous float64 array (broadcast to ``shape`` when given), the kernels' input type."""
    a = np.asarray(a, dtype=np.float64)
    if shape is not None and a.shape != shape:
        a = np.broadcast_to(a, shape)
    return np.ascontiguousarray(a)


def _rows(p: ArrayLike) -> FloatArray:
    p = _f64(p)
    if p.ndim != 2:
        raise OptimizationError(f"positions must have shape (n, d), got {p.shape}")
    return p


def natural_coefficient(eta: ArrayLike, lam: float = 0.1) -> FloatArray:
    """The natural coefficient ``alpha = 1`` if ``eta > lambda`` else ``-1`` (Xue & Shen, Algorithm 2)."""
    return np.where(eta > lam, 1.0, -1.0)


def ball_rolling(
    p: FloatArray, q: FloatArray, worst: FloatArray, alpha: FloatArray, k: float, b: float
) -> FloatArray:
    """Ball rolling without obstacle: ``x = p + b |p - X^w| + alpha k q`` (Xue & Shen, eq. 1).

    Parameters
    ----------
    p, q : ndarray, shape (n, d)
        Current (personal best) and previous positions ``x_i(t)``, ``x_i(t-1)``.
    worst : ndarray, shape (d,)
        Worst position ``X^w``.
    alpha : ndarray, shape (n,)
        Natural coefficients, +1 or -1.
    k, b : float
        Deflection coefficient (0.1) and constant (0.3).
    """
    p = _rows(p)
    n, d = p.shape
    out = np.empty((n, d))
    K.ball_rolling(p, _f64(q, (n, d)), _f64(worst, (d,)), _f64(alpha, (n,)), float(k), float(b), out)
    return out


def dance(p: FloatArray, q: FloatArray, theta: FloatArray, skip_degenerate: bool = True) -> FloatArray:
    """Dancing (obstacle): ``x = p + tan(theta) |p - q|`` (Xue & Shen, eq. 2).

    With ``skip_degenerate`` the paper's rule applies: no move when ``theta`` is 0, pi/2 or pi. Without
    it (the reference code, whose rule is dead code) ``tan`` is applied to every angle.

    Parameters
    ----------
    p, q : ndarray, shape (n, d)
        Current and previous positions of the dancing beetles.
    theta : ndarray, shape (n,)
        Angles [rad].
    """
    p = _rows(p)
    n, d = p.shape
    theta = _f64(theta, (n,))
    out = np.empty((n, d))
    K.dance(p, _f64(q, (n, d)), theta, np.tan(theta), bool(skip_degenerate), out)
    return out


def area(
    center: FloatArray, R: float, lower: FloatArray, upper: FloatArray, regions: str = "multiplicative"
) -> tuple[FloatArray, FloatArray]:
    """Spawning / foraging area ``[c (1 - R), c (1 + R)]`` clipped to the box (Xue & Shen, eq. 3 and 5).

    Multiplicative about the origin, so not translation-invariant; for a negative component the lower
    end exceeds the upper one and clipping to the area then returns the upper end. With
    ``regions="box"``: ``[c - R (ub - lb) / 2, c + R (ub - lb) / 2]``, not clipped to the box.

    Parameters
    ----------
    center : ndarray, shape (d,) or (k, d)
        ``X*`` (spawning area) or ``X^b`` (foraging area); several centres at once along axis 0.
    R : float
        Convergence factor.
    lower, upper : ndarray, shape (d,)
        The box.
    regions : {"multiplicative", "box"}
        The paper's areas or the translation-invariant ones.

    Returns
    -------
    lo, hi : ndarray, shape of ``center``
        Lower and upper ends of each area.
    """
    if regions not in REGIONS:
        raise OptimizationError(f"DBO regions must be one of {REGIONS}, got {regions!r}")
    c = np.asarray(center, dtype=np.float64)
    c2 = _f64(c.reshape(-1, c.shape[-1]) if c.ndim else c.reshape(1, 1))
    lo, hi = np.empty(c2.shape), np.empty(c2.shape)
    K.area(c2, float(R), _f64(lower, c2.shape), _f64(upper, c2.shape), lo, hi, regions == "box")
    return lo.reshape(c.shape), hi.reshape(c.shape)


def breeding(
    x_star: FloatArray,
    p: FloatArray,
    lb_star: FloatArray,
    ub_star: FloatArray,
    b1: FloatArray,
    b2: FloatArray,
) -> FloatArray:
    """Brood balls: ``x = X* + b1 (p - Lb*) + b2 (p - Ub*)``, clipped to ``[Lb*, Ub*]`` (eq. 4).

    Parameters
    ----------
    x_star : ndarray, shape (d,)
        Local best ``X*``.
    p : ndarray, shape (n, d)
        Current positions of the brood balls.
    lb_star, ub_star : ndarray, shape (d,)
        Spawning area.
    b1, b2 : ndarray, shape (n, d)
        Independent U(0,1) draws.
    """
    p = _rows(p)
    n, d = p.shape
    out = np.empty((n, d))
    K.breeding(
        _f64(x_star, (d,)),
        p,
        _f64(lb_star, (d,)),
        _f64(ub_star, (d,)),
        _f64(b1, (n, d)),
        _f64(b2, (n, d)),
        out,
    )
    return out


def foraging(p: FloatArray, lb_b: FloatArray, ub_b: FloatArray, c1: FloatArray, c2: FloatArray) -> FloatArray:
    """Small beetles: ``x = p + C1 (p - Lb^b) + C2 (p - Ub^b)`` (eq. 6; clip to the box afterwards).

    Parameters
    ----------
    p : ndarray, shape (n, d)
        Current positions of the small beetles.
    lb_b, ub_b : ndarray, shape (d,)
        Optimal foraging area.
    c1 : ndarray, shape (n,)
        One N(0,1) draw per beetle (a scalar for all dimensions).
    c2 : ndarray, shape (n, d)
        U(0,1) draws.
    """
    p = _rows(p)
    n, d = p.shape
    out = np.empty((n, d))
    K.foraging(p, _f64(lb_b, (d,)), _f64(ub_b, (d,)), _f64(c1, (n,)), _f64(c2, (n, d)), out)
    return out


def stealing(
    p: FloatArray, x_star: FloatArray, x_best: FloatArray, g: FloatArray, S: float = 0.5
) -> FloatArray:
    """Thieves: ``x = X^b + S g (|p - X*| + |p - X^b|)`` (eq. 7; clip to the box afterwards).

    Parameters
    ----------
    p : ndarray, shape (n, d)
        Current positions of the thieves.
    x_star, x_best : ndarray, shape (d,)
        Local best ``X*`` and global best ``X^b``.
    g : ndarray, shape (n, d)
        N(0,1) draws.
    S : float
        Constant, 0.5.
    """
    p = _rows(p)
    n, d = p.shape
    out = np.empty((n, d))
    K.stealing(p, _f64(x_star, (d,)), _f64(x_best, (d,)), _f64(g, (n, d)), float(S), out)
    return out


# --- the algorithm --------------------------------------------------------------------------
class DBO(Algorithm):
    """Dung beetle optimizer.

    Parameters
    ----------
    pop_size : int
        Population ``N`` (at least 4 with the default split).
    k : float
        Deflection coefficient, 0.1.
    b : float
        Ball-rolling constant, 0.3.
    S : float
        Stealing constant, 0.5.
    lam : float
        Natural-coefficient threshold: ``alpha = -1`` with probability ``lam``.
    roll_prob : float
        Probability of rolling without obstacle (0.9); the dance happens otherwise.
    role_fractions : tuple of 4 floats
        Ball-rolling, brood, small and thief shares.
    obstacle_draw : {"per-beetle", "shared"}
        Paper: a draw per ball-roller; reference code: one draw per iteration for all.
    angle : {"continuous", "integer-degree"}
        Paper: theta ~ U[0, pi] with no move at 0, pi/2, pi; reference code: 1..180 degrees, always moved.
    memory : {"personal-best", "current"}
        Greedy personal best (rules read ``p``, ``q``) or the literal no-selection reading.
    init : {"random", "good-point-set"}
        Initial population.
    gps_prime : {"paper", "classical"} or int
        ``p`` of the good point set (7, or the smallest prime >= 2D+3).
    gps_shift : bool
        Shift the good point set by ``u ~ U(0, 1)^D`` (one ``rng.random(d)`` draw at initialisation).
    regions : {"multiplicative", "box"}
        Spawning and foraging areas: the paper's ``[c (1 - R), c (1 + R)]`` or the translation-invariant
        ``[c - R (ub - lb) / 2, c + R (ub - lb) / 2]``.
    convergence : {"linear", "sine"}
        ``R = 1 - t/T`` or the I-DBO sine factor.
    k_sine : float
        Exponent ``k`` of the sine factor (1.2).
    variant : {"paper", "reference"}, optional
        ``"reference"`` sets ``obstacle_draw="shared"``, ``angle="integer-degree"``,
        ``memory="personal-best"`` unless given explicitly.

    Notes
    -----
    Evaluations: ``N`` at initialisation, ``N`` per iteration (two batches: ball-rollers, then the rest,
    because the local best ``X*`` is taken after the ball-rollers move).

    Draw order per iteration (documented so tests can replay it). Ball-rollers: ``u = random((3, n_roll))``
    gives the obstacle draws ``u[0]`` (with a shared draw every beetle uses ``u[0, 0]``), ``eta = u[1]``
    and ``theta = pi u[2]``; with integer degrees ``u = random((2, n_roll))`` and then
    ``theta = integers(1, 181, n_roll)`` degrees. The rest: ``u = random((2 n_brood + n_small, d))``
    split into ``b1, b2, C2``, then ``z = standard_normal(n_small + n_thief d)`` split into ``C1`` and
    ``g``.

    A good-point-set start with constant or equal columns (the paper's ``p = 7`` from ``D = 4`` on)
    warns with :class:`~armtune.optim.init.GoodPointSetWarning`, naming the coordinates.
    """

    name: ClassVar[str] = "dbo"
    min_pop_size: ClassVar[int] = 1
    _param_names: ClassVar[tuple[str, ...]] = (
        "pop_size",
        "k",
        "b",
        "S",
        "lam",
        "roll_prob",
        "role_fractions",
        "obstacle_draw",
        "angle",
        "memory",
        "init",
        "gps_prime",
        "gps_shift",
        "regions",
        "convergence",
        "k_sine",
        "roles",
    )

    def __init__(
        self,
        pop_size: int = 30,
        *,
        k: float = 0.1,
        b: float = 0.3,
        S: float = 0.5,
        lam: float = 0.1,
        roll_prob: float = 0.9,
        role_fractions: tuple[float, float, float, float] = DBO_ROLE_FRACTIONS,
        obstacle_draw: str | None = None,
        angle: str | None = None,
        memory: str | None = None,
        init: str = "random",
        gps_prime: str | int = "paper",
        gps_shift: bool = False,
        regions: str = "multiplicative",
        convergence: str = "linear",
        k_sine: float = 1.2,
        variant: str = "paper",
    ) -> None:
        super().__init__(pop_size)
        if variant not in ("paper", "reference"):
            raise OptimizationError(f"DBO variant must be 'paper' or 'reference', got {variant!r}")
        ref = variant == "reference"
        obstacle_draw = obstacle_draw or ("shared" if ref else "per-beetle")
        angle = angle or ("integer-degree" if ref else "continuous")
        memory = memory or "personal-best"
        check_choices(
            "DBO",
            (
                ("obstacle_draw", obstacle_draw, ("per-beetle", "shared")),
                ("angle", angle, ("continuous", "integer-degree")),
                ("memory", memory, ("personal-best", "current")),
                ("init", init, ("random", "good-point-set")),
                ("convergence", convergence, ("linear", "sine")),
                ("regions", regions, REGIONS),
            ),
        )
        check_positive("DBO", (("k", k), ("b", b), ("S", S), ("k_sine", k_sine)))
        check_unit_interval("DBO", (("lam", lam), ("roll_prob", roll_prob)))
        gps_prime_checked = gps_prime if gps_prime in ("paper", "classical") else _gps_prime(1, gps_prime)
        self.k, self.b, self.S, self.lam, self.roll_prob = (
            float(k),
            float(b),
            float(S),
            float(lam),
            float(roll_prob),
        )
        self.role_fractions = tuple(float(v) for v in role_fractions)
        self.roles = role_counts(self.pop_size, self.role_fractions)
        self.obstacle_draw, self.angle, self.memory = obstacle_draw, angle, memory
        self.gps_shift, self.regions = bool(gps_shift), regions
        self.init, self.gps_prime, self.convergence, self.k_sine = (
            init,
            gps_prime_checked,
            convergence,
            float(k_sine),
        )

    @classmethod
    def reference_code(cls, pop_size: int = 30, **kwargs: Any) -> DBO:
        """DBO with the reference ``DBO.m`` choices (shared obstacle draw, integer-degree angle)."""
        return cls(pop_size, variant="reference", **kwargs)

    # --- schedule ---
    def factor(self, t: int) -> float:
        """Convergence factor ``R`` at iteration ``t`` (1-based)."""
        T = self._horizon.iterations
        frac = min(t / T, 1.0) if T is not None else self._horizon.fraction(t)
        if self.convergence == "linear":
            return 1.0 - frac
        return sine_factor(frac, self.k_sine)

    # --- ask/tell ---
    # Hot path: one fused compiled kernel per batch (armtune.optim._kernels), with few array arguments
    # (each costs ~0.2 us to unbox): the keys (cv, fk) of trials and personal bests live in (2, N) arrays
    # whose rows are ``cv_x, f_x`` and ``cv_p, f_p``, the box in a (2, d) array.
    def setup(self, problem: Problem, rng: np.random.Generator, horizon: Horizon) -> None:
        self._problem = problem
        self._rng = rng
        self._horizon = horizon
        self._lo, self._hi = problem.lower, problem.upper
        self._box = np.stack((problem.lower, problem.upper))
        n_roll = self.roles[0]
        self._n_rest = self.pop_size - n_roll
        self._no_angles = np.zeros((2, n_roll))
        self._areas = np.empty((4, problem.dim))
        self._continuous = self.angle == "continuous"
        self._box_regions = self.regions == "box"
        self._shared = self.obstacle_draw == "shared"
        self._greedy = self.memory == "personal-best"
        self._t = 0
        self._phase = "init"
        self._pending: FloatArray | None = None

    def ask(self) -> FloatArray:
        if self._phase == "init":
            self._pending = initial_population(
                self.init, self.pop_size, self._lo, self._hi, self._rng, self.gps_prime, self.gps_shift, True
            )
        elif self._phase == "roll":
            self._pending = self._ask_roll()
        else:
            self._pending = self._ask_rest()
        return self._pending

    def _ask_roll(self) -> FloatArray:
        rng = self._rng
        n_roll = self.roles[0]
        continuous, shared = self._continuous, self._shared
        u = rng.random((3 if continuous else 2, n_roll))
        rp = self.roll_prob
        # does any ball-roller dance? (uniform draws are never NaN, so "not max < rp" is "any not r < rp")
        if not (u[0, 0] if shared else max(u[0].tolist())) < rp:
            angles = np.empty((2, n_roll))  # theta and tan(theta); tan stays NumPy's (see _kernels)
            if continuous:
                np.multiply(np.pi, u[2], out=angles[0])
            else:
                np.multiply(rng.integers(1, 181, n_roll), np.pi / 180.0, out=angles[0])
            np.tan(angles[0], out=angles[1])
        else:
            angles = self._no_angles
        out = np.empty((n_roll, self._problem.dim))
        K.roll_batch(
            self.x,
            self._kx,
            self.p,
            self.q,
            u,
            shared,
            rp,
            angles,
            continuous,
            self.k,
            self.b,
            self.lam,
            self._box,
            out,
        )
        return out

    def _ask_rest(self) -> FloatArray:
        rng = self._rng
        n_roll, n_brood, n_small, n_thief = self.roles
        d = self._problem.dim
        R = self.factor(self._t + 1)
        u = rng.random((2 * n_brood + n_small, d))
        z = rng.standard_normal(n_small + n_thief * d)
        out = np.empty((self._n_rest, d))
        K.rest_batch(
            self.x,
            self._kx,
            self.p,
            self.xb,
            R,
            self._box,
            u,
            z,
            n_roll,
            n_brood,
            self.S,
            self._areas,
            out,
            self._box_regions,
        )
        return out

    def tell(self, cv: FloatArray, fk: FloatArray) -> bool:
        X = self._pending
        assert X is not None
        cv, fk = _f64(cv), _f64(fk)
        if self._phase == "init":
            self.x = _f64(X).copy()
            self._kx = np.stack((cv, fk))
            self.cv_x, self.f_x = self._kx[0], self._kx[1]
            self.p = self.x.copy()
            self._kp = self._kx.copy()
            self.cv_p, self.f_p = self._kp[0], self._kp[1]
            self.q = self.p
            i = argbest(cv, fk)
            self.xb, self.cv_b, self.f_b = self.x[i].copy(), float(cv[i]), float(fk[i])
            self._phase = "roll"
            return True
        if self._phase == "roll":
            K.store(self.x, self._kx, 0, X, cv, fk)
            self._phase = "rest"
            return False
        # step 7, greedy selection and memory: q <- p, then p_i <- x_i where the trial is better. The global
        # best can only move to a trial (every old p_i is no better than X^b), so it is taken over the
        # trials: the same beetle the reference loop over p finds.
        p_new = np.empty_like(self.p)
        i = K.store_select(
            self.x,
            self._kx,
            self.roles[0],
            X,
            cv,
            fk,
            self.p,
            self._kp,
            self._greedy,
            self.cv_b,
            self.f_b,
            p_new,
        )
        self.q, self.p = self.p, p_new
        if i >= 0:
            self.xb, self.cv_b, self.f_b = self.x[i].copy(), float(self.cv_x[i]), float(self.f_x[i])
        self._t += 1
        self._phase = "roll"
        return True


class IDBO(DBO):
    """Improved DBO: good-point-set initialisation and sine convergence factor, each switchable.

    Parameters
    ----------
    pop_size : int
        Population ``N``.
    good_point_set : bool
        Good-point-set initialisation (eq. 12-13); False gives uniform random initialisation.
    sine_factor : bool
        Sine convergence factor (eq. 15) in the brood and foraging areas; False gives ``1 - t/T``.
    **kwargs
        Any :class:`DBO` parameter (``k_sine``, ``gps_prime``, ``variant``, ...).

    Notes
    -----
    The ablation is one flag: ``IDBO(sine_factor=False)`` (GPS only), ``IDBO(good_point_set=False)``
    (sine only), ``IDBO(good_point_set=False, sine_factor=False)`` is DBO.
    """

    name: ClassVar[str] = "idbo"
    _param_names: ClassVar[tuple[str, ...]] = (*DBO._param_names, "good_point_set", "sine_factor")

    def __init__(
        self, pop_size: int = 30, *, good_point_set: bool = True, sine_factor: bool = True, **kwargs: Any
    ):
        for key in ("init", "convergence"):
            if key in kwargs:
                raise OptimizationError(
                    f"IDBO sets {key} through good_point_set / sine_factor; do not pass it"
                )
        self.good_point_set = bool(good_point_set)
        self.sine_factor = bool(sine_factor)
        super().__init__(
            pop_size,
            init="good-point-set" if self.good_point_set else "random",
            convergence="sine" if self.sine_factor else "linear",
            **kwargs,
        )


__all__ = [
    "DBO",
    "DBO_ROLE_FRACTIONS",
    "IDBO",
    "REGIONS",
    "area",
    "ball_rolling",
    "breeding",
    "dance",
    "foraging",
    "linear_factor",
    "natural_coefficient",
    "role_counts",
    "sine_factor",
    "stealing",
]
