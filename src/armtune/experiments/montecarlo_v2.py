"""Monte-Carlo robustness, version 2: the controllers that matter, on the realistic loop, with their margins.

Version 1 (:mod:`armtune.experiments.montecarlo`) stays Table 4 v1's controllers on ideal sensing.
Version 2 runs the loop of Table 4 v2 (``[simulation.sensing]``: the filtered difference velocity, the
delay, the actuator lag) and six controllers: **PD** and **fuzzy-PD** (the scheduler scaled from the PD
run, :mod:`armtune.tuning.recipes`); the **best fixed PD** and **DBO-fuzzy-PD** tuned as Table 4 v2
tunes them (unconstrained, its optimiser, box and chatter-weighted cost); and their **deployable**
twins, tuned the same way under the ``[requirements]`` margins as hard constraints (the
``requirements`` of :func:`armtune.tuning.tune`). All four tunings are a pure function of the file,
checkpointed in ``checkpoint/tuning_<row>.json``.

Draw ``k`` is version 1's (:func:`armtune.experiments.montecarlo.draw`: the disturbance realisation
and the mass-mismatched plant, seeded by the draw's index, in checkpointed campaign tasks) and the
``[ranges]`` of :class:`armtune.tuning.robust.Robustness` (a flange payload, the control delay, the
actuator lag, a friction factor), sampled by :meth:`~armtune.tuning.robust.Robustness.sample` from
``ranges.seed``: the payload is merged into the last link and the friction scaled on the plant, the
delay and lag replace the loop's, in the simulation and in the margins alike (:func:`draw_ranges`). Per draw
and controller: the IAE (inf for a run that stopped) and the worst margins on that draw's plant
(:func:`armtune.analysis.draw_margins.draw_margins`: every joint at its smallest, median and largest
inertia along the path, a fuzzy-PD at its factor corners). Per controller: the IAE's mean, p95 and
CVaR_95 with paired bootstrap intervals (:mod:`armtune.analysis.risk`); the probability that it stays
within its requirements (every loop stable, phase margin >= the minimum, ``|gain margin|`` >= the
minimum in dB) with Wilson's interval; and over the draws the probability of each ordering in
:data:`PAIRS` with exact binomial intervals.

Outputs in ``out_dir``: ``config.json``, ``draws.csv``, ``statistics.csv``, ``requirements.csv``,
``orderings.csv``, ``montecarlo.md``, ``metrics.json``, ``iae_cdf.png``; checkpoints in
``checkpoint/``.
"""

from __future__ import annotations

import dataclasses
import functools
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
from armtune.analysis.risk import STATISTICS, binomial_interval, bootstrap_statistics, wilson_interval
from armtune.analysis.stability import LoopParameters
from armtune.campaign import Executor, ExecutorSpec, Seed, Task, resolve_executor
from armtune.control import Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ConfigError, OptimizationError
from armtune.experiments.montecarlo import (
    MonteCarloProgress,
    MonteCarloSection,
    _csv,
    _stack,
    draw,
    lightest_plant,
    statistics_label,
)
from armtune.experiments.schema import ExecutionSection, in_process
from armtune.experiments.table4_v2 import OptimizerV2Section, RealisticLoopConfig
from armtune.robot.mismatch import merge_payload
from armtune.robot.model import RobotModel
from armtune.sections import NonNegativeInt, Section
from armtune.sim.scenario import (
    Scenario,
)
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
_FIELDS = ("IAE", "ok", "PM", "GM_dB", "stable", "within")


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


@dataclass(frozen=True)
class MonteCarloV2Result:
    """Everything the experiment computed.

    Attributes
    ----------
    draws : dict
        ``draws[field][row]``, shape (N,), for the fields ``IAE`` [rad s], ``ok``, ``PM`` [deg],
        ``GM_dB`` [dB], ``stable``, ``within``.
    statistics : dict
        ``statistics[row][stat] = {"value", "ci_low", "ci_high"}`` of the IAE (``STATISTICS``).
    within : dict
        ``within[row] = {"count", "n", "probability", "ci_low", "ci_high"}`` (Wilson).
    orderings : dict
        ``orderings["a < b"]``, the same keys (exact binomial).
    """

    config: MonteCarloV2Config
    out_dir: Path
    controllers: dict[str, Controller]
    tunings: dict[str, TuningResult]
    draws: dict[str, dict[str, np.ndarray]]
    statistics: dict[str, dict[str, dict[str, float]]]
    within: dict[str, dict[str, float]]
    orderings: dict[str, dict[str, float]]
    scenario: Scenario
    wall_time_s: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def iae(self) -> dict[str, np.ndarray]:
        return self.draws["IAE"]

    def timing(self) -> dict[str, Any]:
        """Wall times of this process (the manifest's ``timing``, never a table)."""
        return {"tuning": {r: t.timing() for r, t in self.tunings.items()}, **self.wall_time_s}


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
    cfg: MonteCarloV2Config,
    scenario: Scenario,
    out: Path,
    *,
    resume: bool,
    note: Callable[[MonteCarloProgress], None],
) -> tuple[dict[str, Controller], dict[str, TuningResult]]:
    """The six controllers: PD, the scheduler scaled from its run, and the four tuned rows."""
    pd = cfg.controller.build()
    fuzzy, _ = fuzzy_from_pd_run(scenario, pd, **cfg.fuzzy.scheduler())
    templates = {"pd": pd, "fuzzy": fuzzy}
    o = cfg.optimizer
    tunings = {}
    for row, (key, deployable) in TUNED.items():
        slug = key + ("_deployable" if deployable else "")
        ckpt = out / "checkpoint" / f"tuning_{slug}.json"

        def on_iteration(info: Any, row: str = row) -> None:
            note(MonteCarloProgress(f"tuning {row}", info.iteration, o.iterations, float(info.f)))

        note(MonteCarloProgress(f"tuning {row}", 0, o.iterations))
        tunings[row] = tune_base_gains(
            scenario,
            templates[key],
            **o.tuning(),
            checkpoint=ckpt,
            resume=resume and ckpt.is_file(),
            callback=on_iteration,
            requirements=cfg.requirements.build() if deployable else None,
        )
    controllers: dict[str, Controller] = {"PD": pd, "fuzzy-PD": fuzzy}
    controllers.update({row: t.controller for row, t in tunings.items()})
    return controllers, tunings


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


@functools.lru_cache(maxsize=2)
def _setup(text: str) -> tuple[MonteCarloV2Config, Scenario]:
    cfg = MonteCarloV2Config.model_validate(json.loads(text))
    return cfg, cfg.build()


def run_draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Campaign task: draws ``start`` to ``stop - 1`` under the six controllers, and their margins.

    ``config`` holds ``config`` (the experiment's config as JSON data), ``gains``
    (:func:`controller_gains`), ``start`` and ``stop``. Returns ``start``, ``stop`` and per field of
    :class:`MonteCarloV2Result`'s ``draws`` and controller a list.
    """
    cfg, scenario = _setup(json.dumps(config["config"], sort_keys=True))
    if int(seed) != cfg.montecarlo.seed:
        raise ConfigError(f"task seed {seed} is not the config's montecarlo.seed {cfg.montecarlo.seed}")
    start, stop = int(config["start"]), int(config["stop"])
    ref, nominal = scenario.reference, scenario.nominal
    made = [draw(cfg, nominal, len(ref.t), ref.dt, k) for k in range(start, stop)]  # type: ignore[arg-type]
    base = scenario.options.sensing
    drawn = [draw_ranges(cfg, p, base, k) for k, (p, _) in zip(range(start, stop), made, strict=True)]
    plants, sensing = [p for p, _ in drawn], [s for _, s in drawn]
    batch = scenario.replace(plant=tuple(plants), disturbance=_stack([d for _, d in made]))
    ctrls = controllers_from(cfg, config["gains"])
    out: dict[str, Any] = {"start": start, "stop": stop}
    for row, ctrl in ctrls.items():
        # preflight checked the step on the lightest plant
        res = batch.simulate([ctrl] * len(made), step_check="off", sensing=sensing)
        ok = np.asarray(res.ok, dtype=bool)
        out[row] = {"IAE": np.where(ok, res.metric("IAE"), np.inf).tolist(), "ok": ok.tolist()}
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


def tasks(cfg: MonteCarloV2Config, gains: Mapping[str, Any]) -> list[Task]:
    """The campaign: one task per ``chunk`` draws, ids ``draws-<first>-<end>``."""
    m = cfg.montecarlo
    data = cfg.model_dump(mode="json")
    width = len(str(m.draws))
    return [
        Task(
            f"draws-{a:0{width}d}-{min(a + m.chunk, m.draws):0{width}d}",
            run_draws,
            {"config": data, "gains": dict(gains), "start": a, "stop": min(a + m.chunk, m.draws)},
            m.seed,
        )
        for a in range(0, m.draws, m.chunk)
    ]


def _probability(hits: np.ndarray, confidence: float, interval: Callable[..., tuple[float, float]]) -> dict:
    k, n = int(np.sum(hits)), len(hits)
    lo, hi = interval(k, n, confidence)
    return {"count": k, "n": n, "probability": k / n, "ci_low": lo, "ci_high": hi}


def run_montecarlo_v2(
    out_dir: str | Path,
    config: MonteCarloV2Config | None = None,
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[MonteCarloProgress], None] | None = None,
    extra_formats: Sequence[str] = (),
    executor: Executor | ExecutorSpec | str | None = None,
) -> MonteCarloV2Result:
    """Run (or resume) Monte-Carlo v2 and write its tables and figure (arguments as
    :func:`armtune.experiments.montecarlo.run_montecarlo`'s)."""
    cfg = config or MonteCarloV2Config()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = progress or (lambda p: None)
    note(MonteCarloProgress("reference motion and step checks"))
    scenario = preflight(cfg)
    t0 = time.perf_counter()
    controllers, tunings = tune_rows(cfg, scenario, out, resume=resume, note=note)
    t_tune = time.perf_counter() - t0
    todo = tasks(cfg, controller_gains(controllers, scenario.nominal.n))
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
        key: {row: np.concatenate([np.asarray(r[row][key], dtype=float) for r in results]) for row in ROWS}
        for key in _FIELDS
    }
    for key in ("ok", "stable", "within"):
        draws[key] = {row: v.astype(bool) for row, v in draws[key].items()}
    m = cfg.montecarlo
    stats = bootstrap_statistics(
        draws["IAE"],
        np.random.default_rng(m.bootstrap_seed),
        resamples=m.bootstrap,
        confidence=m.confidence,
        level=m.level,
    )
    within = {row: _probability(draws["within"][row], m.confidence, wilson_interval) for row in ROWS}
    orderings = {
        f"{a} < {b}": _probability(draws["IAE"][a] < draws["IAE"][b], m.confidence, binomial_interval)
        for a, b in PAIRS
    }
    res = MonteCarloV2Result(
        cfg,
        out,
        controllers,
        tunings,
        draws,
        stats,
        within,
        orderings,
        scenario,
        {"tuning_s": t_tune, "draws_s": t_draws, "simulations": len(ROWS) * m.draws},
    )
    note(MonteCarloProgress("writing tables and figure"))
    _write(res, figures, tuple(extra_formats))
    return res


def ranges_text(cfg: MonteCarloV2Config) -> str:
    """The ``[ranges]`` in words."""
    rob = cfg.ranges.robustness()
    from armtune.uncertainty import RANGES

    units = {k: "" if u == "-" else f" {u}" for k, (u, _) in RANGES.items()}
    parts = [f"{k} {lo:g}-{hi:g}{units[k]}" for k, (lo, hi) in rob.ranges.items()]
    return "uniform " + ", ".join(parts) + f" (seed {rob.seed})" if parts else "no further ranges"


def _cell(v: Mapping[str, float]) -> str:
    return f"{fmt(v['value'], nan='nan')} [{fmt(v['ci_low'], nan='nan')}, {fmt(v['ci_high'], nan='nan')}]"


def markdown(res: MonteCarloV2Result) -> str:
    """The IAE statistics, the requirement probabilities and the orderings, and how the draws were made."""
    cfg, m, rq = res.config, res.config.montecarlo, res.config.requirements
    labels = statistics_label(cfg)  # type: ignore[arg-type]
    conf = f"{100 * m.confidence:g} %"
    o = cfg.optimizer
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
        f"## IAE [rad s] per controller ({conf} paired bootstrap intervals, {m.bootstrap} resamples)",
        "",
        "| controller | " + " | ".join(labels[s] for s in STATISTICS) + " | runs ok |",
        "|---|" + "---|" * (len(STATISTICS) + 1),
    ]
    for row in ROWS:
        cells = [_cell(res.statistics[row][s]) for s in STATISTICS]
        lines.append(f"| {row} | " + " | ".join(cells) + f" | {int(res.draws['ok'][row].sum())}/{m.draws} |")
    lines += ["", f"## Within the requirements on the draw's plant ({conf} Wilson intervals)", ""]
    lines += requirement_rows(res)
    lines += ["", f"## Orderings over the draws ({conf} exact binomial intervals)", ""]
    lines += ["| event | draws | probability | interval |", "|---|---|---|---|"]
    for name, v in res.orderings.items():
        interval = f"[{v['ci_low']:.4f}, {v['ci_high']:.4f}]"
        lines.append(f"| {name} | {v['count']}/{v['n']} | {v['probability']:.4f} | {interval} |")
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


def _write(res: MonteCarloV2Result, figures: bool, extra_formats: tuple[str, ...]) -> None:
    out, files, cfg = res.out_dir, res.files, res.config
    atomic_write_json(out / "config.json", cfg.model_dump(mode="json"))
    head = ["draw"] + [f"{k}_{row}" for row in ROWS for k in _FIELDS]
    body = [
        [k]
        + [
            res.draws[f][row][k] if f in ("IAE", "PM", "GM_dB") else int(res.draws[f][row][k])
            for row in ROWS
            for f in _FIELDS
        ]
        for k in range(cfg.montecarlo.draws)
    ]
    atomic_write_text(out / "draws.csv", _csv([head, *body]))
    stat_rows: list[list[Any]] = [["controller", "statistic", "value", "ci_low", "ci_high"]]
    stat_rows += [
        [row, s, *(res.statistics[row][s][k] for k in ("value", "ci_low", "ci_high"))]
        for row in ROWS
        for s in STATISTICS
    ]
    atomic_write_text(out / "statistics.csv", _csv(stat_rows))
    keys = ("count", "n", "probability", "ci_low", "ci_high")
    atomic_write_text(
        out / "requirements.csv",
        _csv([["controller", *keys], *([row, *(res.within[row][k] for k in keys)] for row in ROWS)]),
    )
    atomic_write_text(
        out / "orderings.csv",
        _csv([["event", *keys], *([e, *(v[k] for k in keys)] for e, v in res.orderings.items())]),
    )
    atomic_write_text(out / "montecarlo.md", markdown(res))
    atomic_write_json(
        out / "metrics.json",
        {
            "experiment": cfg.experiment,
            "draws": cfg.montecarlo.draws,
            "statistics": res.statistics,
            "within_requirements": res.within,
            "orderings": res.orderings,
            "tuned_gains": {row: [float(v) for v in t.x[:2]] for row, t in res.tunings.items()},
            "controllers": {k: v.describe() for k, v in res.controllers.items()},
        },
    )
    for name in (
        "draws.csv",
        "statistics.csv",
        "requirements.csv",
        "orderings.csv",
        "montecarlo.md",
        "metrics.json",
    ):
        files[name] = out / name
    if figures:
        from armtune.plotting.montecarlo import plot_iae_cdf

        files["iae_cdf"] = plot_iae_cdf(
            res.iae,
            out / "iae_cdf.png",
            markers={row: res.statistics[row] for row in ROWS},
            title=f"IAE on the realistic loop over {cfg.montecarlo.draws} disturbance and "
            f"+-{100 * cfg.montecarlo.mass_spread:g} % mass draws",
            extra_formats=extra_formats,
        )


__all__ = [
    "EXPERIMENT_ID",
    "PAIRS",
    "ROWS",
    "STATISTICS",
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
    "tasks",
    "tune_rows",
]
