"""The comparison rows and the recipe's building blocks against independent computations: the box
distance in closed form, the mismatch runs with no mismatch against the scenario's own run, the PD and
scheduler batch against one scheduler per run, the fair rows' equivalent PDs against the recorded gains."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.sim.scenario import ScenarioConfig
from armtune.tuning.recipes import FAIR_ROWS, fair_rows, fuzzy_from_pd_run, pd_fuzzy_runs
from armtune.tuning.rows import bound_distance, mismatch_runs

MOTION = {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 0.5}
SCHEDULER = {"rules": "critical", "quantile": 0.9, "alpha": 0.05}


@pytest.fixture(scope="module")
def cfg():
    return ScenarioConfig.model_validate({"motion": MOTION, "disturbance": {"preset": "none"}})


def test_bound_distance_is_the_nearer_bound_over_the_range():
    box = ((0.0, 8000.0), (0.0, 250.0), (5.0, 150.0))
    np.testing.assert_allclose(bound_distance([4000.0, 25.0, 140.0], box), [0.5, 0.1, 10.0 / 145.0])
    np.testing.assert_allclose(bound_distance([7960.0, 0.0, 5.0], box), [0.005, 0.0, 0.0])


def test_mismatch_runs_without_mismatch_are_the_scenarios_run(cfg):
    scenario = cfg.build()
    rows = {"PD": ComputedTorquePD(kp=100.0, kd=20.0), "stiff": ComputedTorquePD(kp=900.0, kd=60.0)}
    kw = {"count": 3, "seed": 7, "preset": "none", "finish": cfg.plant.apply}
    same = mismatch_runs(scenario, rows, ("IAE", "ISE"), spread=0.0, **kw)
    for name, ctrl in rows.items():
        own = scenario.simulate([ctrl])
        for m in ("IAE", "ISE"):
            np.testing.assert_allclose(same[name][m], np.repeat(own.metric(m), 3), rtol=1e-12)
        np.testing.assert_array_equal(same[name]["ok"], [1.0, 1.0, 1.0])
    spread = mismatch_runs(scenario, rows, ("IAE",), spread=0.3, **kw)
    assert np.ptp(spread["PD"]["IAE"]) > 0.0  # each draw its own plant
    again = mismatch_runs(scenario, rows, ("IAE",), spread=0.3, **kw)
    np.testing.assert_array_equal(again["PD"]["IAE"], spread["PD"]["IAE"])
    assert mismatch_runs(scenario, rows, ("IAE",), spread=0.3, **{**kw, "count": 0}) == {}


def test_pd_fuzzy_runs_are_one_scheduler_per_recorded_run(cfg):
    scenario = cfg.build()
    bases = (ComputedTorquePD(kp=100.0, kd=20.0), ComputedTorquePD(kp=400.0, kd=40.0))
    first, second = pd_fuzzy_runs(scenario, bases, **SCHEDULER)
    for b, base in enumerate(bases):
        fuzzy, run = fuzzy_from_pd_run(scenario, base, **SCHEDULER)
        np.testing.assert_array_equal(first.select(b).q, run.q)
        alone = scenario.simulate([fuzzy])
        np.testing.assert_allclose(second.metric("IAE")[b], alone.metric("IAE")[0], rtol=1e-12)


def test_fair_rows_equivalent_pds_are_the_recorded_average_gains(cfg):
    scenario = cfg.build()
    pd = ComputedTorquePD(kp=100.0, kd=20.0)
    fuzzy, pd_run = fuzzy_from_pd_run(scenario, pd, **SCHEDULER)
    best, tuned = ComputedTorquePD(kp=300.0, kd=30.0), fuzzy.with_gains(200.0, 25.0)
    controllers, runs = fair_rows(scenario, pd, pd_run, fuzzy, best, tuned)
    assert tuple(controllers) == tuple(runs) == FAIR_ROWS
    n = scenario.reference.n
    for row, base, (kp, kd) in (
        ("equivalent PD", "fuzzy-PD", (100.0, 20.0)),
        ("equivalent PD (DBO)", "DBO-fuzzy-PD", (200.0, 25.0)),
    ):
        g = runs[base].gains[0]
        got_kp, got_kd = controllers[row].gains(n)
        np.testing.assert_allclose(got_kp, kp * g[:, 2 * n : 3 * n].mean(axis=0), rtol=1e-14)
        np.testing.assert_allclose(got_kd, kd * g[:, 3 * n : 4 * n].mean(axis=0), rtol=1e-14)
    for row in FAIR_ROWS:  # each row alone: a batch holds one control structure
        again = scenario.simulate([controllers[row]])
        np.testing.assert_allclose(
            again.metric("IAE")[0], runs[row].metric("IAE")[0], rtol=1e-12, err_msg=row
        )
