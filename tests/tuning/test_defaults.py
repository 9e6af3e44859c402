"""With the API's defaults, per-joint tuning ends inside its box and meets the default margins.

On the paper's ideal loop (no delay, no filter) the margins allow gains faster than the step
resolves; the step resolution is then a constraint of the tuner, the box reaches beyond it, and the
tuned gains lie inside the box. The margins are confirmed by python-control on each joint's loop.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import control
from armtune.analysis.margins import LOWEST_THETA
from armtune.analysis.requirements import STEP, LoopRequirements
from armtune.analysis.stability import CASES, LoopParameters, linearise, loop_transfer
from armtune.analysis.stepcheck import LOOP_LIMIT, loop_modes
from armtune.control import ComputedTorquePD
from armtune.tuning import GainSpace, tune
from armtune.tuning.problem import DEFAULT_REQUIREMENTS, BoundWarning, bound_report

from .test_default_box import _ideal_panda, _ideal_xarm6


def _python_control_margins(scenario, ctrl):
    """(PM [deg], |GM| [dB]) of every joint and inertia case, shape (n, 3) each, by python-control's
    ``stability_margins`` on each loop's exact discrete response up to the Nyquist frequency, and the
    response at the Nyquist frequency (``z = -1``)."""
    loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
    lin = linearise(scenario.plants[0], scenario.reference, ctrl, nominal=scenario.nominal)
    kp, kd = ctrl.gains(lin.n)
    om = np.geomspace(LOWEST_THETA / loop.dt, (1.0 - 1e-9) * math.pi / loop.dt, 3000)
    pm, gm = np.empty((lin.n, len(CASES))), np.empty((lin.n, len(CASES)))
    for j in range(lin.n):
        for c in range(len(CASES)):
            L = loop_transfer(kp[j], kd[j], lin.joint(j, c), loop)
            assert np.all(np.abs(control.poles(control.feedback(L, 1))) < 1.0)
            mag, phase, _ = control.frequency_response(L, om)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                g, p, *_ = control.stability_margins((mag, np.degrees(phase), om))
            # a loop without delay or filter crosses -180 deg at the Nyquist frequency itself
            nyquist = complex(np.squeeze(L(-1.0 + 0.0j)))
            if nyquist.real < 0.0 and abs(nyquist.imag) <= 1e-9 * abs(nyquist):
                g = min(g, 1.0 / abs(nyquist))
            pm[j, c], gm[j, c] = p, abs(20.0 * np.log10(g))
    return pm, gm


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["xarm6", "panda"])
def test_default_per_joint_tuning_is_interior_and_meets_the_margins(arm):
    sc = _ideal_xarm6() if arm == "xarm6" else _ideal_panda()
    n = sc.nominal.n
    space = GainSpace(ComputedTorquePD(), per_joint=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BoundWarning)
        res = tune(sc, space, rng=np.random.default_rng(1))  # the defaults: population 30, 10 iterations
    assert res.feasible and res.at_bounds == ()
    # the step bounds the box's gains: it is a constraint, candidates beyond it were not simulated
    assert res.constraint_names[-1] == STEP and res.unsimulated > 0
    derived = space.for_requirements(sc, DEFAULT_REQUIREMENTS, step_constraint=True)
    lo, hi = derived.bounds(n)
    assert np.min(np.minimum(res.x - lo, hi - res.x) / (hi - lo)) >= 0.02, res.x
    step = (*sc.path_inertia, sc.plants[0].viscous)
    assert np.all(loop_modes(res.controller, *step) * sc.dt <= LOOP_LIMIT)
    # the box reaches beyond the step: its corner at the largest Kd and no Kp is not resolved
    assert np.any(loop_modes(derived.fastest(n)[1], *step) * sc.dt > LOOP_LIMIT)
    pm, gm = _python_control_margins(sc, res.controller)
    assert pm.min() >= 45.0 - 1e-6 and gm.min() >= 6.0 - 1e-6, (pm.min(), gm.min())


def test_the_active_requirements_and_the_step_constraint_name_the_joints():
    sc = _ideal_xarm6()
    n = sc.nominal.n
    checks = LoopRequirements(DEFAULT_REQUIREMENTS, sc, ComputedTorquePD())
    m, m0 = sc.path_inertia
    r, b = m0 / m, np.asarray(sc.plants[0].viscous) / m
    # Kp = 0: the fastest mode is r Kd + b / m, put at 0.99 / dt on joint 2 and 0.5 / dt elsewhere
    target = np.full(n, 0.5 / sc.dt)
    target[1] = 0.99 / sc.dt
    kd = (target - b) / r
    ctrl = ComputedTorquePD(kp=np.zeros(n), kd=kd)
    np.testing.assert_allclose(checks.step_modes([ctrl])[0], target * sc.dt, rtol=1e-12)
    np.testing.assert_allclose(checks.step_violations([ctrl]), [[0.99 - 1.0]], rtol=1e-9)
    beyond = ComputedTorquePD(kp=np.zeros(n), kd=1.1 * kd)
    expected = np.maximum(1.1 * r * kd * sc.dt + b * sc.dt - 1.0, 0.0).sum()
    np.testing.assert_allclose(checks.step_violations([beyond]), [[expected]], rtol=1e-9)
    lines = checks.active(ctrl, step=True)
    assert any(line.startswith("the step limits the gains (|lambda| dt: joint 2 0.99;") for line in lines)
    assert not any("step" in line for line in checks.active(ctrl, step=False))
    # a loop at PM 45.5 deg on joint 1 (bisected on Kd): the phase margin is active there
    kp = np.full(n, 100.0)

    def pm(kd1: float) -> float:
        c = ComputedTorquePD(kp=kp, kd=np.r_[kd1, np.full(n - 1, 40.0)])
        return float(checks.margins([c]).phase_margin[0, :, :, 0].min())

    lo, hi = 1.0, 40.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pm(mid) < 45.5 else (lo, mid)
    at = ComputedTorquePD(kp=kp, kd=np.r_[hi, np.full(n - 1, 40.0)])
    lines = checks.active(at)
    assert len(lines) == 1 and lines[0].startswith("phase margin limits the gains (joint 1 45.5 deg;"), lines


def test_a_gain_at_a_bound_warns_one_line_naming_it():
    sc = _ideal_xarm6()
    space = GainSpace(ComputedTorquePD(), per_joint=False, kp_bounds=(0.0, 50.0), kd_bounds=(0.0, 20.0))
    with pytest.warns(BoundWarning) as caught:
        res = tune(sc, space, rng=np.random.default_rng(1), population=6, iterations=2)
    lines = [str(w.message) for w in caught if w.category is BoundWarning]
    assert lines == list(res.at_bounds) and all("\n" not in line for line in lines)
    assert any(line.startswith("kp = ") and "upper bound 50" in line for line in lines)
    x = np.array([25.0, 20.0 * 0.99])
    assert bound_report(space, x, 6) == (
        "kd = 19.8 is within 2% of its range from its upper bound 20: widen the box or read the gain as "
        "limited by it",
    )
