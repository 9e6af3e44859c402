"""Tracking metrics against closed forms, the trapezoid error bound, the sum/integral identity,
batching, flange errors and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.analysis.metrics import (
    INDEX_NAMES,
    TrackingMetrics,
    error_indices,
    flange_positions,
    tracking_metrics,
    trapezoid,
)
from armtune.errors import MetricsError
from armtune.robot import fk, xarm6

# --- e(t) = a exp(-t / tau) on [0, L] --------------------------------------------------------
A = np.array([0.3, -0.2, 1.0])
TAU = np.array([0.5, 1.0, 0.2])
L = 3.0


def _exp_closed_forms():
    x1, x2 = np.exp(-L / TAU), np.exp(-2 * L / TAU)
    a2, aa = A**2, np.abs(A)
    return {
        "ISE": a2 * TAU / 2 * (1 - x2),
        "IAE": aa * TAU * (1 - x1),
        "ITSE": a2 * TAU**2 / 4 * (1 - x2 * (1 + 2 * L / TAU)),
        "ITAE": aa * TAU**2 * (1 - x1 * (1 + L / TAU)),
    }


def _exp_integrands(t):
    """g(t) and g'(t) of each index, shape (T, 3), and max |g''| on [0, L], shape (3,)."""
    a2, aa = A**2, np.abs(A)
    t = t[:, None]
    e1, e2 = np.exp(-t / TAU), np.exp(-2 * t / TAU)
    g = {"ISE": a2 * e2, "IAE": aa * e1, "ITSE": a2 * t * e2, "ITAE": aa * t * e1}
    dg = {
        "ISE": -2 / TAU * a2 * e2,
        "IAE": -aa / TAU * e1,
        "ITSE": a2 * e2 * (1 - 2 * t / TAU),
        "ITAE": aa * e1 * (1 - t / TAU),
    }
    # g'' = a^2 c^2 e^{-ct} (ISE, c = 2/tau), and a^2 e^{-ct}(c^2 t - 2c) (ITSE), whose modulus is largest
    # at t = 0 (e^{-x}|x - 2| <= 2 for x >= 0); likewise for IAE, ITAE with c = 1/tau.
    d2max = {"ISE": 4 * a2 / TAU**2, "IAE": aa / TAU**2, "ITSE": 4 * a2 / TAU, "ITAE": 2 * aa / TAU}
    return g, dg, d2max


@pytest.mark.parametrize(("T", "rel"), [(3001, 1e-5), (30001, 1e-7)])
def test_exponential_decay_integrals_match_closed_forms_within_the_trapezoid_bound(T, rel):
    """The composite trapezoid error is E = (h^2/12) (g'(L) - g'(0)) + O(h^4) (Euler-Maclaurin) and
    |E| <= L h^2 / 12 max|g''|. Both are asserted: the error is below the bound, and equals the
    leading term to 1e-4 relative (the next term is smaller by about (c h)^2 / 60 < 1e-5). The
    relative error is at most 8.3 h^2 (ISE at tau = 0.2): below 1e-5 at h = 1e-3, 1e-7 at h = 1e-4."""
    t = np.linspace(0.0, L, T)
    h = L / (T - 1)
    e = A * np.exp(-t[:, None] / TAU)
    m = tracking_metrics(t, e, kind="integral")
    exact = _exp_closed_forms()
    _, dg, d2max = _exp_integrands(t)
    for name in INDEX_NAMES:
        err = getattr(m, name) - exact[name]
        bound = L * h**2 / 12 * d2max[name]
        leading = h**2 / 12 * (dg[name][-1] - dg[name][0])
        assert np.all(np.abs(err) <= bound), (name, err, bound)
        np.testing.assert_allclose(err, leading, rtol=1e-4, atol=1e-16, err_msg=name)
        assert np.all(np.abs(err / exact[name]) < rel), (name, err / exact[name])


def test_exponential_decay_sums_are_the_plain_sample_sums():
    T = 3001
    t = np.linspace(0.0, L, T)
    e = A * np.exp(-t[:, None] / TAU)
    m = tracking_metrics(t, e, kind="sum")
    g, _, _ = _exp_integrands(t)
    for name in INDEX_NAMES:
        np.testing.assert_allclose(getattr(m, name), np.sum(g[name], axis=0), rtol=1e-13, err_msg=name)
    # ISE_sum = (a^2) sum_k r^k with r = exp(-2 h / tau): a geometric series in closed form
    r = np.exp(-2 * (L / (T - 1)) / TAU)
    np.testing.assert_allclose(m.ISE, A**2 * (1 - r**T) / (1 - r), rtol=1e-12)


def test_sums_times_dt_converge_to_the_integrals_at_first_order():
    """h sum_k g_k = Trap(g) + h (g(0) + g(L)) / 2, so h * (per-sample sum) - integral is
    h (g(0) + g(L)) / 2 up to the trapezoid error: first order in h, and zero in the limit."""
    exact = _exp_closed_forms()
    errors = []
    for T in (1001, 2001, 4001):
        t = np.linspace(0.0, L, T)
        h = L / (T - 1)
        s = tracking_metrics(t, A * np.exp(-t[:, None] / TAU), kind="sum")
        g, _, d2max = _exp_integrands(t)
        err = {}
        for k in INDEX_NAMES:
            err[k] = h * getattr(s, k) - exact[k]
            first = h * (g[k][0] + g[k][-1]) / 2
            assert np.all(np.abs(err[k] - first) <= L * h**2 / 12 * d2max[k]), k
        errors.append(err)
    for k in ("ISE", "IAE"):  # g(0) != 0: the first-order term dominates and halves with h
        np.testing.assert_allclose(errors[0][k] / errors[1][k], 2.0, rtol=1e-2)
        np.testing.assert_allclose(errors[1][k] / errors[2][k], 2.0, rtol=1e-2)
    for k in INDEX_NAMES:
        assert np.all(np.abs(errors[2][k]) < np.abs(errors[0][k]))


def test_sum_and_integral_are_tied_exactly_on_a_uniform_grid(rng):
    T, dt = 1001, 1e-3
    t = 2.0 + dt * np.arange(T)  # the time weight starts at 0 from the first sample
    e = rng.normal(0.0, 0.1, (T, 6))
    i = tracking_metrics(t, e, kind="integral")
    s = tracking_metrics(t, e, kind="sum")
    sl = t[-1] - t[0]
    np.testing.assert_allclose(i.ISE, dt * (s.ISE - (e[0] ** 2 + e[-1] ** 2) / 2), rtol=1e-12)
    np.testing.assert_allclose(i.IAE, dt * (s.IAE - (np.abs(e[0]) + np.abs(e[-1])) / 2), rtol=1e-12)
    np.testing.assert_allclose(i.ITSE, dt * (s.ITSE - sl * e[-1] ** 2 / 2), rtol=1e-12)
    np.testing.assert_allclose(i.ITAE, dt * (s.ITAE - sl * np.abs(e[-1]) / 2), rtol=1e-12)
    np.testing.assert_array_equal(i.RMS, s.RMS)
    np.testing.assert_array_equal(i.max_abs, s.max_abs)


# --- constant and sine ------------------------------------------------------------------------
def test_constant_error_on_a_nonuniform_grid_is_exact(rng):
    t = np.sort(np.r_[1.5, 4.0, rng.uniform(1.5, 4.0, 500)])
    T, span = t.size, 2.5
    c = np.array([0.1, -0.02, 0.0, 1.0])
    e = np.broadcast_to(c, (T, 4))
    tau = np.broadcast_to(np.array([2.0, -1.0, 0.0, 5.0]), (T - 1, 4))
    i = tracking_metrics(t, e, tau=tau)
    np.testing.assert_allclose(i.ISE, c**2 * span, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.IAE, np.abs(c) * span, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.ITSE, c**2 * span**2 / 2, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.ITAE, np.abs(c) * span**2 / 2, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.effort_sq, tau[0] ** 2 * span, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.effort_abs, np.abs(tau[0]) * span, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i.RMS, np.abs(c), rtol=1e-13)
    np.testing.assert_array_equal(i.max_abs, np.abs(c))
    s = tracking_metrics(t, e, tau=tau, kind="sum")
    np.testing.assert_allclose(s.ISE, T * c**2, rtol=1e-13)
    np.testing.assert_allclose(s.ITAE, np.abs(c) * np.sum(t - t[0]), rtol=1e-13)
    np.testing.assert_allclose(s.effort_sq, (T - 1) * tau[0] ** 2, rtol=1e-13)
    np.testing.assert_allclose(s.effort_abs, (T - 1) * np.abs(tau[0]), rtol=1e-13)


def test_sine_over_whole_periods():
    """e = A sin(w t) over two 1 s periods at 1 ms: ISE = A^2 L / 2, IAE = 2 A L / pi,
    ITSE = A^2 L^2 / 4, ITAE = A L^2 / pi (each half period of t|sin| weighs its midpoint)."""
    amp, w, span, dt = 0.5, 2 * np.pi, 2.0, 1e-3
    t = dt * np.arange(2001)
    e = amp * np.sin(w * t)[:, None]
    m = tracking_metrics(t, e)
    h2 = dt**2 / 12 * span
    # sin^2 over whole periods: the trapezoid rule is exact (discrete orthogonality)
    assert m.ISE[0] == pytest.approx(amp**2 * span / 2, rel=1e-12)
    # |sin| is smooth between the grid-aligned zeros: bound L h^2/12 max|g''| = A w^2
    assert abs(m.IAE[0] - 2 * amp * span / np.pi) <= h2 * amp * w**2
    # leading term per half period (h^2/12)(g'(end) - g'(start)) = -h^2 A w / 6, four half periods
    assert m.IAE[0] - 2 * amp * span / np.pi == pytest.approx(-4 * dt**2 * amp * w / 6, rel=1e-4)
    assert abs(m.ITSE[0] - amp**2 * span**2 / 4) <= h2 * amp**2 * (2 * w + 2 * w**2 * span)
    assert abs(m.ITAE[0] - amp * span**2 / np.pi) <= h2 * amp * (2 * w + w**2 * span)
    # sample RMS over the 2001 samples: sum_k sin^2 = 1000 exactly
    assert m.RMS[0] == pytest.approx(amp * np.sqrt(1000 / 2001), rel=1e-13)
    assert m.max_abs[0] == pytest.approx(amp, rel=1e-15)


def test_trapezoid_helper_matches_numpy(rng):
    t = np.sort(rng.uniform(0.0, 5.0, 300))
    g = rng.normal(size=(2, 300, 4))
    np.testing.assert_allclose(trapezoid(t, g), np.trapezoid(g, t, axis=1), rtol=1e-13)
    np.testing.assert_allclose(error_indices(t, g[0])["ISE"], np.trapezoid(g[0] ** 2, t, axis=0), rtol=1e-13)


# --- totals, batching, divergence -------------------------------------------------------------
def test_totals_are_sums_over_joints(rng):
    T = 501
    t = 1e-3 * np.arange(T)
    e = rng.normal(0.0, 0.05, (T, 6))
    m = tracking_metrics(t, e, kind="sum", tau=rng.normal(0.0, 3.0, (T, 6)))
    for name in (*INDEX_NAMES, "effort_sq", "effort_abs"):
        assert m.total(name) == pytest.approx(float(np.sum(getattr(m, name))), rel=1e-15)
    norm = np.linalg.norm(e, axis=1)
    assert m.total("RMS") == pytest.approx(np.sqrt(np.mean(norm**2)), rel=1e-13)
    assert m.total("max_abs") == np.max(np.abs(e))
    assert m.totals["IAE_sum"] == pytest.approx(np.sum(np.abs(e)), rel=1e-13)  # the paper's objective


def test_batched_equals_per_row(rng):
    B, T, n = 4, 301, 6
    t = np.sort(rng.uniform(0.0, 1.0, T))
    e = rng.normal(0.0, 0.1, (B, T, n))
    tau = rng.normal(0.0, 2.0, (B, T - 1, n))
    p = rng.normal(0.0, 0.3, (B, T, 3))
    p_ref = rng.normal(0.0, 0.3, (T, 3))
    for kind in ("integral", "sum"):
        batch = tracking_metrics(t, e, kind=kind, tau=tau, flange=p, flange_ref=p_ref)
        assert batch.batched and batch.batch_size == B
        for b in range(B):
            one = tracking_metrics(t, e[b], kind=kind, tau=tau[b], flange=p[b], flange_ref=p_ref)
            for name in (*INDEX_NAMES, "RMS", "max_abs", "effort_sq", "effort_abs"):
                np.testing.assert_allclose(getattr(batch, name)[b], getattr(one, name), rtol=1e-14)
                assert batch.total(name)[b] == pytest.approx(one.total(name), rel=1e-14)
            assert batch.flange_rms[b] == pytest.approx(one.flange_rms, rel=1e-14)
            assert batch.flange_max[b] == one.flange_max
    shared = tracking_metrics(t, e, tau=tau[0])
    np.testing.assert_allclose(
        shared.effort_sq[3], tracking_metrics(t, e[3], tau=tau[0]).effort_sq, rtol=1e-14
    )


def test_diverged_candidates_get_inf_and_leave_the_others_alone(rng):
    B, T = 3, 201
    t = 1e-3 * np.arange(T)
    e = rng.normal(0.0, 0.1, (B, T, 6))
    e[1, 150:] = np.nan
    e[1, 120] = np.inf
    tau = rng.normal(0.0, 1.0, (B, T - 1, 6))
    tau[1, 170:] = np.nan
    m = tracking_metrics(t, e, tau=tau, diverged=np.array([False, True, False]))
    assert np.all(np.isinf(m.ISE[1])) and np.isinf(m.total("IAE")[1]) and np.all(np.isinf(m.effort_sq[1]))
    ok = tracking_metrics(t, e[2], tau=tau[2])
    np.testing.assert_allclose(m.ITAE[2], ok.ITAE, rtol=1e-14)
    np.testing.assert_array_equal(m.diverged, [False, True, False])
    with pytest.raises(MetricsError, match=r"non-finite value \(inf\) at index \(1, 120, 0\)"):
        tracking_metrics(t, e)


# --- flange error -----------------------------------------------------------------------------
def test_flange_error_from_positions(rng):
    T = 401
    t = 1e-3 * np.arange(T)
    c = rng.normal(0.0, 1e-3, T)
    p_ref = rng.normal(0.0, 0.3, (T, 3))
    p = p_ref + np.outer(c, [3.0, 4.0, 0.0])  # |p_ref - p| = 5 |c|
    m = tracking_metrics(t, np.zeros((T, 6)), flange=p, flange_ref=p_ref)
    assert m.flange_rms == pytest.approx(5 * np.sqrt(np.mean(c**2)), rel=1e-9)
    assert m.flange_max == pytest.approx(5 * np.max(np.abs(c)), rel=1e-9)
    assert m.total("flange_rms") == m.flange_rms


def test_flange_error_by_forward_kinematics_matches_a_base_rotation():
    """A constant error delta on joint 1 (the base yaw about the world z axis) swings the flange on a
    circle of radius r = its distance from the axis: the chord is 2 r sin(delta / 2)."""
    robot = xarm6()
    T, delta = 51, 0.02
    t = 1e-3 * np.arange(T)
    q_ref = np.tile(robot.configurations["ready"], (T, 1))
    q = q_ref.copy()
    q[:, 0] -= delta
    e = q_ref - q
    r = np.linalg.norm(fk(robot, q_ref[0])[:2, 3])
    chord = 2 * r * np.sin(delta / 2)
    m = tracking_metrics(t, e, robot=robot, q=q, q_ref=q_ref)
    assert m.flange_rms == pytest.approx(chord, rel=1e-12)
    assert m.flange_max == pytest.approx(chord, rel=1e-12)
    wave = q_ref + 0.1 * np.sin(np.linspace(0, 3, T))[:, None]
    pos = flange_positions(robot, np.stack([wave, q_ref]))
    np.testing.assert_allclose(pos[0, 17], fk(robot, wave[17])[:3, 3], rtol=0, atol=1e-15)
    assert pos.shape == (2, T, 3)


# --- output -----------------------------------------------------------------------------------
def test_labels_dict_and_frame(rng):
    T = 101
    t = 1e-3 * np.arange(T)
    e = rng.normal(0.0, 0.1, (2, T, 6))
    s = tracking_metrics(t, e, kind="sum", tau=rng.normal(size=(2, T, 6)), joint_names=xarm6().joint_names)
    d = s.as_dict()
    assert d["kind"] == "sum"
    np.testing.assert_allclose(d["IAE_sum"], np.abs(e).sum(axis=(1, 2)), rtol=1e-13)
    np.testing.assert_array_equal(d["ISE_sum_j6"], s.ISE[:, 5])
    assert "ISE" not in d and "RMS_j1" in d and "effort_abs_sum" in d
    frame = s.to_frame()
    assert frame.shape == (2 * 7, 8)
    assert frame.loc[(1, "total"), "IAE_sum"] == pytest.approx(d["IAE_sum"][1], rel=1e-15)
    assert frame.loc[(0, "joint6"), "ITAE_sum"] == s.ITAE[0, 5]
    assert frame.attrs["units"]["ISE_sum"] == "rad^2" and frame.attrs["kind"] == "sum"
    i = tracking_metrics(t, e[0], flange=np.zeros((T, 3)), flange_ref=np.ones((T, 3)))
    fi = i.to_frame()
    assert list(fi.index) == [f"joint{j}" for j in range(1, 7)] + ["total"]
    assert fi.loc["total", "flange_rms"] == pytest.approx(np.sqrt(3), rel=1e-15)
    assert np.isnan(fi.loc["joint1", "flange_rms"]) and fi.attrs["units"]["ITSE"] == "rad^2 s^2"
    assert isinstance(i.as_dict()["ISE"], float) and i.label("ISE") == "ISE"
    assert "IAE total" in repr(i) and isinstance(i, TrackingMetrics)


def test_last_logged_torque_is_not_applied(rng):
    T = 101
    t = 1e-3 * np.arange(T)
    tau = rng.normal(size=(T, 6))
    a = tracking_metrics(t, np.zeros((T, 6)), tau=tau)
    tau[-1] = 1e6
    b = tracking_metrics(t, np.zeros((T, 6)), tau=tau)
    np.testing.assert_array_equal(a.effort_sq, b.effort_sq)
    np.testing.assert_allclose(a.effort_sq, np.sum(tau[:-1] ** 2, axis=0) * 1e-3, rtol=1e-12)


# --- bad input --------------------------------------------------------------------------------
T_OK = 11
t_ok = 1e-3 * np.arange(T_OK)
e_ok = np.zeros((T_OK, 6))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"e": np.where(np.arange(T_OK)[:, None] == 3, np.nan, e_ok)},
            r"non-finite value \(nan\) at index \(3, 0\)",
        ),
        ({"e": np.full((T_OK, 6), np.inf)}, "non-finite"),
        ({"t": np.r_[t_ok[:5], np.nan, t_ok[6:]]}, "non-finite"),
        ({"t": t_ok[::-1]}, "increase strictly"),
        ({"t": np.r_[t_ok[:5], t_ok[4], t_ok[6:]]}, "increase strictly"),
        ({"e": np.zeros((T_OK + 1, 6))}, "shape"),
        ({"e": np.zeros(T_OK)}, "shape"),
        ({"kind": "mean"}, "kind"),
        ({"tau": np.zeros((T_OK - 2, 6))}, "tau must have shape"),
        ({"tau": np.full((T_OK, 6), np.nan)}, "tau holds a non-finite"),
        ({"flange": np.zeros((T_OK, 3))}, "both flange and flange_ref"),
        ({"flange": np.zeros((T_OK, 2)), "flange_ref": np.zeros((T_OK, 2))}, "flange positions"),
        ({"robot": xarm6(), "q": e_ok}, "robot, q and q_ref"),
        ({"diverged": np.array([True])}, "batched"),
        ({"joint_names": ("a", "b")}, "joint_names"),
    ],
)
def test_bad_input_raises_a_clear_error(kwargs, match):
    args = {"t": t_ok, "e": e_ok, **kwargs}
    with pytest.raises(MetricsError, match=match):
        tracking_metrics(args.pop("t"), args.pop("e"), **args)


def test_errors_are_value_errors_and_single_sample_sums_work():
    assert issubclass(MetricsError, ValueError)
    m = tracking_metrics(np.array([0.0]), np.array([[0.5, -0.5]]), kind="sum")
    np.testing.assert_array_equal(m.ISE, [0.25, 0.25])
    with pytest.raises(MetricsError, match="at least 2"):
        tracking_metrics(np.array([0.0]), np.array([[0.5, -0.5]]))
    with pytest.raises(MetricsError, match="not computed"):
        m.total("flange_rms")
