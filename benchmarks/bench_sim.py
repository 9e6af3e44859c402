"""Closed-loop simulation speed: the compiled kernel against a plain Python loop on Pinocchio.

Both simulate the same job: the xArm6 following the paper's 10 s circle at 1 kHz with RK4, under
computed-torque PD (eq. 4) and the ``"paper"`` disturbance preset (flange forces through J^T, sensor
noise). The naive loop is what a careful user would write without a compiler: NumPy vector
arithmetic per step and Pinocchio's C++ ABA for each RK4 stage (the wrench passed as Pinocchio
external forces). Both times include the per-trajectory precomputation (nominal M0(q_d), h0).

The kernel's compile time is measured in a fresh process with an empty cache folder, then a second
fresh process shows how long a start takes with the compile cache filled.

Run: ``python benchmarks/bench_sim.py``. The last line is ``speedup_B30 = <kernel sims/s at B=30 /
naive sims/s>`` (target: at least 40).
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

from armtune.controllers import ComputedTorquePD
from armtune.disturbances import make_disturbance
from armtune.robot import xarm6
from armtune.robot.reference import bias, mass_matrix, pinocchio_model
from armtune.trajectories import paper_circle

CHILD = """
import time
t0 = time.perf_counter()
import numpy as np
from armtune.controllers import ComputedTorquePD
from armtune.robot import xarm6
from armtune.sim import simulate
from armtune.trajectories import minimum_jerk_move
robot = xarm6()
motion = minimum_jerk_move(robot.q_zero, robot.configurations["ready"], 0.05)
t1 = time.perf_counter()
simulate(robot, motion, ComputedTorquePD(), record=False)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t2 - t0:.3f}")
"""


def child_start(cache: str) -> tuple[float, float, float]:
    """(import + setup, first simulate call, total) seconds of a fresh process using ``cache``."""
    env = dict(os.environ, ARMTUNE_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    a, b, c = (float(x) for x in out.stdout.split())
    return a, b, c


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
    cache = tempfile.mkdtemp(prefix="armtune-bench-cache-")
    imp, compile_call, _ = child_start(cache)
    print(f"cold process: import + setup {imp:.2f} s, first simulate (compile) {compile_call:.2f} s")
    imp2, call2, total2 = child_start(cache)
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
    print(f"threads: {os.cpu_count()} cores")
    print(f"speedup_B1 = {rates[1] / naive_rate:.2f}")
    print(f"speedup_B300 = {rates[300] / naive_rate:.2f}")
    print(f"speedup_B30 = {rates[30] / naive_rate:.2f}")


if __name__ == "__main__":
    main()
