"""Repeated runs, summaries and the rank tests."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import friedmanchisquare, wilcoxon

from armtune.errors import OptimizationError
from armtune.optim import Result
from armtune.optim.stats import (
    compare_at_evals,
    friedman,
    holm_adjust,
    run_many,
    scores,
    spawn_generators,
    summarize,
    wilcoxon_pairwise,
)
from armtune.problems import get_problem


def _fake(f, feasible=True, violation=0.0):
    return Result(
        x=np.zeros(1),
        f=f,
        fitness=f,
        violation=violation,
        feasible=feasible,
        g=np.zeros(0),
        n_evals=1,
        n_iters=0,
        n_nonfinite=0,
        wall_time=0.0,
        seed={},
        algorithm="a",
        problem="p",
        handling="deb",
    )


def test_runs_come_from_spawned_seed_sequences():
    gens = spawn_generators(7, 3)
    assert [g.bit_generator.seed_seq.spawn_key for g in gens] == [(0,), (1,), (2,)]
    res = run_many(get_problem("three-bar-truss"), "gwo", runs=3, seed=7, max_evals=600)
    assert [r.seed for r in res] == [{"entropy": 7, "spawn_key": [i]} for i in range(3)]
    assert len({r.f for r in res}) == 3
    again = run_many(get_problem("three-bar-truss"), "gwo", runs=3, seed=7, max_evals=600)
    assert [r.f for r in again] == [r.f for r in res]
    with pytest.raises(OptimizationError, match="positive integer"):
        spawn_generators(7, 0)


def test_summary_over_feasible_runs():
    runs = [_fake(3.0), _fake(1.0), _fake(0.5, feasible=False, violation=2.0), _fake(2.0)]
    s = summarize(runs)
    assert (s.best, s.worst, s.mean, s.median) == (1.0, 3.0, 2.0, 2.0)
    assert s.std == pytest.approx(1.0) and (s.n_feasible, s.n_runs, s.best_run) == (3, 4, 1)
    s = summarize(runs, value="fitness")
    assert (s.best, s.best_run, s.n_feasible) == (0.5, 2, 3)
    s = summarize(runs, maximize=True)
    assert (s.best, s.worst, s.best_run) == (3.0, 1.0, 0)
    none = summarize([_fake(1.0, False, 1.0)])
    assert np.isnan(none.best) and none.n_feasible == 0


def test_scores_put_infeasible_runs_last():
    runs = [_fake(3.0), _fake(-100.0, False, 0.5), _fake(1.0), _fake(-50.0, False, 0.1)]
    s = scores(runs)
    np.testing.assert_array_equal(np.argsort(s), [2, 0, 3, 1])
    np.testing.assert_array_equal(scores(runs[::2], maximize=True), [-3.0, -1.0])


def test_friedman_and_wilcoxon_agree_with_scipy():
    rng = np.random.default_rng(0)
    a = rng.normal(0.0, 1.0, 20)
    table = {"a": a, "b": a + 0.8 + rng.normal(0, 0.3, 20), "c": a + rng.normal(0, 0.3, 20)}
    fr = friedman(table)
    stat, p = friedmanchisquare(table["a"], table["b"], table["c"])
    assert fr.statistic == pytest.approx(stat) and fr.pvalue == pytest.approx(p)
    assert fr.mean_ranks["b"] == max(fr.mean_ranks.values()) and fr.n_blocks == 20
    pw = {r.other: r for r in wilcoxon_pairwise(table, "a")}
    raw_b = wilcoxon(table["a"], table["b"], zero_method="zsplit").pvalue
    assert pw["b"].pvalue == pytest.approx(raw_b)
    assert pw["b"].wins == 20 and pw["b"].verdict == "better"
    assert pw["b"].pvalue_holm == pytest.approx(min(1.0, 2 * min(pw["b"].pvalue, pw["c"].pvalue)))
    same = wilcoxon_pairwise({"a": a, "b": a.copy()}, "a")[0]
    assert same.pvalue == 1.0 and same.ties == 20 and same.verdict == "no significant difference"
    with pytest.raises(OptimizationError, match="three"):
        friedman({"a": a, "b": a})


def _statistic_from_ranks(mean_ranks: np.ndarray, table: np.ndarray) -> float:
    """Friedman's chi-square from the mean ranks, with the tie correction (Conover, 1999)."""
    n, k = table.shape
    R = mean_ranks * n
    chi2 = 12.0 / (n * k * (k + 1)) * np.sum(R**2) - 3.0 * n * (k + 1)
    ties = sum(float(c**3 - c) for row in table for c in np.unique(row, return_counts=True)[1])
    return chi2 / (1.0 - ties / (n * k * (k * k - 1)))


def test_friedman_ranks_with_ties_are_averaged():
    """Tied scores share the mean of the ranks they span; the statistic is scipy's, tie-corrected."""
    table = {
        "a": [1.0, 2.0, 5.0, 0.0],
        "b": [1.0, 2.0, 4.0, 1.0],
        "c": [2.0, 2.0, 4.0, 2.0],
        "d": [3.0, 1.0, 4.0, 2.0],
    }
    fr = friedman(table)
    # by hand: block 1 ranks (1.5, 1.5, 3, 4), block 2 (3, 3, 3, 1), block 3 (4, 2, 2, 2),
    # block 4 (1, 2, 3.5, 3.5)
    assert fr.mean_ranks == {"a": 9.5 / 4, "b": 8.5 / 4, "c": 11.5 / 4, "d": 10.5 / 4}
    # by hand: 12 / (n k (k + 1)) sum R^2 - 3 n (k + 1) = 0.15 * 405 - 60 = 0.75, over the tie
    # correction 1 - (6 + 24 + 24 + 6) / (n k (k^2 - 1)) = 0.75
    stat, p = friedmanchisquare(*table.values())
    assert stat == pytest.approx(1.0, abs=1e-12) and fr.statistic == pytest.approx(stat, abs=1e-12)
    assert fr.pvalue == pytest.approx(p, abs=1e-12)


def test_friedman_mean_ranks_give_scipys_statistic_on_tied_tables():
    rng = np.random.default_rng(5)
    for _ in range(50):
        n, k = int(rng.integers(2, 9)), int(rng.integers(3, 6))
        M = rng.integers(0, 3, size=(n, k)).astype(float)  # few levels: ties in most blocks
        if np.all(M == M[:, :1]):
            continue
        fr = friedman({f"x{j}": M[:, j] for j in range(k)})
        ranks = np.array([fr.mean_ranks[f"x{j}"] for j in range(k)])
        stat, p = friedmanchisquare(*M.T)
        assert _statistic_from_ranks(ranks, M) == pytest.approx(stat, rel=1e-10, abs=1e-10)
        assert fr.statistic == pytest.approx(stat, rel=1e-12) and fr.pvalue == pytest.approx(p, rel=1e-12)


def test_holm_adjustment():
    np.testing.assert_allclose(holm_adjust([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm_adjust([0.5, 0.9]), [1.0, 1.0])


def test_equal_evaluation_comparison():
    p = get_problem("three-bar-truss")
    res = {
        "gwo": run_many(p, "gwo", runs=2, seed=1, max_evals=900),
        "bka": run_many(p, "bka", runs=2, seed=1, max_evals=900),
    }
    at = compare_at_evals(res, [30, 450, 870])
    assert at["gwo"].shape == (2, 3)
    assert np.all(np.diff(at["bka"], axis=1) <= 0)
    np.testing.assert_array_equal(at["gwo"][:, 2], [r.best_at(870) for r in res["gwo"]])
    # BKA did 14 iterations (2N each), GWO 30: compared at the same evaluation count, not iteration
    assert res["bka"][0].n_iters == 14 and res["gwo"][0].n_iters == 30
