"""analysis.comparison_tables: grid rows, the spread of final values, best-so-far quartile curves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armtune.analysis.comparison_tables import (
    best_so_far,
    curve_grid,
    curve_quartiles,
    grid_rows,
    no_nan,
    spread,
)
from armtune.analysis.tables import md_table
from armtune.optim import minimize
from armtune.optim.problem import FEASIBILITY_TOL
from armtune.problems import get_problem


@pytest.fixture(scope="module")
def runs():
    prob = get_problem("pressure-vessel")
    gens = [np.random.default_rng(np.random.SeedSequence(5).spawn(4)[s]) for s in range(4)]
    return [minimize(prob, "pso", rng=g, max_evals=300, pop_size=10) for g in gens]


def test_spread_against_numpy():
    v = [3.0, 1.0, 4.0, 1.5, 9.0]
    s = spread(v)
    assert s == {
        "best": 1.0,
        "median": 3.0,
        "mean": 3.7,
        "worst": 9.0,
        "std": pytest.approx(np.std(v, ddof=1)),
    }
    assert s["std"] == pytest.approx(math.sqrt(sum((x - 3.7) ** 2 for x in v) / 4), rel=1e-14)
    one, none = spread([2.0]), spread([])
    assert one["best"] == one["worst"] == 2.0 and math.isnan(one["std"])
    assert all(math.isnan(x) for x in none.values())


def test_grid_rows_per_cell_and_per_run():
    cells = {("x", 1): [10, 20], ("y", 2): [30]}
    per_cell = grid_rows(cells, ("name", "k"), lambda cell, runs: {"total": sum(runs)})
    assert per_cell == [{"name": "x", "k": 1, "total": 30}, {"name": "y", "k": 2, "total": 30}]
    per_run = grid_rows(cells, ("name", "k"), lambda r: {"v": r / 10}, index="seed")
    assert [list(r.values()) for r in per_run] == [["x", 1, 0, 1.0], ["x", 1, 1, 2.0], ["y", 2, 0, 3.0]]


def test_no_nan_and_markdown_table():
    rows = [{"a": float("nan"), "b": float("nan"), "c": 1.5}]
    assert no_nan(rows) == [{"a": "", "b": "", "c": 1.5}]
    assert no_nan(rows, ("a",))[0]["a"] == "" and math.isnan(no_nan(rows, ("a",))[0]["b"])
    assert md_table(("x", "y"), [["1", "2"]]) == ["| x | y |", "|---|---|", "| 1 | 2 |"]


def test_curve_grid_spans_the_budget():
    g = curve_grid(300)
    assert g[0] == 1 and g[-1] == 300 and np.all(np.diff(g) > 0) and len(g) <= 25


def test_quartile_curves_end_at_the_final_costs(runs):
    grid = curve_grid(300)
    q = curve_quartiles(runs, grid, feasible=False)
    assert q.shape == (3, grid.size)
    finals = [r.f for r in runs]
    assert q[:, -1] == pytest.approx(np.quantile(finals, [0.25, 0.5, 0.75]), rel=1e-12)
    assert np.all(q[0] <= q[1]) and np.all(q[1] <= q[2])
    trace = best_so_far(runs[0], grid, False)
    assert trace[-1] == runs[0].f


def test_feasible_curves_start_at_the_first_feasible_design(runs):
    grid = np.arange(1, 301)
    for r in runs:
        viol = r.best_at(grid, "violation")
        feas = best_so_far(r, grid, True)
        assert np.array_equal(np.isnan(feas), ~(viol <= FEASIBILITY_TOL))
    q = curve_quartiles(runs, grid, feasible=True)
    first = min(int(np.argmax(r.best_at(grid, "violation") <= FEASIBILITY_TOL)) for r in runs)
    assert np.all(np.isnan(q[:, :first])) and np.all(np.isfinite(q[:, -1]))


def test_curves_of_the_handled_value(runs):
    grid = curve_grid(300)
    q = curve_quartiles(runs, grid, feasible=False, what="fitness")
    assert q[:, -1] == pytest.approx(np.quantile([r.fitness for r in runs], [0.25, 0.5, 0.75]), rel=1e-12)
