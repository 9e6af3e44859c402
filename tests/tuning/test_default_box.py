"""The default box of a tuning with requirements: derived from the scenario's loops, not the template."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.margins import margins
from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.control import ComputedTorquePD
from armtune.tuning import GainSpace, tune
from armtune.tuning.default_box import BOX_MARGIN, requirement_box

from ..analysis.test_requirements import scenario  # noqa: F401


def _meets(checks, kp, kd):
    m = margins(checks.bank, kp, kd, checks.law)
    return (m.stable & (m.phase_margin >= 45.0) & (np.abs(m.gain_margin_db) >= 6.0)).all(axis=(-3, -1))


def test_box_is_twice_the_largest_gains_meeting_the_requirements(scenario):  # noqa: F811
    kp_b, kd_b = requirement_box(scenario, ComputedTorquePD(), Requirements())
    assert kp_b[0] == 0.0 and kd_b[0] == 0.0
    checks = LoopRequirements(Requirements(), scenario, ComputedTorquePD())
    kd = np.linspace(0.5, 2.0 * kd_b[1], 400)
    kp_max = kp_b[1] / BOX_MARGIN
    # some Kd serves Kp_max on a joint, none 1.2 Kp_max on any (a fine Kd scan, not the box grid)
    at = _meets(checks, np.full((400, 1, 1, 1), kp_max), kd[:, None, None, None])
    past = _meets(checks, np.full((400, 1, 1, 1), 1.2 * kp_max), kd[:, None, None, None])
    assert at.any() and not past.any()
    # the realistic loop leaves PM >= 45 deg to Kp of a few hundred 1/s^2 (not the paper's 200 box)
    assert 300.0 < kp_max < 3000.0


@pytest.mark.slow
def test_per_joint_tuning_in_the_default_box_ends_interior_and_meets_the_margins(scenario):  # noqa: F811
    space = GainSpace(ComputedTorquePD(), per_joint=True)
    res = tune(scenario, space, rng=np.random.default_rng(1), population=30, iterations=15)
    derived = space.for_requirements(scenario, Requirements())
    assert derived.kp_bounds[1] > 1000.0 and len(derived.joint_upper[0]) == 6
    assert res.feasible
    m = LoopRequirements(Requirements(), scenario, space.template).margins([res.controller])
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
    lo, hi = derived.bounds(6)
    assert np.min(np.minimum(res.x - lo, hi - res.x) / (hi - lo)) >= 0.02, res.x


@pytest.mark.slow
def test_per_joint_tuning_of_the_panda_in_the_default_box_ends_interior_and_meets_the_margins():
    from ..helpers import REALISTIC_SENSING, panda_scenario

    sc = panda_scenario(REALISTIC_SENSING)
    space = GainSpace(ComputedTorquePD(), per_joint=True)
    res = tune(sc, space, rng=np.random.default_rng(1), population=30, iterations=15)
    assert res.feasible
    m = LoopRequirements(Requirements(), sc, space.template).margins([res.controller])
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
    lo, hi = space.for_requirements(sc, Requirements()).bounds(sc.nominal.n)
    assert np.min(np.minimum(res.x - lo, hi - res.x) / (hi - lo)) >= 0.02, res.x


def _ideal_panda():
    """The Panda of the vendor zoo on a short via-point motion, the paper's ideal sensing."""
    from ..helpers import panda_scenario

    return panda_scenario()


def _ideal_xarm6():
    """The paper's scenario: Table 4's circle, plant and disturbance, ideal sensing."""
    from armtune.experiments.table4 import Table4Config

    return Table4Config().build()


@pytest.mark.parametrize("arm", ["xarm6", "panda"])
def test_the_ideal_loops_box_is_derived_and_resolved_by_the_step(arm):
    """On a loop without delay or filter the margins allow gains the step cannot resolve: the derived
    box shrinks until the step resolves every loop in it, instead of falling back to the template's
    [0, 200]^2, and its gains meet the margins."""
    from armtune.analysis.stepcheck import LOOP_LIMIT, loop_modes, path_inertia

    sc = _ideal_xarm6() if arm == "xarm6" else _ideal_panda()
    n = sc.nominal.n
    assert sc.options.sensing.delay == 0 and sc.options.sensing.velocity_cutoff == 0.0
    space = GainSpace(ComputedTorquePD(), per_joint=True).for_requirements(sc, Requirements())
    assert space.kp_bounds[1] > 1000.0 and space.joint_upper is not None
    _, hi = space.bounds(n)
    step = (
        path_inertia(sc.plants[0], sc.reference),
        path_inertia(sc.nominal, sc.reference),
        sc.plants[0].viscous,
    )
    # the upper corner of every joint resolves, and 1 % beyond it some joint does not
    for kp in (hi[:n].copy(), np.zeros(n)):
        corner = ComputedTorquePD(kp=kp, kd=hi[n:].copy())
        assert np.all(loop_modes(corner, *step) * sc.dt <= LOOP_LIMIT * (1.0 + 1e-9))
    past = ComputedTorquePD(kp=np.zeros(n), kd=1.01 * hi[n:])
    assert np.any(loop_modes(past, *step) * sc.dt > LOOP_LIMIT)
    sc.check_step([space.decode(hi, n)])
    # the box's middle meets the margins on every joint and case
    mid = space.decode(0.5 * hi, n)
    m = LoopRequirements(Requirements(), sc, space.template).margins([mid])
    assert m.stable.all() and m.phase_margin.min() >= 45.0 and np.abs(m.gain_margin_db).min() >= 6.0
