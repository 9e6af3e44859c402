"""Monte-Carlo robustness of Table 4's controllers: PD, fuzzy-PD and DBO-fuzzy-PD over N draws of the
disturbance and of a mass-mismatched plant.

The controllers are Table 4's: this experiment's file holds Table 4's sections (the scenario,
``[controller]``, ``[fuzzy]``, ``[optimizer]``) and the run repeats Table 4's tuning step on them
(:func:`tune_table4`: the PD run that scales the fuzzy inputs, then the tuner, checkpointed in
``checkpoint/tuning.json``), so the gains are a pure function of the file, and the same file as a
Table 4 run gives that run's tuned gains bit for bit (tested). Reading gains out of another results
folder would tie this run to files it cannot check; re-tuning costs one Table 4 tuning (seconds to a
minute) and needs nothing but the config.

Draw ``k`` (``0 <= k < draws``) is seeded by ``SeedSequence(seed).spawn(draws)[k]``, itself spawned
into the mass mismatch (every link mass times a factor uniform in ``1 +- mass_spread``, then the
plant's unmodelled friction) and the disturbance realisation (the ``[disturbance] preset``). Draws go
in chunks of ``chunk`` to campaign tasks (:mod:`armtune.campaign`: this process, a process pool or a
Ray cluster), each checkpointed on its own (``checkpoint/tasks/draws-<first>-<end>.json``); a draw's
numbers depend on its index only, not on the chunking or on where its task ran. A draw that does not
run to the end (diverged, left the joint limits) counts with IAE = inf: the worst case.

Per controller: the IAE's empirical CDF, mean, 95th percentile (``VaR_95``, the order statistic
``x_(ceil(0.95 N))``) and ``CVaR_95`` (the mean of the worst 5 %, Rockafellar-Uryasev:
``VaR + E[(x - VaR)+] / 0.05``), with paired bootstrap percentile intervals; over the draws, the
probability that DBO-fuzzy-PD < fuzzy-PD < PD and the pairwise probabilities, with exact binomial
(Clopper-Pearson) intervals.

Outputs in ``out_dir``: ``config.json``, ``draws.csv`` (IAE, ISE and status per draw and controller),
``statistics.csv``, ``orderings.csv``, ``montecarlo.md``, ``metrics.json``, ``tuning.json``,
``iae_cdf.png``; checkpoints in ``checkpoint/``.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune._io import atomic_write_json, atomic_write_text, fmt
from armtune.analysis.risk import (
    STATISTICS,
    binomial_interval,
    bootstrap_statistics,
    event_probability,
    tail_statistics,
)
from armtune.campaign import (
    Executor,
    ExecutorSpec,
    Seed,
    Task,
    TaskProgress,
    resolve_executor,
    seed_sequence,
)
from armtune.control import Controller
from armtune.disturbances import Disturbance
from armtune.disturbances.draws import mismatch_draws, stack
from armtune.disturbances.draws import stack as _stack  # noqa: F401  (montecarlo-v2 imports it)
from armtune.errors import ConfigError
from armtune.experiments.schema import ControlledExperimentConfig, ExecutionSection, in_process
from armtune.experiments.table4 import (
    OptimizerSection,
    RobustnessSection,
    Table4Config,
    step_controllers,
)
from armtune.experiments.table4 import preflight as table4_preflight
from armtune.robot.mismatch import ModelMismatch
from armtune.robot.model import RobotModel
from armtune.sections import Fraction, NonNegativeInt, PositiveInt, Section
from armtune.sim.scenario import Scenario, ScenarioConfig
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import TABLE4_ROWS, pd_fuzzy_tuned, trio_controllers
from armtune.tuning.recipes import trio_gains as controller_gains

EXPERIMENT_ID = "montecarlo-v1"
ROWS = TABLE4_ROWS
#: Pairwise events ``(a, b)``: ``IAE_a < IAE_b`` on a draw.
PAIRS = (("DBO-fuzzy-PD", "fuzzy-PD"), ("fuzzy-PD", "PD"), ("DBO-fuzzy-PD", "PD"))
ORDER_EVENT = "DBO-fuzzy-PD < fuzzy-PD < PD"


class MonteCarloSection(Section):
    """The draws (disturbance realisations and mass-mismatched plants) and their statistics."""

    draws: PositiveInt = Field(10000, description="number of draws N")
    chunk: PositiveInt = Field(50, description="draws per campaign task (no effect on the numbers)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.1, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(2026, description="root seed: draw k from SeedSequence(seed).spawn(N)[k]")
    bootstrap: PositiveInt = Field(2000, description="bootstrap resamples of the draws")
    bootstrap_seed: NonNegativeInt = Field(7, description="seed of the bootstrap resampling")
    confidence: Annotated[float, Field(gt=0, lt=1)] = Field(0.95, description="level of every interval")
    level: Fraction = Field(0.95, description="tail level of the percentile and the CVaR")


class MonteCarloConfig(ControlledExperimentConfig):
    """``montecarlo``: Table 4's tuned controllers over N disturbance and mass-mismatch draws (Table
    4's scenario, ``[controller]``, ``[fuzzy]``, ``[optimizer]``, and ``[montecarlo]``)."""

    EXPERIMENT = EXPERIMENT_ID

    optimizer: OptimizerSection = Field(default_factory=OptimizerSection)
    montecarlo: MonteCarloSection = Field(default_factory=MonteCarloSection)
    execution: ExecutionSection = in_process()

    def seeds(self) -> dict[str, int]:
        m = self.montecarlo
        return {
            "disturbance": self.disturbance.seed,
            "tuning": self.optimizer.seed,
            "draws": m.seed,
            "bootstrap": m.bootstrap_seed,
        }

    def table4_config(self) -> Table4Config:
        """The Table 4 config of these controllers (its robustness step off)."""
        keys = (*ScenarioConfig.model_fields, "controller", "fuzzy", "optimizer", "output")
        return Table4Config(**{k: getattr(self, k) for k in keys}, robustness=RobustnessSection(seeds=0))


@dataclass(frozen=True)
class MonteCarloProgress:
    """What the ``progress`` callback sees: a stage, and the counts of iterations or tasks."""

    stage: str
    done: int = 0
    total: int = 0
    best: float = float("nan")


@dataclass(frozen=True)
class MonteCarloResult:
    """Everything the experiment computed.

    Attributes
    ----------
    iae, ise : dict of str to ndarray, shape (N,)
        Per controller (``ROWS``), per draw [rad s, rad^2 s]; inf for a draw that stopped.
    ok : dict of str to ndarray of bool, shape (N,)
    statistics : dict
        ``statistics[row][stat] = {"value", "ci_low", "ci_high"}`` for ``STATISTICS``.
    orderings : dict
        ``orderings[event] = {"count", "n", "probability", "ci_low", "ci_high"}``.
    """

    config: MonteCarloConfig
    out_dir: Path
    controllers: dict[str, Controller]
    tuning: TuningResult
    iae: dict[str, np.ndarray]
    ise: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]
    statistics: dict[str, dict[str, dict[str, float]]]
    orderings: dict[str, dict[str, float]]
    scenario: Scenario
    wall_time_s: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    def timing(self) -> dict[str, Any]:
        """Wall times of this process (the manifest's ``timing``, never a table)."""
        return {"tuning": self.tuning.timing(), **self.wall_time_s}


# --- statistics -----------------------------------------------------------------------------
def ordering_events(iae: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per draw, whether each ordering holds (strict ``<``): the full one and :data:`PAIRS`."""
    a, b, c = (np.asarray(iae[r], dtype=float) for r in ("DBO-fuzzy-PD", "fuzzy-PD", "PD"))
    out = {ORDER_EVENT: (a < b) & (b < c)}
    for x, y in PAIRS:
        out[f"{x} < {y}"] = np.asarray(iae[x], dtype=float) < np.asarray(iae[y], dtype=float)
    return out


def ordering_probabilities(
    iae: Mapping[str, np.ndarray], confidence: float = 0.95
) -> dict[str, dict[str, float]]:
    """Each ordering's frequency over the draws with its exact binomial interval."""
    return {name: event_probability(hits, confidence) for name, hits in ordering_events(iae).items()}


# --- the controllers and the draws ----------------------------------------------------------
def lightest_plant(cfg: MonteCarloConfig, nominal: RobotModel) -> RobotModel:
    """The plant with every link mass and inertia at ``1 - mass_spread`` of nominal (and the friction).

    ``M(q)`` is a sum of positive semi-definite terms linear in each link's mass factor, so its
    diagonal, hence the step check's inertia, is smallest on this plant for every draw.
    """
    return cfg.plant.apply(ModelMismatch(mass_scale=1.0 - cfg.montecarlo.mass_spread).apply(nominal))


def preflight(cfg: MonteCarloConfig) -> Scenario:
    """Table 4's checks on these controllers (robot, motion, disturbance, step), and the step check
    on :func:`lightest_plant`, which bounds every draw's; nothing simulated.

    Raises
    ------
    ConfigError
        One line naming the field.
    """
    t4 = cfg.table4_config()
    scenario = table4_preflight(t4)
    pd, fuzzy, corner = step_controllers(cfg)
    light = scenario.replace(plant=lightest_plant(cfg, scenario.nominal))
    cfg.preflight(light, [pd])
    cfg.preflight(light, [fuzzy, corner])
    return scenario


def tune_table4(
    cfg: Table4Config,
    scenario: Scenario,
    *,
    checkpoint: Path | None = None,
    resume: bool = False,
    callback: Callable[[Any], Any] | None = None,
) -> tuple[dict[str, Controller], TuningResult]:
    """Table 4's three controllers: the PD row, the fuzzy scheduler scaled from the PD run, and the
    same scheduler over the tuned base gains (the calls of :func:`~armtune.experiments.table4.run_table4`).
    """
    trio = pd_fuzzy_tuned(
        scenario,
        cfg.controller.build(),
        **cfg.fuzzy.scheduler(),
        **cfg.optimizer.tuning(),
        checkpoint=checkpoint,
        resume=resume,
        callback=callback,
        requirements=None,
    )
    return trio.controllers(), trio.tuning


def draw(
    cfg: MonteCarloConfig, nominal: RobotModel, T: int, dt: float, k: int
) -> tuple[RobotModel, Disturbance]:
    """Draw ``k``'s plant and disturbance realisation (``T`` samples at ``dt``).

    ``SeedSequence(montecarlo.seed).spawn(N)[k]`` spawns two children: the mass mismatch's
    (:func:`~armtune.robot.mismatch.mass_mismatch_models`, then the ``[plant]`` friction) and the
    disturbance's (:func:`~armtune.disturbances.make_disturbance` of the ``[disturbance] preset``).
    """
    mass, dist = seed_sequence((cfg.montecarlo.seed, int(k))).spawn(2)
    (plant,), d = mismatch_draws(
        nominal,
        [mass],
        dist,
        spread=cfg.montecarlo.mass_spread,
        preset=cfg.disturbance.preset,
        T=T,
        dt=dt,
        finish=cfg.plant.apply,
    )
    return plant, d


def controllers_from(cfg: MonteCarloConfig, gains: Mapping[str, Any]) -> dict[str, Controller]:
    """The three controllers from the config and :func:`controller_gains` (what a task rebuilds)."""
    return trio_controllers(cfg.controller.build(), gains, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)


@functools.lru_cache(maxsize=2)
def _setup(text: str) -> tuple[MonteCarloConfig, Scenario]:
    cfg = MonteCarloConfig.model_validate(json.loads(text))
    return cfg, cfg.build()


def run_draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Campaign task: draws ``start`` to ``stop - 1`` under the three controllers.

    ``config`` holds ``config`` (the experiment's config as JSON data), ``gains``
    (:func:`controller_gains`), ``start`` and ``stop``; ``seed`` is the root seed of the draws (each
    draw is seeded by its own index, see :func:`draw`). The step check is left to :func:`preflight`
    (run by the driver): its lightest plant bounds every draw.

    Returns
    -------
    dict
        ``start``, ``stop`` and, per controller, ``IAE``, ``ISE`` (inf when stopped) and ``ok`` lists.
    """
    cfg, scenario = _setup(json.dumps(config["config"], sort_keys=True))
    if int(seed) != cfg.montecarlo.seed:
        raise ConfigError(f"task seed {seed} is not the config's montecarlo.seed {cfg.montecarlo.seed}")
    start, stop = int(config["start"]), int(config["stop"])
    ref, nominal = scenario.reference, scenario.nominal
    made = [draw(cfg, nominal, len(ref.t), ref.dt, k) for k in range(start, stop)]
    batch = scenario.replace(plant=tuple(p for p, _ in made), disturbance=stack([d for _, d in made]))
    out: dict[str, Any] = {"start": start, "stop": stop}
    for row, ctrl in controllers_from(cfg, config["gains"]).items():
        res = batch.simulate([ctrl] * len(made), step_check="off")  # preflight checked the lightest plant
        ok = np.asarray(res.ok, dtype=bool)
        out[row] = {
            "IAE": np.where(ok, res.metric("IAE"), np.inf).tolist(),
            "ISE": np.where(ok, res.metric("ISE"), np.inf).tolist(),
            "ok": ok.tolist(),
        }
    return out


def tasks(cfg: MonteCarloConfig, gains: Mapping[str, Any]) -> list[Task]:
    """The campaign: one task per ``chunk`` draws, ids ``draws-<first>-<end>``."""
    m = cfg.montecarlo
    data = cfg.model_dump(mode="json")
    width = len(str(m.draws))
    out = []
    for start in range(0, m.draws, m.chunk):
        stop = min(start + m.chunk, m.draws)
        out.append(
            Task(
                f"draws-{start:0{width}d}-{stop:0{width}d}",
                run_draws,
                {"config": data, "gains": dict(gains), "start": start, "stop": stop},
                m.seed,
            )
        )
    return out


# --- the run --------------------------------------------------------------------------------
def run_montecarlo(
    out_dir: str | Path,
    config: MonteCarloConfig | None = None,
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[MonteCarloProgress], None] | None = None,
    extra_formats: Sequence[str] = (),
    executor: Executor | ExecutorSpec | str | None = None,
) -> MonteCarloResult:
    """Run (or resume) the Monte-Carlo experiment and write its tables and figure.

    ``out_dir``, ``figures`` (``iae_cdf.png``) and ``extra_formats`` are those of
    :func:`~armtune.experiments.table4.run_table4`.

    Parameters
    ----------
    config : MonteCarloConfig, optional
        Default: Table 4's scenario and budget, 10,000 draws.
    resume : bool
        Continue from ``out_dir/checkpoint`` (the tuning and every finished task): byte-identical tables.
    progress : callable, optional
        Called with :class:`MonteCarloProgress` (an exception from it interrupts the run; the
        finished tasks stay checkpointed).
    executor : Executor, ExecutorSpec or str, optional
        Where the tasks run (an executor is left open; a name or spec is built with
        ``execution.workers``). The numbers do not depend on it.
    """
    cfg = config or MonteCarloConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = progress or (lambda p: None)
    t4 = cfg.table4_config()
    note(MonteCarloProgress("reference motion and step checks"))
    scenario = preflight(cfg)
    o = cfg.optimizer
    t0 = time.perf_counter()
    checkpoint = out / "checkpoint" / "tuning.json"
    note(MonteCarloProgress("tuning", 0, o.iterations))
    controllers, tuned = tune_table4(
        t4,
        scenario,
        checkpoint=checkpoint,
        resume=resume and checkpoint.is_file(),
        callback=lambda info: note(MonteCarloProgress("tuning", info.iteration, o.iterations, float(info.f))),
    )
    t_tune = time.perf_counter() - t0
    gains = controller_gains(controllers, scenario.nominal.n)
    todo = tasks(cfg, gains)
    note(MonteCarloProgress("draws", 0, len(todo)))

    def on_task(p: TaskProgress) -> None:
        note(MonteCarloProgress("draws", p.done, p.total))

    runner, owned = resolve_executor(executor, int(cfg.execution.workers))
    t1 = time.perf_counter()
    try:
        results = runner.map(
            todo, checkpoint_dir=out / "checkpoint" / "tasks", resume=resume, progress=on_task
        )
    finally:
        if owned:
            runner.close()
    t_draws = time.perf_counter() - t1
    merged = {
        key: {row: np.concatenate([np.asarray(r[row][key], dtype=float) for r in results]) for row in ROWS}
        for key in ("IAE", "ISE", "ok")
    }
    m = cfg.montecarlo
    stats = bootstrap_statistics(
        merged["IAE"],
        np.random.default_rng(m.bootstrap_seed),
        resamples=m.bootstrap,
        confidence=m.confidence,
        level=m.level,
    )
    res = MonteCarloResult(
        cfg,
        out,
        controllers,
        tuned,
        merged["IAE"],
        merged["ISE"],
        {row: v.astype(bool) for row, v in merged["ok"].items()},
        stats,
        ordering_probabilities(merged["IAE"], m.confidence),
        scenario,
        {"tuning_s": t_tune, "draws_s": t_draws, "simulations": 3 * m.draws},
    )
    note(MonteCarloProgress("writing tables and figure"))
    _write(res, figures, tuple(extra_formats))
    return res


# --- output ---------------------------------------------------------------------------------
def _csv(rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in r])
    return buf.getvalue()


def statistics_label(cfg: MonteCarloConfig) -> dict[str, str]:
    """Column names of the statistics at the config's tail level."""
    pct = f"{100 * cfg.montecarlo.level:g}"
    return {"mean": "mean", "p95": f"p{pct}", "cvar95": f"CVaR_{pct}"}


def markdown(res: MonteCarloResult) -> str:
    """The statistics and orderings with their intervals, and how the draws were made."""
    cfg, m = res.config, res.config.montecarlo
    labels = statistics_label(cfg)
    conf = f"{100 * m.confidence:g} %"
    t = res.tuning
    lines = [
        f"# Monte-Carlo robustness ({cfg.experiment}): Table 4's controllers over {m.draws} draws",
        "",
        f"Each draw: a '{cfg.disturbance.preset}' disturbance realisation and a plant with every link mass "
        f"times a factor uniform in 1 +- {m.mass_spread:g} (and the unmodelled friction: viscous "
        f"{cfg.plant.viscous:g} N m s/rad, Coulomb {cfg.plant.coulomb:g} N m), seeded by "
        f"SeedSequence({m.seed}).spawn({m.draws})[k]. Motion: {cfg.motion.fields_text()}; "
        f"{cfg.simulation.integrator} at {cfg.simulation.dt * 1e3:g} ms. Controllers as in Table 4: PD Kp = "
        f"{cfg.controller.kp:g}, Kd = {cfg.controller.kd:g}; fuzzy-PD the '{cfg.fuzzy.rules}' scheduler on "
        f"them; DBO-fuzzy-PD the scheduler on the base gains tuned by {cfg.optimizer.name} (population "
        f"{cfg.optimizer.population}, {cfg.optimizer.iterations} iterations, cost {cfg.optimizer.cost}): "
        f"Kp = {t.x[0]:.4f}, Kd = {t.x[1]:.4f}.",
        "",
        f"## IAE [rad s] per controller ({conf} paired bootstrap intervals, {m.bootstrap} resamples)",
        "",
        "| controller | " + " | ".join(labels[s] for s in STATISTICS) + " | runs ok |",
        "|---|" + "---|" * (len(STATISTICS) + 1),
    ]
    for row in ROWS:
        cells = [
            f"{fmt(v['value'], nan='nan')} [{fmt(v['ci_low'], nan='nan')}, {fmt(v['ci_high'], nan='nan')}]"
            for v in (res.statistics[row][s] for s in STATISTICS)
        ]
        lines.append(f"| {row} | " + " | ".join(cells) + f" | {int(res.ok[row].sum())}/{m.draws} |")
    lines += [
        "",
        f"{labels['p95']}: the order statistic x_(ceil({m.level:g} N)); {labels['cvar95']}: the mean of the "
        f"worst {100 * (1 - m.level):g} % of the draws. A draw that stopped counts with IAE = inf.",
        "",
        f"## Orderings over the draws ({conf} exact binomial intervals)",
        "",
        "| event | draws | probability | interval |",
        "|---|---|---|---|",
    ]
    for name, v in res.orderings.items():
        lines.append(
            f"| {name} | {v['count']}/{v['n']} | {v['probability']:.4f} | "
            f"[{v['ci_low']:.4f}, {v['ci_high']:.4f}] |"
        )
    lines.append("")
    return "\n".join(lines)


def _write(res: MonteCarloResult, figures: bool, extra_formats: tuple[str, ...]) -> None:
    out, files, cfg = res.out_dir, res.files, res.config
    atomic_write_json(out / "config.json", cfg.model_dump(mode="json"))
    head = ["draw"] + [f"{k}_{row}" for row in ROWS for k in ("IAE", "ISE", "ok")]
    body = [
        [k] + [v for row in ROWS for v in (res.iae[row][k], res.ise[row][k], int(res.ok[row][k]))]
        for k in range(cfg.montecarlo.draws)
    ]
    atomic_write_text(out / "draws.csv", _csv([head, *body]))
    stat_rows: list[list[Any]] = [["controller", "statistic", "value", "ci_low", "ci_high"]]
    for row in ROWS:
        for s in STATISTICS:
            v = res.statistics[row][s]
            stat_rows.append([row, s, v["value"], v["ci_low"], v["ci_high"]])
    atomic_write_text(out / "statistics.csv", _csv(stat_rows))
    ord_rows: list[list[Any]] = [["event", "count", "n", "probability", "ci_low", "ci_high"]]
    for name, v in res.orderings.items():
        ord_rows.append([name, v["count"], v["n"], v["probability"], v["ci_low"], v["ci_high"]])
    atomic_write_text(out / "orderings.csv", _csv(ord_rows))
    atomic_write_text(out / "montecarlo.md", markdown(res))
    atomic_write_json(
        out / "metrics.json",
        {
            "experiment": cfg.experiment,
            "draws": cfg.montecarlo.draws,
            "statistics": res.statistics,
            "orderings": res.orderings,
            "tuned_gains": [float(v) for v in res.tuning.x[:2]],
            "controllers": {k: v.describe() for k, v in res.controllers.items()},
        },
    )
    atomic_write_json(out / "tuning.json", res.tuning.as_dict())
    for name in ("draws.csv", "statistics.csv", "orderings.csv", "montecarlo.md", "metrics.json"):
        files[name] = out / name
    if figures:
        from armtune.plotting.montecarlo import plot_iae_cdf

        files["iae_cdf"] = plot_iae_cdf(
            res.iae,
            out / "iae_cdf.png",
            markers={row: res.statistics[row] for row in ROWS},
            title=f"IAE over {cfg.montecarlo.draws} disturbance and +-{100 * cfg.montecarlo.mass_spread:g} % "
            "mass draws",
            extra_formats=extra_formats,
        )


__all__ = [
    "EXPERIMENT_ID",
    "ORDER_EVENT",
    "PAIRS",
    "ROWS",
    "MonteCarloConfig",
    "MonteCarloProgress",
    "MonteCarloResult",
    "MonteCarloSection",
    "binomial_interval",
    "bootstrap_statistics",
    "controller_gains",
    "controllers_from",
    "draw",
    "lightest_plant",
    "ordering_events",
    "ordering_probabilities",
    "preflight",
    "run_draws",
    "run_montecarlo",
    "tail_statistics",
    "tasks",
    "tune_table4",
]
