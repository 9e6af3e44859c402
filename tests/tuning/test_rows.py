"""The comparison rows and the recipe's building blocks against independent computations: the box
distance in closed form, the mismatch runs with no mismatch against the scenario's own run, the PD and
scheduler batch against one scheduler per run, the fair rows' equivalent PDs against the recorded gains."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.sim.scenario import ScenarioConfig
from armtune.tuning.recipes import (
    FAIR_ROWS,
    PAPER_TABLE4,
    fair_gains,
    fair_rows,
    fuzzy_from_pd_run,
    paper_rows,
    pd_fuzzy_runs,
)
from armtune.tuning.rows import bound_distance, edge_flags, joint_shares, mismatch_runs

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


def test_fair_gains_are_relative_differences():
    iae = dict(zip(FAIR_ROWS, (2.0, 1.0, 1.5, 1.2, 0.5, 0.8), strict=True))
    cost = {"best fixed PD": 4.0, "DBO-fuzzy-PD": 3.0}
    g = fair_gains(iae.__getitem__, cost.__getitem__)
    assert g == pytest.approx(
        {
            "fuzzy_vs_PD_IAE": -0.25,
            "fuzzy_vs_equivalent_IAE": 0.25,
            "equivalent_vs_PD_IAE": -0.4,
            "dbo_fuzzy_vs_best_fixed_IAE": -0.5,
            "dbo_fuzzy_vs_best_fixed_cost": -0.25,
            "dbo_fuzzy_vs_equivalent_IAE": -0.375,
        },
        rel=1e-15,
    )


def test_paper_rows_are_the_papers_table():
    rows = paper_rows()
    assert [r["row"] for r in rows] == ["PD", "fuzzy-PD", "DBO-fuzzy-PD"]
    assert [(r["ISE"], r["IAE"], r["IAE_last"]) for r in rows] == [
        (3.4140, 1.9876, 1.4545),
        (0.0595, 0.2332, None),
        (0.0384, 0.1843, 0.1670),
    ]
    assert sum(PAPER_TABLE4["DBO-fuzzy-PD"]["IAE_joints"]) == pytest.approx(0.1843, abs=1e-12)


class _Landscape:
    best = (120.0, 30.0, 0.5)

    def cell_distance(self, kp: float, kd: float) -> int:
        return round(abs(kp - 120.0) / 10.0 + abs(kd - 30.0) / 10.0)


def test_edge_flags_flag_a_point_on_the_bound():
    box = ((0.0, 200.0), (0.0, 100.0))
    inside = edge_flags((100.0, 50.0), box, _Landscape(), 0.01, 0.02)
    assert inside == {
        "kp": 100.0,
        "kd": 50.0,
        "bound_distance": [0.5, 0.5],
        "on_edge": False,
        "inside": True,
        "grid_minimum": [120.0, 30.0],
        "grid_cells_from_tuned": 4,
    }
    edge = edge_flags((199.5, 1.5), box, _Landscape(), 0.01, 0.02)
    assert edge["on_edge"] and not edge["inside"] and edge["bound_distance"] == pytest.approx([0.0025, 0.015])


def test_joint_shares_are_the_runs_metrics(cfg):
    scenario = cfg.build()
    run = scenario.simulate([ComputedTorquePD(kp=100.0, kd=20.0)])
    (r,) = joint_shares({"PD": run})
    iae, ise = run.metric("IAE", total=False)[0], run.metric("ISE", total=False)[0]
    assert r["row"] == "PD" and r["status"] == "ok"
    assert r["IAE"] == pytest.approx(float(run.metric("IAE")[0]), rel=1e-12)
    assert r["joint6_IAE_share"] == pytest.approx(iae[5] / iae.sum(), rel=1e-15)
    assert r["ISE_over_IAE"] == pytest.approx(ise.sum() / iae.sum(), rel=1e-15)
    assert r["max_error_joint6"] == float(run.metric("max_abs_error", total=False)[0][5])
