"""Wall time of the paper's full tuning budget: I-DBO, population 30, 10 iterations = 330 simulations.

The job is the Table 4 experiment's DBO-fuzzy-PD search: the xArm6 on the paper's 10 s circle at
1 kHz with RK4, the 'paper' disturbance on, unmodelled joint friction in the plant, base gains in
[0, 200]^2, the whole population simulated as one batch by the compiled kernel. Every one of the 330
evaluations is simulated (``reuse=False``: no answering repeated candidates from the log). The
kernel is compiled (or loaded from its cache) before the clock starts.

Baseline in the same run: one simulation of the same scenario by the plain Python + Pinocchio loop
of ``bench_sim.py``, times 330 (what the same budget costs without the kernel).

Then the realistic loop's cost (:class:`armtune.sim.sensing.Sensing`): the same scenario, a batch of
30 fuzzy-PD candidates as one tuning iteration simulates it, timed with every sensing option off and
with all of them on (filtered backward-difference velocity, second order at 50 Hz, a one-sample
delay, a 2 ms actuator lag and a torque-rate limit), the two alternating in the same run.

A 3,000-simulation tuning of the same scenario follows: population 30 for 100 iterations, again
with every evaluation simulated (3,030 simulations), on ``NUMBA_NUM_THREADS`` threads (default: one
per core; the kernel hands a batch out to the threads in chunks as they free up).

The timed tunings above run without margin requirements (``requirements=None``): they time the
kernel. The requirements' own cost follows on table4-v2's realistic loop (filtered differenced
velocity, two samples of delay, 2 ms lag): a batch of 30 fuzzy-PD candidates simulated alone, and
simulated then checked (:class:`armtune.analysis.requirements.LoopRequirements`: 6 joints x 3
inertia cases x 4 factor corners = 72 loops per candidate), alternating in the same run; and the
same loops' margins by python-control (``armtune.analysis.stability.analyse_loop``, one loop at a time).

Where the time of the tuner comparison's standard budget goes (``--overhead`` runs this part alone):
each model-based optimiser's own time (TPE, GP, CMA-ES; I-DBO beside them) spending 330 evaluations
in the comparison's three spaces (2, 12 and 26 dimensions) at the comparison's population and with
tuners-v2's keywords (:data:`armtune.experiments.tuners.DEPLOYABLE_PARAMS`), on a
closed-form objective with three constraints of the requirements' shape (so that the clock measures
the optimiser, not the objective), per evaluation, over the time of one simulation of the standard
budget's problem (tuners-v2's 2 s circle on the realistic loop, a batch of 30 fuzzy-PD candidates on
one thread) measured in the same run. Both are CPU times of the process (``time.process_time``), which
other jobs on a shared machine do not inflate. TPE and the GP also run as they did before their own time
was cut (Optuna's ask and tell per trial with a Parzen fit per ask; scikit-learn's regressor estimating
the hyperparameters and refitted at each liar step, fresh EI candidates at each), at the same population
and the settings of :data:`BEFORE_PARAMS`, in the same run, and both versions' median best values over
five seeds on the 12-D stand-in are printed, so that the speed-up is shown not to cost quality.

Run: ``python benchmarks/bench_tuning.py [--overhead]``. The last lines are
``paper_budget_tuning_s = <seconds>`` (target: under 20), ``tuning_3000_s = <seconds>`` (target:
under 60), ``sensing_overhead_ratio = <all on / off, per simulation>`` (target: at most 1.15),
``margin_overhead_ratio = <simulate and check / simulate>`` (target: at most 1.05),
``margins_speedup_vs_python_control = <per loop>`` and ``tpe_overhead``, ``gp_overhead``,
``cmaes_overhead``, ``idbo_overhead`` (the optimiser's own time per evaluation over a simulation's, the
largest over the three spaces; target: at most 0.10).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

from armtune.control import ComputedTorquePD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.experiments.table4 import Table4Config
from armtune.optim import Problem
from armtune.sim import simulate
from armtune.sim.sensing import Sensing
from armtune.tuning.problem import Cost, GainSpace, tune

sys.path.insert(0, str(Path(__file__).parent))
from bench_sim import naive_run


def main() -> None:
    if "--overhead" in sys.argv[1:]:
        print_overheads()
        return
    scenario = Table4Config().build()
    pd = ComputedTorquePD(kp=100.0, kd=20.0)
    fuzzy = FuzzyPD.from_errors(
        pd, *scenario.simulate([pd], record=True).tracking_errors(), rules="critical", quantile=0.9
    )
    t0 = time.perf_counter()
    scenario.simulate([fuzzy] * 2)
    print(f"warm-up (kernel load or compile): {time.perf_counter() - t0:.2f} s")

    t0 = time.perf_counter()
    res = tune(
        scenario,
        GainSpace(fuzzy),
        rng=np.random.default_rng(1),
        algorithm="idbo",
        population=30,
        iterations=10,
        cost=Cost("IAE_sum"),
        reuse=False,
        requirements=None,
    )
    wall = time.perf_counter() - t0
    print(
        f"I-DBO tuning: {res.optimizer.n_evals} evaluations, {res.simulations} simulations, "
        f"{res.failures} stopped as failed, best Kp = {res.x[0]:.3f}, Kd = {res.x[1]:.3f}, "
        f"cost {res.cost:.6g}"
    )
    print(
        f"kernel: {wall:.2f} s wall ({res.simulation_time:.2f} s simulating), "
        f"{res.simulations / res.simulation_time:.1f} simulations/s"
    )

    t0 = time.perf_counter()
    naive_run(scenario.nominal, scenario.reference, scenario.disturbance, 100.0, 20.0)
    naive = time.perf_counter() - t0
    print(
        f"baseline: plain Python + Pinocchio, one simulation {naive:.2f} s (frictionless plant, PD), "
        f"x 330 = {330 * naive:.0f} s; ratio {330 * naive / wall:.1f}x"
    )
    t0 = time.perf_counter()
    big = tune(
        scenario,
        GainSpace(fuzzy),
        rng=np.random.default_rng(1),
        algorithm="idbo",
        population=30,
        iterations=100,
        cost=Cost("IAE_sum"),
        reuse=False,
        requirements=None,
    )
    wall_3000 = time.perf_counter() - t0
    print(
        f"I-DBO 30 x 100: {big.simulations} simulations, {big.failures} stopped as failed, "
        f"{wall_3000:.2f} s wall ({big.simulation_time:.2f} s simulating, "
        f"{big.simulations / big.simulation_time:.1f} simulations/s on {numba.get_num_threads()} threads), "
        f"best cost {big.cost:.6g}"
    )
    print(f"paper_budget_tuning_s = {wall:.2f}")
    print(f"tuning_3000_s = {wall_3000:.2f}")
    print(f"sensing_overhead_ratio = {sensing_overhead(scenario, fuzzy):.3f}")
    ratio, speedup = margin_overhead()
    print(f"margin_overhead_ratio = {ratio:.4f}")
    print(f"margins_speedup_vs_python_control = {speedup:.0f}")
    print_overheads()


#: The optimisers whose own time is measured, and the one beside them.
OVERHEAD_ALGORITHMS = ("tpe", "gp", "cmaes", "idbo")
#: The comparison's spaces: shared gains, per-joint gains, shared gains and rule levels.
OVERHEAD_DIMS = (2, 12, 26)


class _Constrained(Problem):
    """A closed-form stand-in for the tuning problem: a shifted, ill-scaled Rosenbrock valley in the
    unit box with three constraints (a ball, a half-space, a band), so that Deb's rules matter."""

    def __init__(self, dim: int) -> None:
        super().__init__(np.zeros(dim), np.ones(dim), n_constraints=3, name=f"overhead-{dim}d")

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = 4.0 * X - 1.5
        f = np.sum(100.0 * (z[:, 1:] - z[:, :-1] ** 2) ** 2 + (1.0 - z[:, :-1]) ** 2, axis=1) + z[:, 0] ** 2
        G = np.column_stack(
            [np.sum((X - 0.4) ** 2, axis=1) - 0.1 * X.shape[1], X[:, 0] - 0.8, 0.05 - X.mean(axis=1)]
        )
        return f, G


#: The keywords the comparison gave TPE and the GP before their own time was cut.
BEFORE_PARAMS: dict[str, dict[str, Any]] = {
    "tpe": {"constant_liar": False},
    "gp": {"n_candidates": 500, "max_points": 100, "hyper_growth": 1.5, "hyper_points": 50},
}


def _before(algorithm: str) -> Any:
    """The optimiser as it ran before its own time was cut, for the same-run comparison, at the
    comparison's population and :data:`BEFORE_PARAMS`: TPE through ``study.ask`` / ``study.tell`` per
    trial with Optuna's ``log Phi`` and a fit per ask, the GP's hyperparameters estimated by
    scikit-learn's ``GaussianProcessRegressor``, which is refitted at every liar step, predicting
    fresh EI candidates at each."""
    import optuna

    from armtune.optim import get_algorithm
    from armtune.optim.bayes import TPE, GaussianProcessBO, expected_improvement

    params = {"pop_size": get_algorithm(algorithm).params()["pop_size"], **BEFORE_PARAMS[algorithm]}

    class PerTrialTPE(TPE):
        _fast_truncnorm = False

        def _sampler(self, seed: int) -> Any:
            return optuna.samplers.TPESampler(
                n_startup_trials=self.n_startup,
                n_ei_candidates=self.n_ei_candidates,
                multivariate=self.multivariate,
                constant_liar=self.constant_liar,
                seed=seed,
            )

    class RefitGP(GaussianProcessBO):
        def _fit(self, U: np.ndarray, y: np.ndarray, kernel: Any = None, optimize: bool = True) -> Any:
            import warnings

            from sklearn.gaussian_process import GaussianProcessRegressor

            gp = GaussianProcessRegressor(
                kernel if kernel is not None else self._kernel(),
                optimizer="fmin_l_bfgs_b" if optimize else None,
                n_restarts_optimizer=0,
                normalize_y=False,
                random_state=0,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                gp.fit(U, y)
            return gp

        def _batch(self) -> np.ndarray:
            y = normal_scores(self._cv, self._fk)
            U = self._U
            if U.shape[0] > self.max_points:
                keep = np.argsort(y, kind="stable")[: self.max_points]
                U, y = U[keep], y[keep]
            n = U.shape[0]
            if self._last_kernel is None or n >= self.hyper_growth * self._hyper_n:
                h = self.hyper_points
                sub = None if h is None or n <= h else np.argsort(y, kind="stable")[:h]
                gp = self._fit(U if sub is None else U[sub], y if sub is None else y[sub], self._last_kernel)
                self._last_kernel, self._hyper_n = gp.kernel_, n
                if sub is not None:
                    gp = self._fit(U, y, self._last_kernel, optimize=False)
            else:
                gp = self._fit(U, y, self._last_kernel, optimize=False)
            picks = np.empty((self.pop_size, U.shape[1]))
            rng, d = self._rng, U.shape[1]
            for k in range(self.pop_size):
                if k:
                    U = np.vstack((U, picks[k - 1]))
                    y = np.append(y, y.min())
                    gp = self._fit(U, y, gp.kernel_, optimize=False)
                n_u = self.n_candidates // 2
                n_l = self.n_candidates - n_u
                best = np.argsort(y, kind="stable")[: min(5, y.shape[0])]
                centre = U[best[rng.integers(0, best.shape[0], n_l)]]
                local = centre + self.local_sd * rng.standard_normal((n_l, d))
                C = np.concatenate((rng.random((n_u, d)), np.clip(local, 0.0, 1.0)))
                C[:, self._span == 0] = 0.0
                mu, sd = gp.predict(C, return_std=True)
                picks[k] = C[int(np.argmax(expected_improvement(mu, sd, float(y.min()))))]
            return picks

    from armtune.optim.bayes import normal_scores

    cls = {"tpe": PerTrialTPE, "gp": RefitGP}[algorithm]
    return cls(**params)


def optimiser_time(
    algorithm: str | Any, dim: int, budget: int = 330, population: int = 30, seed: int = 7
) -> tuple[float, float]:
    """The optimiser's own CPU time per evaluation [s] over ``budget`` evaluations in ``dim``
    dimensions (the objective's time subtracted), at the comparison's population (or its own), and
    the best value it found.

    CPU time of the process (``time.process_time``): other jobs on a shared machine enter neither this
    figure nor :func:`simulation_time`'s. ``algorithm`` is a registered name (run with tuners-v2's
    keywords) or an instance (run as it is)."""
    from armtune.experiments.tuners import DEPLOYABLE_PARAMS, OWN_POPULATION
    from armtune.optim import get_algorithm, minimize

    problem = _Constrained(dim)
    kw: dict[str, Any] = {}
    if isinstance(algorithm, str):
        pop = get_algorithm(algorithm).params()["pop_size"] if algorithm in OWN_POPULATION else population
        kw = {"pop_size": pop, **DEPLOYABLE_PARAMS.get(algorithm, {})}
    t_eval = 0.0
    evaluate = problem._evaluate

    def timed(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nonlocal t_eval
        t0 = time.process_time()
        out = evaluate(X)
        t_eval += time.process_time() - t0
        return out

    problem._evaluate = timed  # type: ignore[method-assign]
    t0 = time.process_time()
    res = minimize(problem, algorithm, rng=np.random.default_rng(seed), max_evals=budget, **kw)
    return (time.process_time() - t0 - t_eval) / res.n_evals, float(res.f)


def simulation_time(repeats: int = 5) -> float:
    """Median CPU time of one simulation of the standard tuner comparison's problem on one thread [s]."""
    from armtune.experiments.registry import shipped_config
    from armtune.tuning.recipes import fuzzy_from_pd_run

    cfg = shipped_config("tuners-v2", "standard")
    scenario = cfg.build()
    fuzzy = fuzzy_from_pd_run(scenario, cfg.controller.build(), **cfg.fuzzy.scheduler())[0]
    grid = np.linspace(0.0, 1.0, 30)
    batch = [
        fuzzy.with_gains(kp, kd) for kp, kd in zip(50.0 + 900.0 * grid, 5.0 + 60.0 * grid[::-1], strict=True)
    ]
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        scenario.simulate(batch[:2])
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            scenario.simulate(batch)
            times.append((time.process_time() - t0) / len(batch))
    finally:
        numba.set_num_threads(threads)
    return float(np.median(times))


#: Seeds of the before/after quality check (12-D, 330 evaluations).
QUALITY_SEEDS = tuple(range(5))


def print_overheads() -> None:
    """Each optimiser's own time per evaluation over a simulation's, TPE's and the GP's before and after
    in the same run, and their median best values before and after; ``<name>_overhead`` lines."""
    t_sim = simulation_time()
    print(
        "one simulation of the standard comparison's problem (2 s circle, one thread): "
        f"{1e3 * t_sim:.2f} ms CPU"
    )
    worst = {}
    for alg in OVERHEAD_ALGORITHMS:
        optimiser_time(alg, 2, budget=60)
        per = [optimiser_time(alg, d)[0] for d in OVERHEAD_DIMS]
        worst[alg] = max(per) / t_sim
        cells = ", ".join(
            f"{d}-D {1e3 * p:.3f} ms ({p / t_sim:.3f})" for d, p in zip(OVERHEAD_DIMS, per, strict=True)
        )
        print(f"{alg}: own time per evaluation {cells}")
        if alg in ("tpe", "gp"):
            old = [optimiser_time(_before(alg), d)[0] for d in OVERHEAD_DIMS]
            cells = ", ".join(
                f"{d}-D {1e3 * p:.3f} ms ({p / t_sim:.3f})" for d, p in zip(OVERHEAD_DIMS, old, strict=True)
            )
            print(
                f"{alg} before: own time per evaluation {cells}; "
                f"largest after / before {max(per) / max(old):.3f}"
            )
    for alg in ("tpe", "gp"):
        new = [optimiser_time(alg, 12, seed=s)[1] for s in QUALITY_SEEDS]
        old = [optimiser_time(_before(alg), 12, seed=s)[1] for s in QUALITY_SEEDS]
        print(
            f"{alg} on the 12-D stand-in, 330 evaluations, median best over seeds {list(QUALITY_SEEDS)}: "
            f"after {np.median(new):.4g}, before {np.median(old):.4g}"
        )
    for alg in OVERHEAD_ALGORITHMS:
        print(f"{alg}_overhead = {worst[alg]:.4f}")


ALL_ON = Sensing(
    velocity="difference",
    velocity_cutoff=50.0,
    velocity_order=2,
    delay=1,
    actuator_tau=0.002,
    torque_rate_limit=2000.0,
)


def sensing_overhead(scenario, fuzzy, repeats: int = 7) -> float:
    """Median per-simulation time with every sensing option on, over the same with all off."""
    grid = np.linspace(0.0, 1.0, 30)
    gains = zip(60.0 + 80.0 * grid, 15.0 + 45.0 * grid[::-1], strict=True)
    batch = [fuzzy.with_gains(kp, kd) for kp, kd in gains]

    def run(sensing: Sensing) -> tuple[float, tuple[str, ...]]:
        options = {**scenario.simulate_options(), "sensing": sensing}
        t0 = time.perf_counter()
        res = simulate(scenario.plant, scenario.reference, batch, record=False, **options)
        return (time.perf_counter() - t0) / len(batch), res.status

    times: dict[str, list[float]] = {"off": [], "on": []}
    for _ in range(repeats):
        for key, sensing in (("off", Sensing()), ("on", ALL_ON)):
            per, status = run(sensing)
            stopped = sum(s != "ok" for s in status)
            if stopped:
                raise RuntimeError(f"sensing {key}: {stopped} stopped early: timings not comparable")
            times[key].append(per)
    off, on = (float(np.median(times[k])) for k in ("off", "on"))
    print(
        f"sensing: {len(batch)} fuzzy-PD candidates per batch, median of {repeats}: off {1e3 * off:.2f} ms, "
        f"all on {1e3 * on:.2f} ms per simulation ({ALL_ON})"
    )
    return on / off


def margin_overhead(repeats: int = 7) -> tuple[float, float]:
    """(simulate + requirement check) / simulate for one population of table4-v2, and the speed-up of
    the batched margins over python-control's, per loop."""
    from armtune.analysis.requirements import LoopRequirements, Requirements
    from armtune.analysis.stability import CASES, analyse_loop
    from armtune.experiments.registry import shipped_config

    scenario = shipped_config("table4-v2", "full").build()
    pd = ComputedTorquePD(kp=100.0, kd=20.0)
    fuzzy = FuzzyPD.from_errors(
        pd, *scenario.simulate([pd], record=True).tracking_errors(), rules="critical", quantile=0.9
    )
    grid = np.linspace(0.0, 1.0, 30)
    gains = zip(300.0 + 2500.0 * grid, 25.0 + 120.0 * grid[::-1], strict=True)
    batch = [fuzzy.with_gains(kp, kd) for kp, kd in gains]
    t0 = time.perf_counter()
    checks = LoopRequirements(Requirements(), scenario, fuzzy)
    setup = time.perf_counter() - t0
    loops = checks.margins(batch[:1]).phase_margin.size
    scenario.simulate(batch[:2])
    checks.violations(batch)
    sim, check = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scenario.simulate(batch)
        t1 = time.perf_counter()
        scenario.simulate(batch)
        t2 = time.perf_counter()
        checks.violations(batch)
        t3 = time.perf_counter()
        sim += [t1 - t0, t2 - t1]
        check.append(t3 - t2)
    t_sim, t_check = float(np.median(sim)), float(np.median(check))
    lin, loop = checks.linearisations[0], checks.loop
    t0 = time.perf_counter()
    count = 0
    for j in range(lin.n):
        for c in range(len(CASES)):
            analyse_loop(1000.0, 60.0, lin.joint(j, c), loop, lin.law)
            count += 1
    per_pc = (time.perf_counter() - t0) / count
    per_ours = t_check / (len(batch) * loops)
    print(
        f"requirements: {len(batch)} candidates x {loops} loops; setup (linearise, responses) {setup:.2f} s "
        f"once per tuning; median of {repeats}: simulate {1e3 * t_sim:.1f} ms, check {1e3 * t_check:.2f} ms "
        f"per batch; {1e6 * per_ours:.1f} us per loop, python-control {1e3 * per_pc:.1f} ms per loop"
    )
    return (t_sim + t_check) / t_sim, per_pc / per_ours


if __name__ == "__main__":
    main()
