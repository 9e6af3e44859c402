"""The optimiser figures (paper Fig. 3, 4, 5) are drawn from the data they claim to show."""

from __future__ import annotations

import numpy as np

from armtune.optim import minimize
from armtune.optim.dbo import sine_factor
from armtune.optim.init import good_point_population
from armtune.plotting.optim import (
    plot_best_cost,
    plot_convergence,
    plot_convergence_factors,
    plot_initial_populations,
    plot_result,
    plot_simulation_curves,
)
from armtune.problems import get_problem


def test_fig3_shows_the_good_point_set_and_a_random_population(tmp_path):
    fig = plot_initial_populations(tmp_path / "fig3.png", n=100)
    assert (tmp_path / "fig3.png").stat().st_size > 5000
    left, right = fig.axes
    pts = left.collections[0].get_offsets()
    np.testing.assert_allclose(pts, good_point_population(100, np.zeros(2), np.ones(2)))
    assert right.collections[0].get_offsets().shape == (100, 2)


def test_fig4_curves_are_the_factors(tmp_path):
    fig = plot_convergence_factors(tmp_path / "fig4.png", ks=(1.2, 2.0))
    lines = fig.axes[0].get_lines()
    x, y = lines[1].get_data()
    np.testing.assert_allclose(y, sine_factor(np.asarray(x), 1.2))
    np.testing.assert_allclose(lines[0].get_data()[1], 1 - np.asarray(x))
    assert "paper" in lines[1].get_label()


def test_fig5_medians_and_result_plot(tmp_path):
    p = get_problem("three-bar-truss")
    runs = [minimize(p, "gwo", rng=np.random.default_rng(s), max_evals=600) for s in range(3)]
    fig = plot_convergence(
        {"three-bar-truss": {"gwo": runs}}, tmp_path / "fig5.png", optima={"three-bar-truss": p.f_opt}
    )
    x, y = fig.axes[0].get_lines()[0].get_data()
    last = np.median([r.best_at(x[-1]) for r in runs])
    assert y[-1] == last - p.f_opt and fig.axes[0].get_yscale() == "log"
    fig = plot_result(runs[0], path=tmp_path / "one.png")
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_data()[1], runs[0].history_evals)
    assert (tmp_path / "one.png").exists() and (tmp_path / "fig5.png").exists()


def test_simulation_curves_are_the_medians_of_the_runs(tmp_path):
    p = get_problem("three-bar-truss")
    runs = {
        a: [minimize(p, a, rng=np.random.default_rng(s), max_evals=300, handling="death") for s in range(3)]
        for a in ("gwo", "pso")
    }
    fig = plot_simulation_curves({"budget 300": runs}, tmp_path / "c.png", title="t")
    ax = fig.axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log" and (tmp_path / "c.png").exists()
    assert [line.get_label() for line in ax.get_lines()] == ["gwo", "pso"]
    for line, alg in zip(ax.get_lines(), ("gwo", "pso"), strict=True):
        x, y = line.get_data()
        assert x[-1] == 300
        np.testing.assert_allclose(y, np.median([r.best_at(x, "f") for r in runs[alg]], axis=0))


def test_best_cost_is_a_step_curve_of_the_given_points(tmp_path):
    evals, best = np.array([30, 60, 90]), np.array([3.0, 2.0, 1.5])
    path = plot_best_cost(evals, best, tmp_path / "c.png", label="gwo", extra_formats=("svg",))
    assert path == tmp_path / "c.png" and path.stat().st_size > 5000
    svg = (tmp_path / "c.svg").read_text()
    assert "gwo" in svg and "simulations (objective evaluations)" in svg
