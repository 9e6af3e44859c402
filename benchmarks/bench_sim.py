"""Closed-loop simulation speed: the compiled kernel against a plain Python loop on Pinocchio.

Both simulate the same job: the xArm6 following the paper's 10 s circle at 1 kHz with RK4, under
computed-torque PD (eq. 4) and the ``"paper"`` disturbance preset (flange forces through J^T, sensor
noise). The naive loop is what a careful user would write without a compiler: NumPy vector
arithmetic per step and Pinocchio's C++ ABA for each RK4 stage (the wrench passed as Pinocchio
external forces). Both times include the per-trajectory precomputation (nominal M0(q_d), h0).

The kernel's compile time is measured in a fresh process with an empty cache folder, then a second
fresh process shows how long a start takes with the compile cache filled. The first use of a new
arm structure is timed in a fresh process with an empty cache: the kernel variant a plain job
needs (``compile_new_arm_s``, wall, and the process's CPU time beside it, which a loaded machine
distorts less), and in the same run the general kernel with every feature compiled in (what every
first use compiled before the kernel was specialised to the features a run uses).

The plain job (computed-torque PD, exact model, no friction, no disturbance, 10 s at 1 kHz, RK4)
at B = 1 is timed against a dynamics-only loop in the same run, alternating: the same plant steps
from the same recorded states under the same torques (``kernel.replay_dynamics``, which must
reproduce the recorded states bit for bit), without control, metrics or checks.

Run: ``python benchmarks/bench_sim.py``. The last lines are ``plain_overhead_ratio = <full loop /
dynamics only, B=1>`` (target: at most 1.3), ``compile_new_arm_s = <seconds>`` (target: at most 15)
and ``speedup_B30 = <kernel sims/s at B=30 / naive sims/s>`` (target: at least 40).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin

from armtune.control import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.motion import paper_circle
from armtune.robot import xarm6
from armtune.robot.pinocchio import bias, mass_matrix, pinocchio_model

CHILD = """
import sys, time
t0 = time.perf_counter()
import numpy as np
from armtune.control import ComputedTorquePD
from armtune.robot import xarm6
from armtune.sim.engine import prepare, run_kernel
from armtune.sim.kernel.loader import ALL_FEATURES
from armtune.motion import minimum_jerk_move
robot = xarm6()
motion = minimum_jerk_move(robot.q_zero, robot.configurations["ready"], 0.05)
features = ALL_FEATURES if sys.argv[1] == "general" else None
t1 = time.perf_counter()
c1 = time.process_time()
run_kernel(prepare(robot, motion, ComputedTorquePD(), record=False), features=features)
t2 = time.perf_counter()
c2 = time.process_time()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t2 - t0:.3f} {c2 - c1:.3f}")
"""


def child_start(cache: str, variant: str = "specialised") -> tuple[float, float, float, float]:
    """(import + setup, first simulate call, total, CPU of the call) seconds of a fresh process using
    ``cache`` (the plain job's specialised kernel variant, or the ``"general"`` one)."""
    env = dict(os.environ, ARMTUNE_CACHE_DIR=cache)
    out = subprocess.run(
        [sys.executable, "-c", CHILD, variant], env=env, capture_output=True, text=True, check=True
    )
    a, b, c, d = (float(x) for x in out.stdout.split())
    return a, b, c, d


def plain_overhead(robot, repeats: int = 7) -> float:
    """Median B = 1 time of the plain job's full loop over the dynamics-only replay of its steps."""
    from armtune.sim.engine import kernel_bundles, kernel_features, prepare, run_kernel
    from armtune.sim.kernel.loader import load_kernel

    motion = paper_circle(robot)
    ctrl = ComputedTorquePD(kp=100.0, kd=20.0)
    rec = prepare(robot, motion, ctrl, record=True)
    kernel = load_kernel(robot, features=kernel_features(rec))
    bundles = kernel_bundles(rec, kernel)
    kernel.run_range(0, 1, *bundles)
    ref, plant, dist, out = bundles[0], bundles[1], bundles[4], bundles[5]
    T, n = len(motion.t), robot.n
    qn, vn = np.empty((T - 1, n)), np.empty((T - 1, n))
    W = np.ascontiguousarray(dist.W[0])
    if not kernel.replay_dynamics(ref, plant, out.Q, out.QD, out.TAU, W, 0, qn, vn):
        raise RuntimeError("the dynamics-only replay failed")
    if not (np.array_equal(qn, out.Q[0, 1:]) and np.array_equal(vn, out.QD[0, 1:])):
        raise RuntimeError("the dynamics-only replay does not reproduce the kernel's states")
    plain = prepare(robot, motion, ctrl, record=False)
    loop_bundles = kernel_bundles(plain, kernel)
    full, dyn, whole, cpu_full, cpu_dyn = [], [], [], [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        kernel.run_range(0, 1, *loop_bundles)
        full.append(time.perf_counter() - t0)
        cpu_full.append(time.process_time() - c0)
        t0, c0 = time.perf_counter(), time.process_time()
        kernel.replay_dynamics(ref, plant, out.Q, out.QD, out.TAU, W, 0, qn, vn)
        dyn.append(time.perf_counter() - t0)
        cpu_dyn.append(time.process_time() - c0)
        t0 = time.perf_counter()
        run_kernel(plain)
        whole.append(time.perf_counter() - t0)
    f, d, w = statistics.median(full), statistics.median(dyn), statistics.median(whole)
    cf, cd = statistics.median(cpu_full), statistics.median(cpu_dyn)
    us = 1e6 / (T - 1)
    print(
        f"plain job B=1 (features {sorted(kernel_features(plain)) or 'none'}), median of {repeats}: "
        f"full loop {f * 1e3:.1f} ms ({f * us:.2f} us per step wall, {cf * us:.2f} us CPU), dynamics "
        f"only {d * 1e3:.1f} ms ({d * us:.2f} us per RK4 step wall, {cd * us:.2f} us CPU); the whole "
        f"run_kernel call (bundles, nominal M0, h0 on the reference) {w * 1e3:.1f} ms, {1 / w:.1f} sims/s"
    )
    print(f"plain_overhead_ratio_cpu = {cf / cd:.3f}")
    return f / d


def naive_run(robot, motion, dist, kp: float, kd: float) -> float:
    """One simulation in plain Python + Pinocchio; returns its total IAE (per-sample sum).

    Kept lean on purpose (a conservative baseline): the flange wrench is mapped through J(q)^T once
    per step, at the step's start, where the kernel maps it at every RK4 stage.
    """
    model, data = pinocchio_model(robot)
    qr, qdr, qddr, dt = motion.q, motion.qd, motion.qdd, motion.dt
    T = len(qr)
    M0 = [mass_matrix(robot, qr[k]) for k in range(T)]
    h0 = [bias(robot, qr[k], qdr[k]) for k in range(T)]
    effort = robot.effort_limit
    wrench, nq, nqd = dist.wrench[0], dist.q_noise[0], dist.qd_noise[0]
    fid = model.getFrameId("flange")
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q, v = qr[0].copy(), qdr[0].copy()
    iae = 0.0
    for k in range(T - 1):
        iae += float(np.abs(qr[k] - q).sum())
        e = qr[k] - (q + nq[k])
        ed = qdr[k] - (v + nqd[k])
        tau = np.clip(M0[k] @ (qddr[k] + kd * ed + kp * e) + h0[k], -effort, effort)
        tau = tau + pin.computeFrameJacobian(model, data, q, fid, lwa).T @ wrench[k]
        k1v = pin.aba(model, data, q, v, tau)
        k2q = v + 0.5 * dt * k1v
        k2v = pin.aba(model, data, q + 0.5 * dt * v, k2q, tau)
        k3q = v + 0.5 * dt * k2v
        k3v = pin.aba(model, data, q + 0.5 * dt * k2q, k3q, tau)
        k4q = v + dt * k3v
        k4v = pin.aba(model, data, q + dt * k3q, k4q, tau)
        q = q + dt / 6.0 * (v + 2 * k2q + 2 * k3q + k4q)
        v = v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    iae += float(np.abs(qr[-1] - q).sum())
    return iae


def main() -> None:
    general = tempfile.mkdtemp(prefix="armtune-bench-cache-")
    _, general_call, _, general_cpu = child_start(general, "general")
    cache = tempfile.mkdtemp(prefix="armtune-bench-cache-")
    imp, compile_call, _, compile_cpu = child_start(cache)
    print(
        f"cold process, new arm structure: import + setup {imp:.2f} s, first simulate (compile) "
        f"{compile_call:.2f} s wall, {compile_cpu:.2f} s CPU; the general kernel (every feature) "
        f"{general_call:.2f} s wall, {general_cpu:.2f} s CPU"
    )
    imp2, call2, total2, _ = child_start(cache)
    print(
        f"warm process: import + setup {imp2:.2f} s, first simulate {call2:.2f} s, start total {total2:.2f} s"
    )
    os.environ["ARMTUNE_CACHE_DIR"] = cache
    from armtune.sim import simulate

    robot = xarm6()
    motion = paper_circle(robot)
    dist = make_disturbance("paper", T=len(motion.t), n=robot.n, dt=motion.dt, rng=np.random.default_rng(0))
    kp, kd = 100.0, 20.0
    simulate(robot, motion, ComputedTorquePD(kp=kp, kd=kd), disturbance=dist, record=False)

    naive_times, naive_iae = [], 0.0
    for _ in range(2):
        t0 = time.perf_counter()
        naive_iae = naive_run(robot, motion, dist, kp, kd)
        naive_times.append(time.perf_counter() - t0)
    naive_rate = 1.0 / statistics.median(naive_times)
    print(
        f"naive Python + Pinocchio loop: {statistics.median(naive_times):.3f} s per simulation, "
        f"{naive_rate:.3f} sims/s"
    )

    rates = {}
    for B, reps in ((1, 5), (30, 3), (300, 1)):
        ctrls = [ComputedTorquePD(kp=kp, kd=kd)] * B
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            res = simulate(robot, motion, ctrls, disturbance=dist, record=False)
            times.append(time.perf_counter() - t0)
        rates[B] = B / statistics.median(times)
        kernel_iae = float(res.metric("IAE_sum")[0])
        print(
            f"kernel B={B:>3}: {statistics.median(times):.3f} s per batch, {rates[B]:.1f} sims/s, "
            f"{rates[B] / naive_rate:.1f}x naive"
        )
    print(
        f"same job: naive IAE_sum {naive_iae:.10g}, kernel IAE_sum {kernel_iae:.10g}, relative difference "
        f"{abs(naive_iae - kernel_iae) / naive_iae:.2e} (the naive loop holds J^T W over each step)"
    )
    ratio = plain_overhead(robot)
    print(f"threads: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    print(f"speedup_B1 = {rates[1] / naive_rate:.2f}")
    print(f"speedup_B300 = {rates[300] / naive_rate:.2f}")
    print(f"compile_general_s = {general_call:.2f}")
    print(f"compile_new_arm_cpu_s = {compile_cpu:.2f}")
    print(f"plain_overhead_ratio = {ratio:.3f}")
    print(f"compile_new_arm_s = {compile_call:.2f}")
    print(f"speedup_B30 = {rates[30] / naive_rate:.2f}")


if __name__ == "__main__":
    main()
