"""The batched margins against python-control's own margins, and against the closed loop's poles."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import control
from armtune.analysis.margins import LOWEST_THETA, LoopBank, margins, margins_of, schur_stable
from armtune.analysis.stability import (
    JointLoop,
    LoopParameters,
    analyse,
    closed_loop_poles,
    linearise,
    loop_transfer,
)
from armtune.control import CascadePD, ComputedTorquePD
from armtune.errors import ControllerError

#: python-control's margins of an exact response on a grid are accurate to its spline; 3000 log-spaced
#: points (a step of 0.3 %) give about 1e-10 relative, as doubling them shows.
REFERENCE_POINTS = 3000
RTOL = 1e-6

LOOPS = [
    LoopParameters(1e-3, 2, 0.002, "difference", 40.0, 2),  # table4-v2's loop
    LoopParameters(1e-3, 0, 0.0, "ideal"),
    LoopParameters(1e-3, 1, 0.001, "difference", 100.0, 1),
    LoopParameters(2e-3, 3, 0.0, "difference", 0.0, 1),
    LoopParameters(1e-3, 0, 0.005, "noisy"),
]


def _reference(L: control.StateSpace, dt: float) -> tuple[float, ...]:
    """python-control's (GM, PM, SM, w_pc, w_gc) of the exact response on a dense grid."""
    om = np.geomspace(LOWEST_THETA / dt, (1.0 - 1e-9) * math.pi / dt, REFERENCE_POINTS)
    mag, phase, _ = control.frequency_response(L, om)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, _ = control.stability_margins((mag, np.degrees(phase), om))
    return float(gm), float(pm), float(sm), float(wpc), float(wgc)


def _random_loops(
    rng: np.random.Generator, count: int
) -> list[tuple[float, float, JointLoop, LoopParameters]]:
    out = []
    for i in range(count):
        joint = JointLoop(
            rng.uniform(0.05, 3.0), rng.choice([0.0, rng.uniform(0.1, 3.0)]), rng.uniform(0.2, 3)
        )
        out.append((10 ** rng.uniform(0.5, 3.5), 10 ** rng.uniform(-0.5, 2.0), joint, LOOPS[i % len(LOOPS)]))
    return out


def _close(mine: float, ref: float, rtol: float = RTOL) -> bool:
    if math.isinf(ref) or math.isinf(mine):
        return mine == ref
    return abs(mine - ref) <= rtol * max(abs(ref), 1e-12)


@pytest.mark.parametrize("loop", LOOPS, ids=lambda lp: lp.describe())
@pytest.mark.parametrize("law", ["parallel", "cascade"])
def test_response_is_the_state_space_response(loop, law):
    joint = JointLoop(0.7, 1.3, 0.9)
    kp, kd = 400.0, 25.0
    L = loop_transfer(kp, kd, joint, loop, law)
    theta = np.array([1e-6, 1e-3, 0.2, 1.5, 3.0, math.pi])
    ref = np.array([complex(L(np.exp(1j * t))) for t in theta])
    gq, gv = LoopBank.build([joint], loop).response(theta, np.zeros(theta.size, dtype=int))
    a, c = (
        (joint.scale * kp, joint.scale * kd)
        if law == "parallel"
        else (joint.scale * kd * kp, joint.scale * kd)
    )
    np.testing.assert_allclose(a * gq + c * gv, ref, rtol=1e-10)


def test_random_loops_match_python_control(rng):
    cases = _random_loops(rng, 14) + [(3000.0, 5.0, JointLoop(0.5, 1.0, 1.0), LOOPS[0])]
    seen = {"stable": 0, "unstable": 0, "gm": 0, "gm_below_1": 0}
    for kp, kd, joint, loop in cases:
        bank = LoopBank.build([joint], loop)
        m = margins(bank, kp, kd, sensitivity=True, radius=True, nyquist=False)
        gm, pm, sm, wpc, wgc = _reference(loop_transfer(kp, kd, joint, loop), loop.dt)
        what = f"kp={kp:.6g} kd={kd:.6g} {joint} {loop.describe()}"
        assert _close(float(m.phase_margin[0]), pm), what
        assert _close(float(m.gain_margin[0]), gm), what
        assert _close(float(m.sensitivity_peak[0]), 1.0 / sm), what
        if math.isfinite(pm):
            assert _close(float(m.gain_crossover[0]), wgc), what
        if math.isfinite(gm):
            assert _close(float(m.phase_crossover[0]), wpc), what
            seen["gm"] += 1
            seen["gm_below_1"] += gm < 1
        rho = float(np.abs(closed_loop_poles(kp, kd, joint, loop)).max())
        np.testing.assert_allclose(m.spectral_radius[0], rho, rtol=1e-9)
        assert bool(m.stable[0]) == (rho < 1 - 1e-10)
        seen["stable" if rho < 1 else "unstable"] += 1
    assert min(seen.values()) >= 1, seen  # the draw covers stable and unstable loops, both GM kinds


def test_disk_margin_and_peak_are_python_controls_at_its_refined_optimum():
    joint, loop = JointLoop(0.5, 1.0, 1.0), LOOPS[0]
    for kp, kd in [(500.0, 30.0), (2000.0, 60.0), (150.0, 8.0)]:
        L = loop_transfer(kp, kd, joint, loop)
        m = margins(LoopBank.build([joint], loop), kp, kd, sensitivity=True, disk=True)
        om = np.geomspace(LOWEST_THETA / loop.dt, (1 - 1e-9) * math.pi / loop.dt, REFERENCE_POINTS)
        dm_grid = control.disk_margins(L, om, returnall=True)[0]
        i = int(np.argmin(dm_grid))
        fine = np.linspace(om[max(i - 1, 0)], om[min(i + 1, om.size - 1)], 2001)
        dm, dgm, dpm = control.disk_margins(L, fine)
        np.testing.assert_allclose(m.disk_margin[0], dm, rtol=1e-8)
        np.testing.assert_allclose(m.disk_gain_margin[0], dgm, rtol=1e-7)
        np.testing.assert_allclose(m.disk_phase_margin[0], dpm, rtol=1e-7)
        assert m.disk_margin[0] <= dm_grid.min() * (1 + 1e-12)
        S = control.feedback(1, L)
        k = int(np.argmax(control.frequency_response(S, om)[0]))
        res = minimize_scalar(
            lambda w, S=S: -abs(complex(S(np.exp(1j * w * loop.dt)))),
            bounds=(om[max(k - 1, 0)], om[min(k + 1, om.size - 1)]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        np.testing.assert_allclose(m.sensitivity_peak[0], -res.fun, rtol=1e-8)


@pytest.mark.parametrize("law", ["parallel", "cascade"])
def test_gain_margin_is_the_gain_that_puts_a_pole_on_the_unit_circle(rng, law):
    """Independent of python-control, and counting the Nyquist crossover: scaled by GM (1 -+ eps) the
    closed loop is stable / unstable (for GM > 1; the reverse below 1)."""
    checked = 0
    for kp, kd, joint, loop in _random_loops(rng, 24):
        m = margins(LoopBank.build([joint], loop), kp, kd, law)
        gm = float(m.gain_margin[0])
        if not (m.stable[0] and math.isfinite(gm)):
            continue
        for eps, stable in ((-1e-6, True), (1e-6, False)):
            g = gm * (1 + eps) if gm > 1 else gm * (1 - eps)
            # the loop gain scales by g: Kp and Kd by g for the parallel law, Kd for the cascade
            kp2, kd2 = (g * kp, g * kd) if law == "parallel" else (kp, g * kd)
            rho = np.abs(closed_loop_poles(kp2, kd2, joint, loop, law)).max()
            assert (rho < 1) == stable, (kp, kd, joint, loop, gm, eps, rho)
        checked += 1
    assert checked >= 5


def test_no_crossover_gives_infinite_margins_and_zero_gains_are_unstable():
    joint, loop = JointLoop(1.0, 5.0, 1.0), LoopParameters(1e-3)
    # L = kd G_v with |G_v| <= 1 / b: |L| < 1 everywhere, no gain crossover; L is real and negative
    # only at the Nyquist frequency, which python-control's search leaves out
    bank = LoopBank.build([joint], loop)
    m = margins(bank, 0.0, 2.0, sensitivity=True, nyquist=False)
    assert m.phase_margin[0] == np.inf and m.gain_margin[0] == np.inf
    assert np.isnan(m.gain_crossover[0]) and np.isnan(m.phase_crossover[0])
    gm, pm, *_ = _reference(loop_transfer(0.0, 2.0, joint, loop), loop.dt)
    assert gm == np.inf and pm == np.inf
    ny = margins(bank, 0.0, 2.0)
    assert ny.phase_crossover[0] == pytest.approx(math.pi / loop.dt, rel=1e-15)
    np.testing.assert_allclose(
        ny.gain_margin[0], 1 / abs(complex(loop_transfer(0.0, 2.0, joint, loop)(-1.0)))
    )
    for eps, stable in ((-1e-6, True), (1e-6, False)):
        poles = closed_loop_poles(0.0, 2.0 * ny.gain_margin[0] * (1 + eps), joint, loop)
        velocity_pole = poles[np.abs(poles - 1.0) > 1e-9]  # the other is the position's, at z = 1
        assert (np.abs(velocity_pole).max() < 1) == stable
    z = margins(bank, 0.0, 0.0, radius=True)
    assert not z.stable[0] and z.spectral_radius[0] == pytest.approx(1.0, abs=1e-12)


def test_batch_equals_one_loop_at_a_time(rng):
    cases = _random_loops(rng, 6)
    bank = LoopBank.build([c[2] for c in cases], [c[3] for c in cases], (2, 3))
    kp = np.array([c[0] for c in cases]).reshape(2, 3)
    kd = np.array([c[1] for c in cases]).reshape(2, 3)
    batch = margins(bank, np.stack([kp, 2 * kp]), np.stack([kd, kd]), sensitivity=True)
    assert batch.phase_margin.shape == (2, 2, 3)
    for b, scale in enumerate((1.0, 2.0)):
        for s, (p, d, joint, loop) in enumerate(cases):
            one = margins(LoopBank.build([joint], loop), scale * p, d, sensitivity=True)
            i, j = divmod(s, 3)
            for name in ("phase_margin", "gain_margin", "stable", "sensitivity_peak"):
                np.testing.assert_allclose(getattr(batch, name)[b, i, j], getattr(one, name)[0], rtol=1e-12)


def test_schur_cohn_agrees_with_the_roots(rng):
    roots = rng.uniform(0.3, 1.1, (400, 6)) * np.exp(1j * rng.uniform(0, math.pi, (400, 6)))
    polys = np.array([np.real(np.poly(np.r_[r[:3], np.conj(r[:3])])) for r in roots])
    radius = np.abs(roots[:, :3]).max(axis=1)
    near = np.abs(radius - 1.0) < 1e-9
    np.testing.assert_array_equal(schur_stable(polys)[~near], (radius < 1.0)[~near])
    assert schur_stable(polys).any() and not schur_stable(polys).all()


def test_bad_gains_raise_controller_errors():
    bank = LoopBank.build([JointLoop(1.0)] * 3, LoopParameters(1e-3), (3,))
    with pytest.raises(ControllerError, match="broadcast"):
        margins(bank, np.ones(4), 1.0)
    with pytest.raises(ControllerError, match="finite"):
        margins(bank, np.nan, 1.0)
    with pytest.raises(ControllerError, match="law"):
        margins(bank, 1.0, 1.0, "pid")
    with pytest.raises(ControllerError, match="disk margins were not computed"):
        _ = margins(bank, 1.0, 1.0).disk_gain_margin


@pytest.fixture(scope="module")
def xarm6_table4():
    from armtune.experiments.registry import shipped_config

    cfg = shipped_config("table4-v2", "quick")
    scenario = cfg.build()
    return scenario, LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)


@pytest.mark.parametrize(("kp", "kd"), [(100.0, 20.0), (3000.0, 90.0)])
def test_xarm6_table4_loops_match_python_control_and_the_stability_report(xarm6_table4, kp, kd):
    scenario, loop = xarm6_table4
    lin = linearise(
        scenario.plants[0], scenario.reference, ComputedTorquePD(kp=kp, kd=kd), nominal=scenario.nominal
    )
    m = margins_of(lin, loop, sensitivity=True, radius=True)
    assert m.phase_margin.shape == (6, 3)
    report = analyse(lin, loop)
    np.testing.assert_allclose(m.phase_margin, report.phase_margin, rtol=1e-5)
    np.testing.assert_allclose(m.gain_margin, report.gain_margin, rtol=1e-5)
    np.testing.assert_allclose(m.spectral_radius, report.spectral_radius, rtol=1e-9)
    for j in range(6):
        joint = lin.joint(j, "median")
        gm, pm, sm, _, _ = _reference(loop_transfer(kp, kd, joint, loop), loop.dt)
        assert _close(float(m.phase_margin[j, 1]), pm) and _close(float(m.gain_margin[j, 1]), gm)
        assert _close(float(m.sensitivity_peak[j, 1]), 1 / sm)


def test_cascade_law_matches_python_control():
    joint, loop = JointLoop(0.8, 1.0, 0.8), LOOPS[2]
    ctrl = CascadePD(kp=30.0, kd=40.0)
    assert ctrl.law == "cascade"
    m = margins(LoopBank.build([joint], loop), 30.0, 40.0, "cascade", sensitivity=True)
    gm, pm, sm, _, _ = _reference(loop_transfer(30.0, 40.0, joint, loop, "cascade"), loop.dt)
    assert _close(float(m.phase_margin[0]), pm) and _close(float(m.gain_margin[0]), gm)
    assert _close(float(m.sensitivity_peak[0]), 1 / sm)
