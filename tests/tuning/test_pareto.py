"""Pareto tuning by NSGA-II: fronts against closed forms, determinism, budget, resume, the xArm6 front."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune.cli import app
from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.errors import BudgetError, OptimizationError, ResultsError
from armtune.robot import xarm6
from armtune.sim.scenario import Scenario
from armtune.tuning.pareto import knee_index, non_dominated, pareto_search, tune_pareto
from armtune.tuning.problem import Cost, GainSpace
from armtune.tuning.robust import Robustness

from ..helpers import XARM_STEP, out_and_back_motion

runner = CliRunner()


def zdt1(X: np.ndarray) -> np.ndarray:
    """ZDT1 (Zitzler, Deb and Thiele 2000): the front is f2 = 1 - sqrt(f1), f1 in [0, 1]."""
    f1 = X[:, 0]
    g = 1.0 + 9.0 * X[:, 1:].mean(axis=1)
    return np.c_[f1, g * (1.0 - np.sqrt(f1 / g))]


A, B = np.array([0.2, 0.8, 0.5]), np.array([0.9, 0.1, 0.3])


def quadratic_pair(X: np.ndarray) -> np.ndarray:
    """f1 = |x - a|^2, f2 = |x - b|^2: the Pareto set is the segment [a, b], the front
    sqrt(f1) + sqrt(f2) = |a - b|; candidates with x3 > 0.8 fail (+inf)."""
    F = np.c_[((X - A) ** 2).sum(axis=1), ((X - B) ** 2).sum(axis=1)]
    F[X[:, 2] > 0.8] = np.inf
    return F


def test_zdt1_front_and_knee_match_the_closed_form():
    res = pareto_search(zdt1, np.zeros(4), np.ones(4), rng=np.random.default_rng(0), pop_size=40, n_gen=60)
    f1, f2 = res.F[:, 0], res.F[:, 1]
    gap = f2 - (1.0 - np.sqrt(f1))
    assert gap.min() >= -1e-12  # nothing beats the true front
    assert gap.max() < 0.03 and np.median(gap) < 0.005
    assert f1.min() < 0.01 and f1.max() > 0.99 and np.diff(f1).max() < 0.05  # the whole front, no holes
    # knee: maximise 1 - f1' - f2' with f1' = f1, f2' = 1 - sqrt(f1): sqrt(f1) - f1 -> f1 = 1/4
    np.testing.assert_allclose(res.F[res.knee], [0.25, 0.5], atol=0.03)
    assert res.evaluations == 40 * 61 and res.generations == 60


def test_quadratic_pair_front_knee_and_failures():
    res = pareto_search(
        quadratic_pair, np.zeros(3), np.ones(3), rng=np.random.default_rng(3), pop_size=32, n_gen=40
    )
    D = np.linalg.norm(A - B)
    assert np.all(np.isfinite(res.F)) and res.failures > 0
    excess = np.sqrt(res.F).sum(axis=1) / D - 1.0
    assert excess.min() >= -1e-12 and excess.max() < 0.03 and np.median(excess) < 0.01
    # the Pareto set is the segment from a to b, end to end
    t = (res.x - A) @ (B - A) / D**2
    np.testing.assert_allclose(res.x, A + t[:, None] * (B - A), atol=0.08)
    assert t.min() < 0.02 and t.max() > 0.98
    # knee: f' = (t^2, (1 - t)^2), 1 - f1' - f2' = 2 t (1 - t) is largest at t = 1/2
    np.testing.assert_allclose(res.F[res.knee], [D**2 / 4, D**2 / 4], rtol=0.1)
    assert len(res.F_evaluated) == len(res.X_evaluated) and np.isinf(res.F_evaluated).any()


def test_same_seed_same_front_and_the_callers_generator_is_used():
    kw = {"pop_size": 12, "n_gen": 5}
    rng = np.random.default_rng(7)
    a = pareto_search(zdt1, np.zeros(3), np.ones(3), rng=rng, **kw)
    b = pareto_search(zdt1, np.zeros(3), np.ones(3), rng=np.random.default_rng(7), **kw)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.F, b.F)
    assert rng.bit_generator.state != np.random.default_rng(7).bit_generator.state
    c = pareto_search(zdt1, np.zeros(3), np.ones(3), rng=np.random.default_rng(8), **kw)
    assert c.x.shape != a.x.shape or not np.array_equal(c.x, a.x)


def test_budget_counts_as_tune_counts():
    calls: list[int] = []

    def counted(X):
        calls.append(len(X))
        return zdt1(X)

    res = pareto_search(
        counted, np.zeros(3), np.ones(3), rng=np.random.default_rng(1), pop_size=10, max_evals=55
    )
    assert res.evaluations == sum(calls) == 50 and calls == [10] * 5 and res.generations == 4
    with pytest.raises(BudgetError, match="max_evals must be an integer of at least pop_size = 10, got 5"):
        pareto_search(zdt1, np.zeros(3), np.ones(3), rng=np.random.default_rng(1), pop_size=10, max_evals=5)
    with pytest.raises(OptimizationError, match="two objectives"):
        pareto_search(zdt1, np.zeros(3), np.ones(3), rng=np.random.default_rng(1), objectives=("a",), n_gen=1)


def test_interrupted_run_resumes_bit_identical(tmp_path):
    ident = {"scenario": {"fingerprint": "analytic"}}
    kw = {"rng": None, "pop_size": 10, "n_gen": 4, "meta": {**ident, "optimizer": {"problem": "quadratic"}}}
    full = pareto_search(quadratic_pair, np.zeros(3), np.ones(3), **{**kw, "rng": np.random.default_rng(5)})
    path = tmp_path / "log.json"
    stopped = pareto_search(
        quadratic_pair,
        np.zeros(3),
        np.ones(3),
        **{**kw, "rng": np.random.default_rng(5)},
        checkpoint=path,
        callback=lambda p: p.generation == 1,
    )
    assert stopped.evaluations == 20
    calls: list[int] = []

    def counted(X):
        calls.append(len(X))
        return quadratic_pair(X)

    resumed = pareto_search(
        counted,
        np.zeros(3),
        np.ones(3),
        **{**kw, "rng": np.random.default_rng(5)},
        checkpoint=path,
        resume=True,
    )
    assert sum(calls) == 30 and resumed.evaluations == 50
    assert (resumed.simulations, resumed.simulations_here, stopped.simulations) == (50, 30, 20)
    assert resumed.failures == full.failures > 0
    np.testing.assert_array_equal(resumed.x, full.x)
    np.testing.assert_array_equal(resumed.F, full.F)
    with pytest.raises(ResultsError, match="optimizer differs \\(problem 'quadratic' -> 'zdt1'\\)"):
        pareto_search(
            zdt1,
            np.zeros(3),
            np.ones(3),
            **{**kw, "rng": np.random.default_rng(5), "meta": {**ident, "optimizer": {"problem": "zdt1"}}},
            checkpoint=path,
            resume=True,
        )


def test_non_dominated_and_knee_on_hand_fronts():
    F = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0], [1.0, 6.0]])
    np.testing.assert_array_equal(non_dominated(F), [0, 1, 3, 4])
    front = np.array([[0.0, 10.0], [1.0, 4.0], [4.0, 1.0], [10.0, 0.0]])
    # normalised: (0, 1), (0.1, 0.4), (0.4, 0.1), (1, 0); distances 0, 0.5, 0.5, 0 -> tie to lower f1
    assert knee_index(front) == 1
    assert knee_index(np.array([[0.0, 10.0], [3.0, 2.0], [2.0, 4.0], [10.0, 0.0]])) == 1
    assert knee_index(np.array([[2.0, 3.0]])) == 0


@pytest.fixture(scope="module")
def scenario():
    """A 2 s xArm6 motion with the paper disturbance and unmodelled friction."""
    arm = xarm6(armature=0.05)
    motion = out_and_back_motion(arm.configurations["ready"], XARM_STEP, 2.0)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))
    plant = arm.replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 1.0))
    return Scenario(plant, arm, motion, dist, seeds={"disturbance": 0})


@pytest.mark.parametrize("second", ["torque_rate_sq", "feedback_effort_sq"])
def test_xarm6_front_objectives_are_resimulations_of_its_gains(scenario, second, tmp_path):
    space = GainSpace(ComputedTorquePD())
    res = tune_pareto(scenario, space, ("IAE", second), rng=np.random.default_rng(1), pop_size=8, n_gen=1)
    assert len(res.F) >= 2 and res.evaluations == 16 and res.simulations == 16
    assert res.objectives == ("IAE", second) and res.units[0] == "rad s"
    for x, f, ctrl in zip(res.x, res.F, res.controllers, strict=True):
        alone = scenario.simulate([space.decode(x, 6)])
        assert (alone.metric("IAE")[0], alone.metric(second)[0]) == (f[0], f[1])
        assert ctrl.describe() == space.decode(x, 6).describe()
    # the knee is a point of the front, and no evaluated candidate dominates it
    knee = res.F[res.knee]
    E = res.F_evaluated
    assert not np.any(np.all(E <= knee, axis=1) & np.any(E < knee, axis=1))
    assert np.all(np.diff(res.F[:, 0]) >= 0) and np.all(np.diff(res.F[:, 1]) <= 0)
    frame = res.to_frame()
    assert list(frame.columns) == ["kp", "kd", "IAE", second, "knee", "controller"]
    assert frame["knee"].sum() == 1 and frame["knee"].iloc[res.knee]
    assert frame.attrs["units"]["IAE"] == "rad s"
    fig = res.plot(tmp_path / "front.png")
    assert (tmp_path / "front.png").stat().st_size > 10_000
    ax = fig.axes[0]
    assert ax.get_xlabel() == "IAE [rad s]" and second in ax.get_ylabel() and "[N^2 m^2" in ax.get_ylabel()


def test_xarm6_robust_front_is_the_mean_over_draws(scenario):
    space = GainSpace(ComputedTorquePD())
    rob = Robustness(draws=2, mass_spread=0.1, seed=0, risk="mean")
    res = tune_pareto(scenario, space, rng=np.random.default_rng(2), pop_size=6, n_gen=0, robust=rob)
    assert res.simulations == 12 and res.robustness == rob
    from armtune.tuning.robust import RobustScenario

    rs = RobustScenario(scenario, rob)
    for x, f in zip(res.x, res.F, strict=True):
        per = [rs.draw(k).simulate([space.decode(x, 6)]) for k in range(2)]
        np.testing.assert_allclose(
            f, [sum(r.metric(m)[0] for r in per) / 2 for m in ("IAE", "torque_rate_sq")], rtol=1e-12
        )
    with pytest.raises(OptimizationError, match="the two objectives are the same"):
        tune_pareto(scenario, space, ("IAE", Cost("IAE")), rng=np.random.default_rng(2), pop_size=6, n_gen=0)


def test_cli_tune_pareto_writes_front_and_the_report_shows_it(tmp_path):
    args = [
        "tune",
        "--controller",
        "pd",
        "--pareto",
        "--budget",
        "8",
        "--population",
        "4",
        "--out",
        str(tmp_path),
    ]
    res = runner.invoke(app, [*args, "--objectives", "IAE,feedback_effort_sq"])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "pareto.json").read_text())
    assert data["objectives"] == ["IAE", "feedback_effort_sq"] and data["evaluations"] == 8
    front = np.array([[p["objectives"]["IAE"], p["objectives"]["feedback_effort_sq"]] for p in data["front"]])
    assert knee_index(front) == data["knee"] and len(non_dominated(front)) == len(front)
    import pandas as pd

    csv = pd.read_csv(tmp_path / "pareto.csv")
    np.testing.assert_array_equal(csv[["IAE", "feedback_effort_sq"]].to_numpy(), front)
    assert (tmp_path / "pareto.png").stat().st_size > 10_000
    again = runner.invoke(app, [*args, "--objectives", "IAE,feedback_effort_sq", "--resume"])
    assert again.exit_code == 0, again.output
    assert json.loads((tmp_path / "pareto.json").read_text())["front"] == data["front"]
    other = runner.invoke(app, [*args, "--objectives", "IAE,torque_rate_sq", "--resume"])
    assert other.exit_code == 2 and "cost differs" in " ".join(other.output.split())
    other = runner.invoke(app, [*args, "--objectives", "IAE,feedback_effort_sq", "--resume", "--robust", "2"])
    assert other.exit_code == 2 and "robust differs" in " ".join(other.output.split())
    report = runner.invoke(app, ["report", str(tmp_path)])
    assert report.exit_code == 0, report.output
    assert '<img src="pareto.png" alt="pareto.png">' in (tmp_path / "report.html").read_text()
    bad = runner.invoke(app, [*args, "--objectives", "IAE,speed"])
    assert (
        bad.exit_code == 2 and "unknown cost metric 'speed'" in bad.output and "Traceback" not in bad.output
    )
