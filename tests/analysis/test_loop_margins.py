"""The margins rows: loop_margins against the requirement checker's margins of the same loops, the margin
map against loop_margins at each grid point, the worst over corners and plants and the region's limits
by hand."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.loop_margins import loop_margins, margin_map, region_limits, worst_margins
from armtune.analysis.margins import Margins
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.analysis.stability import StabilityRegion
from armtune.control import ComputedTorquePD
from armtune.sim.scenario import ScenarioConfig
from armtune.tuning.recipes import unit_fuzzy

MOTION = {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 0.5}


@pytest.fixture(scope="module")
def scenario():
    sensing = {"velocity": "difference", "velocity_cutoff": 40.0, "velocity_order": 2, "delay": 2}
    return ScenarioConfig.model_validate({"motion": MOTION, "simulation": {"sensing": sensing}}).build()


def test_loop_margins_are_the_checkers_margins(scenario):
    pd = ComputedTorquePD(kp=400.0, kd=40.0)
    fuzzy = unit_fuzzy(pd, rules="critical", alpha=0.05)
    for ctrl in (pd, fuzzy):
        checks = LoopRequirements(Requirements(), scenario, ctrl)
        m = loop_margins(checks, ctrl)
        ref = checks.margins([ctrl])
        assert m.phase_margin.shape == ref.phase_margin.shape[1:] == (4 if ctrl is fuzzy else 1, 1, 6, 3)
        np.testing.assert_allclose(m.phase_margin, ref.phase_margin[0], rtol=1e-12)
        np.testing.assert_array_equal(m.stable, ref.stable[0])
        assert m.sensitivity_peak is not None and np.all(m.sensitivity_peak[m.stable] >= 1.0)


def test_margin_map_is_loop_margins_at_each_grid_point(scenario):
    template = ComputedTorquePD(kp=1.0, kd=1.0)
    checks = LoopRequirements(Requirements(), scenario, template)
    kp, kd = np.array([50.0, 800.0, 20000.0]), np.array([5.0, 60.0])
    mm = margin_map(checks, template, kp, kd)
    for i, p in enumerate(kp):
        for j, d in enumerate(kd):
            w = worst_margins(loop_margins(checks, ComputedTorquePD(kp=p, kd=d)))
            assert mm.stable[i, j] == w["stable"].all()
            assert mm.phase_margin[i, j] == pytest.approx(float(w["phase_margin"].min()), rel=1e-12)
    assert mm.stable[0].all() and not mm.stable[2].all()


def test_worst_margins_take_the_worst_corner_and_plant_and_mark_unstable_loops():
    shape = (2, 2, 1, 3)  # corners, plants, joints, cases
    pm = np.array(
        [[[[50.0, 40.0, 60.0]], [[55.0, 45.0, 30.0]]], [[[70.0, 20.0, 65.0]], [[52.0, 48.0, 35.0]]]]
    )
    gm = np.full(shape, 2.0)
    stable = np.ones(shape, dtype=bool)
    stable[1, 0, 0, 1] = False  # the 20 deg loop is unstable
    ms = np.arange(12.0).reshape(shape)
    m = Margins(pm, gm, np.zeros(shape), np.zeros(shape), stable, sensitivity_peak=ms)
    w = worst_margins(m)
    np.testing.assert_array_equal(w["phase_margin"], [[50.0, -180.0, 30.0]])
    np.testing.assert_allclose(w["gain_margin_db"], [[20 * np.log10(2.0), 0.0, 20 * np.log10(2.0)]])
    np.testing.assert_array_equal(w["ms"], [[9.0, 10.0, 11.0]])
    np.testing.assert_array_equal(w["stable"], [[True, False, True]])


def test_region_limits_read_the_last_stable_gain_on_each_axis():
    kp, kd = np.linspace(0.0, 400.0, 5), np.linspace(0.0, 30.0, 4)
    radius = np.full((1, 3, 5, 4), 2.0)
    radius[0, :, :4, 1:3] = 0.5  # stable for Kp <= 300 and 10 <= Kd <= 20
    region = StabilityRegion(kp, kd, radius, None, None)  # type: ignore[arg-type]
    assert region_limits(region) == {"kp_max": 300.0, "kd_max": 20.0, "grid_kp_step": 100.0}
    none = StabilityRegion(kp, kd, np.full((1, 3, 5, 4), 2.0), None, None)  # type: ignore[arg-type]
    lim = region_limits(none)
    assert np.isnan(lim["kp_max"]) and np.isnan(lim["kd_max"])
