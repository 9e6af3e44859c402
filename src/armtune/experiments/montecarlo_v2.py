"""Monte-Carlo robustness, version 2: the controllers that matter, on the realistic loop, with their margins.

Version 1 (:mod:`armtune.experiments.montecarlo`) stays Table 4 v1's controllers on ideal sensing.
Version 2 runs Table 4 v2's loop (``[simulation.sensing]``) and six controllers: **PD**, **fuzzy-PD**
(the scheduler scaled from the PD run), the **best fixed PD** and **DBO-fuzzy-PD** tuned as Table 4 v2
tunes them, and their **deployable** twins tuned under the ``[requirements]`` margins as hard
constraints; each tuning is checkpointed in ``checkpoint/tuning_<row>.json``.

Draw ``k`` is version 1's and the ``[ranges]`` (a flange payload, the control delay, the actuator lag,
a friction factor) of :meth:`~armtune.tuning.robust.Robustness.sample`, applied to the plant and the
loop in the simulation and in the margins alike (:func:`draw_ranges`). Per draw and controller: the IAE
and the worst margins on that draw's plant (:func:`armtune.campaign.montecarlo.margin_fields`); per
controller, besides the study's IAE statistics, the probability of staying within the requirements
with Wilson's interval (``requirements.csv``), and the orderings in :data:`PAIRS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from armtune.analysis.risk import event_probability, ordering_probabilities, wilson_interval
from armtune.analysis.stability import LoopParameters
from armtune.campaign import Seed
from armtune.campaign import montecarlo as mc
from armtune.campaign.montecarlo import MonteCarloResult, MonteCarloSection, lightest_plant
from armtune.control import Controller
from armtune.experiments.schema import ExecutionSection, RealisticLoopConfig, in_process
from armtune.robot.model import RobotModel
from armtune.sim.scenario import Scenario
from armtune.sim.sensing import Sensing
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import fuzzy_from_pd_run, row_gains, rows_from_gains, tune_base_gains, unit_fuzzy
from armtune.tuning.robust import apply_draw
from armtune.tuning.sections import OptimizerV2Section, RangesSection, RequirementsSection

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


def draw_ranges(
    cfg: MonteCarloV2Config, plant: RobotModel, sensing: Sensing, k: int
) -> tuple[RobotModel, Sensing]:
    """Draw ``k``'s plant and sensing: ``plant`` (v1's draw) and ``sensing`` with the ``[ranges]``' values
    of draw ``k`` (:func:`~armtune.tuning.robust.apply_draw`)."""
    return apply_draw(cfg.ranges.robustness().sample(k), plant, sensing)


class MonteCarloV2Config(RealisticLoopConfig):
    """``montecarlo-v2``: six controllers on the realistic loop over N draws (the scenario's sections,
    Table 4 v2's ``[controller]``, ``[fuzzy]``, ``[optimizer]``, and ``[requirements]``, ``[montecarlo]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Monte-Carlo on the realistic loop: PD, fuzzy-PD, the tuned and the deployable controllers"
    OUTPUTS = "the IAE's mean, p95, CVaR_95, the probability of meeting the margins, and orderings"

    optimizer: OptimizerV2Section
    requirements: RequirementsSection
    ranges: RangesSection
    montecarlo: MonteCarloSection
    execution: ExecutionSection = in_process()

    def seeds(self) -> dict[str, int]:
        return mc.study_seeds(self, ranges=self.ranges.seed)


def preflight(cfg: MonteCarloV2Config) -> Scenario:
    """The scenario and the step check on the lightest plant (:func:`~armtune.campaign.montecarlo.
    lightest_plant`, its friction at the top of ``ranges.friction_scale``: a payload only adds inertia,
    so it bounds every draw's) for the PD row and the scheduler at the box's corner."""
    scenario, pd, o = cfg.build(), cfg.controller.build(), cfg.optimizer
    corner = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    corner = corner.with_gains(float(o.kp_bounds[1]), float(o.kd_bounds[1]))
    top = max(cfg.ranges.friction_scale or [1.0])
    light = scenario.replace(plant=lightest_plant(cfg, scenario.nominal, friction_scale=top))
    cfg.preflight(light, [pd])
    cfg.check_step(light, [corner])
    return scenario


def tune_rows(
    cfg: MonteCarloV2Config, scenario: Scenario, out: Path, resume: bool, note: Any
) -> tuple[dict[str, Controller], dict[str, TuningResult], dict[str, Any]]:
    """The six controllers (PD, the scheduler scaled from its run, the four tuned rows), the tunings
    and :func:`~armtune.tuning.recipes.row_gains`."""
    pd = cfg.controller.build()
    fuzzy, _ = fuzzy_from_pd_run(scenario, pd, **cfg.fuzzy.scheduler())
    templates, n = {"pd": pd, "fuzzy": fuzzy}, cfg.optimizer.iterations
    tunings = {}
    for row, (key, deployable) in TUNED.items():
        ckpt = out / "checkpoint" / f"tuning_{key}{'_deployable' if deployable else ''}.json"
        tunings[row] = tune_base_gains(
            scenario,
            templates[key],
            **cfg.optimizer.tuning(),
            **mc.tuning_options(ckpt, resume, note, f"tuning {row}", n),
            requirements=cfg.requirements.build() if deployable else None,
        )
    controllers: dict[str, Controller] = {"PD": pd, "fuzzy-PD": fuzzy}
    controllers.update({row: t.controller for row, t in tunings.items()})
    return controllers, tunings, row_gains(controllers, scenario.nominal.n, list(TUNED))


def controllers_from(cfg: MonteCarloV2Config, gains: Mapping[str, Any]) -> dict[str, Controller]:
    """The six controllers from the config and :func:`~armtune.tuning.recipes.row_gains` (what a task
    rebuilds)."""
    templates = {row: key for row, (key, _) in TUNED.items()}
    return rows_from_gains(
        cfg.controller.build(), gains, templates, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha
    )


def run_draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Campaign task: :func:`~armtune.campaign.montecarlo.run_draws` of :data:`STUDY` (:data:`FIELDS`)."""
    return mc.run_draws(STUDY, config, seed)


def markdown(res: MonteCarloResult) -> str:
    """The IAE statistics, the requirement probabilities and the orderings, and how the draws were made."""
    cfg, m, rq, o = res.config, res.config.montecarlo, res.config.requirements, res.config.optimizer
    gains = "; ".join(f"{row} Kp = {t.x[0]:.4g}, Kd = {t.x[1]:.4g}" for row, t in res.tunings.items())
    loop = LoopParameters.from_sensing(res.scenario.options.sensing, res.scenario.dt).describe()
    about = (
        f"{mc.draws_text(cfg, drawn=f'; {cfg.ranges.describe()}')}; loop: {loop}. Tuned by {o.name} "
        f"(population {o.population}, {o.iterations} iterations, cost {o.cost} + {o.torque_rate_weight:g} x "
        f"torque rate), the deployable rows under PM >= {rq.phase_margin_min:g} deg and |GM| >= "
        f"{rq.gain_margin_min:g} dB: {gains}."
    )
    within = f"## Within the requirements on the draw's plant ({100 * m.confidence:g} % Wilson intervals)"
    title = f"Monte-Carlo robustness ({cfg.experiment}): six controllers, realistic loop, {m.draws} draws"
    return mc.study_markdown(res, ROWS, title, about, [within, "", *mc.margin_table(res, ROWS, DEPLOYABLE)])


def _probabilities(cfg: MonteCarloV2Config, d: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    c = cfg.montecarlo.confidence
    within = {row: event_probability(d["within"][row], c, wilson_interval) for row in ROWS}
    return {
        "requirements": ("controller", within),
        "orderings": ("event", ordering_probabilities(d["IAE"], PAIRS, c)),
    }


#: Per-draw fields, in ``draws.csv`` order: IAE [rad s], ok, worst PM [deg], GM [dB], stable, within.
FIELDS = ("IAE", "ok", "PM", "GM_dB", "stable", "within")
STUDY = mc.Study(
    rows=ROWS,
    fields=FIELDS,
    task=run_draws,
    model=MonteCarloV2Config,
    rebuild=controllers_from,
    preflight=preflight,
    tune=tune_rows,
    probabilities=_probabilities,
    markdown=markdown,
    metrics=lambda res: mc.metrics(res, {row: [float(v) for v in t.x[:2]] for row, t in res.tunings.items()}),
    title=lambda cfg: (
        f"IAE on the realistic loop over {cfg.montecarlo.draws} disturbance and "
        f"+-{100 * cfg.montecarlo.mass_spread:g} % mass draws"
    ),
    ranges=draw_ranges,
)


def run_montecarlo_v2(
    out_dir: str | Path, config: MonteCarloV2Config | None = None, **options: Any
) -> MonteCarloResult:
    """Run (or resume) Monte-Carlo v2 into ``out_dir`` (``options``: those of
    :func:`~armtune.campaign.montecarlo.run_study`)."""
    return mc.run_study(STUDY, out_dir, config or MonteCarloV2Config(), **options)


MonteCarloV2Result = MonteCarloResult
__all__ = ["FIELDS", "PAIRS", "ROWS", "STUDY", "TUNED", "MonteCarloV2Config", "MonteCarloV2Result"]
__all__ += ["draw_ranges", "run_montecarlo_v2"]
