"""armtune against MuJoCo: the same arm, motion, step, integrator and law, on the same threads.

The job (:mod:`armtune.sim.stage`; :mod:`armtune.results.mujoco_stage` on MuJoCo) is the law MuJoCo's
actuators run natively: joint PD on held set points plus gravity compensation plus a held feed-forward
torque (the reference's rigid-body torque less gravity), re-evaluated at every RK4 stage, no contacts,
no friction. Two arms: the xArm6 (armtune's model and, for MuJoCo, the URDF it comes from) and the
7-joint Franka Panda of example-robot-data. The motion is a 2 s minimum-jerk move of every joint by 0.3
rad from the arm's ready pose, at 1 kHz; the batch is B runs from initial states displaced by up to 0.02
rad.

Three engines run it in one process, alternating, best of ``--repeats``:

* armtune's compiled stage kernel (:mod:`armtune.sim.kernel.stage_pd`), B runs over ``--threads``
  threads (the GIL released);
* ``mujoco.rollout`` on MuJoCo's model of the same URDF (one general actuator per joint, body gravity
  compensation), its persistent thread pool with one ``MjData`` per thread, the output array
  preallocated;
* a plain Python loop on Pinocchio's ABA (NumPy arithmetic per stage), single-threaded, on a few runs.

Throughput is runs per second per thread. The IAE of every run (summed over the joints) is printed
for each engine with the largest relative difference to armtune's: the work is the same when they
agree within 1e-6. MuJoCo's time per step is split into its RK4 step alone (``mj_step`` in a C loop:
``rollout`` of one run) and the rest; armtune's per step beside it.

Run: ``python benchmarks/bench_peers.py [--threads N] [--batch B] [--repeats R]``. The last lines are
``<arm>_<engine>_sims_per_s_per_core``, ``<arm>_iae_max_rel_diff`` and ``armtune_over_mujoco =
<armtune's throughput / MuJoCo's on the xArm6>`` (goal: at least 2).
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

from armtune.motion import minimum_jerk_move
from armtune.results.mujoco_stage import mujoco_inputs, mujoco_stage, run_stage_mujoco
from armtune.robot import xarm6
from armtune.robot.library import xarm6_urdf_path
from armtune.robot.zoo import ZOO
from armtune.sim.stage import run_stage_kernel, run_stage_pinocchio, stage_job

DURATION, DT, STROKE, SPREAD = 2.0, 1e-3, 0.3, 0.02


def best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_arm(name: str, robot, urdf, threads: int, batch: int, repeats: int, n_pin: int) -> dict[str, float]:
    start = robot.configurations["ready"]
    motion = minimum_jerk_move(start, start + STROKE, DURATION, dt=DT)
    job = stage_job(
        robot, motion.q, motion.qd, motion.qdd, DT, batch=batch, spread=SPREAD, rng=np.random.default_rng(7)
    )
    steps = job.qr.shape[0] - 1
    stage = mujoco_stage(urdf, job)
    datas = [mujoco.MjData(stage.model) for _ in range(threads)]
    inputs = mujoco_inputs(stage, job)

    iae_k = run_stage_kernel(job, threads)
    iae_m = run_stage_mujoco(stage, job, datas, inputs)
    t_pin = time.perf_counter()
    iae_p = run_stage_pinocchio(job.head(n_pin))
    t_pin = (time.perf_counter() - t_pin) / n_pin

    from mujoco import rollout

    state = np.empty((batch, steps, inputs[0].shape[1]))
    one_state = np.empty((1, steps, inputs[0].shape[1]))

    def mujoco_run() -> None:
        rollout.rollout(stage.model, datas, inputs[0], inputs[1], state=state, persistent_pool=True)

    def mujoco_one() -> None:
        rollout.rollout(stage.model, datas[0], inputs[0][:1], inputs[1], state=one_state)

    t_k, t_m, t_m1, t_k1 = np.inf, np.inf, np.inf, np.inf
    for _ in range(repeats):
        t_k = min(t_k, best_of(lambda: run_stage_kernel(job, threads), 1))
        t_m = min(t_m, best_of(mujoco_run, 1))
        t_k1 = min(t_k1, best_of(lambda: run_stage_kernel(job.head(1), 1), 1))
        t_m1 = min(t_m1, best_of(mujoco_one, 1))
    rel_m = float(np.max(np.abs(iae_m.sum(1) - iae_k.sum(1)) / np.abs(iae_k.sum(1))))
    rel_p = float(np.max(np.abs(iae_p.sum(1) - iae_k[:n_pin].sum(1)) / np.abs(iae_k[:n_pin].sum(1))))
    rates = {
        "armtune": batch / t_k / threads,
        "mujoco": batch / t_m / threads,
        "pinocchio": 1.0 / t_pin,
    }
    print(f"\n{name}: n = {robot.n}, {steps} RK4 steps of {DT * 1e3:g} ms, B = {batch}, {threads} threads")
    for eng, iae in (("armtune", iae_k), ("mujoco", iae_m), ("pinocchio", iae_p)):
        print(
            f"  {eng:10s} {rates[eng]:10.2f} sims/s per core   mean IAE {iae.sum(1).mean():.9e} rad s "
            f"over {iae.shape[0]} runs"
        )
    print(f"  IAE max relative difference to armtune: mujoco {rel_m:.2e}, pinocchio {rel_p:.2e}")
    print(
        f"  one run on one thread, per RK4 step: armtune {1e6 * t_k1 / steps:.2f} us, "
        f"mujoco rollout {1e6 * t_m1 / steps:.2f} us"
    )
    print(
        f"  time per run in the batch on {threads} threads over a lone run's on one thread x threads: "
        f"armtune {t_k / t_k1 / batch * threads:.2f}, mujoco {t_m / t_m1 / batch * threads:.2f} (1: perfect)"
    )
    return {
        f"{name}_armtune_sims_per_s_per_core": rates["armtune"],
        f"{name}_mujoco_sims_per_s_per_core": rates["mujoco"],
        f"{name}_pinocchio_sims_per_s_per_core": rates["pinocchio"],
        f"{name}_iae_max_rel_diff": max(rel_m, rel_p),
        f"{name}_armtune_over_mujoco": rates["armtune"] / rates["mujoco"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--threads", type=int, default=int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1))
    )
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--pinocchio-runs", type=int, default=2)
    args = ap.parse_args()
    panda = ZOO["panda"]
    out: dict[str, float] = {}
    for name, robot, urdf in (("xarm6", xarm6(), xarm6_urdf_path()), ("panda", panda.load(), panda.file)):
        out.update(bench_arm(name, robot, urdf, args.threads, args.batch, args.repeats, args.pinocchio_runs))
    print()
    for key, value in out.items():
        print(f"{key} = {value:.6g}")
    print(f"armtune_over_mujoco = {out['xarm6_armtune_over_mujoco']:.3f}")


if __name__ == "__main__":
    main()
