"""Monte-Carlo robustness, version 2: the controllers that matter, on the realistic loop, with their margins.

Version 1 (:mod:`armtune.experiments.montecarlo`) stays Table 4 v1's controllers on ideal sensing.
Version 2 runs the loop of Table 4 v2 (``[simulation.sensing]``: the filtered difference velocity, the
delay, the actuator lag) and six controllers: **PD** and **fuzzy-PD** (the scheduler scaled from the PD
run, :mod:`armtune.tuning.recipes`); the **best fixed PD** and **DBO-fuzzy-PD** tuned as Table 4 v2
tunes them (unconstrained, its optimiser, box and chatter-weighted cost); and their **deployable**
twins, tuned the same way under the ``[requirements]`` margins as hard constraints (the
``requirements`` of :func:`armtune.tuning.tune`). All four tunings are a pure function of the file,
checkpointed in ``checkpoint/tuning_<row>.json``.

Draw ``k`` is version 1's (:func:`armtune.experiments.montecarlo.draw`) and the ``[ranges]`` of
:class:`armtune.tuning.robust.Robustness` (a flange payload, the control delay, the actuator lag, a
friction factor), sampled by :meth:`~armtune.tuning.robust.Robustness.sample` from ``ranges.seed``: the
payload is merged into the last link and the friction scaled on the plant, the delay and lag replace
the loop's, in the simulation and in the margins alike (:func:`draw_ranges`). Per draw and controller:
the IAE (inf for a run that stopped) and the worst margins on that draw's plant
(:func:`armtune.analysis.draw_margins.draw_margins`: every joint at its smallest, median and largest
inertia along the path, a fuzzy-PD at its factor corners). Per controller, besides the study's IAE
statistics (:mod:`armtune.campaign.montecarlo`): the probability that it stays within its requirements
(every loop stable, phase margin >= the minimum, ``|gain margin|`` >= the minimum in dB) with Wilson's
interval (``requirements.csv``); and over the draws the probability of each ordering in :data:`PAIRS`
with exact binomial intervals.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune._io import fmt
from armtune.analysis.draw_margins import draw_margins
from armtune.analysis.risk import STATISTICS, event_probability, ordering_probabilities, wilson_interval
from armtune.analysis.stability import LoopParameters
from armtune.campaign import Seed
from armtune.campaign.montecarlo import (
    MonteCarloProgress,
    MonteCarloResult,
    MonteCarloSection,
    Study,
    draw_results,
    draw_setup,
    probability_table,
    run_study,
    statistics_label,
    statistics_table,
)
from armtune.control import Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.disturbances.draws import stack
from armtune.errors import ConfigError, OptimizationError
from armtune.experiments.montecarlo import draw, lightest_plant
from armtune.experiments.schema import ExecutionSection, in_process
from armtune.experiments.table4_v2 import OptimizerV2Section, RealisticLoopConfig
from armtune.robot.mismatch import merge_payload
from armtune.robot.model import RobotModel
from armtune.sections import NonNegativeInt, Section
from armtune.sim.scenario import Scenario
from armtune.sim.sensing import Sensing
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import fuzzy_from_pd_run, tune_base_gains, unit_fuzzy
from armtune.tuning.robust import Robustness
from armtune.tuning.sections import RequirementsSection

EXPERIMENT_ID = "montecarlo-v2"
DEPLOYABLE = " (deployable)"
#: Tuned rows: (template, tuned under the requirements).
TUNED = {
    "best fixed PD": ("pd", False),
    "DBO-fuzzy-PD": ("fuzzy", False),
    f"best fixed PD{DEPLOYABLE}": ("pd", True),
    f"DBO-fuzzy-PD{DEPLOYABLE}": ("fuzzy", True),
}
ROWS = ("PD", "fuzzy-PD", *TUNED)
#: Pairwise events ``(a, b)``: ``IAE_a < IAE_b`` on a draw.
PAIRS = (
    ("fuzzy-PD", "PD"),
    ("DBO-fuzzy-PD", "best fixed PD"),
    (f"DBO-fuzzy-PD{DEPLOYABLE}", f"best fixed PD{DEPLOYABLE}"),
    (f"best fixed PD{DEPLOYABLE}", "best fixed PD"),
    (f"DBO-fuzzy-PD{DEPLOYABLE}", "DBO-fuzzy-PD"),
)

Range = list[Annotated[float, Field(ge=0, allow_inf_nan=False)]] | None


class RangesSection(Section):
    """Draws besides masses and disturbance, each a range [low, high] sampled uniformly (none: off)."""

    payload_mass: Range = Field([0.0, 1.0], description="point-mass payload at the flange [kg]")
    payload_offset: Range = Field(
        [0.0, 0.1], description="its centre's distance from the flange along the flange z axis [m]"
    )
    delay: Range = Field([1.0, 3.0], description="control delay [samples], whole, both bounds included")
    actuator_tau: Range = Field([0.001, 0.004], description="actuator lag time constant [s]")
    friction_scale: Range = Field(
        [0.5, 1.5], description="factor on the plant's viscous and Coulomb friction"
    )
    seed: NonNegativeInt = Field(
        2027, description="seed of the ranges' uniforms (draw k: Robustness.sample(k))"
    )

    def robustness(self) -> Robustness:
        """The :class:`~armtune.tuning.robust.Robustness` whose :meth:`sample` gives each draw's values."""
        ranges = {k: None if v is None else tuple(v) for k, v in self.model_dump().items() if k != "seed"}
        try:
            return Robustness(seed=self.seed, **ranges)  # type: ignore[arg-type]
        except OptimizationError as exc:
            raise ConfigError(f"ranges: {exc}") from None


def draw_ranges(
    cfg: MonteCarloV2Config, plant: RobotModel, sensing: Sensing, k: int
) -> tuple[RobotModel, Sensing]:
    """Draw ``k``'s plant and sensing: ``plant`` (v1's draw) with the payload merged into its last link
    (centre on the flange z axis) and its friction scaled, ``sensing`` with the drawn delay and lag."""
    v = cfg.ranges.robustness().sample(k)
    if "payload_mass" in v:
        plant = merge_payload(plant, v["payload_mass"], np.array([0.0, 0.0, v.get("payload_offset", 0.0)]))
    if "friction_scale" in v:
        f = v["friction_scale"]
        plant = plant.replace(viscous=plant.viscous * f, coulomb=plant.coulomb * f)
    loop = {name: v[name] for name in ("delay", "actuator_tau") if name in v}
    return plant, dataclasses.replace(sensing, **loop) if loop else sensing


class MonteCarloV2Config(RealisticLoopConfig):
    """``montecarlo-v2``: six controllers on the realistic loop over N draws (the scenario's sections,
    Table 4 v2's ``[controller]``, ``[fuzzy]``, ``[optimizer]``, and ``[requirements]``, ``[montecarlo]``)."""

    EXPERIMENT = EXPERIMENT_ID

    optimizer: OptimizerV2Section = Field(default_factory=OptimizerV2Section)
    requirements: RequirementsSection = Field(default_factory=RequirementsSection)
    ranges: RangesSection = Field(default_factory=RangesSection)
    montecarlo: MonteCarloSection = Field(default_factory=MonteCarloSection)
    execution: ExecutionSection = in_process()

    def seeds(self) -> dict[str, int]:
        m = self.montecarlo
        return {
            "disturbance": self.disturbance.seed,
            "tuning": self.optimizer.seed,
            "draws": m.seed,
            "ranges": self.ranges.seed,
            "bootstrap": m.bootstrap_seed,
        }


def preflight(cfg: MonteCarloV2Config) -> Scenario:
    """The scenario and the step check on the lightest plant (:func:`~armtune.experiments.montecarlo.
    lightest_plant`, its friction at the top of ``ranges.friction_scale``: a payload only adds inertia,
    so it bounds every draw's) for the PD row and the scheduler at the box's corner."""
    scenario = cfg.build()
    pd = cfg.controller.build()
    o = cfg.optimizer
    corner = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha).with_gains(
        float(o.kp_bounds[1]), float(o.kd_bounds[1])
    )
    light_plant = lightest_plant(cfg, scenario.nominal)  # type: ignore[arg-type]
    scale = cfg.ranges.friction_scale
    if scale is not None:
        f = max(scale)
        light_plant = light_plant.replace(viscous=light_plant.viscous * f, coulomb=light_plant.coulomb * f)
    light = scenario.replace(plant=light_plant)
    cfg.preflight(light, [pd])
    cfg.check_step(light, [corner])
    return scenario


def tune_rows(
    cfg: MonteCarloV2Config, scenario: Scenario, out: Path, resume: bool, note: Any
) -> tuple[dict[str, Controller], dict[str, TuningResult], dict[str, Any]]:
    """The six controllers (PD, the scheduler scaled from its run, the four tuned rows), the tunings
    and :func:`controller_gains`."""
    pd = cfg.controller.build()
    fuzzy, _ = fuzzy_from_pd_run(scenario, pd, **cfg.fuzzy.scheduler())
    templates = {"pd": pd, "fuzzy": fuzzy}
    n = cfg.optimizer.iterations
    tunings = {}
    for row, (key, deployable) in TUNED.items():
        ckpt = out / "checkpoint" / f"tuning_{key}{'_deployable' if deployable else ''}.json"
        note(MonteCarloProgress(f"tuning {row}", 0, n))
        tunings[row] = tune_base_gains(
            scenario,
            templates[key],
            **cfg.optimizer.tuning(),
            checkpoint=ckpt,
            resume=resume and ckpt.is_file(),
            callback=lambda info, row=row: note(
                MonteCarloProgress(f"tuning {row}", info.iteration, n, float(info.f))
            ),
            requirements=cfg.requirements.build() if deployable else None,
        )
    controllers: dict[str, Controller] = {"PD": pd, "fuzzy-PD": fuzzy}
    controllers.update({row: t.controller for row, t in tunings.items()})
    return controllers, tunings, controller_gains(controllers, scenario.nominal.n)


def controller_gains(controllers: Mapping[str, Controller], n: int) -> dict[str, Any]:
    """What a task needs besides the config: the fuzzy input scales and every tuned row's base gains."""
    fuzzy = controllers["fuzzy-PD"]
    assert isinstance(fuzzy, FuzzyPD)
    sch = fuzzy.scheduling(n)
    rows = {}
    for row in TUNED:
        kp, kd = controllers[row].gains(n)
        rows[row] = [float(kp[0]), float(kd[0])]
    return {"e_max": [float(v) for v in sch.e_max], "de_max": [float(v) for v in sch.de_max], "rows": rows}


def controllers_from(cfg: MonteCarloV2Config, gains: Mapping[str, Any]) -> dict[str, Controller]:
    """The six controllers from the config and :func:`controller_gains` (what a task rebuilds)."""
    pd = cfg.controller.build()
    e_max, de_max = (np.asarray(gains[k], dtype=float) for k in ("e_max", "de_max"))
    fuzzy = FuzzyPD(pd, rules=cfg.fuzzy.rules, e_max=e_max, de_max=de_max, alpha=cfg.fuzzy.alpha)
    out: dict[str, Controller] = {"PD": pd, "fuzzy-PD": fuzzy}
    for row, (key, _) in TUNED.items():
        kp, kd = (float(v) for v in gains["rows"][row])
        out[row] = (fuzzy if key == "fuzzy" else pd).with_gains(kp, kd)
    return out


def run_draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Campaign task: draws ``start`` to ``stop - 1`` under the six controllers, and their margins.

    ``config`` holds ``config`` (the experiment's config as JSON data), ``gains``
    (:func:`controller_gains`), ``start`` and ``stop``. Returns ``start``, ``stop`` and per controller
    a list per field of :data:`FIELDS`.
    """
    cfg, scenario, ks = draw_setup(MonteCarloV2Config, config, seed)
    ref = scenario.reference
    made = [draw(cfg, scenario.nominal, len(ref.t), ref.dt, k) for k in ks]
    drawn = [draw_ranges(cfg, p, scenario.options.sensing, k) for k, (p, _) in zip(ks, made, strict=True)]
    plants, sensing = [p for p, _ in drawn], [s for _, s in drawn]
    batch = scenario.replace(plant=tuple(plants), disturbance=stack([d for _, d in made]))
    ctrls = controllers_from(cfg, config["gains"])
    out = draw_results(ks, batch, ctrls, ("IAE",), sensing=sensing)
    loops = [LoopParameters.from_sensing(s, scenario.dt) for s in sensing]
    dm = draw_margins(cfg.requirements.build(), scenario, list(ctrls.values()), plants, loops)
    for i, row in enumerate(ctrls):
        out[row].update(
            PM=dm.phase_margin[i].tolist(),
            GM_dB=dm.gain_margin_db[i].tolist(),
            stable=dm.stable[i].tolist(),
            within=dm.within[i].tolist(),
        )
    return out


def ranges_text(cfg: MonteCarloV2Config) -> str:
    """The ``[ranges]`` in words."""
    rob = cfg.ranges.robustness()
    from armtune.uncertainty import RANGES

    units = {k: "" if u == "-" else f" {u}" for k, (u, _) in RANGES.items()}
    parts = [f"{k} {lo:g}-{hi:g}{units[k]}" for k, (lo, hi) in rob.ranges.items()]
    return "uniform " + ", ".join(parts) + f" (seed {rob.seed})" if parts else "no further ranges"


def markdown(res: MonteCarloResult) -> str:
    """The IAE statistics, the requirement probabilities and the orderings, and how the draws were made."""
    cfg, m, rq, o = res.config, res.config.montecarlo, res.config.requirements, res.config.optimizer
    gains = "; ".join(f"{row} Kp = {t.x[0]:.4g}, Kd = {t.x[1]:.4g}" for row, t in res.tunings.items())
    loop = LoopParameters.from_sensing(res.scenario.options.sensing, res.scenario.dt).describe()
    lines = [
        f"# Monte-Carlo robustness ({cfg.experiment}): six controllers, realistic loop, {m.draws} draws",
        "",
        f"Each draw: a '{cfg.disturbance.preset}' disturbance realisation and a plant with every link mass "
        f"times a factor uniform in 1 +- {m.mass_spread:g}, seeded by "
        f"SeedSequence({m.seed}).spawn({m.draws})[k]; {ranges_text(cfg)}. "
        f"Motion: {cfg.motion.fields_text()}; "
        f"{cfg.simulation.integrator} at {cfg.simulation.dt * 1e3:g} ms; loop: {loop}. "
        f"Tuned by {o.name} (population {o.population}, "
        f"{o.iterations} iterations, cost {o.cost} + {o.torque_rate_weight:g} x torque rate), the deployable "
        f"rows under PM >= {rq.phase_margin_min:g} deg and |GM| >= {rq.gain_margin_min:g} dB: {gains}.",
        "",
        *statistics_table(res, ROWS),
        "",
        f"## Within the requirements on the draw's plant ({100 * m.confidence:g} % Wilson intervals)",
        "",
        *requirement_rows(res),
        "",
        *probability_table(res),
    ]
    return "\n".join([*lines, ""])


def requirement_rows(res: MonteCarloV2Result) -> list[str]:
    """The Markdown table of the worst margins and the probability of meeting the requirements."""
    rq = res.config.requirements
    lines = [
        f"| controller | worst PM median [deg] | worst PM min [deg] | worst GM min [dB] | all loops stable "
        f"| P(PM >= {rq.phase_margin_min:g}, GM >= {rq.gain_margin_min:g} dB) | tuned to meet them |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        d, v = res.draws, res.within[row]
        tuned = "-"
        if row.endswith(DEPLOYABLE):
            tuned = "met" if res.tunings[row].feasible else "not met (best infeasible candidate)"
        lines.append(
            f"| {row} | {fmt(float(np.median(d['PM'][row])))} | {fmt(float(np.min(d['PM'][row])))} | "
            f"{fmt(float(np.min(d['GM_dB'][row])))} | {int(d['stable'][row].sum())}/{v['n']} | "
            f"{v['probability']:.4f} [{v['ci_low']:.4f}, {v['ci_high']:.4f}] | {tuned} |"
        )
    return [
        *lines,
        "",
        "The margins are the draw's worst over the joints at their smallest, median and largest inertia "
        "along the path, a fuzzy-PD at the corners of its factor box (a bound: the scheduler seldom sits "
        "there). 'Tuned to meet them': whether the tuner found a candidate meeting the requirements on "
        "the nominal plant.",
    ]


def _probabilities(cfg: MonteCarloV2Config, d: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    c = cfg.montecarlo.confidence
    within = {row: event_probability(d["within"][row], c, wilson_interval) for row in ROWS}
    return {
        "requirements": ("controller", within),
        "orderings": ("event", ordering_probabilities(d["IAE"], PAIRS, c)),
    }


def _metrics(res: MonteCarloResult) -> dict[str, Any]:
    return {
        "experiment": res.config.experiment,
        "draws": res.config.montecarlo.draws,
        "statistics": res.statistics,
        "within_requirements": res.within,
        "orderings": res.orderings,
        "tuned_gains": {row: [float(v) for v in t.x[:2]] for row, t in res.tunings.items()},
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }


#: Per-draw fields, in ``draws.csv`` order: IAE [rad s], ok, worst PM [deg], GM [dB], stable, within.
FIELDS = ("IAE", "ok", "PM", "GM_dB", "stable", "within")
STUDY = Study(
    rows=ROWS,
    fields=FIELDS,
    task=run_draws,
    preflight=preflight,
    tune=tune_rows,
    probabilities=_probabilities,
    markdown=markdown,
    metrics=_metrics,
    title=lambda cfg: (
        f"IAE on the realistic loop over {cfg.montecarlo.draws} disturbance and "
        f"+-{100 * cfg.montecarlo.mass_spread:g} % mass draws"
    ),
)
MonteCarloV2Result = MonteCarloResult


def run_montecarlo_v2(
    out_dir: str | Path, config: MonteCarloV2Config | None = None, **options: Any
) -> MonteCarloResult:
    """Run (or resume) Monte-Carlo v2 into ``out_dir``; ``options`` are
    :func:`~armtune.campaign.montecarlo.run_study`'s."""
    return run_study(STUDY, out_dir, config or MonteCarloV2Config(), **options)


__all__ = [
    "EXPERIMENT_ID",
    "FIELDS",
    "PAIRS",
    "ROWS",
    "STATISTICS",
    "STUDY",
    "TUNED",
    "MonteCarloV2Config",
    "MonteCarloV2Result",
    "RangesSection",
    "RequirementsSection",
    "controller_gains",
    "controllers_from",
    "draw_ranges",
    "preflight",
    "run_draws",
    "run_montecarlo_v2",
    "statistics_label",
    "tune_rows",
]
