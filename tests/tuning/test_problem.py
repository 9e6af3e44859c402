"""The tuning bridge: gain vectors to batched simulations to costs, any optimiser, resumable."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
from armtune.errors import OptimizationError, ResultsError
from armtune.sim.scenario import ScenarioConfig
from armtune.tuning.problem import Cost, GainSpace, TuningProblem, tune


def test_gain_space_decodes_shared_and_per_joint():
    shared = GainSpace(ComputedTorquePD())
    assert shared.dim(6) == 2 and shared.names(6) == ("kp", "kd")
    c = shared.decode(np.array([120.0, 30.0]), 6)
    assert isinstance(c, ComputedTorquePD) and c.kp == 120.0 and c.kd == 30.0
    per = GainSpace(CascadePD(model_state="measured"), per_joint=True, kp_bounds=(1.0, 50.0))
    lo, hi = per.bounds(6)
    np.testing.assert_array_equal(lo, [1.0] * 6 + [0.0] * 6)
    np.testing.assert_array_equal(hi, [50.0] * 6 + [200.0] * 6)
    x = np.arange(1.0, 13.0)
    c = per.decode(x, 6)
    assert c.model_state == "measured"
    np.testing.assert_array_equal(c.gains(6)[0], x[:6])
    np.testing.assert_array_equal(c.gains(6)[1], x[6:])
    with pytest.raises(OptimizationError, match="12 entries"):
        per.decode(np.zeros(2), 6)


def test_problem_cost_equals_direct_simulation(scenario):
    space = GainSpace(ComputedTorquePD())
    problem = TuningProblem(scenario, space, Cost("IAE_sum", effort_weight=1e-4, saturation_weight=2.0))
    X = np.array([[100.0, 20.0], [150.0, 60.0], [30.0, 5.0]])
    f, G = problem.evaluate(X)
    assert G.shape == (3, 0)
    res = scenario.simulate([ComputedTorquePD(kp=k, kd=d) for k, d in X])
    expected = res.metric("IAE_sum") + 1e-4 * res.metric("effort_sq") + 2.0 * res.saturation_time.sum(1)
    np.testing.assert_allclose(f, expected, rtol=1e-14)
    assert problem.simulations == 3
    problem.evaluate(X[:2])
    assert problem.simulations == 3  # known rows are not simulated again


def test_diverging_candidates_cost_inf_and_the_run_goes_on(scenario):
    strict = scenario.with_options(error_bound=0.1)
    space = GainSpace(IndependentJointPD(), kp_bounds=(0.0, 400.0), kd_bounds=(0.0, 20.0))
    problem = TuningProblem(strict, space)
    f, _ = problem.evaluate(np.array([[300.0, 10.0], [0.0, 0.0]]))
    assert np.isfinite(f[0]) and np.isinf(f[1])
    assert problem.failures == 1
    res = tune(strict, space, rng=np.random.default_rng(3), population=8, iterations=2)
    assert np.isfinite(res.cost)
    assert res.optimizer.n_evals == 24


@pytest.mark.parametrize("algorithm", ["idbo", "gwo", "de", "cmaes"])
def test_any_optimizer_tunes_and_reports_the_true_cost(scenario, algorithm):
    space = GainSpace(ComputedTorquePD())
    res = tune(
        scenario, space, rng=np.random.default_rng(11), algorithm=algorithm, population=8, max_evals=40
    )
    again = Cost()(scenario.simulate([res.controller]))[0]
    assert res.cost == pytest.approx(again, rel=1e-14)
    evals, best = res.convergence()
    assert np.all(np.diff(best) <= 0) and np.all(np.diff(evals) > 0)
    assert res.optimizer.n_evals <= 40
    baseline = Cost()(scenario.simulate([ComputedTorquePD(kp=25.0, kd=10.0)]))[0]
    assert res.cost < baseline


def test_same_seed_same_tuning_and_resume_is_bit_identical(scenario, tmp_path):
    space = GainSpace(ComputedTorquePD(), per_joint=True)
    kwargs = dict(population=6, iterations=4, seed=21)
    full = tune(scenario, space, rng=np.random.default_rng(21), **kwargs)
    again = tune(scenario, space, rng=np.random.default_rng(21), **kwargs)
    np.testing.assert_array_equal(full.x, again.x)
    other = tune(scenario, space, rng=np.random.default_rng(22), **kwargs)
    assert not np.array_equal(full.x, other.x)

    ckpt = tmp_path / "tuning.json"
    stopped = tune(
        scenario,
        space,
        rng=np.random.default_rng(21),
        checkpoint=ckpt,
        callback=lambda info: info.iteration >= 2,
        **kwargs,
    )
    assert stopped.optimizer.n_iters < 4
    resumed = tune(scenario, space, rng=np.random.default_rng(21), checkpoint=ckpt, resume=True, **kwargs)
    np.testing.assert_array_equal(resumed.x, full.x)
    assert resumed.cost == full.cost
    np.testing.assert_array_equal(resumed.optimizer.history.iter_f, full.optimizer.history.iter_f)
    assert resumed.simulations_here < full.simulations_here == full.simulations
    assert (resumed.simulations, resumed.failures) == (full.simulations, full.failures)
    with pytest.raises(ResultsError, match=r"optimizer differs \(iterations 4 -> 5\)"):
        tune(
            scenario,
            space,
            rng=np.random.default_rng(21),
            checkpoint=ckpt,
            resume=True,
            population=6,
            iterations=5,
            seed=21,
        )
    with pytest.raises(ResultsError, match="no checkpoint"):
        tune(
            scenario,
            space,
            rng=np.random.default_rng(21),
            checkpoint=tmp_path / "none.json",
            resume=True,
            **kwargs,
        )


def test_bad_cost_and_budget():
    with pytest.raises(OptimizationError, match="unknown cost metric"):
        Cost("MSE")
    with pytest.raises(OptimizationError, match="non-negative"):
        Cost(effort_weight=-1.0)


def test_rule_levels_can_be_tuned_and_stay_symmetric(scenario):
    from armtune.control.fuzzy_pd import FuzzyPD
    from armtune.control.rules import SchedulerRules

    cells = SchedulerRules.symmetric_cells(5)
    assert len(cells) == 12 and (2, 2) not in cells
    fz = FuzzyPD(ComputedTorquePD(), rules="critical", e_max=0.01, de_max=0.1)
    space = GainSpace(fz, tune_rules=True)
    assert space.dim(6) == 2 + 24
    assert space.names(6)[2] == "kp[NL,NL]"
    x = np.r_[150.0, 30.0, np.linspace(0.5, 2.0, 24)]
    c = space.decode(x, 6)
    for table in (c.rules.kp, c.rules.kd):
        np.testing.assert_array_equal(table, table[::-1, ::-1])
        assert table[2, 2] == 1.0
    assert c.rules.kp[0, 0] == 0.5 and c.rules.kd[cells[-1]] == 2.0
    assert c.kp == 150.0 and c.kd == 30.0
    res = tune(scenario, space, rng=np.random.default_rng(4), population=6, iterations=1)
    assert res.optimizer.n_evals == 12 and np.isfinite(res.cost)
    with pytest.raises(OptimizationError, match="FuzzyPD"):
        GainSpace(ComputedTorquePD(), tune_rules=True)
    with pytest.raises(OptimizationError, match="not a box"):
        GainSpace(ComputedTorquePD(), kp_bounds=(10.0, 1.0))


@pytest.fixture(scope="module")
def short_config():
    """The Table 4 scenario on a 2 s circle (fast enough to tune in a test)."""
    return ScenarioConfig.model_validate({"motion": {"duration": 6.0, "n_via": 7}})


def _stop_early(scn, tmp_path, **kw):
    space = GainSpace(ComputedTorquePD())
    return tune(
        scn,
        space,
        rng=np.random.default_rng(2),
        population=4,
        iterations=3,
        seed=2,
        checkpoint=tmp_path / "ckpt.json",
        callback=lambda info: info.iteration >= 1,
        **kw,
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"disturbance": {"seed": 3}}, "scenario differs (disturbance seed 0 -> 3)"),
        ({"plant": {"coulomb": 0.0}}, "scenario differs (plant)"),
        ({"robot": {"armature": 0.04}}, "scenario differs (plant, nominal)"),
        ({"motion": {"n_via": 8}}, "scenario differs (motion)"),
        ({"simulation": {"integrator": "rk4_sdirk2"}}, "scenario differs (simulation)"),
    ],
)
def test_resume_against_another_scenario_names_what_differs(short_config, tmp_path, change, message):
    base = short_config.build()
    _stop_early(base, tmp_path)
    other = ScenarioConfig.model_validate(
        {k: v | change.get(k, {}) for k, v in short_config.model_dump().items()}
    ).build()
    with pytest.raises(ResultsError) as err:
        _stop_early(other, tmp_path, resume=True)
    assert message in str(err.value) and str(tmp_path / "ckpt.json") in str(err.value)
    again = _stop_early(short_config.build(), tmp_path, resume=True)
    assert np.isfinite(again.cost)


def test_resume_against_another_cost_or_space_is_refused(short_config, tmp_path):
    scn = short_config.build()
    _stop_early(scn, tmp_path)
    with pytest.raises(ResultsError, match=r"cost differs \(metric 'IAE' -> 'ISE'\)"):
        _stop_early(scn, tmp_path, resume=True, cost=Cost("ISE"))
    with pytest.raises(ResultsError, match="space differs"):
        tune(
            scn,
            GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 100.0)),
            rng=np.random.default_rng(2),
            population=4,
            iterations=3,
            seed=2,
            checkpoint=tmp_path / "ckpt.json",
            resume=True,
        )
    with pytest.raises(ResultsError, match=r"space differs .*template_digest"):
        tune(
            scn,
            GainSpace(ComputedTorquePD(model_state="measured")),
            rng=np.random.default_rng(2),
            population=4,
            iterations=3,
            seed=2,
            checkpoint=tmp_path / "ckpt.json",
            resume=True,
        )


def test_checkpoint_of_an_older_armtune_is_refused(short_config, tmp_path):
    import json

    (tmp_path / "ckpt.json").write_text(json.dumps({"meta": {"algorithm": "idbo"}, "costs": {}}))
    with pytest.raises(ResultsError, match="older armtune, without the scenario's fingerprint"):
        _stop_early(short_config.build(), tmp_path, resume=True)


def test_checkpoint_of_an_earlier_solver_revision_is_refused(short_config, tmp_path):
    import json

    scn = short_config.build()
    _stop_early(scn, tmp_path)
    path = tmp_path / "ckpt.json"
    data = json.loads(path.read_text())
    ident = data["meta"]["scenario"]
    assert ident["parts"]["solver"] == "2"
    del ident["parts"]["solver"]  # as written before the revision was recorded
    ident["fingerprint"] = "0" * 64
    path.write_text(json.dumps(data))
    with pytest.raises(ResultsError, match=r"scenario differs \(solver revision 1 -> 2\)"):
        _stop_early(scn, tmp_path, resume=True)


def test_cost_weights_on_torque_rate_and_feedback_effort(scenario):
    res = scenario.simulate([ComputedTorquePD(kp=k, kd=d) for k, d in ((100.0, 20.0), (180.0, 90.0))])
    cost = Cost("IAE", torque_rate_weight=1e-6, feedback_weight=0.5)(res)
    expected = (
        res.metric("IAE") + 1e-6 * res.metric("torque_rate_sq") + 0.5 * res.metric("feedback_effort_sq")
    )
    np.testing.assert_allclose(cost, expected, rtol=1e-14)
    assert np.all(res.metric("torque_rate_sq") > 0) and np.all(res.metric("feedback_effort_sq") > 0)
    assert cost[1] != pytest.approx(Cost("IAE")(res)[1], rel=1e-6)
    np.testing.assert_array_equal(Cost("feedback_effort_sq")(res), res.metric("feedback_effort_sq"))
    for name in ("torque_rate_weight", "feedback_weight"):
        with pytest.raises(OptimizationError, match=name):
            Cost(**{name: -1.0})


def test_gain_space_box_comes_from_the_controller():
    from armtune.control.fuzzy_pd import FuzzyPD

    # the paper's [0, 200]^2 for the computed-torque laws (Table 4's box), the independent-joint PD's own
    assert GainSpace(ComputedTorquePD()).bounds(6)[1].tolist() == [200.0, 200.0]
    assert GainSpace(CascadePD()).kp_bounds == (0.0, 200.0)
    ij = GainSpace(IndependentJointPD())
    assert (ij.kp_bounds, ij.kd_bounds) == ((0.0, 500.0), (0.0, 50.0))
    fz = FuzzyPD(IndependentJointPD(), rules="critical", e_max=0.01, de_max=0.1)
    assert GainSpace(fz).kd_bounds == (0.0, 50.0)
    assert GainSpace(FuzzyPD(ComputedTorquePD(), e_max=0.01, de_max=0.1)).kd_bounds == (0.0, 200.0)
    mixed = GainSpace(IndependentJointPD(), per_joint=True, kd_bounds=(1.0, 2.0))
    lo, hi = mixed.bounds(2)
    assert lo.tolist() == [0.0, 0.0, 1.0, 1.0] and hi.tolist() == [500.0, 500.0, 2.0, 2.0]
