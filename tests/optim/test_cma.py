"""The lean CMA-ES state and lin-quad map against the ``cmaes`` package and pycma: bitwise equal."""

from __future__ import annotations

import hashlib
import math
import warnings

import cmaes
import numpy as np
import pytest
from cma.transformations import BoxConstraintsLinQuadTransformation

from armtune.optim import minimize
from armtune.optim.cma import CMAState, linquad_unit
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


def _drive(f, m0, lam, gens, seed=0, restart=True):
    """Sample from ``cmaes.CMA``'s distribution, tell both, compare every generation.

    Returns the generations at which both stopped. On a stop, both restart from the same new mean
    (until ``gens`` generations in all) when ``restart`` is set.
    """
    rng = np.random.default_rng(seed)
    d = len(m0)
    ref, ours = cmaes.CMA(m0, 0.3, population_size=lam, seed=0), CMAState(m0, 0.3, lam)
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
            ref, ours = cmaes.CMA(m0, 0.3, population_size=lam, seed=0), CMAState(m0, 0.3, lam)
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
@pytest.mark.parametrize("d", [2, 4, 10, 30])
@pytest.mark.parametrize("lam", [None, 3, 9, 32])
@pytest.mark.parametrize("ties", [False, True])
def test_state_is_the_cmaes_package_generation_by_generation(d, lam, ties):
    lam = lam or 4 + math.floor(3 * math.log(d))
    stops = _drive(_rotated_ellipsoid(d, 1e4, ties), np.full(d, 0.5), lam, 300)
    if d == 2:
        assert stops  # the small cases stop and restart within the 300 generations


@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")
@pytest.mark.parametrize(("d", "lam"), [(1, None), (2, 2), (2, 3), (4, 8), (7, 11), (30, 14), (30, 200)])
def test_parameters_are_the_packages(d, lam):
    ref = cmaes.CMA(np.zeros(d), 0.25, population_size=lam, seed=0)
    ours = CMAState(np.zeros(d), 0.25, lam)
    assert np.array_equal(ref._weights, ours.weights)
    for a, b in (
        ("_popsize", "popsize"),
        ("_mu", "mu"),
        ("_mu_eff", "mu_eff"),
        ("_c1", "c1"),
        ("_cmu", "cmu"),
        ("_c_sigma", "c_sigma"),
        ("_d_sigma", "d_sigma"),
        ("_cc", "cc"),
        ("_chi_n", "chi_n"),
        ("_tolx", "tolx"),
        ("_tolxup", "tolxup"),
        ("_tolfun", "tolfun"),
        ("_tolconditioncov", "tolconditioncov"),
        ("_funhist_term", "funhist_term"),
    ):
        assert getattr(ref, a) == getattr(ours, b), a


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
    ref, ours = cmaes.CMA(m0, 0.3, population_size=lam, seed=0), CMAState(m0, 0.3, lam)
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
    from armtune.errors import OptimizationError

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


def _digest(h) -> str:
    m = hashlib.sha256()
    for name in (
        "iter_index",
        "iter_evals",
        "iter_fitness",
        "iter_f",
        "iter_violation",
        "imp_evals",
        "imp_fitness",
        "imp_f",
        "imp_violation",
    ):
        a = np.ascontiguousarray(getattr(h, name))
        m.update(a.dtype.str.encode())
        m.update(a.tobytes())
    return m.hexdigest()


# minimize(problem, "cmaes", ...) with the cmaes-package engine (cmaes.CMA's tell and should_stop,
# pycma's transformation; main at c146bb4): fitness, x, n_evals, n_iters, stop reason and a SHA-256
# of the whole history (every array's dtype and bytes, in the order of _digest)
REFERENCE = [
    (
        ("pressure-vessel", {}, 0, {"max_evals": 15000, "handling": "deb"}),
        5885.775322435479,
        [0.7784257712407705, 0.384776727446086, 40.33293357118352, 199.81475250181145],
        (15000, 1875, "max_evals"),
        "ee808ac5f22d7e93deee4968b6477962592e0033774845b7df6ccf6cad4f2b01",
    ),
    (
        ("three-bar-truss", {}, 1, {"max_evals": 4000, "handling": "deb"}),
        263.8958433764684,
        [0.788675142543, 0.4082482679829953],
        (3984, 446, "max_evals"),
        "ba55309a19d209ac4a3ccbc040619420053b6489c25e87eb15a963b6eb7a87a1",
    ),
    (
        ("speed-reducer", {}, 3, {"max_evals": 3000, "handling": "penalty"}),
        2994.502479212535,
        [
            3.500009328454594,
            0.700001827510737,
            17.0,
            7.301713802968025,
            7.715431253090578,
            3.3502183337215063,
            5.28665604722379,
        ],
        (2997, 333, "max_evals"),
        "6dc61ed76d0e5a54f67d4aa26f47e28f7abcdc8bb08be5a2ae9cb6c5c3312bc5",
    ),
    (
        ("rosenbrock", {"dim": 10}, 2, {"max_evals": 6000}),
        0.0008550856276196611,
        [
            1.000847456893009,
            1.0003347087413523,
            1.0005740008565276,
            1.0003009335465833,
            0.9997682632663079,
            1.0000354682072228,
            0.9992717250490379,
            0.9972099960632939,
            0.9932064470438249,
            0.9872073639931429,
        ],
        (6000, 600, "max_evals"),
        "779fa46f5b05d0a1f4133da96c5a00c80fe66d53576fd1fac332e8cb4eb38f8a",
    ),
    (
        ("rastrigin", {"dim": 30}, 5, {"max_evals": 8000}),
        46.76303538094422,
        None,  # 30 coordinates: the history digest covers them
        (7994, 571, "max_evals"),
        "f824fabc24d3d92e3bf7fcc0751a602d4f1da2000a6af323231429fa7bf89bf7",
    ),
    (
        ("sphere", {"dim": 2}, 4, {"max_evals": 3000, "pop_size": 6}),
        3.195374194806299e-18,
        [-4.5851322738599265e-10, -1.7277557162742596e-09],
        (2970, 220, "max_evals"),
        "271d41fd3a5bdc273725bbe1f2f90b1de92b9bd88df83358364db45ee5afb4e9",
    ),
    (
        ("ackley", {"dim": 4}, 6, {"max_iters": 200, "restarts": False}),
        7.179723482408917e-11,
        [1.2811085525754606e-11, -3.157651917717885e-11, 2.5082158572331537e-12, 1.1006306976923952e-11],
        (1600, 200, "max_iters"),
        "2d4861b14eb1d53f6224b72a4249f29823fec4e76a69558dc39a604f4defab1d",
    ),
]


@pytest.mark.parametrize(
    ("case", "fitness", "x", "counts", "digest"), REFERENCE, ids=[r[0][0] for r in REFERENCE]
)
def test_minimize_is_bitwise_the_cmaes_package_engine(case, fitness, x, counts, digest):
    name, kw, seed, opts = case
    res = minimize(get_problem(name, **kw), "cmaes", rng=np.random.default_rng(seed), **opts)
    assert res.fitness == fitness and res.f == fitness
    if x is not None:
        assert res.x.tolist() == x
    assert (res.n_evals, res.n_iters, res.stop_reason) == counts
    assert _digest(res.history) == digest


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
