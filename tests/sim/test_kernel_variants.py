"""Kernel variants specialised to a run's features give the general kernel's numbers bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numba
import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import SimulationError
from armtune.robot.mismatch import ModelMismatch
from armtune.sim import Sensing
from armtune.sim.engine import kernel_bundles, kernel_features, kernel_variant, prepare, run_kernel
from armtune.sim.kernel.loader import ALL_FEATURES, load_kernel

from ..helpers import rough_disturbance

SERIES = ("q", "qd", "tau", "tau_disturbance", "gains", "saturation_time")


def _assert_identical(a, b) -> None:
    assert a.status == b.status
    for key in SERIES:
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    for name in a.metrics:
        assert np.array_equal(a.metrics[name], b.metrics[name]), name


def _plain(arm, short_motion):
    ctrls = [ComputedTorquePD(kp=100.0, kd=20.0), ComputedTorquePD(kp=60.0, kd=12.0)]
    return prepare(arm, short_motion, ctrls, q0=short_motion.q[0] + 0.01)


def _full(arm, short_motion, pick=slice(None)):
    """Friction, mass mismatch, flange wrench, encoder noise, every sensing stage, fuzzy scheduling
    (the two controllers, or those ``pick`` selects)."""
    plant = ModelMismatch(mass_scale=1.1, viscous=1.0, coulomb=0.5).apply(arm)
    dist = rough_disturbance(len(short_motion.t), 6, np.random.default_rng(3))
    base = ComputedTorquePD(kp=100.0, kd=20.0, model_state="measured")
    ctrls = [
        FuzzyPD(base, e_max=0.01, de_max=0.1, alpha=0.5),
        FuzzyPD(base, e_max=0.02, de_max=0.2, alpha=0.3),
    ]
    sensing = Sensing(
        velocity="difference", velocity_cutoff=80.0, velocity_order=2, delay=1, actuator_tau=0.002,
        torque_rate_limit=600.0,
    )  # fmt: skip
    return prepare(plant, short_motion, ctrls[pick], nominal=arm, disturbance=dist, sensing=sensing)


@pytest.fixture(autouse=True)
def _used_features(monkeypatch):
    """These tests are about the specialised variants: the suite-wide ``all`` (tests/conftest.py) off."""
    monkeypatch.delenv("ARMTUNE_KERNEL_FEATURES", raising=False)


def test_features_of_a_request(arm, short_motion):
    assert kernel_features(_plain(arm, short_motion)) == frozenset()
    assert kernel_features(_full(arm, short_motion)) == ALL_FEATURES
    dist = rough_disturbance(len(short_motion.t), 6, np.random.default_rng(3))
    no_wrench = replace(dist, wrench=np.zeros_like(dist.wrench))
    req = prepare(arm, short_motion, ComputedTorquePD(), disturbance=no_wrench)
    assert kernel_features(req) == frozenset({"noise"})
    signed = replace(
        dist, wrench=-np.zeros_like(dist.wrench), q_noise=0 * dist.q_noise, qd_noise=0 * dist.qd_noise
    )
    # a -0.0 could flip the sign of a zero result: it counts as used
    assert "wrench" in kernel_features(prepare(arm, short_motion, ComputedTorquePD(), disturbance=signed))


def test_plain_variant_equals_general_kernel(arm, short_motion):
    req = _plain(arm, short_motion)
    special, general = run_kernel(req), run_kernel(req, features=ALL_FEATURES)
    _assert_identical(special, general)
    assert np.all(np.isfinite(special.q)) and special.status == ("ok", "ok")
    plain = load_kernel(arm, features=frozenset())
    assert plain is not load_kernel(arm) and plain.FRICTION is False and load_kernel(arm).FRICTION is True


def test_full_feature_job_on_a_partly_specialised_variant(arm, short_motion):
    """The full job on the general kernel; without its wrench, on the variant that lacks only the wrench."""
    req = _full(arm, short_motion)
    general = run_kernel(req)
    assert kernel_features(req) == ALL_FEATURES
    # the same request with the wrench zeroed: its own variant against the general kernel
    calm_dist = replace(req.disturbance, wrench=np.zeros_like(req.disturbance.wrench))
    calm = prepare(
        req.plants,
        short_motion,
        list(req.controllers),
        nominal=arm,
        sensing=req.sensing,
        disturbance=calm_dist,
    )
    assert kernel_features(calm) == ALL_FEATURES - {"wrench"}
    special, full = run_kernel(calm), run_kernel(calm, features=ALL_FEATURES)
    _assert_identical(special, full)
    assert not np.array_equal(special.q, general.q)  # the wrench did act in the full job


def test_a_variant_lacking_a_used_feature_is_refused(arm, short_motion):
    with pytest.raises(SimulationError, match="lack \\['friction'"):
        run_kernel(_full(arm, short_motion), features=ALL_FEATURES - {"friction"})
    with pytest.raises(SimulationError, match="kernel features must be among"):
        load_kernel(arm, features=frozenset({"gravity"}))


def test_threads_and_chunks_do_not_change_the_numbers(arm, short_motion):
    ctrls = [ComputedTorquePD(kp=20.0 + 15.0 * i, kd=5.0 + 3.0 * i) for i in range(7)]
    req = prepare(arm, short_motion, ctrls, record=False)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = run_kernel(req)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = run_kernel(req)
    finally:
        numba.set_num_threads(before)
    assert one.status == two.status
    for name in one.metrics:
        assert np.array_equal(one.metrics[name], two.metrics[name]), name


def test_a_candidate_after_another_in_one_workspace_is_simulated_as_alone(arm, short_motion):
    """run_range reuses one workspace for the candidates of its range: nothing of the first candidate
    (warm starts, filter and lag states, metrics) may reach the second."""
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        pair = run_kernel(_full(arm, short_motion))
        alone = run_kernel(_full(arm, short_motion, slice(1, 2)))
        first = run_kernel(_full(arm, short_motion, slice(0, 1)))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(pair.q[1], alone.q[0]) and np.array_equal(pair.tau[1], alone.tau[0])
    assert np.array_equal(pair.gains[1], alone.gains[0])
    for name in pair.metrics:
        assert np.array_equal(pair.metrics[name][1], alone.metrics[name][0]), name
    assert not np.array_equal(pair.q[0], pair.q[1])  # two different runs
    assert np.array_equal(pair.q[0], first.q[0])


def test_the_loop_is_compiled_without_reference_counting(arm, short_motion):
    """The loop and the functions it calls per step run without Numba's reference counting (the kernel
    module's docstring: it took a quarter of a simulation); losing the flag on one brings it back."""
    from armtune.control import laws
    from armtune.control.fuzzy import schedule_factors

    kernel = load_kernel(arm, features=kernel_features(_plain(arm, short_motion)))
    hot = [
        kernel.run_one,
        kernel._replay,
        kernel.implicit_velocity,
        kernel.friction_flow,
        kernel._residual_guarded,
        kernel._potential,
        kernel.mass_matrix,
        kernel._bias_free,
        kernel._bias_wrench,
        kernel.cholesky_solve,
        laws.gain_term,
        laws.mode_torque,
        laws.saturate,
        laws.filter_factors,
        schedule_factors,
    ]
    for f in hot:
        assert f.targetoptions.get("_nrt") is False, f.py_func.__name__


def test_dynamics_replay_reproduces_the_kernel_states(arm, short_motion):
    """The benchmark's dynamics-only loop takes the kernel's own plant steps (friction on here)."""
    plant = ModelMismatch(viscous=1.0, coulomb=0.5).apply(arm)
    req = prepare(plant, short_motion, ComputedTorquePD(), nominal=arm)
    kernel = load_kernel(arm, features=kernel_features(req))
    bundles = kernel_bundles(req, kernel)
    kernel.run_range(0, 1, *bundles)
    out = bundles[-1]
    T, n = len(short_motion.t), arm.n
    qn, vn = np.empty((T - 1, n)), np.empty((T - 1, n))
    W = np.ascontiguousarray(bundles[4].W[0])
    assert kernel.replay_dynamics(bundles[0], bundles[1], out.Q, out.QD, out.TAU, W, 0, qn, vn)
    assert np.array_equal(qn, out.Q[0, 1:]) and np.array_equal(vn, out.QD[0, 1:])
    assert np.max(np.abs(out.QD[0, 1:] - out.QD[0, :-1])) > 1e-4  # it moved


def test_environment_selects_the_general_kernel(arm, short_motion, monkeypatch):
    req = _plain(arm, short_motion)
    assert kernel_variant(req) == frozenset()
    monkeypatch.setenv("ARMTUNE_KERNEL_FEATURES", "all")
    assert kernel_variant(req) == ALL_FEATURES
    monkeypatch.setenv("ARMTUNE_KERNEL_FEATURES", "some")
    with pytest.raises(SimulationError, match="ARMTUNE_KERNEL_FEATURES must be 'all' or 'used'"):
        kernel_variant(req)


def test_one_compiled_kernel_per_structure(arm):
    """A model with the same kinematics under another name and other masses loads the same module."""
    other = replace(ModelMismatch(mass_scale=1.3).apply(arm), name="heavier twin")
    assert load_kernel(other, features=frozenset()) is load_kernel(arm, features=frozenset())
    assert load_kernel(arm, features=frozenset({"noise"})) is not load_kernel(arm, features=frozenset())
