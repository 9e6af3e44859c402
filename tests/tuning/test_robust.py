"""Robust costs: the mean and CVaR over K disturbance and mass-mismatch draws, in one batch."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune.analysis.risk import risk_measure, tail_weights
from armtune.cli import app
from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.errors import OptimizationError, ResultsError
from armtune.robot import xarm6
from armtune.robot.mismatch import mass_mismatch_models
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import Cost, GainSpace, TuningProblem, tune
from armtune.tuning.robust import Robustness, RobustScenario

from ..helpers import XARM_STEP, out_and_back_motion

runner = CliRunner()


@pytest.fixture(scope="module")
def scenario():
    """A 2 s xArm6 motion with the paper disturbance (seed 0) and unmodelled friction."""
    arm = xarm6(armature=0.05)
    motion = out_and_back_motion(arm.configurations["ready"], XARM_STEP, 2.0)
    dist = make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))
    plant = arm.replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 1.0))
    return Scenario(plant, arm, motion, dist, seeds={"disturbance": 0})


def _ru_cvar(c: np.ndarray, alpha: float) -> float:
    """Rockafellar-Uryasev: min over v of v + E[(c - v)^+] / (1 - alpha); the minimum of this convex
    piecewise-linear function lies at one of the samples."""
    return min(v + np.mean(np.maximum(c - v, 0.0)) / (1.0 - alpha) for v in c)


@pytest.mark.parametrize("K", [1, 4, 7, 10])
@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.6, 0.9, 0.95])
def test_cvar_is_the_rockafellar_uryasev_minimum_and_above_the_mean(K, alpha):
    c = np.random.default_rng(K).lognormal(size=K)
    cvar = float(risk_measure(c, "cvar", alpha))
    assert cvar == pytest.approx(_ru_cvar(c, alpha), rel=1e-12)
    assert cvar >= float(risk_measure(c, "mean")) - 1e-15
    assert float(risk_measure(c, "mean")) == pytest.approx(np.mean(c), rel=1e-15)
    w = tail_weights(K, alpha)
    assert w.sum() == pytest.approx(1.0, rel=1e-15) and np.all(w >= 0)


def test_risk_of_failed_draws_and_a_single_draw():
    c = np.array([[1.0, 2.0, np.inf], [1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(risk_measure(c, "mean"), [np.inf, 2.0])
    assert risk_measure(c, "cvar", 0.5)[0] == np.inf
    assert risk_measure(c, "cvar", 0.5)[1] == pytest.approx((3.0 + 0.5 * 2.0) / 1.5, rel=1e-15)
    x = np.array([0.1234567891234])
    assert risk_measure(x, "cvar", 0.9) == x[0] and risk_measure(x, "mean") == x[0]
    with pytest.raises(OptimizationError, match="unknown risk 'max'"):
        risk_measure(c, "max")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"draws": 0}, "draws must be a positive integer, got 0"),
        ({"mass_spread": 1.0}, r"mass_spread must be in \[0, 1\), got 1.0"),
        ({"alpha": 1.0}, r"alpha must be in \[0, 1\), got 1.0"),
        ({"risk": "worst"}, "unknown risk 'worst'; use one of mean, cvar"),
        ({"preset": "storm"}, "preset 'storm' is not a disturbance preset"),
        ({"seed": -1}, "seed must be a non-negative integer, got -1"),
    ],
)
def test_bad_robustness_is_refused(kwargs, match):
    with pytest.raises(OptimizationError, match=match):
        Robustness(**kwargs)


@pytest.mark.parametrize(("risk", "alpha"), [("mean", 0.9), ("cvar", 0.5), ("cvar", 0.6)])
def test_robust_cost_equals_the_risk_of_k_separate_simulations(scenario, risk, alpha):
    K, spread, seed = 4, 0.3, 3
    rob = Robustness(draws=K, mass_spread=spread, preset="paper", seed=seed, risk=risk, alpha=alpha)
    space = GainSpace(ComputedTorquePD())
    X = np.array([[60.0, 15.0], [150.0, 120.0], [20.0, 5.0]])
    problem = TuningProblem(scenario, space, Cost("IAE"), robust=rob)
    robust_cost = problem.evaluate(X)[0]
    assert problem.simulations == len(X) * K
    # by hand: the documented draws, built here, each simulated on its own
    plants = mass_mismatch_models(scenario.plant, np.random.SeedSequence(seed).spawn(K), spread=spread)
    dist = make_disturbance("paper", T=2001, n=6, dt=1e-3, rng=np.random.default_rng(seed), batch=K)
    per_draw = np.empty((len(X), K))
    for k in range(K):
        draw = scenario.replace(plant=plants[k], disturbance=dist.select(k))
        for i, x in enumerate(X):
            per_draw[i, k] = draw.simulate([space.decode(x, 6)]).metric("IAE")[0]
    assert np.ptp(per_draw, axis=1).min() > 1e-3 * per_draw.min()  # the draws matter
    if risk == "mean":
        expected = per_draw.sum(axis=1) / K
    else:
        expected = np.array([_ru_cvar(c, alpha) for c in per_draw])
        assert np.all(robust_cost > per_draw.mean(axis=1))
    np.testing.assert_allclose(robust_cost, expected, rtol=1e-12, atol=0)
    if risk == "cvar" and alpha == 0.5:
        np.testing.assert_allclose(robust_cost, np.sort(per_draw, axis=1)[:, 2:].mean(axis=1), rtol=1e-12)


@pytest.mark.parametrize("risk", ["mean", "cvar"])
def test_one_draw_without_spread_is_the_plain_cost_bit_for_bit(scenario, risk):
    space = GainSpace(ComputedTorquePD())
    X = np.array([[60.0, 15.0], [150.0, 120.0], [0.0, 0.0]])
    cost = Cost("IAE", torque_rate_weight=1e-6)
    plain = TuningProblem(scenario, space, cost).evaluate(X)[0]
    rob = Robustness(draws=1, mass_spread=0.0, preset="paper", seed=0, risk=risk, alpha=0.9)
    robust = TuningProblem(scenario, space, cost, robust=rob).evaluate(X)[0]
    assert np.all(np.isfinite(plain[:2]))
    np.testing.assert_array_equal(robust, plain)


def test_robust_tune_resumes_and_its_checkpoint_names_k_alpha_and_seed(scenario, tmp_path):
    space = GainSpace(ComputedTorquePD())
    rob = Robustness(draws=2, mass_spread=0.1, seed=1, risk="cvar", alpha=0.5)
    kw = {"algorithm": "gwo", "population": 4, "iterations": 1, "cost": Cost("IAE"), "seed": 2}
    path = tmp_path / "ck.json"
    first = tune(scenario, space, rng=np.random.default_rng(2), checkpoint=path, robust=rob, **kw)
    logged = json.loads(path.read_text())
    assert first.simulations == 2 * len(logged["costs"]) and first.as_dict()["robust"]["draws"] == 2
    meta = logged["meta"]["robust"]
    assert (meta["draws"], meta["alpha"], meta["seed"], meta["risk"]) == (2, 0.5, 1, "cvar")
    again = tune(
        scenario, space, rng=np.random.default_rng(2), checkpoint=path, resume=True, robust=rob, **kw
    )
    assert again.simulations_here == 0 and again.simulations == first.simulations and again.cost == first.cost
    np.testing.assert_array_equal(again.x, first.x)
    for other, what in (
        (Robustness(draws=3, mass_spread=0.1, seed=1, risk="cvar", alpha=0.5), "draws 2 -> 3"),
        (Robustness(draws=2, mass_spread=0.1, seed=1, risk="cvar", alpha=0.8), "alpha 0.5 -> 0.8"),
        (Robustness(draws=2, mass_spread=0.1, seed=4, risk="cvar", alpha=0.5), "seed 1 -> 4"),
        (None, "robust differs"),
    ):
        with pytest.raises(ResultsError, match="robust differs") as err:
            tune(
                scenario,
                space,
                rng=np.random.default_rng(2),
                checkpoint=path,
                resume=True,
                robust=other,
                **kw,
            )
        assert what in str(err.value)


def test_robust_scenario_batches_p_times_k_candidates(scenario):
    rs = RobustScenario(scenario, Robustness(draws=3, mass_spread=0.2, seed=5))
    ctrls = [ComputedTorquePD(kp=80.0, kd=30.0), ComputedTorquePD(kp=120.0, kd=60.0)]
    res = rs.simulate(ctrls)
    assert res.batch == 6 and res.disturbance.batch_size == 6
    iae = res.metric("IAE").reshape(2, 3)
    for k in range(3):
        alone = rs.draw(k).simulate(ctrls).metric("IAE")
        np.testing.assert_array_equal(iae[:, k], alone)
    masses = np.array([p.masses for p in rs.plants])
    assert np.all(np.abs(masses / scenario.plant.masses - 1.0) <= 0.2) and np.ptp(masses[:, 0]) > 0


def test_cli_tune_robust_writes_draw_costs_and_the_report_shows_them(tmp_path):
    args = ["tune", "--controller", "pd", "--budget", "8", "--population", "4", "--out", str(tmp_path)]
    res = runner.invoke(
        app, [*args, "--robust", "2", "--risk", "cvar", "--alpha", "0.5", "--mass-spread", "0.1"]
    )
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "tuning.json").read_text())
    assert data["robust"] == {
        "draws": 2,
        "mass_spread": 0.1,
        "preset": "paper",
        "seed": 0,
        "risk": "cvar",
        "alpha": 0.5,
    }
    logged = json.loads((tmp_path / "checkpoint.json").read_text())["costs"]
    assert data["simulations"] == 2 * len(logged) and len(logged) <= data["evaluations"] <= 8
    rows = (tmp_path / "robust.csv").read_text().split()
    costs = np.array([float(r.split(",")[1]) for r in rows[1:]])
    # the tuned cost is the CVaR_0.5 of its two draws: the worse one
    assert len(costs) == 2 and data["cost"] == pytest.approx(costs.max(), rel=1e-12)
    assert (tmp_path / "robust.png").stat().st_size > 10_000
    report = runner.invoke(app, ["report", str(tmp_path)])
    assert report.exit_code == 0, report.output
    page = (tmp_path / "report.html").read_text()
    assert '<img src="robust.png" alt="robust.png">' in page
    bad = runner.invoke(app, [*args, "--robust", "2", "--alpha", "1.5"])
    assert bad.exit_code == 2 and "alpha must be in [0, 1), got 1.5" in " ".join(bad.output.split())
    assert "Traceback" not in bad.output
