"""minimize's ``initial``: every registered algorithm evaluates the given designs in its first batch, so
that a run seeded with a feasible point of a problem whose feasible set a small budget cannot find by
itself ends feasible and no worse than the seed; bad seeds are one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.errors import OptimizationError
from armtune.optim import algorithm_names, minimize
from armtune.optim.cma import linquad_genotype, linquad_unit
from armtune.optim.problem import FunctionProblem

LOWER, UPPER = np.array([-5.0, 0.0, 10.0]), np.array([5.0, 2.0, 110.0])
#: The only feasible designs: within 1e-6 (per coordinate, relative to the box) of this point.
SEED = np.array([3.0, 1.9991, 10.5])
#: Population 12 for every algorithm (SciPy's DE is given its population explicitly).
POP = 12


class Recording:
    """The problem (objective ``sum(x^2)`` under one constraint) and every batch it was given."""

    def __init__(self) -> None:
        self.batches: list[np.ndarray] = []
        span = UPPER - LOWER

        def objective(X: np.ndarray) -> np.ndarray:
            self.batches.append(np.array(X))
            return np.sum(X * X, axis=1)

        def constraints(X: np.ndarray) -> np.ndarray:
            return (np.abs(X - SEED) / span).max(axis=1, keepdims=True) - 1e-6

        self.problem = FunctionProblem(
            objective, LOWER, UPPER, constraints=constraints, n_constraints=1, vectorized=True, name="needle"
        )


def _run(name: str, initial=None, seed: int = 3):
    rec = Recording()
    res = minimize(
        rec.problem, name, rng=np.random.default_rng(seed), max_iters=2, pop_size=POP, initial=initial
    )
    return rec, res


@pytest.mark.parametrize("name", algorithm_names())
def test_every_algorithm_evaluates_the_seeds_first(name):
    second = SEED + np.array([-1.0, -0.5, 20.0])
    rec, res = _run(name, initial=[SEED, second])
    first = rec.batches[0]
    np.testing.assert_allclose(first[:2], [SEED, second], rtol=1e-12, atol=1e-12)
    assert res.feasible, name
    assert res.f <= float(SEED @ SEED) + 1e-9
    # without the seed, the same budget finds no feasible design: the seed is what makes it feasible
    _, unseeded = _run(name)
    assert not unseeded.feasible, name


@pytest.mark.parametrize("name", ["idbo-tuning", "pso", "bka", "gwo", "random", "de"])
def test_the_other_rows_are_the_algorithms_own(name):
    seeded, _ = _run(name, initial=SEED)
    plain, _ = _run(name)
    np.testing.assert_allclose(seeded.batches[0][0], SEED, rtol=1e-15)  # SciPy: through its unit cube
    np.testing.assert_array_equal(seeded.batches[0][1:], plain.batches[0][1:])


def test_linquad_genotype_inverts_the_boundary_map():
    u = np.array([0.0, 1e-9, 0.01, 0.049, 0.05, 0.5, 0.95, 0.97, 1.0 - 1e-12, 1.0])
    np.testing.assert_allclose(linquad_unit(linquad_genotype(u)), u, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("initial", "message"),
    [
        ([[0.0, 1.0]], r"shape \(1, 2\)"),
        ([[0.0, 1.0, 200.0]], r"x\[2\] = 200.0 outside the box \[10.0, 110.0\]"),
        ([[np.nan, 1.0, 20.0]], "non-finite"),
        (np.tile(SEED, (POP + 1, 1)), "13 initial designs, but its first batch evaluates 12"),
    ],
)
def test_bad_seeds_are_one_line_errors(initial, message):
    with pytest.raises(OptimizationError, match=message):
        _run("idbo-tuning", initial=initial)


def test_scipy_latin_hypercube_takes_one_seed():
    rec = Recording()
    with pytest.raises(OptimizationError, match="takes one"):
        minimize(rec.problem, "de", rng=np.random.default_rng(0), max_iters=1, initial=[SEED, SEED])
    res = minimize(rec.problem, "de", rng=np.random.default_rng(0), max_iters=1, initial=SEED)
    assert res.feasible


def test_tpe_batch_sampler_evaluates_the_seeds_first():
    """Without the liar TPE asks a whole batch from one Parzen fit; the seeds still lead it and are
    told to the study as the designs they are."""
    rec = Recording()
    res = minimize(
        rec.problem,
        "tpe",
        rng=np.random.default_rng(3),
        max_iters=2,
        pop_size=POP,
        initial=[SEED],
        constant_liar=False,
    )
    np.testing.assert_allclose(rec.batches[0][0], SEED, rtol=1e-12, atol=1e-12)
    assert res.feasible
    assert res.f <= float(SEED @ SEED) + 1e-9
