"""The algorithm checker passes every registered optimiser and catches each broken rule it names."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.errors import OptimizationError
from armtune.optim import Algorithm, algorithm_names
from armtune.optim.base import register, unregister
from armtune.optim.check import check_algorithm

#: The model-based tuners, whose iteration refits a model on every design so far: a third of the budget.
_MODEL_BASED = {"gp": 80, "tpe": 80}


@pytest.mark.parametrize("name", algorithm_names())
def test_every_registered_optimiser_passes_the_checker(name):
    budget = _MODEL_BASED.get(name, 240)
    out = check_algorithm(name, max_evals=budget)
    assert 0 < out["n_evals"] <= budget
    assert out["n_iters"] >= 1
    assert np.isfinite(out["f"])


class _Random(Algorithm):
    """Uniform random search, ``pop_size`` designs per iteration: the well-behaved base of the fakes."""

    name = "check-random"

    def setup(self, problem, rng, horizon):
        self.lo, self.hi, self.rng = problem.lower, problem.upper, rng

    def draw(self):
        return self.lo + self.rng.random((self.pop_size, self.lo.size)) * (self.hi - self.lo)

    def ask(self):
        return self.draw()

    def tell(self, cv, fk):
        return True


class _OutOfBox(_Random):
    def ask(self):
        X = self.draw()
        X[0, 2] = self.hi[2] + 1e-9
        return X


class _Unseeded(_Random):
    def setup(self, problem, rng, horizon):
        super().setup(problem, np.random.default_rng(), horizon)


class _FixedSeed(_Random):
    def setup(self, problem, rng, horizon):
        super().setup(problem, np.random.default_rng(0), horizon)


class _Miscounted(_Random):
    def evals_per_iter(self):
        return self.pop_size + 1


class _WrongShape(_Random):
    def ask(self):
        return self.draw()[:, :-1]


class _Overspends(_Random):
    def run(self, run):
        self.setup(run.problem, run.rng, None)
        while run.evaluator.n_evals <= run.termination.max_evals:
            run.evaluator(self.ask())
        return 1, "max_evals"


class _Uncounted(_Random):
    def run(self, run):
        out = super().run(run)
        run.problem.evaluate(self.draw())  # behind the evaluator's back
        return out


def test_a_well_behaved_random_search_passes():
    register("check-random", _Random)
    try:
        out = check_algorithm("check-random")
    finally:
        unregister("check-random")
    assert out["n_evals"] == 240 and out["n_iters"] == 7 and out["batches"] == 4


@pytest.mark.parametrize(
    "cls, message",
    [
        (_OutOfBox, "outside the box"),
        (_Unseeded, "two runs with seed 3 differ"),
        (_FixedSeed, "seeds 3 and 4 give the same run"),
        (_Miscounted, "declared 31"),
        (_WrongShape, "must return shape (n >= 1, 4)"),
        (_Overspends, "more than max_evals = 240"),
        (_Uncounted, "but the problem evaluated 270 designs"),
    ],
)
def test_the_checker_catches_a_broken_algorithm(cls, message):
    register("check-broken", cls)
    try:
        with pytest.raises(OptimizationError, match="check_algorithm\\('check-broken'\\)") as exc:
            check_algorithm("check-broken")
    finally:
        unregister("check-broken")
    assert message in str(exc.value)
