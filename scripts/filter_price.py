#!/usr/bin/env python3
"""The price of the margin requirements on the table4-v2 scenario, with the fixed and the tuned filter.

Usage::

    python scripts/filter_price.py [--population 10] [--iterations 8] [--seed 1] [--per-joint]

Tunes the computed-torque PD of table4-v2's best-fixed-PD row (its scenario at the quick budget's
settings, its cost: IAE + 1e-7 x torque-rate integral) with :func:`armtune.tune`'s default optimiser
three times at one budget: without requirements (the unconstrained optimum, in table4-v2's own
box), with the default
requirements (PM >= 45 deg, GM >= 6 dB) and the scenario's fixed 40 Hz second-order velocity
filter, and with the requirements and the filter's cutoff tuned jointly
(:class:`armtune.tuning.velocity_filter.FilterDesign`, order 2, default box and noise weight); with
requirements the gain box is the one derived from them.
Prints each run's gains, cutoff, IAE, smallest margins and noise term, then ``name = value`` lines.
"""

from __future__ import annotations

import argparse

import numpy as np

from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.control import ComputedTorquePD
from armtune.experiments.registry import shipped_config
from armtune.tuning import Cost, GainSpace, tune
from armtune.tuning.velocity_filter import FilterDesign, encoder_noise_variance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--population", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--per-joint", action="store_true", help="a (Kp, Kd) pair per joint")
    args = parser.parse_args()
    cfg = shipped_config("table4-v2", "quick")
    scenario = cfg.build()
    box = {"kp_bounds": tuple(cfg.optimizer.kp_bounds), "kd_bounds": tuple(cfg.optimizer.kd_bounds)}
    cost = Cost("IAE", torque_rate_weight=1e-7)
    template = ComputedTorquePD()
    runs = {
        "unconstrained": (None, None),
        "fixed_filter": (Requirements(), None),
        "tuned_filter": (Requirements(), FilterDesign(order=2)),
    }
    iae = {}
    for name, (req, design) in runs.items():
        bounds = box if req is None else {}  # with requirements: the box derived from them
        space = GainSpace(template, per_joint=args.per_joint, velocity_filter=design, **bounds)
        res = tune(
            scenario,
            space,
            rng=np.random.default_rng(args.seed),
            population=args.population,
            iterations=args.iterations,
            cost=cost,
            seed=args.seed,
            requirements=req,
        )
        tuned = scenario if res.sensing is None else scenario.with_options(sensing=res.sensing)
        sim = tuned.simulate([res.controller], stability=False)
        iae[name] = float(sim.metric("IAE")[0])
        m = LoopRequirements(Requirements(), tuned, res.controller).margins([res.controller])
        pm = float(np.where(m.stable, m.phase_margin, -180.0).min())
        gm = float(np.where(m.stable, np.abs(m.gain_margin_db), 0.0).min())
        cutoff = tuned.options.sensing.velocity_cutoff
        noise = 0.0
        if design is not None:
            var_q = encoder_noise_variance(scenario.disturbance, scenario.nominal.n)
            kd = res.controller.gains(scenario.nominal.n)[1]
            noise = float(design.noise(kd[None], np.array([cutoff]), var_q, scenario.dt)[0])
        met = "off" if req is None else "met" if res.feasible else "NOT met"
        print(
            f"{name}: {res.controller.describe()}, f_c {cutoff:.4g} Hz, cost {res.cost:.5g}, "
            f"IAE {iae[name]:.5g} rad s, noise term {noise:.3g}, min PM {pm:.3g} deg, "
            f"min |GM| {gm:.3g} dB, requirements {met}, {res.simulations} simulations"
        )
    print(f"iae_unconstrained = {iae['unconstrained']:.6g}")
    print(f"iae_fixed_filter = {iae['fixed_filter']:.6g}")
    print(f"iae_tuned_filter = {iae['tuned_filter']:.6g}")
    print(f"price_fixed_filter = {iae['fixed_filter'] / iae['unconstrained']:.4g}")
    print(f"price_tuned_filter = {iae['tuned_filter'] / iae['unconstrained']:.4g}")


if __name__ == "__main__":
    main()
