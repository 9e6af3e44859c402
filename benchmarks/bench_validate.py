"""The second simulator's speed: a 10 s motion on MuJoCo with armtune's compiled law each period.

The job is ``armtune validate``'s: the xArm6 on the paper's 10 s circle at 1 kHz, the table4-v2
realistic loop (filtered difference velocity, 2 samples of delay, 2 ms actuator lag), a fuzzy-PD on
computed torque, disturbance-free, viscous friction only. It runs on the MuJoCo plant compiled from
the shipped URDF (:func:`armtune.results.mujoco_loop.run_mujoco`: RK4, the law in two Numba
functions around ``mj_step``) and, as the baseline in the same run, on MuJoCo alone: the same model
stepped the same number of times under a constant torque, no law. Both exclude compilation (one
warm-up run each); the times are the best of three.

Run: ``python benchmarks/bench_validate.py``. The last lines are ``mujoco_run_s = <seconds per 10 s
motion>`` (target: a few seconds) and ``law_overhead_ratio = <closed loop / MuJoCo stepping alone>``.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from armtune.control import ComputedTorquePD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.results.mujoco_loop import mujoco_plant, run_mujoco
from armtune.robot import xarm6_urdf_path
from armtune.sim.scenario import ScenarioConfig, SimulationSection
from armtune.sim.sensing import REALISTIC


def main() -> None:
    cfg = ScenarioConfig(simulation=SimulationSection(sensing=REALISTIC)).model_dump()
    cfg["disturbance"] = {"preset": "none"}
    cfg["plant"]["coulomb"] = 0.0
    scenario = ScenarioConfig.model_validate(cfg, strict=False).build()
    pd = ComputedTorquePD(kp=400.0, kd=40.0)
    e, de = scenario.simulate([pd], record=True).tracking_errors()
    ctrl = FuzzyPD.from_errors(pd, e, de, rules="critical", quantile=0.9)
    plant = mujoco_plant(xarm6_urdf_path(), scenario.plants[0], dt=scenario.dt)
    T = len(scenario.reference.t)

    def closed_loop() -> None:
        run_mujoco(scenario, ctrl, plant)

    def stepping() -> None:
        data = mujoco.MjData(plant.model)
        data.qpos[plant.qadr] = scenario.reference.q[0]
        data.qfrc_applied[plant.vadr] = 1.0
        for _ in range(T - 1):
            mujoco.mj_step(plant.model, data)

    times = {}
    for name, job in (("closed_loop", closed_loop), ("stepping", stepping)):
        job()
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            job()
            best = min(best, time.perf_counter() - t0)
        times[name] = best
        print(f"{name}: {best:.3f} s for {T - 1} steps ({1e6 * best / (T - 1):.1f} us per step)")
    print(f"mujoco_run_s = {times['closed_loop']:.3f}")
    print(f"law_overhead_ratio = {times['closed_loop'] / times['stepping']:.3f}")


if __name__ == "__main__":
    main()
