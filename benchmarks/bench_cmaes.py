"""The two CMA-ES engines side by side: same search, final values, time per run.

``"cmaes"`` (the ``cmaes`` package's update and stopping rules, ported bitwise in
:mod:`armtune.optim.cma`, with pycma's step-size learning rate and damping, batched sampling, pycma's
boundary transformation; ``--step-size cmaes``: the package's own rate, ``table1-v2``'s engine) against
``"cmaes-pycma"`` (pycma's ``CMAEvolutionStrategy``, the engine of ``table1-v1``), on the four Table 1
problems under both of Table 1's handlings (the feasibility rules on the standard formulations, the
paper's penalty on the paper's), at Table 1's budget (15,000 evaluations) and seeds (run ``i`` uses
``SeedSequence(20250331).spawn(runs)[i]``). Per cell it prints the median final handled value of each
engine, the two-sided Mann-Whitney U p-value of the final values (``scipy.stats.mannwhitneyu``) and the
mean wall time per run of each engine; the runs of the two engines alternate, so a change of machine
load affects both alike. The test is made on the values rounded to ``DIGITS`` significant digits (the
precision of Table 1's tables): where both engines converge to the optimum, the raw values differ only
in their last digits (round-off at the end of each engine's own stopping rules), a difference the raw
test (printed too, ``raw p``) detects at 30 seeds and no reported figure shows.

Run: ``python benchmarks/bench_cmaes.py [--runs 30] [--evals 15000] [--step-size pycma|cmaes]`` (5 min
50 s at the defaults on the 2-core development VM). The last lines are ``min_p_value = X`` (the
smallest p-value over the eight cells), ``holm_min_p = X`` (that one Holm-corrected, i.e. times eight,
at most 1; the engines are statistically indistinguishable at the 5 % level when it is above 0.05) and
``cmaes_time_ratio = X`` (pycma's total time over ``cmaes``').

Measured (pycma 4.6.0, cmaes 0.13.1): by default ``min_p_value = 0.0215`` (the pressure vessel under
the feasibility rules, medians 5886.19 against 5887.16; every other cell p >= 0.97),
``holm_min_p = 0.1720``, ``cmaes_time_ratio = 5.32``; with ``--step-size cmaes`` that cell differs
(medians 5885.58 against 5887.16, p = 1.3e-5, ``holm_min_p = 0.0001``), the seven others not
(p >= 0.17).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.stats import mannwhitneyu

from armtune.optim import minimize
from armtune.optim.stats import spawn_generators
from armtune.problems import TABLE1_PROBLEMS, get_problem

ENGINES = ("cmaes", "cmaes-pycma")
HANDLING = (("deb", "standard"), ("paper-penalty", "paper"))
SEED = 20250331
DIGITS = 10


def mwu(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Mann-Whitney U p-value; 1 when the two samples are the same multiset."""
    if np.array_equal(np.sort(a), np.sort(b)):
        return 1.0
    return float(mannwhitneyu(a, b).pvalue)


def rounded(a: np.ndarray, digits: int = DIGITS) -> np.ndarray:
    """``a`` rounded to ``digits`` significant digits."""
    return np.array([float(f"{v:.{digits - 1}e}") for v in a])


def cell(
    problem: str, handling: str, formulation: str, runs: int, evals: int, step_size: str = "pycma"
) -> dict[str, list[float]]:
    """Final handled values and wall times of both engines over ``runs`` seeds."""
    prob = get_problem(problem, formulation=formulation)
    out: dict[str, list[float]] = {f"{e}:{k}": [] for e in ENGINES for k in ("f", "t")}
    params = {"cmaes": {"step_size": step_size}, "cmaes-pycma": {}}
    for i in range(runs):
        for e in ENGINES:
            rng = spawn_generators(SEED, runs)[i]
            t = time.perf_counter()
            res = minimize(prob, e, rng=rng, max_evals=evals, handling=handling, **params[e])
            out[f"{e}:t"].append(time.perf_counter() - t)
            out[f"{e}:f"].append(res.fitness)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--evals", type=int, default=15000)
    ap.add_argument("--step-size", choices=("pycma", "cmaes"), default="pycma", help="cmaes' step_size")
    args = ap.parse_args()
    prob = get_problem("three-bar-truss")
    for e in ENGINES:  # warm-up: imports
        minimize(prob, e, rng=np.random.default_rng(0), max_evals=500)
    print(f"{args.runs} seeds per cell, {args.evals} evaluations per run, cmaes step_size={args.step_size}")
    print(
        f"{'handling':14s} {'problem':16s} {'median cmaes':>16s} {'median pycma':>16s} {'MWU p':>7s} "
        f"{'raw p':>7s} {'t cmaes [s]':>11s} {'t pycma [s]':>11s}"
    )
    ps, tn, to = [], 0.0, 0.0
    for handling, formulation in HANDLING:
        for problem in TABLE1_PROBLEMS:
            r = cell(problem, handling, formulation, args.runs, args.evals, args.step_size)
            a, b = np.array(r["cmaes:f"]), np.array(r["cmaes-pycma:f"])
            p, p_raw = mwu(rounded(a), rounded(b)), mwu(a, b)
            ps.append(p)
            ta, tb = float(np.mean(r["cmaes:t"])), float(np.mean(r["cmaes-pycma:t"]))
            tn, to = tn + ta, to + tb
            print(
                f"{handling:14s} {problem:16s} {np.median(a):16.10g} {np.median(b):16.10g} {p:7.3f} "
                f"{p_raw:7.3f} {ta:11.3f} {tb:11.3f}"
            )
    print(f"min_p_value = {min(ps):.4f}")
    print(f"holm_min_p = {min(1.0, len(ps) * min(ps)):.4f}")
    print(f"cmaes_time_ratio = {to / tn:.2f}")


if __name__ == "__main__":
    main()
