"""Monte-Carlo robustness of Table 4's controllers: PD, fuzzy-PD and DBO-fuzzy-PD over N draws of the
disturbance and of a mass-mismatched plant.

The file holds Table 4's sections and the run repeats Table 4's tuning on them (:func:`tune_table4`,
checkpointed in ``checkpoint/tuning.json``): the gains are a pure function of the file, those of a
Table 4 run of the same file bit for bit. Draw ``k`` is :func:`armtune.campaign.montecarlo.draw`
(every link mass times a factor uniform in ``1 +- mass_spread``, the plant's friction, a realisation
of the ``[disturbance] preset``); a draw that does not run to the end counts with IAE = inf. Per
controller the study gives the IAE's CDF, mean, ``VaR_95`` (the order statistic ``x_(ceil(0.95 N))``)
and ``CVaR_95`` with paired bootstrap intervals, and the probability of each ordering in
:data:`ORDERINGS` with its exact binomial interval; ``tuning.json`` beside its files.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from armtune.analysis.risk import ordering_probabilities
from armtune.campaign import Seed
from armtune.campaign import montecarlo as mc
from armtune.campaign.montecarlo import MonteCarloResult, MonteCarloSection, lightest_plant
from armtune.control import Controller
from armtune.experiments.schema import ControlledExperimentConfig, ExecutionSection, in_process
from armtune.experiments.table4 import Table4Config
from armtune.experiments.table4 import preflight as table4_preflight
from armtune.sim.scenario import Scenario, ScenarioConfig
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import TABLE4_ROWS, pd_fuzzy_tuned, step_controllers, trio_controllers
from armtune.tuning.recipes import trio_gains as controller_gains
from armtune.tuning.sections import OptimizerSection, RobustnessSection

EXPERIMENT_ID = "montecarlo-v1"
ROWS = TABLE4_ROWS
#: The orderings whose probability is reported: the full one, then the pairs.
ORDERINGS = (
    ("DBO-fuzzy-PD", "fuzzy-PD", "PD"),
    ("DBO-fuzzy-PD", "fuzzy-PD"),
    ("fuzzy-PD", "PD"),
    ("DBO-fuzzy-PD", "PD"),
)
ORDER_EVENT = " < ".join(ORDERINGS[0])


class MonteCarloConfig(ControlledExperimentConfig):
    """``montecarlo``: Table 4's tuned controllers over N disturbance and mass-mismatch draws (Table
    4's scenario, ``[controller]``, ``[fuzzy]``, ``[optimizer]``, and ``[montecarlo]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Monte-Carlo robustness: Table 4's tuned controllers over disturbance and mass-mismatch draws"
    OUTPUTS = "the IAE distribution (CDF), mean, p95, CVaR_95 and ordering probabilities of Table 4's rows"

    optimizer: OptimizerSection
    montecarlo: MonteCarloSection
    execution: ExecutionSection = in_process()

    def seeds(self) -> dict[str, int]:
        return mc.study_seeds(self)

    def table4_config(self) -> Table4Config:
        """The Table 4 config of these controllers (its robustness step off)."""
        keys = (*ScenarioConfig.model_fields, "controller", "fuzzy", "optimizer", "output")
        return Table4Config(**{k: getattr(self, k) for k in keys}, robustness=RobustnessSection(seeds=0))


def preflight(cfg: MonteCarloConfig) -> Scenario:
    """Table 4's checks on these controllers (robot, motion, disturbance, step), and the step check
    on :func:`~armtune.campaign.montecarlo.lightest_plant`, which bounds every draw's; nothing simulated
    (a refusal: a :class:`~armtune.errors.ConfigError` naming the field)."""
    scenario = table4_preflight(cfg.table4_config())
    pd, fuzzy, corner = step_controllers(cfg)
    light = scenario.replace(plant=lightest_plant(cfg, scenario.nominal))
    cfg.preflight(light, [pd])
    cfg.preflight(light, [fuzzy, corner])
    return scenario


def tune_table4(
    cfg: MonteCarloConfig, scenario: Scenario, out: Path, resume: bool, note: Any
) -> tuple[dict[str, Controller], dict[str, TuningResult], dict[str, Any]]:
    """Table 4's three controllers (the calls of :func:`~armtune.experiments.table4.run_table4`: the PD
    row, the scheduler scaled from its run, the scheduler over the tuned base gains), the tuning and
    :func:`controller_gains`."""
    ckpt = out / "checkpoint" / "tuning.json"
    progress = mc.tuning_options(ckpt, resume, note, "tuning", cfg.optimizer.iterations)
    tuning = {**cfg.fuzzy.scheduler(), **cfg.optimizer.tuning(), **progress}
    trio = pd_fuzzy_tuned(scenario, cfg.controller.build(), **tuning, requirements=None)
    controllers = trio.controllers()
    return controllers, {"DBO-fuzzy-PD": trio.tuning}, controller_gains(controllers, scenario.nominal.n)


def run_draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Campaign task: :func:`~armtune.campaign.montecarlo.run_draws` of :data:`STUDY` (per controller
    ``IAE``, ``ISE`` and ``ok``)."""
    return mc.run_draws(STUDY, config, seed)


def _rebuild(cfg: MonteCarloConfig, gains: Mapping[str, Any]) -> dict[str, Controller]:
    return trio_controllers(cfg.controller.build(), gains, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)


def markdown(res: MonteCarloResult) -> str:
    """The statistics and orderings with their intervals, and how the draws were made."""
    cfg, m, t, o = res.config, res.config.montecarlo, res.tuning, res.config.optimizer
    labels = mc.statistics_label(cfg)
    friction = f"viscous {cfg.plant.viscous:g} N m s/rad, Coulomb {cfg.plant.coulomb:g} N m"
    about = (
        f"{mc.draws_text(cfg, plant=f' (and the unmodelled friction: {friction})')}. Controllers as in "
        f"Table 4: PD Kp = {cfg.controller.kp:g}, Kd = {cfg.controller.kd:g}; fuzzy-PD the "
        f"'{cfg.fuzzy.rules}' scheduler on them; DBO-fuzzy-PD the scheduler on the base gains tuned by "
        f"{o.name} (population {o.population}, {o.iterations} iterations, cost {o.cost}): Kp = {t.x[0]:.4f}, "
        f"Kd = {t.x[1]:.4f}."
    )
    tail = [
        f"{labels['p95']}: the order statistic x_(ceil({m.level:g} N)); {labels['cvar95']}: the mean of the "
        f"worst {100 * (1 - m.level):g} % of the draws. A draw that stopped counts with IAE = inf."
    ]
    title = f"Monte-Carlo robustness ({cfg.experiment}): Table 4's controllers over {m.draws} draws"
    return mc.study_markdown(res, ROWS, title, about, tail)


STUDY = mc.Study(
    rows=ROWS,
    fields=("IAE", "ISE", "ok"),
    task=run_draws,
    model=MonteCarloConfig,
    rebuild=_rebuild,
    preflight=preflight,
    tune=tune_table4,
    probabilities=lambda cfg, d: {
        "orderings": ("event", ordering_probabilities(d["IAE"], ORDERINGS, cfg.montecarlo.confidence))
    },
    markdown=markdown,
    metrics=lambda res: mc.metrics(res, [float(v) for v in res.tuning.x[:2]]),
    title=lambda cfg: (
        f"IAE over {cfg.montecarlo.draws} disturbance and +-{100 * cfg.montecarlo.mass_spread:g} % mass draws"
    ),
    extra=lambda res: {"tuning.json": res.tuning.as_dict()},
)


def run_montecarlo(
    out_dir: str | Path, config: MonteCarloConfig | None = None, **options: Any
) -> MonteCarloResult:
    """Run (or resume) the Monte-Carlo experiment into ``out_dir`` (default config: Table 4's scenario and
    budget, 10,000 draws; ``options``: :func:`~armtune.campaign.montecarlo.run_study`'s)."""
    return mc.run_study(STUDY, out_dir, config or MonteCarloConfig(), **options)


__all__ = ["ORDERINGS", "ORDER_EVENT", "ROWS", "STUDY", "MonteCarloConfig", "run_montecarlo"]
