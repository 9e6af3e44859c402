"""minimize(), the ask/tell loop, callbacks, the registry and results."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from armtune.errors import OptimizationError
from armtune.optim import Result, algorithm_names, get_algorithm, minimize, register
from armtune.optim.base import unregister
from armtune.optim.dbo import DBO
from armtune.problems import get_problem


def test_generator_is_required():
    p = get_problem("sphere", dim=2)
    with pytest.raises(OptimizationError, match=r"numpy\.random\.Generator"):
        minimize(p, "dbo", rng=None, max_evals=300)  # type: ignore[arg-type]
    with pytest.raises(OptimizationError, match=r"numpy\.random\.Generator"):
        minimize(p, "dbo", rng=42, max_evals=300)  # type: ignore[arg-type]


def test_unknown_algorithm_and_bad_parameters():
    with pytest.raises(OptimizationError, match="choose one of dbo"):
        get_algorithm("abc")
    with pytest.raises(OptimizationError, match="bad parameters"):
        get_algorithm("gwo", colour="grey")
    with pytest.raises(OptimizationError, match="constructor"):
        minimize(get_problem("sphere", dim=2), DBO(), rng=np.random.default_rng(0), max_evals=300, k=0.2)


def test_instances_are_copied_not_mutated():
    alg = DBO(10)
    minimize(get_problem("sphere", dim=2), alg, rng=np.random.default_rng(0), max_evals=300)
    assert not hasattr(alg, "p")


def test_callback_every_iteration_and_early_stop():
    seen = []

    def cb(info):
        seen.append((info.iteration, info.n_evals, info.fitness))
        return info.iteration >= 5

    res = minimize(
        get_problem("sphere", dim=2), "dbo", rng=np.random.default_rng(0), max_evals=3000, callback=cb
    )
    assert [s[0] for s in seen] == [0, 1, 2, 3, 4, 5]
    assert [s[1] for s in seen] == [30, 60, 90, 120, 150, 180]
    assert all(b[2] <= a[2] for a, b in itertools.pairwise(seen))
    assert res.stop_reason == "callback" and res.n_iters == 5 and res.n_evals == 180


def test_histories_are_consistent_with_the_result():
    res = minimize(get_problem("i-beam"), "idbo", rng=np.random.default_rng(1), max_evals=1500)
    h = res.history
    per_eval = res.history_evals
    assert per_eval.shape == (1500,)
    viol = h.per_evaluation(1500, "violation")
    assert np.all(np.diff(viol) <= 0)  # Deb's order: violation first, then the objective among feasible
    feasible = viol[1:] == 0
    assert np.all(np.diff(per_eval)[feasible & (viol[:-1] == 0)] <= 0)
    assert per_eval[-1] == res.fitness == res.f
    np.testing.assert_array_equal(h.iter_evals, 30 + 30 * np.arange(h.iter_evals.size))
    np.testing.assert_array_equal(res.history_iter, per_eval[h.iter_evals - 1])
    assert res.best_at(15)[()] == per_eval[14] and np.isnan(res.best_at(0)[()])


def test_seed_is_recorded_and_results_round_trip_exactly(tmp_path):
    rng = np.random.default_rng(np.random.SeedSequence(1234).spawn(3)[2])
    res = minimize(get_problem("speed-reducer"), "dbo", rng=rng, max_evals=900)
    assert res.seed == {"entropy": 1234, "spawn_key": [2]}
    path = tmp_path / "r.json"
    path.write_text(json.dumps(res.to_dict()))
    back = Result.from_dict(json.loads(path.read_text()))
    np.testing.assert_array_equal(back.x, res.x)
    assert (back.f, back.fitness, back.violation, back.n_evals, back.params) == (
        res.f,
        res.fitness,
        res.violation,
        res.n_evals,
        res.params,
    )
    np.testing.assert_array_equal(back.history_evals, res.history_evals)
    assert res.params["roles"] == [6, 6, 7, 11]
    frame = res.to_frame()
    assert (
        list(frame.columns) == ["iteration", "evals", "fitness", "f", "violation"]
        and len(frame) == res.n_iters + 1
    )


def test_user_registration():
    class Tiny(DBO):
        name = "tiny"

    register("tiny-dbo", Tiny, pop_size=8)
    try:
        assert "tiny-dbo" in algorithm_names()
        assert get_algorithm("tiny-dbo").pop_size == 8
        with pytest.raises(OptimizationError, match="built-in"):
            register("dbo", Tiny)
    finally:
        unregister("tiny-dbo")
    assert "tiny-dbo" not in algorithm_names()
