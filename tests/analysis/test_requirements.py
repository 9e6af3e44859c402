"""Margin requirements: their shortfalls, the loops they check, and the tuner that must meet them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtune.analysis.margins import Margins, margins_of
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.analysis.stability import LoopParameters, linearise
from armtune.control import ComputedTorquePD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import OptimizationError
from armtune.robot import xarm6
from armtune.tuning import DEFAULT_ALGORITHM, DEFAULT_REQUIREMENTS, GainSpace, TuningProblem, tune
from armtune.tuning.robust import Robustness

from ..helpers import REALISTIC_SENSING, out_and_back_scenario, panda_scenario

SENSING = REALISTIC_SENSING


@pytest.fixture(scope="module")
def scenario():
    arm = xarm6(armature=0.05)
    plant = xarm6(armature=0.05, friction=True).replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 0.05))
    step = np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5])
    sc = out_and_back_scenario(arm, plant, arm.configurations["ready"], step)
    return sc.with_options(sensing=SENSING)


def _margins(pm, gm, stable, **extra) -> Margins:
    pm = np.asarray(pm, float)
    nan = np.full(pm.shape, np.nan)
    return Margins(pm, np.asarray(gm, float), nan, nan, np.asarray(stable, bool), **extra)


def test_defaults_and_bad_values_name_the_field():
    r = Requirements()
    assert (r.phase_margin_min, r.gain_margin_min, r.mode) == (45.0, 6.0, "constraint")
    assert r.names == ("stable", "phase_margin", "gain_margin")
    assert Requirements(disk_margin_min=0.5, ms_max=1.6).names[-2:] == ("disk_margin", "ms")
    assert DEFAULT_REQUIREMENTS == r and DEFAULT_ALGORITHM == "idbo-tuning"
    for kwargs, field in [
        ({"phase_margin_min": 200.0}, "phase_margin_min"),
        ({"gain_margin_min": -1.0}, "gain_margin_min"),
        ({"disk_margin_min": 2.5}, "disk_margin_min"),
        ({"ms_max": 0.9}, "ms_max"),
        ({"mode": "soft"}, "mode"),
        ({"penalty_weight": 0.0}, "penalty_weight"),
    ]:
        with pytest.raises(OptimizationError, match=field):
            Requirements(**kwargs)


def test_shortfalls_by_hand():
    r = Requirements(phase_margin_min=45.0, gain_margin_min=6.0, ms_max=1.5)
    # two candidates x two joints x two loops; GM as ratios (2 = 6.02 dB, 0.25 = -12.04 dB)
    pm = [[[50.0, 60.0], [40.0, 70.0]], [[50.0, 46.0], [90.0, np.inf]]]
    gm = [[[2.0, 4.0], [0.25, 3.0]], [[1.5, np.inf], [4.0, 4.0]]]
    stable = [[[True, True], [True, False]], [[True, True], [True, True]]]
    ms = np.array([[[1.2, 1.3], [1.6, 1.1]], [[1.4, 1.4], [1.2, 1.0]]])
    m = _margins(pm, gm, stable, sensitivity_peak=ms)
    g = r.violations(m, joint_axis=1)
    db = 20 * np.log10([2.0, 1.5])
    # the first candidate's joint 2 has an unstable loop: it counts with PM -180 deg and GM 0 dB
    np.testing.assert_allclose(g[0], [0.5, 225 / 45, 1.0, 0.1 / 1.5], rtol=1e-12)
    # the second candidate: joint 1 short of GM, everything else met (largest negative shortfall)
    np.testing.assert_allclose(g[1], [0.0, -1 / 45, (6 - db[1]) / 6, -0.1 / 1.5], rtol=1e-12)
    worst = Requirements().violations(_margins(pm, gm, np.ones((2, 2, 2), bool)))
    np.testing.assert_allclose(worst[:, 1], [5 / 45, -1 / 45])
    expected = [0.5**2 + 5.0**2 + 1.0 + (0.1 / 1.5) ** 2, ((6 - db[1]) / 6) ** 2]
    np.testing.assert_allclose(r.penalty(g), expected, rtol=1e-12)


def test_loops_are_the_stability_analysis_at_every_case_draw_and_factor_corner(scenario):
    pd = ComputedTorquePD(kp=300.0, kd=30.0)
    loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
    plants = [scenario.plant, scenario.plant.replace(viscous=np.full(6, 2.0))]
    checks = LoopRequirements(Requirements(), scenario, pd, plants)
    m = checks.margins([pd, pd.with_gains(100.0, 20.0)])
    assert m.phase_margin.shape == (2, 1, 2, 6, 3)
    for k, plant in enumerate(plants):
        lin = linearise(plant, scenario.reference, pd, nominal=scenario.nominal)
        ref = margins_of(lin, loop)
        np.testing.assert_array_equal(m.phase_margin[0, 0, k], ref.phase_margin)
        np.testing.assert_array_equal(m.gain_margin[0, 0, k], ref.gain_margin)
    fuzzy = FuzzyPD(pd, rules="critical", e_max=1.0, de_max=1.0)
    levels = fuzzy.rules.levels
    fm = LoopRequirements(Requirements(), scenario, fuzzy).margins([fuzzy])
    assert fm.phase_margin.shape == (1, 4, 1, 6, 3)
    lin = linearise(scenario.plant, scenario.reference, pd, nominal=scenario.nominal)
    corners = [(p, d) for p in (levels[0].min(), levels[0].max()) for d in (levels[1].min(), levels[1].max())]
    for f, (fp, fd) in enumerate(corners):
        ref = margins_of(lin, loop, np.full(6, 300.0 * fp), np.full(6, 30.0 * fd))
        np.testing.assert_allclose(fm.phase_margin[0, f, 0], ref.phase_margin, rtol=1e-12)


@pytest.mark.slow
def test_constraint_mode_gives_the_problem_its_constraints(scenario):
    space = GainSpace(ComputedTorquePD(), per_joint=True, kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    problem = TuningProblem(scenario, space, requirements=Requirements())
    assert problem.n_constraints == 3
    X = np.array([[300.0] * 6 + [35.0] * 6, [2500.0] * 6 + [20.0] * 6])
    f, G = problem.evaluate(X)
    direct = LoopRequirements(Requirements(), scenario, space.template).violations(problem.controllers(X))
    np.testing.assert_array_equal(G, direct)
    assert np.all(G[0] <= 0) and np.any(G[1] > 0)
    soft = TuningProblem(scenario, space, requirements=Requirements(mode="penalty", penalty_weight=2.0))
    f_soft, G_soft = soft.evaluate(X)
    assert soft.n_constraints == 0 and G_soft.shape == (2, 0)
    np.testing.assert_allclose(f_soft, f + 2.0 * np.sum(np.maximum(G, 0) ** 2, axis=1), rtol=1e-14)
    plain = TuningProblem(scenario, space)
    np.testing.assert_array_equal(plain.evaluate(X)[0], f)


def test_tuned_gains_meet_the_requirements_and_resume_bit_identically(scenario, tmp_path):
    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 1500.0), kd_bounds=(0.0, 150.0))
    ckpt = tmp_path / "ckpt.json"
    res = tune(scenario, space, rng=np.random.default_rng(2), population=10, iterations=4, checkpoint=ckpt)
    assert res.requirements == Requirements() and res.feasible
    m = LoopRequirements(Requirements(), scenario, space.template).margins([res.controller])
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
    assert np.all(res.violations <= 0)
    data = json.loads(ckpt.read_text())
    assert data["meta"]["requirements"]["phase_margin_min"] == 45.0 and len(data["constraints"]) > 0
    again = tune(
        scenario,
        space,
        rng=np.random.default_rng(2),
        population=10,
        iterations=4,
        checkpoint=ckpt,
        resume=True,
    )
    np.testing.assert_array_equal(again.x, res.x)
    assert again.simulations_here == 0
    off = tune(scenario, space, rng=np.random.default_rng(2), population=10, iterations=4, requirements=None)
    assert off.requirements is None and off.violations.size == 0 and "requirements" not in off.as_dict()
    assert off.cost <= res.cost  # the unconstrained search is free to trade the margins away


def test_robust_tuning_checks_every_draw(scenario):
    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    rob = Robustness(draws=3, mass_spread=0.2, preset="none", seed=4)
    problem = TuningProblem(scenario, space, robust=rob, requirements=Requirements())
    assert problem.checks is not None and problem.checks.bank.shape == (3, 6, 3)
    plants = problem.robust.plants
    assert len({id(p) for p in plants}) == 3
    X = np.array([[500.0, 40.0]])
    _, G = problem.evaluate(X)
    ctrls = problem.controllers(X)
    per_draw = [
        LoopRequirements(Requirements(), scenario, space.template, [p]).margins(ctrls) for p in plants
    ]
    fields = ("phase_margin", "gain_margin", "gain_crossover", "phase_crossover", "stable")
    joined = Margins(*(np.concatenate([getattr(m, f) for m in per_draw], axis=2) for f in fields))
    np.testing.assert_array_equal(G, Requirements().violations(joined, joint_axis=3))


def test_per_joint_tuning_with_the_defaults_meets_the_margins_off_the_bounds(scenario):
    """The realistic loop leaves PM >= 45 deg up to Kp ~ 600 1/s^2: a box past it, the defaults' search
    (idbo-tuning, the default requirements) ends interior and meets them on every joint and case."""
    space = GainSpace(ComputedTorquePD(), per_joint=True, kp_bounds=(0.0, 1500.0), kd_bounds=(0.0, 150.0))
    res = tune(scenario, space, rng=np.random.default_rng(1), population=30, iterations=15)
    assert res.feasible and res.optimizer.algorithm == DEFAULT_ALGORITHM
    m = LoopRequirements(Requirements(), scenario, space.template).margins([res.controller])
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
    lo, hi = space.bounds(6)
    assert np.min(np.minimum(res.x - lo, hi - res.x) / (hi - lo)) >= 0.02, res.x


@pytest.mark.slow
def test_per_joint_tuning_of_the_panda_with_the_defaults_meets_the_margins():
    sc = panda_scenario(SENSING)
    space = GainSpace(ComputedTorquePD(), per_joint=True, kp_bounds=(0.0, 1500.0), kd_bounds=(0.0, 150.0))
    res = tune(sc, space, rng=np.random.default_rng(1), population=30, iterations=40)
    assert res.feasible
    m = LoopRequirements(Requirements(), sc, space.template).margins([res.controller])
    assert m.phase_margin.shape == (1, 1, 1, 7, 3)
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
    lo, hi = space.bounds(sc.nominal.n)
    assert np.min(np.minimum(res.x - lo, hi - res.x) / (hi - lo)) >= 0.02, res.x


def test_pareto_front_holds_only_candidates_that_meet_the_requirements(scenario):
    from armtune.tuning import tune_pareto

    space = GainSpace(ComputedTorquePD(), kp_bounds=(0.0, 3000.0), kd_bounds=(0.0, 150.0))
    res = tune_pareto(
        scenario, space, ("IAE", "torque_rate_sq"), rng=np.random.default_rng(3), pop_size=10, n_gen=3
    )
    checks = LoopRequirements(Requirements(), scenario, space.template)
    evaluated = checks.violations([space.decode(x, 6) for x in res.X_evaluated])
    assert np.any(evaluated > 0) and len(res.F) >= 1  # the box holds candidates that miss them
    front = checks.violations(list(res.controllers))
    assert np.all(front <= 0)
    free = tune_pareto(
        scenario,
        space,
        ("IAE", "torque_rate_sq"),
        rng=np.random.default_rng(3),
        pop_size=10,
        n_gen=3,
        requirements=None,
    )
    assert np.any(checks.violations(list(free.controllers)) > 0)  # without them the front crosses the bounds
