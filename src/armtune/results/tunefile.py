"""Tune your own arm from one file: ``armtune tune FILE.toml``.

The file holds the scenario's sections of any experiment file (``[robot]`` with a registered arm or
a URDF, ``[plant]``, ``[motion]``, ``[disturbance]``, ``[simulation]``, as
:class:`~armtune.sim.scenario.ScenarioConfig` declares them) and optional sections of the tuning:

* ``[tuning]`` (:class:`TuningSection`: controller, which gains, box, optimiser, budget, seed, cost);
* ``[requirements]`` (:class:`TuneRequirementsSection`: the margins every joint loop meets);
* ``[robust]`` (:class:`TuneRobustSection`: K draws of link masses, payload, delay, lag, friction and
  disturbance; the cost is their mean or CVaR, the margins hold on every draw; absent: no draws);
* ``[filter]`` (:class:`~armtune.tuning.sections.FilterSection`: the velocity filter's cutoff tuned
  with the gains within ``cutoff_bounds``, the noise it passes priced by ``noise_weight``; absent or
  ``enabled = false``: the scenario's filter, fixed). It needs the differenced velocity estimate
  (``[simulation.sensing] velocity = "difference"``).

Other sections of an experiment file (``[optimizer]``, ``[landscape]``, ...) belong to that
experiment and are left out, and the result says which. :func:`tune_file` tunes and writes into a
folder:

* ``gains.json``: the tuned controller (gains per joint with units, and everything needed to rebuild
  it: :mod:`armtune.results.controllers`), the velocity filter (its cutoff in Hz, tuned or fixed),
  the stability margins per joint and inertia case (the worst over the robust draws) and per draw,
  the draws (their spec, the values each took and the cost on each), the margin requirements and
  whether each joint meets them, the tracking metrics per joint, the scenario's fingerprint, the
  seed, the resolved config and the package versions;
* ``gains.csv``, ``margins.csv``, ``tracking.csv`` and ``tune.md``: the same as tables, by the arm's
  own joint names (``margins_draws.csv`` and ``draws.csv`` with robust draws);
* ``config.toml`` (the resolved scenario and tuning), ``manifest.json``, ``convergence.png``,
  ``tracking.png``, the checkpoint ``checkpoint/tuning.json`` and ``report.html``
  (:func:`armtune.results.report.build_report`).
"""

from __future__ import annotations

import datetime as _dt
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from armtune._io import (
    DEPENDENCIES,
    atomic_write_csv,
    atomic_write_json,
    atomic_write_text,
    runtime_versions,
)
from armtune.analysis.tables import cell
from armtune.control import CascadePD, ComputedTorquePD, Controller, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ConfigError
from armtune.results.controllers import controller_record, gain_units
from armtune.sections import (
    Fraction,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    Section,
    one_of,
    resolve_file,
)
from armtune.sim.scenario import Scenario, ScenarioConfig
from armtune.tuning import Cost, GainSpace, TuningResult, tune
from armtune.tuning.problem import BoundWarning
from armtune.tuning.robust import Robustness, RobustScenario
from armtune.tuning.sections import (
    AlgorithmName,
    Bounds,
    CostMetric,
    FilterSection,
    RequirementsSection,
    RobustSection,
)
from armtune.tuning.velocity_filter import FilterDesign

#: The controllers a tuning section may name.
CONTROLLERS = ("pd", "cascade", "fuzzy-pd", "cascade-fuzzy", "ij-pd")
#: The sections of a file that make the scenario.
SCENARIO_SECTIONS = tuple(ScenarioConfig.model_fields)
#: The margins a deployable loop should keep (the usual design targets).
PHASE_MARGIN_MIN = 45.0
GAIN_MARGIN_MIN_DB = 6.0


class TuningSection(Section):
    """What to tune on the scenario: the controller, its gains, the optimiser and its budget."""

    controller: str = Field("fuzzy-pd", description=f"one of {', '.join(CONTROLLERS)}")
    kp: PositiveFloat = Field(
        100.0, description="starting Kp (the fuzzy scaling run): 1/s^2, or N m/rad for ij-pd"
    )
    kd: PositiveFloat = Field(20.0, description="starting Kd: 1/s, or N m s/rad for ij-pd")
    model_state: Literal["desired", "measured"] = Field(
        "desired", description="state the computed-torque model terms are evaluated on"
    )
    per_joint: bool = Field(True, description="tune a (Kp, Kd) pair per joint (false: one shared pair)")
    tune_rules: bool = Field(False, description="fuzzy only: also tune the symmetric rule levels")
    kp_bounds: Bounds | None = Field(None, description="search interval of Kp (default: the law's box)")
    kd_bounds: Bounds | None = Field(None, description="search interval of Kd (default: the law's box)")
    rules: str = Field("critical", description="fuzzy rule table: 'critical', 'overdamped' or a file")
    alpha: Fraction = Field(0.05, description="fuzzy factors' low-pass coefficient per step")
    scaling_quantile: Fraction = Field(0.9, description="quantile of the starting run's |e|, |de| (fuzzy)")
    optimizer: AlgorithmName = Field(
        "idbo-tuning", description="registered optimiser (the default pins no gain)"
    )
    population: Annotated[int, Field(ge=4)] = Field(10, description="population size")
    budget: Annotated[int, Field(ge=4)] = Field(200, description="closed-loop simulations")
    seed: NonNegativeInt = Field(1, description="seed of the optimiser")
    cost: CostMetric = Field("IAE", description="tracking metric of the cost (IAE, ISE, IAE_sum, ...)")
    effort_weight: NonNegativeFloat = Field(0.0, description="weight of the control effort integral")
    torque_rate_weight: NonNegativeFloat = Field(
        0.0, description="weight of the torque-rate integral [rad s per N^2 m^2/s]"
    )

    @field_validator("controller")
    @classmethod
    def _controller(cls, value: str) -> str:
        return one_of(value, CONTROLLERS)

    @field_validator("rules")
    @classmethod
    def _rules(cls, value: str, info: ValidationInfo) -> str:
        from armtune.control import available_rules

        if value in available_rules():
            return value
        return resolve_file(value, info, "rule table", (".toml", ".csv"))

    def build_cost(self) -> Cost:
        return Cost(self.cost, effort_weight=self.effort_weight, torque_rate_weight=self.torque_rate_weight)

    def template(self, scenario: Scenario) -> Controller:
        """The controller to tune; a fuzzy one is scaled from a run of its base on ``scenario``."""
        if self.controller == "ij-pd":
            return IndependentJointPD(kp=self.kp, kd=self.kd)
        cls = CascadePD if self.controller.startswith("cascade") else ComputedTorquePD
        base = cls(kp=self.kp, kd=self.kd, model_state=self.model_state)
        if "fuzzy" not in self.controller:
            return base
        e, de = scenario.simulate([base], record=True).tracking_errors()
        return FuzzyPD.from_errors(
            base, e, de, rules=self.rules, quantile=self.scaling_quantile, alpha=self.alpha
        )

    def space(self, template: Controller, velocity_filter: FilterDesign | None = None) -> GainSpace:
        """The search space of ``template``'s gains (and the filter's cutoff with ``velocity_filter``)."""
        return GainSpace(
            template,
            per_joint=self.per_joint,
            kp_bounds=None if self.kp_bounds is None else tuple(self.kp_bounds),  # type: ignore[arg-type]
            kd_bounds=None if self.kd_bounds is None else tuple(self.kd_bounds),  # type: ignore[arg-type]
            tune_rules=self.tune_rules,
            velocity_filter=velocity_filter,
        )


class TuneRequirementsSection(RequirementsSection):
    """The margins the tuned loop must meet; ``enabled = false`` tunes the cost alone (printed)."""

    enabled: bool = Field(True, description="require the margins (false: tune the cost alone)")

    def requirements(self) -> Any:
        """The :class:`~armtune.analysis.requirements.Requirements`, or None when disabled."""
        return self.build() if self.enabled else None


class TuneRobustSection(RobustSection):
    """The draws the controller is tuned on: its cost is their mean or CVaR, its margins hold on each."""

    risk: str = Field("mean", description="how the draws' costs become one: 'mean' or 'cvar'")
    alpha: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.9, description="CVaR level of risk = 'cvar' (the mean of the worst 1 - alpha of the draws)"
    )

    @field_validator("risk")
    @classmethod
    def _risk(cls, value: str) -> str:
        from armtune.analysis.risk import RISKS

        return one_of(value, RISKS)

    def robustness(self, preset: str) -> Robustness:
        """The :class:`~armtune.tuning.robust.Robustness` of this section, drawing ``preset``."""
        return self.build(preset, self.risk, self.alpha)


#: The sections of a file that ``armtune tune FILE`` reads besides the scenario's.
TUNING_SECTIONS = ("tuning", "requirements", "robust", "filter")


class TuneFileConfig(ScenarioConfig):
    """The sections ``armtune tune FILE`` reads: the scenario's, ``[tuning]``, ``[requirements]``,
    ``[robust]`` and ``[filter]``."""

    tuning: TuningSection
    requirements: TuneRequirementsSection
    robust: TuneRobustSection | None = Field(None, description="robust draws (absent: none)")
    filter: FilterSection | None = Field(
        None, description="the velocity filter's cutoff tuned (absent: fixed)"
    )

    def robustness(self) -> Robustness | None:
        """The robust draws of ``[robust]`` (the scenario's disturbance preset), or None."""
        return None if self.robust is None else self.robust.robustness(self.disturbance.preset)

    def velocity_filter(self, source: str) -> FilterDesign | None:
        """The filter design of ``[filter]`` at the scenario's filter order, or None (absent or disabled).

        Raises
        ------
        ConfigError
            The scenario has no differenced velocity estimate for the filter to act on (``source``:
            the file's name, for the message).
        """
        f = self.filter
        if f is None or not f.enabled:
            return None
        s = self.simulation.sensing
        if not s.difference:
            raise ConfigError(
                f"config {source}: filter.enabled = true: tuning the velocity filter needs a filtered "
                f"velocity estimate, simulation.sensing.velocity = 'difference' (got {s.velocity!r}); "
                "set it, or enabled = false"
            )
        return f.build(s.velocity_order)


@dataclass(frozen=True)
class TuneFileResult:
    """What :func:`tune_file` computed and wrote.

    Attributes
    ----------
    config : TuneFileConfig
        The file's validated scenario and ``[tuning]`` sections.
    scenario : Scenario
        The scenario built from them.
    tuning : TuningResult
        The optimiser's run (best gains, costs, convergence).
    gains : dict
        The content of ``gains.json``.
    out_dir : Path
        The results folder written.
    ignored : tuple of str
        The file's sections that are not the scenario's nor ``[tuning]``.
    files : dict of str to Path
        The files written into ``out_dir`` (``gains.json``, ``tune.md``, ...), by name.
    """

    config: TuneFileConfig
    scenario: Scenario
    tuning: TuningResult
    gains: dict[str, Any]
    out_dir: Path
    ignored: tuple[str, ...] = ()
    files: dict[str, Path] = field(default_factory=dict)


def read_tune_file(path: str | Path) -> tuple[TuneFileConfig, tuple[str, ...]]:
    """The validated scenario and tuning sections of a TOML file, and the names of the sections left out.

    Raises
    ------
    ConfigError
        One line naming the file, the field, its value and what is allowed.
    """
    from armtune.config_files import read_toml, validate

    p = Path(path)
    data = read_toml(p, str(path))
    keep = (*SCENARIO_SECTIONS, *TUNING_SECTIONS)
    used = {k: v for k, v in data.items() if k in keep}
    ignored = tuple(k for k in data if k not in keep)
    return validate(TuneFileConfig, used, str(path), p.parent.resolve()), ignored


def strict_json(value: Any) -> Any:
    """``value`` with every non-finite float as the string ``"inf"``, ``"-inf"`` or ``"nan"`` (strict
    JSON has no infinities: an infinite gain margin, an unlimited torque rate)."""
    if isinstance(value, Mapping):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return str(float(value))
    return value


def _strip_none(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _strip_none(v) for k, v in value.items() if v is not None}
    return value


def config_toml(cfg: TuneFileConfig) -> str:
    """The resolved config as TOML (valid input to :func:`read_tune_file`)."""
    import tomli_w

    return "# armtune tune: the resolved scenario and tuning sections\n" + tomli_w.dumps(
        _strip_none(cfg.model_dump())
    )


def margins_rows(
    scenario: Scenario,
    controller: Controller,
    requirements: Any = None,
    draws: RobustScenario | None = None,
) -> list[dict[str, Any]]:
    """Each joint's linearised loop at each inertia case of the path: margins (the worst over a
    fuzzy-PD's scheduler corners and over the robust ``draws``) and whether they meet ``requirements``
    (default: the usual targets, :data:`PHASE_MARGIN_MIN` and :data:`GAIN_MARGIN_MIN_DB`).

    The loops are the scenario's sensing (a tuned filter: give the scenario with it), or with
    ``draws`` each draw's plant and loop. The margins are the tuner's own
    (:class:`armtune.analysis.requirements.LoopRequirements`, exact up to the Nyquist frequency, where
    a loop without delay or filter has its phase crossover); the gain margin in dB on its magnitude,
    as the requirements read it."""
    return _margin_rows(scenario, controller, requirements, draws)[0]


def _margin_rows(
    scenario: Scenario, controller: Controller, requirements: Any, draws: RobustScenario | None
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """:func:`margins_rows`, and the same rows per draw (``draw`` first; empty without draws)."""
    from armtune.analysis.requirements import LoopRequirements, Requirements
    from armtune.analysis.stability import CASES

    rq = requirements if requirements is not None else Requirements(PHASE_MARGIN_MIN, GAIN_MARGIN_MIN_DB)
    if draws is None:
        checks = LoopRequirements(rq, scenario, controller)
    else:
        checks = LoopRequirements(rq, scenario, controller, draws.plants, loops=draws.loops)
    m = checks.margins([controller])
    lin = checks.linearisations[0]
    # (corners, plants, joints, cases) -> the worst over the corners, per plant
    pm = np.min(m.phase_margin[0], axis=0)
    gm = np.min(np.abs(np.asarray(m.gain_margin_db, dtype=float)[0]), axis=0)
    stable = np.all(m.stable[0], axis=0)
    ms = None if m.sensitivity_peak is None else np.max(m.sensitivity_peak[0], axis=0)
    disk = None if m.disk_margin is None else np.min(m.disk_margin[0], axis=0)

    def row(j: int, c: int, sel: Any, inertia: float) -> dict[str, Any]:
        ok = bool(np.all(stable[sel, j, c]))
        p, g = float(np.min(pm[sel, j, c])), float(np.min(gm[sel, j, c]))
        out = {
            "joint": lin.joint_names[j],
            "case": CASES[c],
            "inertia_kg_m2": inertia,
            "stable": ok,
            "phase_margin_deg": p,
            "gain_margin_db": g,
        }
        meets = ok and p >= rq.phase_margin_min and g >= rq.gain_margin_min
        if ms is not None:
            out["sensitivity_peak"] = float(np.max(ms[sel, j, c]))
            meets = meets and out["sensitivity_peak"] <= rq.ms_max
        if disk is not None:
            out["disk_margin"] = float(np.min(disk[sel, j, c]))
            meets = meets and out["disk_margin"] >= rq.disk_margin_min
        out["meets"] = bool(meets)
        return out

    every = slice(None)
    rows = [row(j, c, every, float(lin.joint(j, c).inertia)) for j in range(lin.n) for c in range(len(CASES))]
    per_draw = []
    if draws is not None:
        for k, lk in enumerate(checks.linearisations):
            for j in range(lin.n):
                for c in range(len(CASES)):
                    per_draw.append({"draw": k, **row(j, c, [k], float(lk.joint(j, c).inertia))})
    return rows, per_draw


def filter_record(sensing: Any, design: FilterDesign | None) -> dict[str, Any]:
    """The velocity estimate of the tuned loop: its filter's cutoff [Hz] and order, tuned or fixed."""
    out: dict[str, Any] = {
        "velocity": sensing.velocity,
        "tuned": design is not None,
        "cutoff": {"value": float(sensing.velocity_cutoff), "unit": "Hz"},
        "order": int(sensing.velocity_order),
    }
    if design is not None:
        out["cutoff_bounds"] = {"value": list(design.cutoff_bounds), "unit": "Hz"}
        out["noise_weight"] = design.noise_weight
    return out


def draws_record(draws: RobustScenario, controller: Controller, cost: Cost) -> dict[str, Any]:
    """The robust draws: their spec, the values each drew, its link masses [kg] and the controller's
    tracking cost on each (and reduced by the spec's risk), on the draws' own loops."""
    values = draws.draw_values([controller], cost)[0]
    rob = draws.robustness
    return {
        "spec": rob.to_dict(),
        "describe": rob.describe(),
        "cost": float(rob.reduce(np.asarray(values, dtype=float))),
        "draws": [
            {
                "draw": k,
                **draws.samples[k],
                "link_masses_kg": [float(v) for v in draws.plants[k].masses],
                "cost": float(values[k]),
            }
            for k in range(draws.draws)
        ],
    }


def _requirements(res: TuningResult, margins: list[dict[str, Any]]) -> dict[str, Any]:
    """The margin requirements: the ones the tuner enforced when it did (its result records them),
    and whether the tuned loops meet them (without requirements: :data:`PHASE_MARGIN_MIN` and
    :data:`GAIN_MARGIN_MIN_DB`, the usual targets)."""
    enforced = getattr(res, "requirements", None)
    out: dict[str, Any] = {
        "phase_margin_min_deg": PHASE_MARGIN_MIN if enforced is None else enforced.phase_margin_min,
        "gain_margin_min_db": GAIN_MARGIN_MIN_DB if enforced is None else enforced.gain_margin_min,
        "enforced_by_tuner": enforced is not None,
        "met": all(r["meets"] for r in margins),
        "active": list(getattr(res, "active", ())),
        "at_bounds": list(getattr(res, "at_bounds", ())),
    }
    if enforced is not None:
        out["tuner"] = enforced.identity()
        out["tuner_feasible"] = bool(res.feasible)  # type: ignore[attr-defined]
    return out


def _filter_line(f: Mapping[str, Any]) -> str:
    if f["velocity"] != "difference":
        return f"Velocity estimate: {f['velocity']} (no filter)."
    cutoff = f"{f['cutoff']['value']:.4g} {f['cutoff']['unit']} (order {f['order']})"
    if f["tuned"]:
        lo, hi = f["cutoff_bounds"]["value"]
        return (
            f"Velocity filter: cutoff {cutoff}, tuned within [{lo:g}, {hi:g}] Hz with noise weight "
            f"{f['noise_weight']:g}."
        )
    return f"Velocity filter: cutoff {cutoff}, the scenario's (fixed)."


def _markdown(res: TuneFileResult, tracking: list[dict[str, Any]], margins: list[dict[str, Any]]) -> str:
    cfg, t, s = res.config.tuning, res.tuning, res.scenario
    robot = s.nominal
    g = res.gains
    ku, du = g["controller"]["units"]["kp"], g["controller"]["units"]["kd"]
    lines = [
        f"# Tuned {cfg.controller} for {robot.name} ({robot.n} joints)",
        "",
        f"Robot: {Path(res.config.robot.name).name} ({', '.join(robot.joint_names)}); armature "
        f"{res.config.robot.armature:g} kg m^2; plant friction viscous {res.config.plant.viscous:g} "
        f"N m s/rad, Coulomb {res.config.plant.coulomb:g} N m; motion {res.config.motion.fields_text()}; "
        f"disturbance '{res.config.disturbance.preset}' (seed {res.config.disturbance.seed}); "
        f"{s.integrator} at {s.dt * 1e3:g} ms; sensing: {s.options.sensing.to_dict()}.",
        "",
        f"Optimiser {cfg.optimizer} (population {cfg.population}, {t.optimizer.n_evals} evaluations, seed "
        f"{cfg.seed}), cost {cfg.cost}"
        + (f" + {cfg.torque_rate_weight:g} x torque rate" if cfg.torque_rate_weight else "")
        + (f" + {cfg.effort_weight:g} x effort" if cfg.effort_weight else "")
        + f": {t.cost:.6g}. Scenario fingerprint {g['scenario']['fingerprint'][:16]}.",
        "",
        _filter_line(g["velocity_filter"]),
        "",
        "## Gains",
        "",
        f"| joint | Kp [{ku}] | Kd [{du}] |",
        "|---|---|---|",
    ]
    for name, v in g["gains"].items():
        lines.append(f"| {name} | {v['kp']['value']:.6g} | {v['kd']['value']:.6g} |")
    lines += [
        "",
        "## Tracking on the scenario",
        "",
        "| joint | IAE [rad s] | ISE [rad^2 s] | max abs error [rad] |",
        "|---|---|---|---|",
    ]
    for r in tracking:
        lines.append(f"| {r['joint']} | {cell(r['IAE'])} | {cell(r['ISE'])} | {cell(r['max_abs_error'])} |")
    req = g["requirements"]
    rob = g["robust"]
    if rob is not None:
        lines += [
            "",
            "## Robust draws",
            "",
            f"Tuned on the {rob['describe']}: {rob['spec']['risk']} {cfg.cost} {rob['cost']:.6g}.",
            "",
            f"| draw | drawn values | link masses [kg] | {cfg.cost} |",
            "|---|---|---|---|",
        ]
        for d in rob["draws"]:
            drawn = ", ".join(
                f"{k} {v:.4g}" for k, v in d.items() if k not in ("draw", "link_masses_kg", "cost")
            )
            masses = " ".join(f"{m:.4g}" for m in d["link_masses_kg"])
            lines.append(f"| {d['draw']} | {drawn or '-'} | {masses} | {cell(d['cost'])} |")
    lines += [
        "",
        "## Stability margins per joint and inertia case",
        "",
        "Each joint's loop linearised at the minimum, median and maximum of its inertia along the path "
        "(the loop's sensing, delay and lag included"
        + ("; the worst over the robust draws, each draw's in margins_draws.csv" if rob is not None else "")
        + "). Requirement: phase margin >= "
        f"{req['phase_margin_min_deg']:g} deg and gain margin >= {req['gain_margin_min_db']:g} dB "
        f"({'met on every joint and case' if req['met'] else 'NOT met everywhere'}).",
        "",
        "| joint | case | inertia [kg m^2] | stable | phase margin [deg] | gain margin [dB] | meets |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in margins:
        lines.append(
            f"| {r['joint']} | {r['case']} | {r['inertia_kg_m2']:.4g} | {'yes' if r['stable'] else 'no'} | "
            f"{cell(r['phase_margin_deg'])} | {cell(r['gain_margin_db'])} | {'yes' if r['meets'] else 'no'} |"
        )
    if req["active"] or req["at_bounds"]:
        lines += ["", "## What limits the gains", ""]
        lines += [f"- {line}" for line in req["active"]]
        lines += [f"- at a bound of the box: {line}" for line in req["at_bounds"]]
    if res.ignored:
        lines += ["", f"Sections of the file not used here: {', '.join(res.ignored)}."]
    return "\n".join(lines) + "\n"


def tune_file(
    path: str | Path,
    out_dir: str | Path,
    *,
    resume: bool = False,
    figures: bool = True,
    callback: Callable[[Any], bool | None] | None = None,
) -> TuneFileResult:
    """Tune the controller of a file's ``[tuning]`` section on the file's scenario; write the results.

    Parameters
    ----------
    path : str or Path
        A TOML file with the scenario's sections and an optional ``[tuning]`` section.
    out_dir : str or Path
        The results folder (created).
    resume : bool
        Continue from ``out_dir/checkpoint/tuning.json``.
    figures : bool
        Write ``convergence.png`` and ``tracking.png``.
    callback : callable, optional
        Called after every optimiser iteration (:class:`~armtune.optim.IterationInfo`).

    Raises
    ------
    ConfigError
        A bad file (one line naming the field), or a robot that cannot do the motion.
    """
    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    cfg, ignored = read_tune_file(path)
    tcfg = cfg.tuning
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = cfg.build()
    design = cfg.velocity_filter(str(path))
    rob = cfg.robustness()
    template = tcfg.template(scenario)
    space = tcfg.space(template, design)
    cost = tcfg.build_cost()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BoundWarning)  # recorded in gains.json's requirements
            res = tune(
                scenario,
                space,
                rng=np.random.default_rng(tcfg.seed),
                algorithm=tcfg.optimizer,
                population=tcfg.population,
                max_evals=tcfg.budget,
                cost=cost,
                checkpoint=out / "checkpoint" / "tuning.json",
                resume=resume,
                callback=callback,
                seed=tcfg.seed,
                requirements=cfg.requirements.requirements(),
                robust=rob,
            )
    except Exception as exc:
        from armtune.errors import SimulationError

        if isinstance(exc, SimulationError):
            raise ConfigError(f"config {path}: simulation.{exc}") from None
        raise
    robot = scenario.nominal
    n = robot.n
    tuned = scenario if res.sensing is None else scenario.with_options(sensing=res.sensing)
    draws = None if rob is None else RobustScenario(tuned, rob)
    final = tuned.simulate([res.controller], record=True)
    kp, kd = res.controller.gains(n)
    ku, du = gain_units(res.controller)
    tracking = [
        {
            "joint": robot.joint_names[j],
            **{m: float(final.metric(m, total=False)[0][j]) for m in ("IAE", "ISE", "max_abs_error")},
        }
        for j in range(n)
    ]
    margins, draw_margins = _margin_rows(tuned, res.controller, cfg.requirements.requirements(), draws)
    gains = {
        "robot": {"name": robot.name, "source": cfg.robot.name, "joints": list(robot.joint_names), "n": n},
        "controller": controller_record(res.controller, n),
        "gains": {
            robot.joint_names[j]: {
                "kp": {"value": float(kp[j]), "unit": ku},
                "kd": {"value": float(kd[j]), "unit": du},
            }
            for j in range(n)
        },
        "velocity_filter": filter_record(tuned.options.sensing, design),
        "margins": margins,
        "robust": None
        if draws is None
        else {**draws_record(draws, res.controller, cost), "margins": draw_margins},
        "requirements": _requirements(res, margins),
        "tracking": {
            "status": final.status[0],
            "joints": tracking,
            "cost": res.cost,
            "cost_metric": tcfg.cost,
        },
        "scenario": scenario.identity(),
        "seed": tcfg.seed,
        "tuning": res.as_dict(),
        "config": cfg.model_dump(mode="json"),
        "versions": runtime_versions((*DEPENDENCIES, "mujoco")),
    }
    result = TuneFileResult(cfg, scenario, res, gains, out, ignored)
    files = result.files
    files["gains.json"] = atomic_write_json(out / "gains.json", strict_json(gains))
    files["gains.csv"] = atomic_write_csv(
        out / "gains.csv",
        [
            {"joint": name, f"kp [{ku}]": v["kp"]["value"], f"kd [{du}]": v["kd"]["value"]}
            for name, v in gains["gains"].items()
        ],
    )
    files["margins.csv"] = atomic_write_csv(out / "margins.csv", margins)
    if gains["robust"] is not None:
        files["margins_draws.csv"] = atomic_write_csv(out / "margins_draws.csv", draw_margins)
        files["draws.csv"] = atomic_write_csv(
            out / "draws.csv",
            [
                {k: (" ".join(f"{m:.6g}" for m in v) if isinstance(v, list) else v) for k, v in d.items()}
                for d in gains["robust"]["draws"]
            ],
        )
    files["tracking.csv"] = atomic_write_csv(out / "tracking.csv", tracking)
    files["tune.md"] = atomic_write_text(out / "tune.md", _markdown(result, tracking, margins))
    files["config.toml"] = atomic_write_text(out / "config.toml", config_toml(cfg))
    if figures:
        from armtune.plotting.optim import plot_best_cost

        evals, best = res.convergence()
        files["convergence.png"] = plot_best_cost(
            evals, best, out / "convergence.png", label=tcfg.optimizer, ylabel=f"best {tcfg.cost}"
        )
        files["tracking.png"] = final.plot(
            out / "tracking.png", title=f"{robot.name}: tuned {tcfg.controller}"
        )
    files["manifest.json"] = atomic_write_json(
        out / "manifest.json",
        {
            "experiment": "tune",
            "title": f"{robot.name}: tuned {tcfg.controller}",
            "status": "complete",
            "seed": tcfg.seed,
            "budget": f"{tcfg.budget} simulations",
            "armtune_version": gains["versions"]["armtune"],
            "versions": gains["versions"],
            "created": started,
            "wall_time_s": time.perf_counter() - t0,
            "scenario": gains["scenario"],
        },
    )
    from armtune.results.report import build_report

    files["report.html"] = build_report(out)
    return result


__all__ = [
    "CONTROLLERS",
    "GAIN_MARGIN_MIN_DB",
    "PHASE_MARGIN_MIN",
    "TuneFileConfig",
    "TuneFileResult",
    "TuningSection",
    "config_toml",
    "margins_rows",
    "read_tune_file",
    "strict_json",
    "tune_file",
]
