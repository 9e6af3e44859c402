"""Parallel efficiency of the campaign executors on one quick campaign: a Table 1 slice.

The campaign is Table 1's own tasks (:func:`armtune.experiments.table1.tasks`): I-DBO, DBO, GWO, PSO
and SciPy's DE on the four engineering problems under the feasibility rules, ``--runs`` runs of
``--evals`` evaluations each (default 5 x 60,000: 100 tasks of 0.1-1 s, about 30 s in one process on
this machine), every task checkpointed to a temporary folder as in a real run. It runs

1. serially in this process (``LocalExecutor(workers=1)``; the baseline),
2. on the local executor with 2 worker processes,
3. on a Ray instance started here with 2 CPUs (its start-up and that of its worker processes are
   printed, not counted: a cluster starts once for many campaigns),

interleaved ``--repeats`` times (default 3). The local pool's time includes starting its worker
processes (spawned: each imports armtune; 0.3 s for a pool of two and two tiny tasks on this machine);
the results of the three must be identical (checked).

Efficiency is ``serial time / (2 x parallel time)``, from times taken close together: each repeat runs
the serial campaign before and after the two parallel ones, and its efficiency takes the mean of the
two serial times; the printed figure is the median over the repeats. On this 2-core virtual machine
the speed of the same serial campaign drifts by up to 25 % from one minute to the next (22.8 to
28.0 s in one run), so a ratio of best times taken minutes apart measured the drift, not the executor
(two serial campaigns run at once in two processes took 4 % longer each than one alone).

Run: ``python benchmarks/bench_scale.py`` (Ray from ``pip install -e ".[ray]"``). The last lines are
``efficiency_local_2 = X`` and ``efficiency_ray_2 = X`` (goal: at least 0.8). Run it on an idle
machine: other processes on the two cores lower both (with Linux's autogroup scheduling, one session
gets one share of the CPUs however many processes it starts, so on a busy machine no executor can
speed up; the script says so).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from armtune.campaign import LocalExecutor, RayExecutor
from armtune.experiments.table1 import Table1Config, tasks

ALGORITHMS = ("idbo", "dbo", "gwo", "pso", "de")


def _autogroup() -> bool:
    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled") as fh:
            return fh.read().strip() == "1"
    except OSError:
        return False


def timed(executor, campaign) -> tuple[float, list]:
    with tempfile.TemporaryDirectory() as ck:
        t = time.perf_counter()
        out = executor.map(campaign, checkpoint_dir=ck)
        return time.perf_counter() - t, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="runs per algorithm and problem")
    ap.add_argument("--evals", type=int, default=60000, help="evaluations per run")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repetitions (median kept)")
    args = ap.parse_args()
    cfg = Table1Config(runs=args.runs, evals=args.evals, algorithms=ALGORITHMS, handling=("deb",))
    campaign = tasks(cfg)
    print(
        f"campaign: Table 1 slice, {len(ALGORITHMS)} algorithms x {len(cfg.problems)} problems x "
        f"{cfg.runs} runs (deb), {cfg.evals} evaluations per run: {len(campaign)} tasks"
    )
    load = os.getloadavg()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in load)} on {os.cpu_count()} CPUs")
    if load[0] > 1.0 and _autogroup():
        print(
            "note: the machine is busy and the kernel's autogroup scheduling is on, so this session gets "
            "one share of the CPUs however many processes it runs: the efficiencies below are bounded "
            "by the others' load, not by the executors"
        )
    LocalExecutor().map(campaign[:1])  # imports and compiled kernels warm in this process

    t0 = time.perf_counter()
    ray_ex = RayExecutor(num_cpus=2, max_in_flight=8)
    ray_ex.connect()
    print(f"ray_start_s = {time.perf_counter() - t0:.2f}")
    t0 = time.perf_counter()
    ray_ex.map(campaign[:4])  # Ray's worker processes start (and import armtune) once per cluster
    print(f"ray_workers_start_s = {time.perf_counter() - t0:.2f}")
    best = {"serial": float("inf"), "local_2": float("inf"), "ray_2": float("inf")}
    eff: dict[str, list[float]] = {"local_2": [], "ray_2": []}
    outs = {}
    try:
        for r in range(args.repeats):
            times = {}
            runs = (("serial", LocalExecutor(1)), ("local_2", LocalExecutor(2)), ("ray_2", ray_ex))
            for name, ex in (*runs, ("serial_after", LocalExecutor(1))):
                t, out = timed(ex, campaign)
                times[name] = t
                outs[name] = out
                key = "serial" if name == "serial_after" else name
                best[key] = min(best[key], t)
                print(f"repeat {r + 1}: {name} {t:.2f} s", flush=True)
            ref = 0.5 * (times["serial"] + times["serial_after"])
            for name in eff:
                eff[name].append(ref / (2 * times[name]))
            print(
                f"repeat {r + 1}: efficiency local_2 {eff['local_2'][-1]:.3f}, ray_2 {eff['ray_2'][-1]:.3f}",
                flush=True,
            )
    finally:
        ray_ex.close()
    strip = [[{k: v for k, v in rec.items() if k != "wall_time"} for rec in o] for o in outs.values()]
    identical = all(s == strip[0] for s in strip)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for name, t in best.items():
        print(f"{name}_s = {t:.2f} (best)")
    print(f"speedup_local_2 = {best['serial'] / best['local_2']:.3f} (of the best times)")
    print(f"speedup_ray_2 = {best['serial'] / best['ray_2']:.3f} (of the best times)")
    print(f"identical = {identical}")
    print(f"efficiency_local_2 = {statistics.median(eff['local_2']):.3f}")
    print(f"efficiency_ray_2 = {statistics.median(eff['ray_2']):.3f}")
    if not identical:
        raise SystemExit("the executors gave different results")


if __name__ == "__main__":
    main()
