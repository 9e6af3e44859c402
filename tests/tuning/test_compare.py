"""The tuner-comparison library: the named spaces and their boxes, the least budget a tuner can spend, the
statistics of a cell's runs, the best-so-far curve rows and the [comparison] section's checks."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.comparison_tables import curve_grid, curve_rows
from armtune.campaign.grid import GridProgress
from armtune.errors import BudgetError, ConfigError
from armtune.experiments.registry import shipped_config
from armtune.optim import Problem, get_algorithm, minimize
from armtune.optim.termination import Termination
from armtune.problems import get_problem
from armtune.tuning.compare import (
    ComparisonSection,
    DeployableComparisonSection,
    build_space,
    cell_summary,
    smallest_budget,
)
from armtune.tuning.recipes import unit_fuzzy

BOX = {"kp_bounds": [10.0, 4000.0], "kd_bounds": [1.0, 150.0], "rule_bounds": [0.5, 2.0]}


@pytest.fixture(scope="module")
def template():
    cfg = shipped_config("tuners", "quick")
    return unit_fuzzy(cfg.controller.build(), rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)


def test_spaces_have_the_dimensions_and_box_they_name(template):
    lo, hi = build_space(template, "shared", BOX).bounds(6)
    np.testing.assert_array_equal(lo, [10.0, 1.0])
    np.testing.assert_array_equal(hi, [4000.0, 150.0])
    lo, hi = build_space(template, "per-joint", BOX).bounds(6)
    np.testing.assert_array_equal(lo, [10.0] * 6 + [1.0] * 6)
    lo, hi = build_space(template, "rules", BOX).bounds(6)
    assert len(lo) == 2 + 24 and np.all(lo[2:] == 0.5) and np.all(hi[2:] == 2.0)
    with pytest.raises(ValueError, match="space must be one of shared, per-joint, rules"):
        build_space(template, "diagonal", BOX)


@pytest.mark.parametrize(
    ("algorithm", "population", "dim"), [("pso", 10, 2), ("dbo", 30, 12), ("gp", None, 26)]
)
def test_smallest_budget_is_the_one_termination_accepts(algorithm, population, dim):
    lo, hi = np.zeros(dim), np.ones(dim)
    need = smallest_budget(lo, hi, algorithm, population)
    alg = get_algorithm(algorithm) if population is None else get_algorithm(algorithm, pop_size=population)
    alg.prepare(Problem(lo, hi))
    ip = (alg.evals_init(), alg.evals_per_iter())
    assert Termination(max_evals=need).horizon(*ip) == 1
    with pytest.raises(BudgetError):
        Termination(max_evals=need - 1).horizon(*ip)
    if algorithm == "pso":
        assert need == 20  # a population to start, a population per iteration


def _runs():
    prob = get_problem("pressure-vessel")
    kids = np.random.SeedSequence(11).spawn(4)
    return [minimize(prob, "pso", rng=np.random.default_rng(k), max_evals=120, pop_size=10) for k in kids]


def test_cell_summary_states_the_spread_of_the_final_costs():
    runs = _runs()
    recs = [{"simulations": 120 - k, "failures": k, "x": {"kp": float(k), "kd": 2.0 * k}} for k in range(4)]
    f = np.array([r.f for r in runs])
    row = cell_summary(runs, recs, feasible=False)
    assert row["median"] == np.median(f) and row["best"] == f.min() and row["std"] == np.std(f, ddof=1)
    k = int(np.argmin(f))
    assert row["best_seed"] == k and row["x_at_best"] == f"kp={k:.6g} kd={2.0 * k:.6g}"
    assert (row["mean_simulations"], row["max_simulations"], row["failed_candidates"]) == (118.5, 120, 6)
    ok = np.array([r.feasible for r in runs])
    row = cell_summary(runs, recs, feasible=True)
    assert row["feasible_runs"] == ok.sum()
    if ok.any():
        assert row["median"] == np.median(f[ok]) and row["best"] == f[ok].min()


def test_curve_rows_are_the_quartiles_of_the_best_so_far_values():
    runs = _runs()
    rows = curve_rows({("pv", 120, "pso"): runs}, ("problem", "budget", "algorithm"), lambda c: c[1], False)
    grid = curve_grid(120)
    assert [r["simulations"] for r in rows] == list(grid)
    by_hand = np.quantile(np.array([r.best_at(grid, "f") for r in runs]), [0.25, 0.5, 0.75], axis=0)
    np.testing.assert_allclose([[r[k] for r in rows] for k in ("q25", "median", "q75")], by_hand, rtol=1e-12)
    assert rows[0]["problem"] == "pv" and rows[-1]["median"] == pytest.approx(np.median([r.f for r in runs]))


def test_comparison_section_checks_its_fields_and_budgets(template):
    with pytest.raises(ValueError, match="unknown 'woa'; allowed: "):
        ComparisonSection(algorithms=["idbo", "woa"])
    with pytest.raises(ValueError, match="has duplicates"):
        ComparisonSection(budgets=[60, 60])
    c = ComparisonSection(algorithms=["pso", "gp"], spaces=["rules"], budgets=[40])
    assert c.box() == {"kp_bounds": [0.0, 8000.0], "kd_bounds": [0.0, 250.0], "rule_bounds": [0.5, 2.0]}
    assert c.cost_fields() == {"metric": "IAE", "effort_weight": 0.0, "torque_rate_weight": 1e-7}
    assert c.requirements() is None and c.tested() == ["idbo"]
    pops = {"pso": 10, "gp": get_algorithm("gp").params()["pop_size"]}
    with pytest.raises(ConfigError, match=r"comparison.budgets = \[40\]: gp needs at least \d+ simulations"):
        c.check_budgets(template, 6, pops.get)
    ComparisonSection(algorithms=["pso", "random"], spaces=["shared"], budgets=[20]).check_budgets(
        template, 6, {"pso": 10, "random": 10}.get
    )
    d = DeployableComparisonSection(references=["idbo-tuning", "idbo"])
    assert d.tested() == ["idbo", "idbo-tuning"] and d.requirements().describe()
    assert d.box()["kp_bounds"] is None


def test_grid_progress_names_its_cell_coordinates():
    p = GridProgress(3, 8, {"space": "shared", "budget": 60}, 1, 0.5, 0.4, True, False)
    assert (p.space, p.budget, p.run, p.best) == ("shared", 60, 1, 0.4)
    with pytest.raises(AttributeError):
        _ = p.handling
