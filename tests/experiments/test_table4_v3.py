"""Table 4 v3: registered beside v1 and v2; a small run whose deployable rows meet the margins on every
joint, inertia case, scheduler corner and draw by python-control's margins of the same loops, whose
tuned gains lie inside their boxes, and whose tables are byte-identical on a rerun."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import control
from armtune.analysis.margins import LOWEST_THETA
from armtune.analysis.requirements import _factor_corners
from armtune.analysis.stability import CASES, LoopParameters, closed_loop_poles, linearise, loop_transfer
from armtune.experiments.registry import experiment_names, get_experiment, shipped_config
from armtune.experiments.table4_v2 import TUNED
from armtune.experiments.table4_v3 import (
    DEPLOYABLE,
    FILTERED,
    PROBLEMS,
    UNCONSTRAINED,
    Table4V3Config,
    run_table4_v3,
)
from armtune.results.summary import table4_v3_summary as summary
from armtune.sim.sensing import Sensing

MOTION = {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 0.5}
SMALL = {
    "motion": MOTION,
    "optimizer": {"population": 6, "iterations": 2},
    "robust": {"draws": 2},
    "landscape": {"kp_points": 3, "kd_points": 3, "region_points": 9},
    "output": {"figures": True, "svg": False},
}
#: Points of the dense grid python-control's margins are read on (as tests/analysis/test_margins.py).
REFERENCE_POINTS = 3000


def test_v3_is_registered_beside_v1_and_v2():
    v3 = get_experiment("table4-v3")
    assert v3.id == "table4-v3" and v3.slug == "table4-v3" and "table4-v3" in experiment_names()
    assert get_experiment("table4").id == "table4-v1"
    quick, full = shipped_config("table4-v3", "quick"), shipped_config("table4-v3", "full")
    assert isinstance(full, Table4V3Config) and full == Table4V3Config(budget="full")
    assert quick.optimizer.population < full.optimizer.population and quick.robust.draws < full.robust.draws
    assert full.build().options.sensing == Sensing("difference", 40.0, 2, 2, 2e-3)
    assert full.optimizer.name == "idbo-tuning"
    assert (full.requirements.phase_margin_min, full.requirements.gain_margin_min) == (45.0, 6.0)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    cfg = Table4V3Config.model_validate(SMALL)
    return cfg, run_table4_v3(tmp_path_factory.mktemp("v3a"), cfg)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The shipped quick config (the 10 s circle, population 8, 4 iterations, 2 draws)."""
    cfg = shipped_config("table4-v3", "quick")
    return cfg, run_table4_v3(tmp_path_factory.mktemp("v3q"), cfg, figures=False)


def _python_control(L: control.StateSpace, dt: float) -> tuple[float, float]:
    """python-control's (GM [ratio], PM [deg]) of the exact response on a dense grid."""
    om = np.geomspace(LOWEST_THETA / dt, (1.0 - 1e-9) * math.pi / dt, REFERENCE_POINTS)
    mag, phase, _ = control.frequency_response(L, om)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, *_ = control.stability_margins((mag, np.degrees(phase), om))
    return float(gm), float(pm)


@pytest.mark.parametrize(
    ("run", "problem", "every_loop"),
    [
        pytest.param("small", DEPLOYABLE, False, id="small-fixed-filter-worst-loops"),
        pytest.param("small", DEPLOYABLE, True, id="small-fixed-filter", marks=pytest.mark.slow),
        pytest.param("small", FILTERED, True, id="small-filter-tuned", marks=pytest.mark.slow),
        pytest.param("quick", DEPLOYABLE, True, id="quick-fixed-filter", marks=pytest.mark.slow),
        pytest.param("quick", FILTERED, True, id="quick-filter-tuned", marks=pytest.mark.slow),
    ],
)
def test_deployable_rows_meet_the_margins_by_python_control(run, problem, every_loop, request):
    """Every loop's poles lie inside the unit circle, and python-control's margins of the loops (every
    loop, or the two the experiment names its worst PM and GM at) give the experiment's worst margins."""
    cfg, res = request.getfixturevalue(run)
    sc = res.scenario
    from armtune.tuning.robust import RobustScenario

    plants = RobustScenario(sc, cfg.robust.build(cfg.disturbance.preset)).plants
    assert len(plants) == 2 and plants[0] is not plants[1]
    for row in TUNED:
        r = res.get(row, problem)
        loop = LoopParameters.from_sensing(r.sensing, sc.dt)
        assert r.tuning.feasible and r.meets(cfg.requirements.build())
        ctrl = r.tuning.controller
        kp, kd = ctrl.gains(sc.nominal.n)
        m = r.margins  # fields (corners, draws, joints, cases)
        named = {
            np.unravel_index(np.argmin(np.where(m.stable, m.phase_margin, -180.0)), m.stable.shape),
            np.unravel_index(np.argmin(np.where(m.stable, np.abs(m.gain_margin_db), 0.0)), m.stable.shape),
        }
        worst_pm, worst_gm, checked = np.inf, np.inf, 0
        for k, plant in enumerate(plants):
            lin = linearise(plant, sc.reference, ctrl, nominal=sc.nominal)
            for f, (fp, fd) in enumerate(_factor_corners(ctrl)):
                for j in range(lin.n):
                    for c, case in enumerate(CASES):
                        joint = lin.joint(j, case)
                        p, d = kp[j] * fp, kd[j] * fd
                        assert np.abs(closed_loop_poles(p, d, joint, loop, lin.law)).max() < 1.0
                        if not every_loop and (f, k, j, c) not in named:
                            continue
                        gm, pm = _python_control(loop_transfer(p, d, joint, loop, lin.law), loop.dt)
                        worst_pm = min(worst_pm, pm)
                        worst_gm = min(worst_gm, abs(20.0 * math.log10(gm)))
                        checked += 1
        assert checked == (m.stable.size if every_loop else len(named))
        assert worst_pm >= 45.0 and worst_gm >= 6.0, (row, worst_pm, worst_gm)
        # the experiment's own worst margins are python-control's
        w = r.worst()
        assert float(w["phase_margin"].min()) == pytest.approx(worst_pm, rel=1e-5)
        assert float(w["gain_margin_db"].min()) == pytest.approx(worst_gm, rel=1e-5)


@pytest.mark.slow
def test_shipped_quick_tuned_gains_lie_inside_their_boxes(quick):
    _, res = quick
    rq = res.config.requirements.build()
    for row in TUNED:
        for problem in PROBLEMS:
            r = res.get(row, problem)
            lo = np.array([b[0] for b in r.box])
            hi = np.array([b[1] for b in r.box])
            x = np.asarray(r.tuning.x)
            assert x.shape == lo.shape == ((3,) if problem == FILTERED else (2,))
            assert np.all(np.minimum(x - lo, hi - x) / (hi - lo) >= 0.02), (row, problem, x, r.box)
            assert np.all(r.bound_distance() >= 0.02)
            if problem != UNCONSTRAINED:
                assert r.meets(rq) and r.tuning.feasible, (row, problem)
        assert not res.get(row, UNCONSTRAINED).meets(rq)
    text = (res.out_dir / "table4_v3.md").read_text()
    assert "4 of 4 deployable rows do." in text


def test_the_deployable_box_is_the_requirements(small):
    cfg, res = small
    from armtune.tuning.default_box import requirement_box
    from armtune.tuning.robust import RobustScenario

    plants = RobustScenario(res.scenario, cfg.robust.build(cfg.disturbance.preset)).plants
    for row in TUNED:
        d = res.get(row, DEPLOYABLE)
        template = d.tuning.controller.with_gains(1.0, 1.0)
        assert d.box == requirement_box(res.scenario, template, cfg.requirements.build(), plants=plants)
    assert res.get("best fixed PD", UNCONSTRAINED).box == cfg.optimizer.box
    f = res.get("best fixed PD", FILTERED)
    assert f.box[2] == tuple(cfg.filter.cutoff_bounds) and f.tuning.x.shape == (3,)
    assert f.cutoff == pytest.approx(f.tuning.x[2], rel=1e-15)


def test_the_filter_tuned_search_starts_from_the_fixed_filter_optimum(small):
    """Its box holds the deployable row's, its first evaluation (the checkpoint's first entry) is that
    optimum at the scenario's cutoff and meets the requirements, and what it returns is at least as
    good in its own cost, and feasible."""
    cfg, res = small
    for row, key in TUNED.items():
        d, f = res.get(row, DEPLOYABLE), res.get(row, FILTERED)
        for (lo, hi), (dlo, dhi) in zip(f.box[:2], d.box, strict=True):
            assert lo <= dlo and hi >= dhi
        seed = np.r_[d.tuning.x, cfg.simulation.sensing.velocity_cutoff]
        log = json.loads((res.out_dir / "checkpoint" / f"tuning_{key}_filter.json").read_text())
        first = next(iter(log["costs"]))
        assert first == seed.tobytes().hex()
        assert max(float(g) for g in log["constraints"][first]) <= 0.0
        assert f.tuning.feasible and f.tuning.cost <= float(log["costs"][first])
        assert len(log["costs"]) > 1


def test_a_cutoff_box_without_the_scenarios_cutoff_is_a_config_error():
    from armtune.errors import ConfigError
    from armtune.experiments.table4_v3 import preflight

    cfg = Table4V3Config.model_validate({**SMALL, "filter": {"cutoff_bounds": [50.0, 150.0]}})
    with pytest.raises(ConfigError, match=r"filter.cutoff_bounds = \[50, 150\]: must contain .* = 40 Hz"):
        preflight(cfg)


def test_rows_are_what_they_say(small):
    _, res = small
    sc = res.scenario
    assert set(res.rows) == {f"{row}, {p}" for row in TUNED for p in PROBLEMS}
    for k, r in res.rows.items():
        again = sc.simulate([r.tuning.controller], sensing=[r.sensing])
        np.testing.assert_array_equal(again.metric("IAE")[0], r.run.metric("IAE")[0], err_msg=k)
    for row in TUNED:
        u, d = res.get(row, UNCONSTRAINED), res.get(row, DEPLOYABLE)
        assert u.tuning.requirements is None and d.tuning.requirements is not None
        assert d.tuning.robustness is not None and d.tuning.robustness.draws == 2
    s = summary(res, "quick")
    assert s.id == "table4-v3" and len(s.tables[0].rows) == 6
    for name in ("table4_v3.md", "margins.csv", "metrics.json", "landscape_pd.png", "landscape_fuzzy.png"):
        assert (res.out_dir / name).is_file(), name


@pytest.mark.slow
def test_tables_are_byte_identical_on_a_rerun(small, tmp_path):
    cfg, res = small
    again = run_table4_v3(tmp_path, cfg, figures=False)
    for name in ("table4_v3.md", "margins.csv", "landscape_pd.csv", "landscape_fuzzy.csv"):
        assert (again.out_dir / name).read_bytes() == (res.out_dir / name).read_bytes(), name
