"""Monte-Carlo v2: the worst margins per draw against python-control, the probabilities against direct
counts, the Wilson interval against SciPy's, and the deployable rows against their requirements."""

from __future__ import annotations

import csv
import math
import warnings

import numpy as np
import pytest
from scipy.stats import binomtest

from armtune.analysis.risk import wilson_interval
from armtune.analysis.stability import CASES, LoopParameters, linearise, loop_transfer
from armtune.campaign.montecarlo import draw
from armtune.errors import ConfigError
from armtune.experiments.montecarlo_v2 import (
    PAIRS,
    ROWS,
    MonteCarloV2Config,
    draw_ranges,
    run_montecarlo_v2,
)
from armtune.experiments.registry import parse_config, shipped_config

control = pytest.importorskip("control")

TINY = MonteCarloV2Config(
    motion={"kind": "sinusoid", "duration": 0.5, "amplitude": 0.2, "frequency": 1.0}
).override(
    {
        "optimizer": {"population": 4, "iterations": 1},
        "montecarlo": {"draws": 6, "chunk": 4, "bootstrap": 100},
        "output": {"svg": False},
    }
)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    return run_montecarlo_v2(tmp_path_factory.mktemp("mc2"), TINY)


def _python_control_pm(kp: float, kd: float, joint, loop: LoopParameters) -> tuple[float, float]:
    """python-control's (PM [deg], |GM| [dB]) of one loop from its exact response on a dense grid."""
    L = loop_transfer(kp, kd, joint, loop)
    om = np.geomspace(1e-7 / loop.dt, (1.0 - 1e-9) * math.pi / loop.dt, 3000)
    mag, phase, _ = control.frequency_response(L, om)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, *_ = control.stability_margins((mag, np.degrees(phase), om))
    return float(pm), abs(20.0 * math.log10(gm)) if np.isfinite(gm) and gm > 0 else math.inf


def test_wilson_interval_is_scipys():
    for k, n in ((0, 10), (3, 10), (10, 10), (57, 200), (1, 1)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        np.testing.assert_allclose(wilson_interval(k, n), (ci.low, ci.high), rtol=1e-12, atol=1e-15)
    with pytest.raises(ConfigError, match="count=11, n=10"):
        wilson_interval(11, 10)


# The fuzzy row is four times a fixed row's loops (its scheduler's corners): slow. The default tier
# checks the corners' margins in tests/analysis/test_requirements.py (the loops at every factor corner).
@pytest.mark.parametrize(
    "row", ["PD", "best fixed PD", pytest.param("DBO-fuzzy-PD (deployable)", marks=pytest.mark.slow)]
)
def test_worst_phase_margin_per_draw_is_python_controls(tiny_run, row):
    res, k = tiny_run, 2
    sc = res.scenario
    plant, _ = draw(TINY, sc.nominal, len(sc.reference.t), sc.reference.dt, k)
    plant, sensing = draw_ranges(TINY, plant, sc.options.sensing, k)
    loop = LoopParameters.from_sensing(sensing, sc.dt)
    ctrl = res.controllers[row]
    lin = linearise(plant, sc.reference, ctrl, nominal=sc.nominal)
    kp, kd = ctrl.gains(6)
    rules = getattr(ctrl, "rules", None)
    corners = [(1.0, 1.0)]
    if rules is not None and ctrl.structure()[2]:
        lv = np.asarray(rules.levels)
        corners = [(p, d) for p in (lv[0].min(), lv[0].max()) for d in (lv[1].min(), lv[1].max())]
    pms, gms = [], []
    for fp, fd in corners:
        for j in range(6):
            for c in range(len(CASES)):
                pm, gm = _python_control_pm(kp[j] * fp, kd[j] * fd, lin.joint(j, c), loop)
                pms.append(pm)
                gms.append(gm)
    assert res.draws["PM"][row][k] == pytest.approx(min(pms), rel=1e-6), row
    assert res.draws["GM_dB"][row][k] == pytest.approx(min(gms), rel=1e-6), row


def test_probabilities_match_direct_counts(tiny_run):
    res, out = tiny_run, tiny_run.out_dir
    rq = TINY.requirements
    with open(out / "draws.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6
    for row in ROWS:
        pm = np.array([float(r[f"PM_{row}"]) for r in rows])
        gm = np.array([float(r[f"GM_dB_{row}"]) for r in rows])
        stable = np.array([r[f"stable_{row}"] == "1" for r in rows])
        hits = stable & (pm >= rq.phase_margin_min) & (gm >= rq.gain_margin_min)
        assert res.within[row]["count"] == int(hits.sum()), row
        assert res.within[row]["probability"] == hits.mean()
        assert (res.within[row]["ci_low"], res.within[row]["ci_high"]) == wilson_interval(int(hits.sum()), 6)
        iae = np.array([float(r[f"IAE_{row}"]) for r in rows])
        np.testing.assert_array_equal(iae, res.iae[row])
        assert np.all(np.isfinite(iae)) and np.unique(iae).size == 6
    for a, b in PAIRS:
        count = sum(float(r[f"IAE_{a}"]) < float(r[f"IAE_{b}"]) for r in rows)
        assert res.orderings[f"{a} < {b}"]["count"] == count
    assert "Wilson" in (out / "montecarlo.md").read_text()


def test_tuning_feasibility_is_the_margins_on_the_nominal_plant(tiny_run):
    """A deployable row's tuning says whether it met the requirements on the nominal plant; the draw
    margins on that plant say the same."""
    from armtune.analysis.draw_margins import draw_margins

    res = tiny_run
    sc = res.scenario
    rows = [r for r in ROWS if r.endswith("(deployable)")]
    dm = draw_margins(TINY.requirements.build(), sc, [res.controllers[r] for r in rows], [sc.plants[0]])
    for i, row in enumerate(rows):
        assert bool(dm.within[i, 0]) == res.tunings[row].feasible, row
    assert "tuned to meet them" in (res.out_dir / "montecarlo.md").read_text()


def test_shipped_config_and_bad_values():
    quick, full = shipped_config("montecarlo-v2", "quick"), shipped_config("montecarlo-v2", "full")
    assert quick.simulation.sensing.delay == 2 and full.montecarlo.draws == 10000
    assert quick.montecarlo.draws < full.montecarlo.draws
    assert full.identity() == MonteCarloV2Config().identity()
    with pytest.raises(ConfigError, match="phase_margin_min"):
        parse_config({"experiment": "montecarlo-v2", "requirements": {"phase_margin_min": 200.0}}, "mc2.toml")


def test_summary_cells_are_the_results(tiny_run):
    from armtune.results.summary import montecarlo_v2_summary

    res = tiny_run
    s = montecarlo_v2_summary(res, "quick")
    table, orders = s.tables
    assert [r[0] for r in table.rows] == list(ROWS)
    for r in table.rows:
        w = res.within[r[0]]
        assert r[-1].startswith(f"{w['probability']:.3f} [")
        assert r[4] == f"{int(res.draws['ok'][r[0]].sum())}/6"
    assert [r[0] for r in orders.rows] == [f"{a} < {b}" for a, b in PAIRS]
    assert s.numbers["within_requirements"] == res.within


def test_a_draw_with_its_ranges_equals_a_direct_simulation(tiny_run):
    res, k = tiny_run, 3
    sc = res.scenario
    plant, d = draw(TINY, sc.nominal, len(sc.reference.t), sc.reference.dt, k)
    drawn, sensing = draw_ranges(TINY, plant, sc.options.sensing, k)
    r = TINY.ranges
    assert r.delay[0] <= sensing.delay <= r.delay[1] and sensing.delay == int(sensing.delay)
    assert r.actuator_tau[0] <= sensing.actuator_tau <= r.actuator_tau[1]
    assert drawn.masses[-1] > plant.masses[-1] and np.all(drawn.viscous != plant.viscous)
    one = sc.replace(plant=drawn, disturbance=d)
    for row in ("PD", "DBO-fuzzy-PD"):
        direct = one.simulate([res.controllers[row]], step_check="off", sensing=[sensing])
        assert direct.metric("IAE")[0] == pytest.approx(res.iae[row][k], rel=1e-12), row


def test_the_rows_round_trip_through_their_gains():
    from armtune.control import ComputedTorquePD
    from armtune.control.fuzzy_pd import FuzzyPD
    from armtune.experiments.montecarlo_v2 import TUNED, controllers_from
    from armtune.tuning.recipes import row_gains

    cfg = MonteCarloV2Config()
    pd = cfg.controller.build()
    e_max, de_max = np.linspace(0.01, 0.06, 6), np.linspace(0.1, 0.6, 6)
    fuzzy = FuzzyPD(pd, rules=cfg.fuzzy.rules, e_max=e_max, de_max=de_max, alpha=cfg.fuzzy.alpha)
    set_by_hand = {row: (100.0 + 7 * k, 20.0 + k) for k, row in enumerate(TUNED)}
    controllers = {"PD": pd, "fuzzy-PD": fuzzy}
    for row, (key, _) in TUNED.items():
        controllers[row] = (fuzzy if key == "fuzzy" else pd).with_gains(*set_by_hand[row])
    gains = row_gains(controllers, 6, list(TUNED))
    assert gains["rows"] == {row: list(g) for row, g in set_by_hand.items()}
    np.testing.assert_array_equal(gains["e_max"], e_max)
    np.testing.assert_array_equal(gains["de_max"], de_max)
    rebuilt = controllers_from(cfg, gains)
    assert list(rebuilt) == list(ROWS)
    for row, (key, _) in TUNED.items():
        assert isinstance(rebuilt[row], FuzzyPD if key == "fuzzy" else ComputedTorquePD), row
        kp, kd = rebuilt[row].gains(6)
        np.testing.assert_array_equal(kp, np.full(6, set_by_hand[row][0]))
        np.testing.assert_array_equal(kd, np.full(6, set_by_hand[row][1]))
    np.testing.assert_array_equal(rebuilt["fuzzy-PD"].scheduling(6).de_max, de_max)
