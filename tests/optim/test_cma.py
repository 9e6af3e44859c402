"""The lean CMA-ES state and lin-quad map against the ``cmaes`` package and pycma: bitwise equal."""

from __future__ import annotations

import math
import warnings

import cma
import cmaes
import numpy as np
import pytest
from cma.transformations import BoxConstraintsLinQuadTransformation

from armtune.errors import OptimizationError
from armtune.optim import minimize
from armtune.optim.base import clip
from armtune.optim.baselines import PyCMAES, rank_values
from armtune.optim.cma import CMAState, linquad_unit, pycma_step_size
from armtune.problems import get_problem


def _bits(a) -> bytes:
    """The bytes of ``a`` as float64: equal bytes are equal bits, the sign of a zero included."""
    return np.asarray(a, dtype=np.float64).tobytes()


def _assert_same(ref: cmaes.CMA, ours: CMAState) -> None:
    assert np.array_equal(ref._mean, ours.mean) and _bits(ref._mean) == _bits(ours.mean)
    assert ref._sigma == ours.sigma and _bits(ref._sigma) == _bits(ours.sigma)
    assert np.array_equal(ref._C, ours.C) and _bits(ref._C) == _bits(ours.C)
    assert _bits(ref._p_sigma) == _bits(ours.p_sigma)
    assert _bits(ref._pc) == _bits(ours.pc)
    assert ref.generation == ours.generation


def _pycma_step_size(d, lam):
    """pycma's own ``(cs, damps)`` for dimension ``d`` and population ``lam``, read off an instance.

    Without mirrored samples (``CMA_mirrors = 0``), as our engine: pycma's default mirrors only below
    ``lambda = 6``, where its damping then differs.
    """
    opts = {"popsize": lam, "verbose": -9, "seed": 1, "CMA_mirrors": 0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(np.full(d, 0.5), 0.3, opts)
    assert es.sp.lam_mirr == 0 and es.popsize == lam
    return es.adapt_sigma.cs, es.adapt_sigma.damps


def _pair(m0, lam, step_size="pycma"):
    """``cmaes.CMA`` and our state from the same start; the package told our ``c_sigma``, ``d_sigma``.

    The package reads ``_c_sigma`` and ``_d_sigma`` only in ``tell`` (path, step size, ``h_sigma``), so
    setting them after construction makes it the engine of ``step_size="pycma"``.
    """
    ref, ours = cmaes.CMA(m0, 0.3, population_size=lam, seed=0), CMAState(m0, 0.3, lam, step_size=step_size)
    if step_size == "pycma":
        ref._c_sigma, ref._d_sigma = ours.c_sigma, ours.d_sigma
    else:
        assert (ref._c_sigma, ref._d_sigma) == (ours.c_sigma, ours.d_sigma)
    return ref, ours


def _drive(f, m0, lam, gens, seed=0, restart=True, step_size="pycma"):
    """Sample from ``cmaes.CMA``'s distribution, tell both, compare every generation.

    Returns the generations at which both stopped. On a stop, both restart from the same new mean
    (until ``gens`` generations in all) when ``restart`` is set.
    """
    rng = np.random.default_rng(seed)
    d = len(m0)
    ref, ours = _pair(m0, lam, step_size)
    stops = []
    for g in range(gens):
        stop = ref.should_stop()
        assert ours.should_stop() is stop
        _assert_same(ref, ours)  # should_stop rebuilt C from its eigendecomposition
        B, D = ref._eigen_decomposition()
        B2, D2 = ours.eigen()
        assert _bits(B) == _bits(B2) and _bits(D) == _bits(D2)
        if stop:
            stops.append(g)
            if not restart:
                break
            m0 = rng.random(d)
            ref, ours = _pair(m0, lam, step_size)
            continue
        Y = ref._mean + ref._sigma * (rng.standard_normal((lam, d)) @ (B * D).T)
        v = f(Y, g)
        ref.tell(list(zip(Y, v.tolist(), strict=True)))
        ours.tell(Y, v)
        _assert_same(ref, ours)
    return stops


def _rotated_ellipsoid(d, cond, ties):
    Q, _ = np.linalg.qr(np.random.default_rng(d).standard_normal((d, d)))
    w = cond ** (np.arange(d) / max(d - 1, 1))

    def f(Y, g):
        v = (((Y - 0.7) @ Q) ** 2 * w).sum(axis=1)
        return np.round(v, 1) if ties else v  # rounding makes many equal values (ties keep Y's order)

    return f


@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")  # the package's, at lambda = 3
@pytest.mark.parametrize("d", [2, 4, 10, pytest.param(30, marks=pytest.mark.slow)])
@pytest.mark.parametrize("lam", [None, 3, 9, 32])
@pytest.mark.parametrize("ties", [False, True])
def test_state_is_the_cmaes_package_generation_by_generation(d, lam, ties):
    lam = lam or 4 + math.floor(3 * math.log(d))
    stops = _drive(_rotated_ellipsoid(d, 1e4, ties), np.full(d, 0.5), lam, 300)
    if d == 2:
        assert stops  # the small cases stop and restart within the 300 generations


@pytest.mark.parametrize(
    ("d", "lam"), [(2, None), (4, 8), (10, None), pytest.param(30, 32, marks=pytest.mark.slow)]
)
def test_state_with_the_packages_step_size_is_the_unchanged_package(d, lam):
    lam = lam or 4 + math.floor(3 * math.log(d))
    stops = _drive(_rotated_ellipsoid(d, 1e4, False), np.full(d, 0.5), lam, 300, step_size="cmaes")
    if d == 2:
        assert stops


@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")
@pytest.mark.parametrize("step_size", ["pycma", "cmaes"])
@pytest.mark.parametrize(("d", "lam"), [(1, None), (2, 2), (2, 3), (4, 8), (7, 11), (30, 14), (30, 200)])
def test_parameters_are_the_packages(d, lam, step_size):
    ref = cmaes.CMA(np.zeros(d), 0.25, population_size=lam, seed=0)
    ours = CMAState(np.zeros(d), 0.25, lam, step_size=step_size)
    assert np.array_equal(ref._weights, ours.weights)
    same = (ours.c_sigma, ours.d_sigma) == (ref._c_sigma, ref._d_sigma)
    assert same is (step_size == "cmaes")
    if step_size == "pycma":
        assert (ours.c_sigma, ours.d_sigma) == pycma_step_size(d, ref._popsize)
    for a, b in (
        ("_popsize", "popsize"),
        ("_mu", "mu"),
        ("_mu_eff", "mu_eff"),
        ("_c1", "c1"),
        ("_cmu", "cmu"),
        ("_cc", "cc"),
        ("_chi_n", "chi_n"),
        ("_tolx", "tolx"),
        ("_tolxup", "tolxup"),
        ("_tolfun", "tolfun"),
        ("_tolconditioncov", "tolconditioncov"),
        ("_funhist_term", "funhist_term"),
    ):
        assert getattr(ref, a) == getattr(ours, b), a


@pytest.mark.parametrize("d", [2, 3, 4, 5, 7, 10, 13, 30, 100])
@pytest.mark.parametrize("lam", [None, 2, 3, 5, 6, 8, 9, 16, 64, 1000])
def test_step_size_is_pycmas_own(d, lam):
    lam = lam or 4 + math.floor(3 * math.log(d))
    cs, damps = _pycma_step_size(d, lam)
    ours = CMAState(np.zeros(d), 0.3, lam)
    assert (ours.c_sigma, ours.d_sigma) == (cs, damps) == pycma_step_size(d, lam)  # bit for bit
    assert _bits([ours.c_sigma, ours.d_sigma]) == _bits([cs, damps])
    if lam >= 6:  # pycma's default options draw no mirrors there: its own defaults give the same
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            es = cma.CMAEvolutionStrategy(np.full(d, 0.5), 0.3, {"popsize": lam, "verbose": -9, "seed": 1})
        assert (es.adapt_sigma.cs, es.adapt_sigma.damps) == (cs, damps)


def test_step_size_rules_differ_where_documented():
    ours, pkg = CMAState(np.zeros(4), 0.3, 8), CMAState(np.zeros(4), 0.3, 8, step_size="cmaes")
    assert round(ours.c_sigma, 3) == 0.479 and round(pkg.c_sigma, 3) == 0.397  # d = 4, lambda = 8
    assert ours.d_sigma - ours.c_sigma == pkg.d_sigma - pkg.c_sigma == 1.0  # mueff < n + 2: no mueff term
    assert CMAState(np.zeros(2), 0.3, 16).c_sigma == 0.5  # pycma's cap
    with pytest.raises(OptimizationError, match="step_size"):
        CMAState(np.zeros(2), 0.3, step_size="pycma4")
    with pytest.raises(OptimizationError, match="at least 2"):
        CMAState(np.zeros(2), 0.3, 1)


def _ranked(f):
    """Values ``g + rank / lambda``: the order of ``f`` exactly, and no TolFun (they grow with g)."""

    def v(Y, g):
        r = np.empty(len(Y))
        r[np.argsort(f(Y), kind="stable")] = np.arange(len(Y))
        return g + r / len(Y)

    return v


def _first_rule(s: CMAState) -> str:
    """Which of ``cmaes.CMA.should_stop``'s rules holds first (its order, read off its source)."""
    B, D = s.eigen()
    dC = np.diag(s.C)
    if s.generation > s.funhist_term and np.ptp(s.funhist_values) < s.tolfun:
        return "tolfun"
    if np.all(s.sigma * dC < s.tolx) and np.all(s.sigma * s.pc < s.tolx):
        return "tolx"
    if s.sigma * D.max() > s.tolxup:
        return "tolxup"
    if np.any(s.mean == s.mean + 0.2 * s.sigma * np.sqrt(dC)):
        return "noeffectcoord"
    i = s.generation % s.dim
    if np.all(s.mean == s.mean + 0.1 * s.sigma * D[i] * B[:, i]):
        return "noeffectaxis"
    if D.max() / D.min() > s.tolconditioncov:
        return "conditioncov"
    return ""


_Q2, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((2, 2)))
STOP_CASES = {
    "tolfun": (4, None, lambda Y, g: np.zeros(len(Y)), np.full(4, 0.5)),
    "tolx": (2, None, lambda Y, g: g + ((Y - 0.7) ** 2).sum(axis=1), np.full(2, 0.5)),
    "tolxup": (4, None, lambda Y, g: Y.sum(axis=1), np.full(4, 0.5)),
    "noeffectcoord": (  # coordinate 0 (at 1e8) unselected while the others converge
        10,
        None,
        lambda Y, g: g + ((Y[:, 1:] - 0.5) ** 2).sum(axis=1),
        np.r_[1e8, np.full(9, 0.5)],
    ),
    "noeffectaxis": (
        2,
        None,
        lambda Y, g: g + (((Y - 0.7) @ _Q2) ** 2 * [1.0, 1e12]).sum(axis=1),
        np.full(2, 0.5),
    ),
    "conditioncov": (2, None, _ranked(lambda Y: (Y**2 * [1.0, 1e30]).sum(axis=1)), np.full(2, 0.5)),
}


@pytest.mark.parametrize("rule", list(STOP_CASES))
def test_each_stop_rule_fires_at_the_packages_generation(rule):
    d, lam, f, m0 = STOP_CASES[rule]
    lam = lam or 4 + math.floor(3 * math.log(d))
    rng = np.random.default_rng(0)
    ref, ours = _pair(m0, lam)
    for g in range(3000):
        stop = ref.should_stop()
        assert ours.should_stop() is stop
        if stop:
            break
        B, D = ref._eigen_decomposition()
        Y = ref._mean + ref._sigma * (rng.standard_normal((lam, d)) @ (B * D).T)
        v = f(Y, g)
        ref.tell(list(zip(Y, v.tolist(), strict=True)))
        ours.tell(Y, v)
        _assert_same(ref, ours)
    assert stop and g > 10, g
    assert _first_rule(ours) == rule


def test_tell_checks_its_input():
    s = CMAState(np.zeros(3), 0.3, 6)
    with pytest.raises(OptimizationError, match="genotypes"):
        s.tell(np.zeros((5, 3)), np.zeros(5))
    with pytest.raises(OptimizationError, match="below"):
        s.tell(np.full((6, 3), 1e33), np.zeros(6))
    with pytest.raises(OptimizationError, match="sigma"):
        CMAState(np.zeros(3), 0.0)


_EDGES = np.array(
    [0, -0.0, 1, 0.05, 0.95, -0.05, 1.05, -0.6, 1.6, 2.2, -2.8, 3.8, 1e16, 1e20, 1e300, 12345.6]
)
_EDGES = np.r_[_EDGES, -_EDGES, np.nextafter(_EDGES, np.inf), np.nextafter(_EDGES, -np.inf)]


def test_linquad_is_pycmas_bitwise():
    tf = BoxConstraintsLinQuadTransformation([[0.0, 1.0]])
    rng = np.random.default_rng(0)
    for trial in range(2000):
        scale = (0.1, 0.3, 1.0, 3.0, 30.0, 1e3, 1e8, 1e17, 1e300)[trial % 9]
        Y = 0.5 + scale * rng.standard_normal((int(rng.integers(1, 9)), int(rng.integers(1, 6))))
        if trial % 3 == 0:
            Y.ravel()[rng.integers(0, Y.size)] = rng.choice(_EDGES)
        if trial % 7 == 0:
            Y = rng.choice(_EDGES, size=Y.shape)
        Y0 = Y.copy()
        huge = np.abs(Y).max() > 1e15
        with warnings.catch_warnings():
            warnings.simplefilter("ignore" if huge else "error")  # pycma's overflows far out, alike
            U = linquad_unit(Y)
            ref = tf(Y.ravel().copy())
        assert np.array_equal(Y, Y0)
        assert U.shape == Y.shape
        assert _bits(U.ravel()) == _bits(ref), Y
        if not huge:
            assert np.all((U >= 0) & (U <= 1))
    with np.errstate(all="ignore"):
        Y = np.array([[np.nan, 1.2, -0.3, 0.5], [np.inf, -np.inf, 1.0, 0.02]])
        assert _bits(linquad_unit(Y).ravel()) == _bits(tf(Y.ravel().copy()))
    inner = np.linspace(0.05, 0.95, 50)
    assert np.array_equal(linquad_unit(inner), inner)  # the identity on [0.05, 0.95]


_HISTORY = (
    "iter_index",
    "iter_evals",
    "iter_fitness",
    "iter_f",
    "iter_violation",
    "imp_evals",
    "imp_fitness",
    "imp_f",
    "imp_violation",
)


class _PackageEngine(PyCMAES):
    """The former ``"cmaes"`` engine, as on main at c146bb4: the packages themselves.

    ``cmaes.CMA`` 0.13.1 for tell and should_stop, the batched sampling ``m + sigma Z (B D)^T`` from its
    ``_eigen_decomposition()``, pycma's ``BoxConstraintsLinQuadTransformation`` for the unit cube and the
    one-BLAS-thread limit around each ask and tell. With ``step_size="pycma"`` each ``cmaes.CMA`` gets
    pycma's ``cs`` and ``damps``, read off a ``cma.CMAEvolutionStrategy`` of the same dimension and
    population, as its ``_c_sigma`` and ``_d_sigma``. A live reference: the same BLAS kernels run both
    engines, so the comparison holds on any CPU (``OPENBLAS_CORETYPE``), where pinned values would not.
    """

    name = "cmaes"

    def __init__(self, step_size, **params):
        super().__init__(**params)
        self.step_size = step_size

    def setup(self, problem, rng, horizon):
        super().setup(problem, rng, horizon)
        self._tf = BoxConstraintsLinQuadTransformation([[0.0, 1.0]])

    def _start(self):
        self.n_restarts += 1
        if self.n_restarts:
            self._lam = self._lam * self.incpopsize
        d = self._problem.dim
        self._es = cmaes.CMA(self._rng.random(d), self.sigma0, population_size=self._lam, seed=0)
        if self.step_size == "pycma":
            self._es._c_sigma, self._es._d_sigma = _pycma_step_size(d, self._lam)

    def ask(self):
        with self._blas.limit(limits=1, user_api="blas"):
            if self._es is None or (self.restarts and self._es.should_stop()):
                self._start()
            es = self._es
            B, D = es._eigen_decomposition()
            Z = self._rng.standard_normal((self._lam, self._problem.dim))
            Y = es._mean + es._sigma * (Z @ (B * D).T)
        self._U = Y
        lo, hi = self._problem.lower, self._problem.upper
        U = np.asarray(self._tf(Y.ravel()), dtype=float).reshape(Y.shape)
        return clip(lo + U * (hi - lo), lo, hi)

    def tell(self, cv, fk):
        with self._blas.limit(limits=1, user_api="blas"):
            self._es.tell(list(zip(self._U, rank_values(cv, fk).tolist(), strict=True)))
        return True


# (problem, its keywords, seed, minimize's options, the algorithm's parameters, the stop reason)
MINIMIZE_CASES = [
    ("pressure-vessel", {}, 0, {"max_evals": 15000, "handling": "deb"}, {}, "max_evals"),
    ("three-bar-truss", {}, 1, {"max_evals": 4000, "handling": "deb"}, {}, "max_evals"),
    ("speed-reducer", {}, 3, {"max_evals": 3000, "handling": "penalty"}, {}, "max_evals"),
    ("rosenbrock", {"dim": 10}, 2, {"max_evals": 6000}, {}, "max_evals"),
    ("rastrigin", {"dim": 30}, 5, {"max_evals": 8000}, {}, "max_evals"),
    ("sphere", {"dim": 2}, 4, {"max_evals": 3000}, {"pop_size": 6}, "max_evals"),
    ("ackley", {"dim": 4}, 6, {"max_iters": 200}, {"restarts": False}, "max_iters"),
]


@pytest.mark.parametrize("step_size", ["pycma", "cmaes"])
@pytest.mark.parametrize(
    ("name", "kw", "seed", "opts", "params", "reason"), MINIMIZE_CASES, ids=[c[0] for c in MINIMIZE_CASES]
)
def test_minimize_is_bitwise_the_cmaes_package_engine(name, kw, seed, opts, params, reason, step_size):
    p = get_problem(name, **kw)
    ref = minimize(p, _PackageEngine(step_size, **params), rng=np.random.default_rng(seed), **opts)
    if step_size == "pycma":  # the default
        res = minimize(p, "cmaes", rng=np.random.default_rng(seed), **opts, **params)
    else:
        res = minimize(p, "cmaes", rng=np.random.default_rng(seed), **opts, **params, step_size=step_size)
    assert res.params["step_size"] == step_size
    assert _bits(res.fitness) == _bits(ref.fitness) and _bits(res.f) == _bits(ref.f)
    assert _bits(res.x) == _bits(ref.x) and _bits(res.violation) == _bits(ref.violation)
    assert (res.n_evals, res.n_iters, res.stop_reason) == (ref.n_evals, ref.n_iters, ref.stop_reason)
    assert res.stop_reason == reason and res.n_evals > 0.95 * opts.get("max_evals", 0)
    for field in _HISTORY:
        a, b = getattr(res.history, field), getattr(ref.history, field)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), field
    assert len(res.history.imp_evals) > 5  # the runs improve many times: the histories compare a search


def test_run_holds_one_blas_thread():
    from threadpoolctl import threadpool_info

    def blas_threads():
        return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    seen = []
    minimize(
        get_problem("three-bar-truss"),
        "cmaes",
        rng=np.random.default_rng(0),
        max_iters=3,
        callback=lambda info: seen.append(blas_threads()) and None,
    )
    assert seen and all(s == {1} for s in seen)
