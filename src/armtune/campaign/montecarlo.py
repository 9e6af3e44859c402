"""Monte-Carlo studies: a set of controllers over N indexed draws, as a campaign, with their statistics.

A study is declared by a :class:`Study` (its rows, per-draw fields, campaign task and hooks) and run by
:func:`run_study`: the preflight, the study's tuning, the draws in chunks of ``montecarlo.chunk`` as
campaign tasks (each checkpointed as ``checkpoint/tasks/draws-<first>-<end>.json``; a draw's numbers
depend on its index only, see :func:`~armtune.disturbances.draws.indexed_draw`), then per row the
IAE's mean, ``VaR`` and ``CVaR`` with paired bootstrap intervals
(:func:`~armtune.analysis.risk.bootstrap_statistics`), the study's probabilities with their intervals,
and the files: ``config.json``, ``draws.csv`` (one line per draw), ``statistics.csv``, one CSV per
probability table, ``montecarlo.md``, ``metrics.json`` and the IAE's CDF (``iae_cdf.png``).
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
from armtune.analysis.draw_margins import draw_margins
from armtune.analysis.risk import STATISTICS, bootstrap_statistics
from armtune.analysis.stability import LoopParameters
from armtune.campaign.spec import resolve_executor
from armtune.campaign.task import Seed, Task
from armtune.control import Controller
from armtune.disturbances import Disturbance
from armtune.disturbances.draws import indexed_draw, stack
from armtune.errors import ConfigError
from armtune.robot.mismatch import ModelMismatch
from armtune.robot.model import RobotModel
from armtune.sections import Fraction, NonNegativeInt, PositiveInt, Section
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import TuningResult

__all__ = [
    "MonteCarloProgress",
    "MonteCarloResult",
    "MonteCarloSection",
    "Study",
    "csv_text",
    "draw",
    "draw_batch",
    "draw_results",
    "draw_setup",
    "draws_text",
    "lightest_plant",
    "margin_fields",
    "margin_table",
    "metrics",
    "probability_table",
    "run_draws",
    "run_study",
    "statistics_label",
    "statistics_table",
    "study_markdown",
    "study_seeds",
    "tuning_options",
]

#: The keys of a probability (:func:`~armtune.analysis.risk.event_probability`), in its CSV's order.
PROBABILITY = ("count", "n", "probability", "ci_low", "ci_high")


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


@dataclass(frozen=True)
class MonteCarloProgress:
    """What the ``progress`` callback sees: a stage, and the counts of iterations or tasks."""

    stage: str
    done: int = 0
    total: int = 0
    best: float = float("nan")


@dataclass(frozen=True)
class MonteCarloResult:
    """Everything a study computed.

    Attributes
    ----------
    draws : dict
        ``draws[field][row]``, shape (N,): the study's per-draw fields (``IAE`` [rad s], inf for a run
        that stopped; ``ok`` and the other flags as bool).
    statistics : dict
        ``statistics[row][stat] = {"value", "ci_low", "ci_high"}`` of the IAE (``STATISTICS``).
    probabilities : dict
        ``probabilities[table][name] = {"count", "n", "probability", "ci_low", "ci_high"}``, by the
        stem of the table's CSV (``orderings``; ``requirements``, :attr:`within`, where the study has it).
    """

    config: Any
    out_dir: Path
    controllers: dict[str, Controller]
    tunings: dict[str, TuningResult]
    draws: dict[str, dict[str, np.ndarray]]
    statistics: dict[str, dict[str, dict[str, float]]]
    probabilities: dict[str, dict[str, dict[str, float]]]
    scenario: Scenario
    wall_time_s: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def iae(self) -> dict[str, np.ndarray]:
        return self.draws["IAE"]

    @property
    def ise(self) -> dict[str, np.ndarray]:
        return self.draws["ISE"]

    @property
    def ok(self) -> dict[str, np.ndarray]:
        return self.draws["ok"]

    @property
    def orderings(self) -> dict[str, dict[str, float]]:
        return self.probabilities["orderings"]

    @property
    def within(self) -> dict[str, dict[str, float]]:
        return self.probabilities["requirements"]

    @property
    def tuning(self) -> TuningResult:
        """The tuning of a study with one tuned row."""
        (only,) = self.tunings.values()
        return only

    def timing(self) -> dict[str, Any]:
        """Wall times of this process (the manifest's ``timing``, never a table): the tuning's, per row
        where the study tunes several, and the draws'."""
        tuning = {r: t.timing() for r, t in self.tunings.items()}
        return {"tuning": self.tuning.timing() if len(tuning) == 1 else tuning, **self.wall_time_s}


@dataclass(frozen=True)
class Study:
    """A Monte-Carlo experiment's declaration.

    Attributes
    ----------
    rows : tuple of str
        The controllers, in table order.
    fields : tuple of str
        Per-draw fields of a task's result, in ``draws.csv`` order (``IAE`` first; ``BOOL`` ones as 0/1).
    task : callable
        The campaign task, ``task(config, seed) -> {"start", "stop", row: {field: list}}``: a module's
        function, so that a worker process can import it, calling :func:`run_draws` of the study.
    model : type
        The study's config model (what a task validates its config with).
    rebuild : callable
        ``rebuild(cfg, gains) -> {row: Controller}``: the controllers from the tuning's JSON data.
    preflight : callable
        ``preflight(cfg) -> Scenario``: the checks before the work.
    tune : callable
        ``tune(cfg, scenario, out, resume, note) -> (controllers, tunings, gains)``: the controllers,
        their tunings by row and the JSON data a task rebuilds them from.
    probabilities : callable
        ``probabilities(cfg, draws) -> {table: (first column, {name: probability})}``, in file order
        (``table``: the CSV's stem).
    markdown, metrics : callable
        ``f(result)``: ``montecarlo.md``'s text and ``metrics.json``'s data.
    title : callable
        ``title(cfg)``: the CDF figure's title.
    extra : callable, optional
        ``extra(result) -> {file name: JSON data}`` written beside the tables.
    ranges : callable, optional
        ``ranges(cfg, plant, sensing, k) -> (plant, sensing)``: draw ``k``'s further changes to its plant
        and loop, in the simulation and in the margins alike.
    """

    rows: tuple[str, ...]
    fields: tuple[str, ...]
    task: Callable[[Mapping[str, Any], Seed], dict[str, Any]]
    model: type
    rebuild: Callable[[Any, Mapping[str, Any]], dict[str, Controller]]
    preflight: Callable[[Any], Scenario]
    tune: Callable[..., tuple[dict[str, Controller], dict[str, TuningResult], Mapping[str, Any]]]
    probabilities: Callable[[Any, dict[str, dict[str, np.ndarray]]], dict[str, tuple[str, dict[str, Any]]]]
    markdown: Callable[[MonteCarloResult], str]
    metrics: Callable[[MonteCarloResult], dict[str, Any]]
    title: Callable[[Any], str]
    extra: Callable[[MonteCarloResult], dict[str, Any]] | None = None
    ranges: Callable[[Any, RobotModel, Any, int], tuple[RobotModel, Any]] | None = None

    #: Per-draw fields held as flags.
    BOOL = ("ok", "stable", "within")
    #: Per-draw fields of the worst margins (:func:`margin_fields`).
    MARGINS = ("PM", "GM_dB", "stable", "within")

    def tasks(self, cfg: Any, gains: Mapping[str, Any]) -> list[Task]:
        """The campaign: one task per ``montecarlo.chunk`` draws, ids ``draws-<first>-<end>``."""
        m = cfg.montecarlo
        data = cfg.model_dump(mode="json")
        width = len(str(m.draws))
        return [
            Task(
                f"draws-{a:0{width}d}-{min(a + m.chunk, m.draws):0{width}d}",
                self.task,
                {"config": data, "gains": dict(gains), "start": a, "stop": min(a + m.chunk, m.draws)},
                m.seed,
            )
            for a in range(0, m.draws, m.chunk)
        ]


def run_study(
    study: Study,
    out_dir: str | Path,
    cfg: Any,
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[MonteCarloProgress], None] | None = None,
    extra_formats: Sequence[str] = (),
    executor: Any = None,
) -> MonteCarloResult:
    """Run (or resume) ``study`` on ``cfg`` and write its tables and figure into ``out_dir``.

    Parameters
    ----------
    resume : bool
        Continue from ``out_dir/checkpoint`` (the tunings and every finished task): byte-identical tables.
    figures : bool
        Write ``iae_cdf.png`` (and ``extra_formats``, ``("svg",)``, beside it).
    progress : callable, optional
        Called with :class:`MonteCarloProgress` (an exception from it interrupts the run; the finished
        tasks stay checkpointed).
    executor : Executor, ExecutorSpec or str, optional
        Where the tasks run (an executor is left open; a name or spec is built with
        ``execution.workers``). The numbers do not depend on it.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = progress or (lambda p: None)
    note(MonteCarloProgress("reference motion and step checks"))
    scenario = study.preflight(cfg)
    t0 = time.perf_counter()
    controllers, tunings, gains = study.tune(cfg, scenario, out, resume, note)
    t_tune = time.perf_counter() - t0
    todo = study.tasks(cfg, gains)
    note(MonteCarloProgress("draws", 0, len(todo)))
    runner, owned = resolve_executor(executor, int(cfg.execution.workers))
    t1 = time.perf_counter()
    try:
        results = runner.map(
            todo,
            checkpoint_dir=out / "checkpoint" / "tasks",
            resume=resume,
            progress=lambda p: note(MonteCarloProgress("draws", p.done, p.total)),
        )
    finally:
        if owned:
            runner.close()
    t_draws = time.perf_counter() - t1
    draws = {
        f: {row: np.concatenate([np.asarray(r[row][f], dtype=float) for r in results]) for row in study.rows}
        for f in study.fields
    }
    for f in set(study.BOOL) & set(draws):
        draws[f] = {row: v.astype(bool) for row, v in draws[f].items()}
    m = cfg.montecarlo
    stats = bootstrap_statistics(
        draws["IAE"],
        np.random.default_rng(m.bootstrap_seed),
        resamples=m.bootstrap,
        confidence=m.confidence,
        level=m.level,
    )
    tables = study.probabilities(cfg, draws)
    wall = {"tuning_s": t_tune, "draws_s": t_draws, "simulations": len(study.rows) * m.draws}
    probabilities = {name: items for name, (_, items) in tables.items()}
    res = MonteCarloResult(cfg, out, controllers, tunings, draws, stats, probabilities, scenario, wall)
    note(MonteCarloProgress("writing tables and figure"))
    _write(study, res, {name: first for name, (first, _) in tables.items()}, figures, tuple(extra_formats))
    return res


def run_draws(study: Study, config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """A study's campaign task: draws ``start`` to ``stop - 1`` under its controllers.

    ``config`` holds ``config`` (the study's config as JSON data), ``gains`` (what ``study.rebuild``
    makes the controllers of), ``start`` and ``stop``; ``seed`` is ``montecarlo.seed``. Returns
    ``start``, ``stop`` and per controller a list per field of ``study.fields``: each simulation metric
    (inf for a run that stopped), ``ok`` and, where the study has them, the worst margins.
    """
    cfg, scenario, ks = draw_setup(study.model, config, seed)
    plants, disturbance = draw_batch(cfg, scenario, ks)
    sensing = None
    if study.ranges is not None:
        drawn = [study.ranges(cfg, p, scenario.options.sensing, k) for k, p in zip(ks, plants, strict=True)]
        plants, sensing = [p for p, _ in drawn], [s for _, s in drawn]
    batch = scenario.replace(plant=tuple(plants), disturbance=disturbance)
    ctrls = study.rebuild(cfg, config["gains"])
    metrics = [f for f in study.fields if f != "ok" and f not in study.MARGINS]
    out = draw_results(ks, batch, ctrls, metrics, sensing=sensing)
    if "within" not in study.fields:
        return out
    sensing = sensing or [scenario.options.sensing] * len(ks)
    return margin_fields(out, cfg.requirements.build(), scenario, ctrls, plants, sensing)


def tuning_options(
    checkpoint: Path, resume: bool, note: Callable[[MonteCarloProgress], Any], stage: str, iterations: int
) -> dict[str, Any]:
    """The ``checkpoint``, ``resume`` and ``callback`` keywords of one of a study's tunings
    (:func:`~armtune.tuning.recipes.tune_base_gains`): resumed where its checkpoint exists, its
    iterations reported to ``note`` as ``stage`` (announced at 0 here)."""
    note(MonteCarloProgress(stage, 0, iterations))
    return {
        "checkpoint": checkpoint,
        "resume": resume and checkpoint.is_file(),
        "callback": lambda info: note(MonteCarloProgress(stage, info.iteration, iterations, float(info.f))),
    }


def study_seeds(cfg: Any, **more: int) -> dict[str, int]:
    """Every seed of a study's config, by name: the disturbance's, the tuning's, the draws', ``more``,
    the bootstrap's."""
    m = cfg.montecarlo
    return (
        {"disturbance": cfg.disturbance.seed, "tuning": cfg.optimizer.seed, "draws": m.seed}
        | more
        | {"bootstrap": m.bootstrap_seed}
    )


# --- the draws ---------------------------------------------------------------------------
def draw(cfg: Any, nominal: RobotModel, T: int, dt: float, k: int) -> tuple[RobotModel, Disturbance]:
    """Draw ``k``'s plant and disturbance realisation (``T`` samples at ``dt``) of a study's config:
    :func:`~armtune.disturbances.draws.indexed_draw` of ``montecarlo.seed`` and ``mass_spread``, the
    ``[disturbance] preset``, the ``[plant]`` friction on the plant."""
    m, preset = cfg.montecarlo, cfg.disturbance.preset
    return indexed_draw(
        nominal, m.seed, k, spread=m.mass_spread, preset=preset, T=T, dt=dt, finish=cfg.plant.apply
    )


def draw_batch(cfg: Any, scenario: Scenario, ks: range) -> tuple[list[RobotModel], Disturbance]:
    """The plants of draws ``ks`` and their disturbance realisations stacked into one batch."""
    ref = scenario.reference
    made = [draw(cfg, scenario.nominal, len(ref.t), ref.dt, k) for k in ks]
    return [p for p, _ in made], stack([d for _, d in made])


def lightest_plant(cfg: Any, nominal: RobotModel, friction_scale: float = 1.0) -> RobotModel:
    """The plant with every link mass and inertia at ``1 - mass_spread`` of nominal, and the ``[plant]``
    friction times ``friction_scale`` (the largest a study draws).

    ``M(q)`` is a sum of positive semi-definite terms linear in each link's mass factor, so its
    diagonal, hence the step check's inertia, is smallest on this plant for every draw.
    """
    plant = cfg.plant.apply(ModelMismatch(mass_scale=1.0 - cfg.montecarlo.mass_spread).apply(nominal))
    if friction_scale == 1.0:
        return plant
    return plant.replace(viscous=plant.viscous * friction_scale, coulomb=plant.coulomb * friction_scale)


# --- the tasks ------------------------------------------------------------------------------
@functools.lru_cache(maxsize=2)
def _setup(model: type, text: str) -> tuple[Any, Scenario]:
    cfg = model.model_validate(json.loads(text))
    return cfg, cfg.build()


def draw_setup(model: type, config: Mapping[str, Any], seed: Seed) -> tuple[Any, Scenario, range]:
    """A task's config (of ``model``), its scenario (cached per process) and its draws' indices.

    Raises
    ------
    ConfigError
        If ``seed`` is not the config's ``montecarlo.seed``.
    """
    cfg, scenario = _setup(model, json.dumps(config["config"], sort_keys=True))
    if int(seed) != cfg.montecarlo.seed:
        raise ConfigError(f"task seed {seed} is not the config's montecarlo.seed {cfg.montecarlo.seed}")
    return cfg, scenario, range(int(config["start"]), int(config["stop"]))


def draw_results(
    ks: range, batch: Scenario, controllers: Mapping[str, Controller], metrics: Sequence[str], **options: Any
) -> dict[str, Any]:
    """Every controller on every plant of ``batch`` (one per draw of ``ks``): per row ``metrics`` (inf
    for a run that stopped) and ``ok`` as lists. The step check is the study's preflight's (its
    lightest plant bounds every draw's); ``options`` go to :meth:`Scenario.simulate`."""
    out: dict[str, Any] = {"start": ks.start, "stop": ks.stop}
    for row, ctrl in controllers.items():
        res = batch.simulate([ctrl] * len(ks), step_check="off", **options)
        ok = np.asarray(res.ok, dtype=bool)
        out[row] = {m: np.where(ok, res.metric(m), np.inf).tolist() for m in metrics} | {"ok": ok.tolist()}
    return out


def margin_fields(
    out: dict[str, Any],
    requirements: Any,
    scenario: Scenario,
    controllers: Mapping[str, Controller],
    plants: Sequence[Any],
    sensing: Sequence[Any],
) -> dict[str, Any]:
    """``out`` (:func:`draw_results`) with per row the worst margins of each draw on its plant and loop
    (:func:`~armtune.analysis.draw_margins.draw_margins`): ``PM`` [deg], ``GM_dB`` [dB], ``stable`` and
    ``within`` (the ``requirements`` met)."""
    loops = [LoopParameters.from_sensing(s, scenario.dt) for s in sensing]
    dm = draw_margins(requirements, scenario, list(controllers.values()), list(plants), loops)
    for i, row in enumerate(controllers):
        out[row].update(
            PM=dm.phase_margin[i].tolist(),
            GM_dB=dm.gain_margin_db[i].tolist(),
            stable=dm.stable[i].tolist(),
            within=dm.within[i].tolist(),
        )
    return out


# --- output ---------------------------------------------------------------------------------
def csv_text(rows: Sequence[Sequence[Any]]) -> str:
    """CSV lines, floats as ``repr`` (round-trip exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in r])
    return buf.getvalue()


def statistics_label(cfg: Any) -> dict[str, str]:
    """Column names of the statistics at the config's tail level (``montecarlo.level``)."""
    pct = f"{100 * cfg.montecarlo.level:g}"
    return {"mean": "mean", "p95": f"p{pct}", "cvar95": f"CVaR_{pct}"}


def _cell(v: Mapping[str, float]) -> str:
    return f"{fmt(v['value'], nan='nan')} [{fmt(v['ci_low'], nan='nan')}, {fmt(v['ci_high'], nan='nan')}]"


def draws_text(cfg: Any, plant: str = "", drawn: str = "") -> str:
    """How a study's draws are made, for its Markdown: ``Each draw: a '<preset>' disturbance realisation
    and a plant with every link mass times a factor uniform in 1 +- <spread><plant>, seeded by
    SeedSequence(<seed>).spawn(<N>)[k]<drawn>. Motion: <motion>; <integrator> at <dt> ms``."""
    m, sim = cfg.montecarlo, cfg.simulation
    return (
        f"Each draw: a '{cfg.disturbance.preset}' disturbance realisation and a plant with every link mass "
        f"times a factor uniform in 1 +- {m.mass_spread:g}{plant}, seeded by "
        f"SeedSequence({m.seed}).spawn({m.draws})[k]{drawn}. Motion: {cfg.motion.fields_text()}; "
        f"{sim.integrator} at {sim.dt * 1e3:g} ms"
    )


def study_markdown(
    res: MonteCarloResult, rows: Sequence[str], title: str, about: str, middle: list[str]
) -> str:
    """A study's ``montecarlo.md``: ``# title``, the paragraph ``about`` its draws and controllers, the
    IAE statistics of ``rows``, the lines ``middle``, then the orderings."""
    lines = [
        f"# {title}",
        "",
        about,
        "",
        *statistics_table(res, rows),
        "",
        *middle,
        "",
        *probability_table(res),
    ]
    return "\n".join([*lines, ""])


def statistics_table(res: MonteCarloResult, rows: Sequence[str]) -> list[str]:
    """The Markdown lines of the IAE statistics per row, with their intervals and runs that finished."""
    m = res.config.montecarlo
    labels = statistics_label(res.config)
    lines = [
        f"## IAE [rad s] per controller ({100 * m.confidence:g} % paired bootstrap intervals, "
        f"{m.bootstrap} resamples)",
        "",
        "| controller | " + " | ".join(labels[s] for s in STATISTICS) + " | runs ok |",
        "|---|" + "---|" * (len(STATISTICS) + 1),
    ]
    for row in rows:
        cells = " | ".join(_cell(res.statistics[row][s]) for s in STATISTICS)
        lines.append(f"| {row} | {cells} | {int(res.ok[row].sum())}/{m.draws} |")
    return lines


def probability_table(res: MonteCarloResult) -> list[str]:
    """The Markdown lines of the orderings' probabilities with their exact binomial intervals."""
    lines = [
        f"## Orderings over the draws ({100 * res.config.montecarlo.confidence:g} % exact binomial "
        "intervals)",
        "",
        "| event | draws | probability | interval |",
        "|---|---|---|---|",
    ]
    for name, v in res.orderings.items():
        interval = f"[{v['ci_low']:.4f}, {v['ci_high']:.4f}]"
        lines.append(f"| {name} | {v['count']}/{v['n']} | {v['probability']:.4f} | {interval} |")
    return lines


def metrics(res: MonteCarloResult, tuned_gains: Any) -> dict[str, Any]:
    """``metrics.json``'s data: the statistics, the probabilities (``within_requirements`` where the
    study has them), ``tuned_gains`` and every controller's description."""
    within = {"within_requirements": res.within} if "requirements" in res.probabilities else {}
    return {
        "experiment": res.config.experiment,
        "draws": res.config.montecarlo.draws,
        "statistics": res.statistics,
        **within,
        "orderings": res.orderings,
        "tuned_gains": tuned_gains,
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }


def margin_table(res: MonteCarloResult, rows: Sequence[str], tuned: str) -> list[str]:
    """The Markdown lines of the worst margins per row and its probability of meeting the requirements
    (``res.within``); a row named ``...<tuned>`` was tuned under them (whether it met them on the nominal
    plant is its tuning's ``feasible``)."""
    rq = res.config.requirements
    lines = [
        f"| controller | worst PM median [deg] | worst PM min [deg] | worst GM min [dB] | all loops stable "
        f"| P(PM >= {rq.phase_margin_min:g}, GM >= {rq.gain_margin_min:g} dB) | tuned to meet them |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        d, v = res.draws, res.within[row]
        met = "-"
        if row.endswith(tuned):
            met = "met" if res.tunings[row].feasible else "not met (best infeasible candidate)"
        lines.append(
            f"| {row} | {fmt(float(np.median(d['PM'][row])))} | {fmt(float(np.min(d['PM'][row])))} | "
            f"{fmt(float(np.min(d['GM_dB'][row])))} | {int(d['stable'][row].sum())}/{v['n']} | "
            f"{v['probability']:.4f} [{v['ci_low']:.4f}, {v['ci_high']:.4f}] | {met} |"
        )
    return [
        *lines,
        "",
        "The margins are the draw's worst over the joints at their smallest, median and largest inertia "
        "along the path, a fuzzy-PD at the corners of its factor box (a bound: the scheduler seldom sits "
        "there). 'Tuned to meet them': whether the tuner found a candidate meeting the requirements on "
        "the nominal plant.",
    ]


def _write(study: Study, res: MonteCarloResult, first: Mapping, figures: bool, formats: tuple) -> None:
    out, files, cfg, rows = res.out_dir, res.files, res.config, study.rows
    atomic_write_json(out / "config.json", cfg.model_dump(mode="json"))
    head = ["draw"] + [f"{f}_{row}" for row in rows for f in study.fields]
    cells = [(res.draws[f][row], f in study.BOOL) for row in rows for f in study.fields]
    body = [[k] + [int(x[k]) if flag else x[k] for x, flag in cells] for k in range(cfg.montecarlo.draws)]
    text = {"draws.csv": csv_text([head, *body])}
    stat_rows = [["controller", "statistic", "value", "ci_low", "ci_high"]]
    stat_rows += [
        [row, s, *(res.statistics[row][s][k] for k in ("value", "ci_low", "ci_high"))]
        for row in rows
        for s in STATISTICS
    ]
    text["statistics.csv"] = csv_text(stat_rows)
    for name, items in res.probabilities.items():
        table = [[first[name], *PROBABILITY], *([k, *(v[p] for p in PROBABILITY)] for k, v in items.items())]
        text[f"{name}.csv"] = csv_text(table)
    text["montecarlo.md"] = study.markdown(res)
    for name, body_text in text.items():
        atomic_write_text(out / name, body_text)
    atomic_write_json(out / "metrics.json", study.metrics(res))
    for name, data in (study.extra(res) if study.extra else {}).items():
        atomic_write_json(out / name, data)
    files.update({name: out / name for name in (*text, "metrics.json")})
    if figures:
        from armtune.plotting.montecarlo import plot_iae_cdf

        files["iae_cdf"] = plot_iae_cdf(
            res.iae,
            out / "iae_cdf.png",
            markers={row: res.statistics[row] for row in rows},
            title=study.title(cfg),
            extra_formats=formats,
        )
