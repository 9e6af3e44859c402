"""The trial loop of iterative learning control (eq. 17): convergence over trials, each trial's law,
the trial functional, and where the learning fails (:mod:`armtune.sim.trials`)."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control.ilc import GainSchedule, ILCGains, IterativeLearningPD, QFilter
from armtune.disturbances import Disturbance, make_disturbance
from armtune.errors import ControllerError, SimulationError
from armtune.robot import mass_matrix, xarm6
from armtune.sim.trials import run_trials

from ..helpers import via_motion

PAPER_KP, PAPER_KD = 120.2798, 157.9241


@pytest.fixture(scope="module")
def arm():
    """The xArm6 with 0.05 kg m^2 armature per joint, which makes the wrist controllable."""
    return xarm6(armature=0.05)


@pytest.fixture(scope="module")
def motion(arm):
    return via_motion(arm)


@pytest.fixture(scope="module")
def dist(motion):
    """The 'paper' disturbance, one seeded realisation repeated in every trial."""
    return make_disturbance("paper", T=len(motion.t), n=6, dt=1e-3, rng=np.random.default_rng(0))


@pytest.fixture(scope="module")
def learned(arm, motion, dist):
    """Ten trials with per-joint gains, linear growth to 3, 20 Hz Q-filter, from tau^0 = 0."""
    ilc = IterativeLearningPD.from_inertia(arm, motion)
    return run_trials(ilc, arm, motion, trials=10, disturbance=dist, keep_runs=True)


def test_error_falls_monotonically_to_below_ten_percent(learned):
    assert learned.converged_ok and learned.trials == 10
    for name in ("iae", "ise", "rms", "V"):
        assert learned.is_monotone(name), f"{name}: {learned.relative(name)}"
    # acceptance: below 10 % of trial 1; measured 0.07 % (IAE), 1.0 % (max |e|)
    assert learned.relative("iae")[-1] < 0.01
    assert learned.relative("max_abs")[-1] < 0.05
    assert learned.relative("V")[-1] < 1e-3
    np.testing.assert_allclose(learned.beta, np.minimum(1 + 0.25 * np.arange(10), 3.0))


def test_each_trial_applies_eq_17(learned, dist):
    # tau^2 = Kp^2 e^2 + Kd^2 de^2 + Q[tau^1], with e measured through the encoder noise
    ilc_run1, ilc_run2 = learned.runs[0], learned.runs[1]
    T = len(ilc_run2.t)
    q_meas = ilc_run2.q[0] + dist.q_noise[0]
    qd_meas = ilc_run2.qd[0] + dist.qd_noise[0]
    fb = learned.kp[1] * (ilc_run2.q_ref - q_meas) + learned.kd[1] * (ilc_run2.qd_ref - qd_meas)
    ff = QFilter()(ilc_run1.tau[0], 1e-3)
    assert np.max(ilc_run2.saturation_time) == 0.0
    np.testing.assert_allclose(ilc_run2.tau[0, : T - 1], (fb + ff)[: T - 1], rtol=1e-12, atol=1e-10)
    np.testing.assert_array_equal(learned.feedforward, learned.runs[-1].tau[0])
    np.testing.assert_allclose(learned.next_feedforward, QFilter()(learned.feedforward, 1e-3), rtol=1e-14)
    np.testing.assert_array_equal(learned.initial, 0.0)


def test_trial_functional_V_by_hand(arm, motion, learned):
    run = learned.runs[4]
    e = run.error[0]
    ed = run.qd_ref - run.qd[0]
    density = np.array(
        [
            0.5 * ed[k] @ mass_matrix(arm, motion.q[k]) @ ed[k] + 0.5 * np.sum(learned.kp[0] * e[k] ** 2)
            for k in range(len(e))
        ]
    )
    V = 1e-3 * (density.sum() - 0.5 * (density[0] + density[-1]))
    assert learned.V[4] == pytest.approx(V, rel=1e-10)
    assert learned.iae[4] == pytest.approx(run.metric("IAE")[0], rel=1e-15)
    assert learned.rms[4] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)


def test_result_frame_and_plot(learned, tmp_path):
    frame = learned.to_frame()
    assert list(frame["trial"]) == list(range(1, 11))
    np.testing.assert_allclose(frame["iae_rel"], learned.iae / learned.iae[0])
    np.testing.assert_allclose(frame[[f"iae{j}" for j in range(1, 7)]].sum(axis=1), learned.iae, rtol=1e-12)
    assert set(frame["status"]) == {"ok"}
    path = learned.plot(tmp_path / "ilc.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    with pytest.raises(ControllerError, match="unknown trial norm"):
        learned.norm("l2")


def test_nominal_start_stalls_at_the_repeating_noise_floor(arm, motion, dist):
    # From the nominal computed torque, trial 1 is already good; the learning then tracks the
    # (repeating) encoder noise and the IAE creeps up again after trial 7: not monotone, though far
    # below 10 % of trial 1. Without encoder noise the same run falls monotonically.
    ilc = IterativeLearningPD.from_inertia(arm, motion, initial="nominal")
    noisy = run_trials(ilc, arm, motion, trials=10, disturbance=dist)
    rel = noisy.relative("iae")
    assert noisy.converged_ok and rel[-1] < 0.02
    assert not noisy.is_monotone("iae")
    assert 3 <= int(np.argmin(rel)) < 9 and rel[-1] > rel.min() * 1.01
    quiet = Disturbance(
        wrench=dist.wrench,
        q_noise=np.zeros_like(dist.q_noise),
        qd_noise=np.zeros_like(dist.qd_noise),
        q_quantum=np.zeros(6),
        qd_quantum=np.zeros(6),
        dt=1e-3,
    )
    clean = run_trials(ilc, arm, motion, trials=10, disturbance=quiet)
    assert clean.is_monotone("iae") and clean.relative("iae")[-1] < 0.01
    np.testing.assert_allclose(clean.initial, clean.last.tau_ideal, rtol=1e-9, atol=1e-9)


def test_a_shared_scalar_gain_pair_fails(arm, motion, dist):
    # the paper's gains as one pair for all joints: without armature (the paper's model, wrist
    # M66 = 1.4e-4 kg m^2, Kd dt / M66 = 1100) trial 1 already leaves the error bound ...
    bare = xarm6()
    paper = IterativeLearningPD(PAPER_KP, PAPER_KD)
    with pytest.raises(SimulationError, match=r"^dt = 0.001 s does not resolve the fastest mode"):
        run_trials(paper, bare, motion, trials=10, disturbance=dist)  # the step check refuses it first
    at_once = run_trials(paper, bare, motion, trials=10, disturbance=dist, step_check="off")
    assert at_once.trials == 1 and at_once.status[0] != "ok" and not at_once.converged_ok
    # ... and with 0.05 kg m^2 armature (Kd dt / M66 = 3.2 > 2) it runs, but the error grows trial after trial
    grows = run_trials(paper, arm, motion, trials=10, disturbance=dist, step_check="off")
    assert grows.converged_ok and grows.iae[-1] > 1.2 * grows.iae[0] and not grows.is_monotone("iae")
    g = ILCGains(
        kp=np.full(6, PAPER_KP),
        kd=np.full(6, PAPER_KD),
        m_min=np.diag(mass_matrix(arm, motion.q[0])),
        m_max=np.diag(mass_matrix(arm, motion.q[0])),
    )
    assert g.stability_number(1.0, 1e-3)[5] > 2.0


def test_without_the_q_filter_the_wrist_builds_up(motion, dist):
    # the paper's model (no armature), per-joint gains: unfiltered learning reaches its best near
    # trial 15 and then grows; the 20 Hz zero-phase Q-filter keeps the error falling
    bare = xarm6()
    plain = run_trials(
        IterativeLearningPD.from_inertia(bare, motion, q_filter=None),
        bare,
        motion,
        trials=25,
        disturbance=dist,
    )
    filtered = run_trials(
        IterativeLearningPD.from_inertia(bare, motion), bare, motion, trials=25, disturbance=dist
    )
    assert plain.converged_ok and filtered.converged_ok
    assert int(np.argmin(plain.iae)) < 20 and plain.iae[-1] > 3 * plain.iae.min()
    assert filtered.is_monotone("iae") and filtered.relative("iae")[-1] < 1e-3
    assert filtered.iae[-1] < plain.iae[-1] / 10


def test_gain_growth_speeds_the_learning(arm, motion, dist):
    const = IterativeLearningPD.from_inertia(arm, motion, schedule=GainSchedule(growth=0.0))
    res = run_trials(const, arm, motion, trials=10, disturbance=dist)
    # measured: constant gains still converge monotonically here (0.44 % of trial 1), but slower
    assert res.is_monotone("iae") and 0.002 < res.relative("iae")[-1] < 0.1
    np.testing.assert_array_equal(res.beta, 1.0)


def test_bad_requests_name_the_fix(arm, motion):
    ilc = IterativeLearningPD(1.0, 0.1)
    with pytest.raises(ControllerError, match="positive integer"):
        run_trials(ilc, arm, motion, trials=0)
    with pytest.raises(ControllerError, match="set by the learning loop"):
        run_trials(ilc, arm, motion, record=False)
    with pytest.raises(ControllerError, match=r"\(T, n\) = \(2001, 6\)"):
        run_trials(ilc, arm, motion, feedforward=np.zeros((10, 6)))
