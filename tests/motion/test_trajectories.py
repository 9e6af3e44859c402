"""Trajectories: closed forms, continuity at the knots, boundary conditions, optimality, the paper circle."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.interpolate import BSpline, PPoly

from armtune.errors import IKError, LimitViolationError, TrajectoryError, ViaPointTimeError
from armtune.motion import (
    Trajectory,
    cartesian_path,
    cartesian_shape,
    from_csv,
    ik_via_points,
    minimum_jerk_move,
    paper_circle,
    paper_circle_poses,
    sinusoid,
    via_point_spline,
)
from armtune.robot import fk, xarm6
from armtune.robot.kinematics import ik, ik_multistart, start_seeds


@pytest.fixture(scope="module")
def robot():
    return xarm6()


@pytest.fixture(scope="module")
def circle(robot):
    return paper_circle(robot)


def _random_via(rng, k=7, n=3):
    times = np.cumsum(rng.uniform(0.3, 1.5, size=k))
    times = np.round(times - times[0], 2)
    return times, rng.uniform(-1.5, 1.5, size=(k, n))


def _knot_jumps(spline, knots, max_derivative):
    """Max |right limit - left limit| of derivatives 0..max_derivative at the interior knots.

    Exact one-sided limits from the piecewise-polynomial form of each joint's spline: the left piece
    evaluated at its end, the right piece at its start. Relative to each derivative's largest value.
    """
    out = np.zeros(max_derivative + 1)
    for j in range(spline.c.shape[1]):
        pp = PPoly.from_spline(BSpline(spline.t, spline.c[:, j], spline.k))
        for d in range(max_derivative + 1):
            ppd = pp.derivative(d) if d else pp
            scale = max(np.max(np.abs(ppd(np.linspace(knots[0], knots[-1], 2001)))), 1e-300)
            for tk in knots[1:-1]:
                i = int(np.searchsorted(ppd.x, tk, side="left")) - 1
                r = int(np.searchsorted(ppd.x, tk, side="right")) - 1
                left = np.polyval(ppd.c[:, i], tk - ppd.x[i])
                right = ppd.c[-1, r]
                out[d] = max(out[d], abs(left - right) / scale)
    return out


def _gauss_integral(f, knots, nodes=8):
    """Integral of f over [knots[0], knots[-1]] by Gauss-Legendre on each knot interval (exact for
    piecewise polynomials of degree < 2 * nodes)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    a, b = knots[:-1, None], knots[1:, None]
    tt = 0.5 * (b - a) * x + 0.5 * (a + b)
    vals = f(tt.ravel()).reshape((*tt.shape, -1))
    return np.sum(0.5 * (b - a)[..., None] * w[None, :, None] * vals, axis=(0, 1))


# --- the closed-form minimum-jerk move ------------------------------------------------------
def test_minimum_jerk_move_matches_closed_form():
    q0, q1, T = np.array([0.1, -0.4, 1.0]), np.array([1.1, 0.6, -1.0]), 2.0
    traj = minimum_jerk_move(q0, q1, T, dt=1e-3)
    d = q1 - q0
    s = traj.t / T
    assert traj.t.shape == (2001,) and traj.q.shape == (2001, 3)
    np.testing.assert_allclose(traj.q, q0 + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, d), atol=1e-14)
    np.testing.assert_allclose(traj.qd, np.outer(30 * s**2 * (1 - s) ** 2, d) / T, atol=1e-13)
    mid = 1000
    assert traj.t[mid] == pytest.approx(1.0)
    np.testing.assert_allclose(traj.qd[mid], 1.875 * d / T, rtol=1e-13)
    np.testing.assert_allclose(np.abs(traj.qd).max(axis=0), 1.875 * np.abs(d) / T, rtol=1e-13)
    # peak acceleration 10 / sqrt(3) d / T^2 at s = 1/2 - sqrt(3)/6
    np.testing.assert_allclose(np.abs(traj.qdd).max(axis=0), 10 / np.sqrt(3) * np.abs(d) / T**2, rtol=1e-5)
    s_star = 0.5 - np.sqrt(3) / 6
    np.testing.assert_allclose(traj.evaluate(s_star * T, 2), 10 / np.sqrt(3) * d / T**2, rtol=1e-12)
    np.testing.assert_allclose(traj.jerk[0], 60 * d / T**3, rtol=1e-13)
    np.testing.assert_allclose(traj.jerk[-1], 60 * d / T**3, rtol=1e-12)
    np.testing.assert_allclose(traj.jerk[mid], -30 * d / T**3, rtol=1e-12)
    np.testing.assert_allclose(traj.q[[0, -1]], [q0, q1], atol=1e-15)
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(traj.qdd[[0, -1]], 0.0, atol=1e-14)
    # the continuous handle holds the same polynomial
    tt = np.linspace(0, T, 37)
    for nu, arr in enumerate((traj.q, traj.qd, traj.qdd, traj.jerk)):
        np.testing.assert_allclose(traj.evaluate(traj.t, nu), arr, atol=1e-12)
    np.testing.assert_allclose(
        traj.evaluate(tt, 1), np.outer(30 * (tt / T) ** 2 * (1 - tt / T) ** 2, d) / T, atol=1e-13
    )


def test_minimum_jerk_move_with_start_time():
    traj = minimum_jerk_move([0.0], [2.0], 1.0, t0=3.0, dt=0.01)
    assert traj.start_time == 3.0 and traj.end_time == 4.0 and traj.duration == pytest.approx(1.0)
    assert traj.evaluate(3.5)[0] == pytest.approx(1.0, abs=1e-14)
    assert traj.evaluate(3.5, 1)[0] == pytest.approx(3.75, rel=1e-13)


# --- via-point splines ----------------------------------------------------------------------
@pytest.mark.parametrize("order", [5, 7])
def test_two_via_points_equal_single_segment_closed_form(order):
    q0, q1, T = np.array([0.3, -0.2]), np.array([-0.5, 1.4]), 1.5
    spline = via_point_spline([0.0, T], np.stack([q0, q1]), order=order, dt=1e-3)
    s = spline.t / T
    if order == 5:
        shape = 10 * s**3 - 15 * s**4 + 6 * s**5
        np.testing.assert_allclose(spline.q, minimum_jerk_move(q0, q1, T).q, atol=1e-13)
        np.testing.assert_allclose(spline.jerk, minimum_jerk_move(q0, q1, T).jerk, rtol=1e-9, atol=1e-9)
    else:
        shape = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    np.testing.assert_allclose(spline.q, q0 + np.outer(shape, q1 - q0), atol=1e-13)


@pytest.mark.parametrize("order", [5, 7])
def test_spline_passes_via_points_and_is_at_rest_at_the_ends(rng, order):
    times, points = _random_via(rng)
    traj = via_point_spline(times, points, order=order)
    idx = np.rint(times / traj.dt).astype(int)
    np.testing.assert_allclose(traj.t[idx], times, atol=1e-12)
    np.testing.assert_allclose(traj.q[idx], points, atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(times), points, atol=1e-12)
    for nu in range(1, (order - 1) // 2 + 1):
        np.testing.assert_allclose(traj.evaluate(times[[0, -1]], nu), 0.0, atol=1e-10)
    if order == 5:
        assert np.max(np.abs(traj.jerk[[0, -1]])) > 1e-3
    np.testing.assert_array_equal(traj.via_times, times)


@pytest.mark.parametrize(("order", "smooth_up_to"), [(5, 4), (7, 6)])
def test_spline_continuity_at_the_knots(rng, order, smooth_up_to):
    times, points = _random_via(rng, k=9, n=6)
    traj = via_point_spline(times, points, order=order)
    jumps = _knot_jumps(traj.spline, times, order)
    # q .. jerk (and snap for the quintic, up to d6 for the septic) continuous to round-off
    assert np.all(jumps[: smooth_up_to + 1] < 1e-10), jumps
    # the next derivative does jump: the continuity test can see a jump
    assert jumps[smooth_up_to + 1] > 1e-3, jumps
    # the sampled arrays agree with the one-sided behaviour: no spikes at the knots
    dj = np.abs(np.diff(traj.jerk, axis=0)).max()
    assert dj < 50 * traj.dt * np.abs(traj.evaluate(traj.t, 4)).max()


def test_quintic_spline_is_the_minimum_jerk_interpolant(rng):
    times, points = _random_via(rng, k=6, n=2)
    traj = via_point_spline(times, points, order=5)
    jerk_cost = _gauss_integral(lambda t: traj.spline(t, 3) ** 2, times)

    def bump3(t, a, b):
        # third derivative of ((t - a)(b - t))^3 on [a, b], zero outside: vanishes with its first two
        # derivatives at a and b, so the via points and end conditions stay fixed
        inside = (t >= a) & (t <= b)
        u = np.polynomial.Polynomial([-a, 1]) * np.polynomial.Polynomial([b, -1])
        return np.where(inside, (u**3).deriv(3)(t), 0.0)

    for i in range(len(times) - 1):
        a, b = times[i], times[i + 1]
        cross = _gauss_integral(lambda t, a=a, b=b: traj.spline(t, 3) * bump3(t, a, b)[:, None], times)
        scale = np.sqrt(jerk_cost * _gauss_integral(lambda t, a=a, b=b: bump3(t, a, b)[:, None] ** 2, times))
        # first-order optimality: the jerk is orthogonal to every admissible perturbation
        assert np.all(np.abs(cross) < 1e-9 * scale), (cross, scale)
        for eps in (1e-3, -1e-3, 0.5):
            for_each = _gauss_integral(
                lambda t, a=a, b=b, e=eps: (traj.spline(t, 3) + e * bump3(t, a, b)[:, None]) ** 2, times
            )
            assert np.all(for_each > jerk_cost)
    # a random smooth perturbation spanning every interval increases the cost too
    weights = rng.normal(size=len(times) - 1)

    def pert(t):
        return sum(w * bump3(t, a, b) for w, a, b in zip(weights, times[:-1], times[1:], strict=True))

    perturbed = _gauss_integral(lambda t: (traj.spline(t, 3) + 0.05 * pert(t)[:, None]) ** 2, times)
    assert np.all(perturbed > jerk_cost)
    # and so does another admissible interpolant: the septic spline through the same points
    septic = via_point_spline(times, points, order=7)
    assert np.all(_gauss_integral(lambda t: septic.spline(t, 3) ** 2, times) > jerk_cost)


def test_septic_spline_is_the_minimum_snap_interpolant(rng):
    times, points = _random_via(rng, k=5, n=2)
    traj = via_point_spline(times, points, order=7)
    snap_cost = _gauss_integral(lambda t: traj.spline(t, 4) ** 2, times)
    for i in range(len(times) - 1):
        a, b = times[i], times[i + 1]
        u = np.polynomial.Polynomial([-a, 1]) * np.polynomial.Polynomial([b, -1])
        d4 = (u**4).deriv(4)

        def bump4(t, a=a, b=b, d4=d4):
            return np.where((t >= a) & (t <= b), d4(t), 0.0)[:, None]

        cross = _gauss_integral(lambda t, f=bump4: traj.spline(t, 4) * f(t), times)
        scale = np.sqrt(snap_cost * _gauss_integral(lambda t, f=bump4: f(t) ** 2, times))
        assert np.all(np.abs(cross) < 1e-9 * scale)


def test_trajectory_resample_and_evaluate(rng):
    times, points = _random_via(rng, k=4, n=2)
    traj = via_point_spline(times, points, dt=1e-3)
    coarse = traj.resample(1e-2)
    assert coarse.dt == 1e-2 and coarse.duration == pytest.approx(traj.duration)
    np.testing.assert_allclose(coarse.q, traj.q[::10], atol=1e-12)
    np.testing.assert_allclose(coarse.jerk, traj.jerk[::10], atol=1e-9)
    assert coarse.spline is traj.spline
    with pytest.raises(TrajectoryError, match="hold=True"):
        traj.evaluate(traj.end_time + 0.1)
    held = traj.evaluate([traj.end_time + 1.0], 0, hold=True)
    np.testing.assert_allclose(held[0], points[-1], atol=1e-12)
    np.testing.assert_array_equal(traj.evaluate([traj.end_time + 1.0], 2, hold=True), 0.0)
    with pytest.raises(TrajectoryError, match="divide"):
        traj.resample(0.3331)
    with pytest.raises(ValueError, match="read-only"):
        traj.q[0, 0] = 1.0


def test_to_frame(rng):
    traj = minimum_jerk_move([0.0, 1.0], [1.0, 0.0], 1.0, dt=0.1)
    df = traj.to_frame()
    assert list(df.columns) == ["t", "q1", "q2", "qd1", "qd2", "qdd1", "qdd2", "jerk1", "jerk2"]
    assert len(df) == 11
    np.testing.assert_allclose(df["qd2"].to_numpy(), traj.qd[:, 1])
    assert df["q1"].iloc[5] == pytest.approx(0.5)


def test_quintic_spline_builds_fast(circle):
    start = time.perf_counter()
    traj = via_point_spline(circle.via_times, circle.via_points, dt=1e-3)
    elapsed = time.perf_counter() - start
    assert len(traj) == 10001
    assert elapsed < 0.25, elapsed


# --- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("times", "points", "error", "match"),
    [
        ([0.0, 1.0, 1.0], np.zeros((3, 2)), ViaPointTimeError, r"strictly increasing.*sort the via points"),
        ([0.0, 2.0, 1.0], np.zeros((3, 2)), ViaPointTimeError, r"t\[2\] = 1 s <= t\[1\] = 2 s"),
        ([0.0, 1.0, 2.0], np.zeros((2, 2)), TrajectoryError, r"shape \(K, n\) = \(3, n\).*one row per via"),
        ([0.0, 1.0], np.zeros(2), TrajectoryError, r"points\[:, None\]"),
        ([[0.0, 1.0]], np.zeros((2, 2)), TrajectoryError, r"1-D array of shape \(K,\)"),
        ([0.0], np.zeros((1, 2)), TrajectoryError, r"at least 2 via points.*add the end point"),
        ([0.0, np.nan], np.zeros((2, 2)), TrajectoryError, r"times must be finite.*replace them"),
        ([0.0, 1.0], [[0.0, np.inf], [0.0, 0.0]], TrajectoryError, r"rows \[0\].*joint angles in rad"),
    ],
)
def test_bad_via_points(times, points, error, match):
    with pytest.raises(error, match=match):
        via_point_spline(times, points)


def test_bad_spline_options():
    with pytest.raises(TrajectoryError, match=r"order must be 5 .* or 7"):
        via_point_spline([0.0, 1.0], np.zeros((2, 1)), order=3)
    with pytest.raises(TrajectoryError, match="dt must be a positive"):
        via_point_spline([0.0, 1.0], np.zeros((2, 1)), dt=0.0)
    with pytest.raises(TrajectoryError, match="integer number of steps"):
        via_point_spline([0.0, 1.0], np.zeros((2, 1)), dt=0.3)
    with pytest.raises(TrajectoryError, match="one shape"):
        minimum_jerk_move([0.0, 1.0], [0.0], 1.0)
    with pytest.raises(TrajectoryError, match="positive finite time"):
        minimum_jerk_move([0.0], [1.0], -1.0)
    with pytest.raises(TrajectoryError, match="finite joint angles"):
        minimum_jerk_move([np.nan], [1.0], 1.0)
    assert issubclass(ViaPointTimeError, TrajectoryError) and issubclass(TrajectoryError, ValueError)


# --- limits ---------------------------------------------------------------------------------
def test_check_limits_names_joint_time_and_limit(robot):
    q1 = np.zeros(6)
    q1[2] = -2.0
    fast = minimum_jerk_move(np.zeros(6), q1, 0.5)  # peak 1.875 * 2 / 0.5 = 7.5 rad/s at 0.25 s
    with pytest.raises(LimitViolationError, match=r"joint 3 \(joint3\) peaks at \|qd\| = 7\.5 rad/s") as err:
        fast.check_limits(robot)
    msg = str(err.value)
    assert "t = 0.2500 s" in msg and "3.14 rad/s" in msg and "lengthen the duration" in msg
    minimum_jerk_move(np.zeros(6), q1, 2.0).check_limits(robot)  # 1.875 rad/s: fine
    q1[2] = 0.5  # joint 3's upper limit is 11 deg = 0.192 rad
    with pytest.raises(LimitViolationError, match=r"joint 3 .* q = 0\.5 rad, beyond its upper limit 0\.192"):
        minimum_jerk_move(np.zeros(6), q1, 5.0).check_limits(robot)
    with pytest.raises(TrajectoryError, match="has 6"):
        minimum_jerk_move([0.0], [1.0], 1.0).check_limits(robot)


# --- Cartesian paths and the paper circle ----------------------------------------------------
def test_paper_circle_poses_formula():
    t = np.array([0.0, 2.5, 5.0, 7.5, 10.0])
    P = paper_circle_poses(t)
    expected = np.array(
        [[0.3, 0.5, 0.3], [0.45, 0.25, 0.32], [0.3, 0.0, 0.3], [0.15, 0.25, 0.28], [0.3, 0.5, 0.3]]
    )
    np.testing.assert_allclose(P[:, :3, 3], expected, atol=1e-15)
    np.testing.assert_array_equal(P[:, :3, :3], np.broadcast_to(np.diag([1.0, -1.0, -1.0]), (5, 3, 3)))
    np.testing.assert_array_equal(P[:, 3], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (5, 4)))


def test_paper_circle_via_points_lie_on_the_circle(robot, circle):
    assert circle.via_times.shape == (11,) and circle.via_points.shape == (11, 6)
    np.testing.assert_allclose(circle.via_times, np.arange(11.0), atol=1e-12)
    np.testing.assert_array_equal(circle.via_points[[0, -1]], 0.0)
    targets = paper_circle_poses(circle.via_times)
    for k in range(1, 10):
        T = fk(robot, circle.via_points[k])
        assert np.linalg.norm(T[:3, 3] - targets[k, :3, 3]) < 1e-8
        np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-8)
    # and the sampled reference passes through them at the via times
    np.testing.assert_allclose(circle.q[::1000], circle.via_points, atol=1e-12)
    # the q = 0 endpoints: flange at the zero pose, at rest
    np.testing.assert_allclose(fk(robot, circle.q[0])[:3, 3], [0.207, 0.0, 0.112], atol=1e-5)
    np.testing.assert_allclose(circle.qd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(circle.qdd[[0, -1]], 0.0, atol=1e-10)


def test_paper_circle_within_limits(robot, circle):
    assert circle.duration == pytest.approx(10.0) and circle.t.shape == (10001,) and circle.dt == 1e-3
    circle.check_limits(robot)
    peak = np.abs(circle.qd).max(axis=0)
    assert np.all(peak < robot.velocity_limit)
    # measured: joint 3 is the fastest, about 2.49 rad/s, while leaving the zero pose
    assert peak[2] == pytest.approx(2.487, abs=5e-3)
    assert np.all(circle.q >= robot.lower) and np.all(circle.q <= robot.upper)


def test_paper_circle_too_fast_raises(robot):
    with pytest.raises(LimitViolationError, match=r"velocity limits of xArm6: joint 3 .*3\.14 rad/s"):
        paper_circle(robot, duration=1.0)
    fast = paper_circle(robot, duration=1.0, check_limits=False)
    assert np.abs(fast.qd).max() > 3.14


def test_paper_circle_options(robot, circle):
    on_loop = paper_circle(robot, endpoints_at_zero=False, dt=1e-2)
    start = fk(robot, on_loop.q[0])
    np.testing.assert_allclose(start[:3, 3], [0.3, 0.5, 0.3], atol=1e-8)
    np.testing.assert_allclose(on_loop.via_points[1:-1], circle.via_points[1:-1], atol=1e-8)
    septic = paper_circle(robot, order=7, dt=1e-2)
    assert septic.order == 7
    np.testing.assert_allclose(septic.jerk[[0, -1]], 0.0, atol=1e-9)
    with pytest.raises(TrajectoryError, match="n_via >= 3"):
        paper_circle(robot, n_via=2)


def test_cartesian_path_seeded_ik_and_failure(robot):
    times = np.arange(7.0)
    poses = paper_circle_poses(times, duration=6.0)
    traj = cartesian_path(robot, times, poses, dt=1e-2)
    for k in range(7):
        np.testing.assert_allclose(fk(robot, traj.via_points[k])[:3, 3], poses[k, :3, 3], atol=1e-8)
    # seeded from the previous solution: consecutive via points on one branch, no jumps
    assert np.max(np.abs(np.diff(traj.via_points, axis=0))) < 1.0
    np.testing.assert_allclose(ik_via_points(robot, poses, times=times), traj.via_points, atol=1e-12)
    far = poses.copy()
    far[2, :3, 3] = [2.0, 0.0, 0.3]  # 2 m away: out of reach
    with pytest.raises(IKError, match=r"waypoint 2 \(t = 2 s\)"):
        cartesian_path(robot, times, far)
    with pytest.raises(TrajectoryError, match=r"K = len\(times\) = 7"):
        cartesian_path(robot, times, poses[:3])
    with pytest.raises(ViaPointTimeError):
        cartesian_path(robot, times[::-1], poses)


def test_trajectory_is_a_value_object(circle):
    assert isinstance(circle, Trajectory)
    assert circle.n == 6 and len(circle) == 10001
    assert circle.start_time == 0.0 and circle.end_time == 10.0


def test_plot_trajectory_writes_png(tmp_path, robot, circle):
    from armtune.plotting.trajectories import plot_trajectory

    path = plot_trajectory(circle.resample(1e-2), tmp_path / "fig" / "fig8.png", robot=robot, title="circle")
    assert path.exists() and path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(TrajectoryError, match="6 names"):
        plot_trajectory(circle, tmp_path / "x.png", joint_labels=["a"])


def test_paper_circle_flange_between_via_points(robot, circle):
    # the joint spline only touches the loop at the via points; mid-loop it stays within 1 cm
    t = np.linspace(4.0, 6.0, 21)
    flange = np.array([fk(robot, q)[:3, 3] for q in circle.evaluate(t)])
    deviation = np.linalg.norm(flange - paper_circle_poses(t)[:, :3, 3], axis=1)
    assert deviation.max() < 0.01
    assert deviation.max() > 1e-4


# --- trajectories from arrays and functions -------------------------------------------------
def test_from_arrays_derivatives_by_the_quintic_spline():
    t = np.linspace(0.0, 2.0, 201)
    c = np.array([[0.3, -1.0, 0.5, 0.2, -0.1, 0.05], [1.0, 0.0, -0.4, 0.0, 0.3, -0.02]])  # degree 5
    polys = [np.polynomial.Polynomial(ci) for ci in c]
    q = np.stack([p(t) for p in polys], axis=1)
    traj = Trajectory.from_arrays(t, q)
    np.testing.assert_array_equal(traj.q, q)
    assert traj.dt == pytest.approx(1e-2, rel=1e-12) and len(traj.via_times) == 0
    # the not-a-knot quintic spline reproduces a quintic exactly: derivatives to rounding
    for arr, d, tol in ((traj.qd, 1, 1e-10), (traj.qdd, 2, 1e-9), (traj.jerk, 3, 1e-7)):
        exact = np.stack([p.deriv(d)(t) for p in polys], axis=1)
        np.testing.assert_allclose(arr, exact, atol=tol)
    # a sine at 1 ms: interpolation error O(h^5)
    t = np.linspace(0.0, 2.0, 2001)
    s = Trajectory.from_arrays(t, np.sin(3.0 * t))
    np.testing.assert_allclose(s.qd[:, 0], 3.0 * np.cos(3.0 * t), atol=1e-9)
    np.testing.assert_allclose(s.qdd[:, 0], -9.0 * np.sin(3.0 * t), atol=1e-6)
    np.testing.assert_allclose(s.evaluate(0.5005, 1), [3.0 * np.cos(1.5015)], atol=1e-9)


def test_from_arrays_keeps_given_derivatives_and_checks_the_step():
    t = np.linspace(0.0, 1.0, 101)
    q, qd, qdd = np.sin(2 * t)[:, None], 2 * np.cos(2 * t)[:, None], -4 * np.sin(2 * t)[:, None]
    traj = Trajectory.from_arrays(t, q, qd, qdd)
    np.testing.assert_array_equal(traj.qd, qd)
    np.testing.assert_array_equal(traj.qdd, qdd)
    np.testing.assert_allclose(traj.evaluate(t[37], 1), qd[37], atol=1e-12)
    mid = 0.5 * (t[37] + t[38])  # the quintic Hermite curve between samples
    np.testing.assert_allclose(traj.evaluate(mid), [np.sin(2 * mid)], atol=1e-12)
    np.testing.assert_allclose(traj.jerk[:, 0], -8 * np.cos(2 * t), atol=1e-3)
    assert traj.resample(0.005).t.size == 201
    bent = t.copy()
    bent[40] += 1e-4
    with pytest.raises(TrajectoryError, match=r"uniformly spaced .* t\[40\] - t\[39\]"):
        Trajectory.from_arrays(bent, q)
    bad = q.copy()
    bad[7] = np.nan
    with pytest.raises(TrajectoryError, match=r"q has a NaN or inf at sample 7"):
        Trajectory.from_arrays(t, bad)
    with pytest.raises(TrajectoryError, match=r"qd must have shape \(101, n\)"):
        Trajectory.from_arrays(t, q, qd[:50])


def test_from_function_uses_the_closed_form():
    w = np.array([1.0, 2.5])

    def f(t):
        return np.sin(np.outer(t, w)), w * np.cos(np.outer(t, w))

    traj = Trajectory.from_function(f, 2.0, 1e-3)
    np.testing.assert_array_equal(traj.qd, w * np.cos(np.outer(traj.t, w)))
    np.testing.assert_allclose(traj.qdd, -(w**2) * np.sin(np.outer(traj.t, w)), atol=1e-7)
    fine = traj.resample(2e-4)
    np.testing.assert_array_equal(fine.q, np.sin(np.outer(fine.t, w)))
    assert traj.qd[0, 0] == 1.0  # starts in motion
    with pytest.raises(TrajectoryError, match=r"output 0 has shape \(3,\)"):
        Trajectory.from_function(lambda t: np.zeros(3), 1.0, 1e-2)
    with pytest.raises(TrajectoryError, match="raised ZeroDivisionError"):
        Trajectory.from_function(lambda t: 1 / 0, 1.0, 1e-2)
    with pytest.raises(TrajectoryError, match="does not divide"):
        Trajectory.from_function(f, 1.0, 0.3)


def test_sinusoid_derivatives_are_exact():
    A, f, ph, c = np.array([0.3, 0.1, 0.0]), np.array([0.5, 2.0, 1.0]), np.array([0.0, 1.0, 2.0]), 0.2
    traj = sinusoid(A, f, phase=ph, offset=c, duration=3.0, dt=1e-3)
    w = 2 * np.pi * f
    x = np.outer(traj.t, w) + ph
    np.testing.assert_allclose(traj.q, c + A * np.sin(x), atol=1e-15)
    np.testing.assert_allclose(traj.qd, A * w * np.cos(x), atol=1e-14)
    np.testing.assert_allclose(traj.qdd, -A * w**2 * np.sin(x), atol=1e-13)
    np.testing.assert_allclose(traj.jerk, -A * w**3 * np.cos(x), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(1.234, 5), A * w**5 * np.cos(1.234 * w + ph), atol=1e-10)
    assert traj.qd[0, 0] == pytest.approx(0.3 * np.pi)  # in motion at t = 0
    with pytest.raises(TrajectoryError, match="one length n"):
        sinusoid([0.1, 0.2], [1.0, 2.0, 3.0], duration=1.0)
    with pytest.raises(TrajectoryError, match="frequency must be >= 0"):
        sinusoid(0.1, -1.0, duration=1.0)


def test_via_points_with_boundary_velocities(rng):
    times, points = _random_via(rng, k=5, n=2)
    v0, v1 = np.array([0.5, -0.2]), np.array([0.0, 0.8])
    traj = via_point_spline(times, points, dt=1e-2, start_velocity=v0, end_velocity=v1)
    np.testing.assert_allclose(traj.evaluate(times), points, atol=1e-12)
    np.testing.assert_allclose(traj.qd[0], v0, atol=1e-12)
    np.testing.assert_allclose(traj.qd[-1], v1, atol=1e-12)
    np.testing.assert_allclose(traj.qdd[[0, -1]], 0.0, atol=1e-10)
    rest = via_point_spline(times, points, dt=1e-2)
    same = via_point_spline(times, points, dt=1e-2, start_velocity=np.zeros(2), end_velocity=[0.0, 0.0])
    np.testing.assert_array_equal(rest.q, same.q)
    with pytest.raises(TrajectoryError, match="start_velocity must be finite"):
        via_point_spline(times, points, start_velocity=[np.nan, 0.0])


# --- Cartesian shapes by IK -------------------------------------------------------------------
def test_circle_flange_path_by_fk(robot):
    traj = cartesian_shape(robot, "circle", size=0.08, duration=4.0, plane="xy", centre=(0.02, 0, 0.05))
    home = fk(robot, robot.configurations["ready"])
    centre = home[:3, 3] + [0.02, 0.0, 0.05]
    P = np.stack([fk(robot, q) for q in traj.q])
    radius = np.linalg.norm(P[:, :2, 3] - centre[:2], axis=1)
    assert np.max(np.abs(radius - 0.08)) < 1e-6
    assert np.max(np.abs(P[:, 2, 3] - centre[2])) < 1e-6  # in the plane z = centre
    assert np.max(np.abs(P[:, :3, :3] - home[:3, :3])) < 1e-6  # tool orientation held
    np.testing.assert_allclose(P[0, :3, 3], centre + [0.08, 0.0, 0.0], atol=1e-6)
    angle = np.unwrap(np.arctan2(P[:, 1, 3] - centre[1], P[:, 0, 3] - centre[0]))
    np.testing.assert_allclose(angle, 2 * np.pi * traj.t / 4.0, atol=1e-5)  # constant rate
    assert np.linalg.norm(traj.qd[0]) > 0.05  # starts in motion
    assert traj.ik_error is not None and traj.ik_error[0] < 1e-6 and traj.ik_error[1] < 1e-6
    worst = max(np.max(np.abs(radius - 0.08)), np.max(np.abs(P[:, 2, 3] - centre[2])))
    assert worst <= traj.ik_error[0] + 1e-15


@pytest.mark.parametrize("shape", ["line", "figure_eight"])
def test_line_and_figure_eight_follow_their_formulas(robot, shape):
    traj = cartesian_shape(robot, shape, size=0.06, duration=3.0, plane="yz", timing="smooth")
    home = fk(robot, robot.configurations["ready"])
    P = np.stack([fk(robot, q)[:3, 3] for q in traj.q])
    s = traj.t / 3.0
    phi = 2 * np.pi * (10 * s**3 - 15 * s**4 + 6 * s**5)
    y = home[1, 3] + 0.06 * np.sin(phi)
    z = home[2, 3] + (0.0 if shape == "line" else 0.03 * np.sin(2 * phi))
    np.testing.assert_allclose(P[:, 1], y, atol=1e-6)
    np.testing.assert_allclose(P[:, 2], z, atol=1e-6)
    np.testing.assert_allclose(P[:, 0], home[0, 3], atol=1e-6)
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-6)  # smooth timing: at rest at the ends


def test_cartesian_shape_errors(robot):
    with pytest.raises(IKError, match=r"circle at t = 0 s: .* from 8 starts"):
        cartesian_shape(robot, "circle", size=0.5, duration=2.0, centre=(1.5, 0, 0))
    with pytest.raises(LimitViolationError, match="velocity limits"):
        cartesian_shape(robot, "circle", size=0.15, duration=0.2, dt=1e-3, ik_step=0.01)
    with pytest.raises(TrajectoryError, match="unknown Cartesian shape 'square'"):
        cartesian_shape(robot, "square", size=0.1, duration=1.0)
    with pytest.raises(TrajectoryError, match="unknown plane 'xw'"):
        cartesian_shape(robot, "circle", size=0.1, duration=1.0, plane="xw")


def test_ik_multistart_reaches_what_one_start_misses(robot, rng):
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    missed = 0
    for _ in range(30):
        target = fk(robot, rng.uniform(lo, hi))
        seed = rng.uniform(lo, hi)
        if ik(robot, target, seed, raise_on_failure=False).success:
            continue
        missed += 1
        res = ik_multistart(robot, target, seed)
        assert res.success and np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
        np.testing.assert_allclose(fk(robot, res.q), target, atol=1e-9)
    assert missed >= 5
    seeds = start_seeds(robot, robot.q_zero, 4)
    assert seeds.shape == (4, 6) and np.array_equal(seeds[0], robot.q_zero)
    np.testing.assert_array_equal(seeds, start_seeds(robot, robot.q_zero, 4))  # deterministic


# --- CSV files ------------------------------------------------------------------------------
def test_csv_samples_and_via_points(tmp_path):
    sine = sinusoid([0.2, 0.1], [0.5, 1.0], duration=1.0, dt=1e-2)
    path = tmp_path / "motion.csv"
    lines = ["# a sinusoid", "t,q1,q2,qd1,qd2"]
    lines += [
        ",".join(repr(float(x)) for x in (t, *q, *qd))
        for t, q, qd in zip(sine.t, sine.q, sine.qd, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    traj = from_csv(path, n=2)
    np.testing.assert_array_equal(traj.q, sine.q)
    np.testing.assert_array_equal(traj.qd, sine.qd)
    np.testing.assert_allclose(traj.qdd, sine.qdd, atol=1e-4)
    via = tmp_path / "via.csv"
    via.write_text("t,q1,q2,qd1,qd2\n0,0,0,0.5,0\n1,0.4,-0.2,,\n2.5,0.1,0.3,0,0\n")
    v = from_csv(via, kind="via", dt=1e-2)
    np.testing.assert_allclose(v.evaluate([0.0, 1.0, 2.5]), [[0, 0], [0.4, -0.2], [0.1, 0.3]], atol=1e-12)
    np.testing.assert_allclose(v.qd[0], [0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize(
    ("text", "kind", "match"),
    [
        ("t,q1,q2\n0,0,0\n0.1,abc,0\n0.2,0,0\n", "via", r"^m\.csv: row 3, column q1: 'abc' is not a number"),
        ("t,q1,q2\n0,0,0\n0.1,0\n", "via", r"^m\.csv: row 3 has 2 values, the header 3"),
        ("time,q1,q3\n0,0,0\n1,0,0\n", "via", r"^m\.csv: row 1: unknown column 'q3'"),
        ("x,q1\n0,0\n1,0\n", "via", r"^m\.csv: row 1: the first column must be 't'"),
        ("t,q1\n0,0\n1,\n", "via", r"^m\.csv: row 3, column q1: empty"),
        ("t,q1\n0,0\n1,1\n0.5,2\n", "via", r"^m\.csv: via-point times must be strictly increasing"),
        (
            "t,q1\n" + "".join(f"{0.1 * k + (0.01 if k == 4 else 0)},0\n" for k in range(8)),
            "samples",
            r"^m\.csv: t must be uniformly",
        ),
        ("t,q1,q2\n0,0,0\n1,0,0\n", "via", r"^m\.csv: has 2 joint columns .* the robot has 6"),
    ],
)
def test_csv_errors_name_file_row_and_column(tmp_path, text, kind, match):
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(TrajectoryError, match=match):
        from_csv(path, kind=kind, n=6 if "robot has 6" in match else None)


def test_a_motion_shorter_than_one_step_is_refused_in_one_line():
    """A paper circle of 3e-297 s (a fuzzed config) is refused before its spline divides by it."""
    from armtune.errors import TrajectoryError
    from armtune.motion import paper_circle
    from armtune.robot import xarm6

    with pytest.raises(TrajectoryError, match="shorter than one step"):
        paper_circle(xarm6(), duration=3.3122234114034526e-297, dt=1e-3)
