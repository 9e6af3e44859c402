"""The paper's Table 4, redone: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance.

A thin layer over the library. The three controllers share the motion (the paper's circle through
inverse kinematics), the disturbance realisation and the plant:

* **PD**: computed torque (eq. 4, or the cascade of eq. 6-8 when ``law = "cascade"``) with fixed
  gains ``[controller] kp, kd``. The paper does not say which gains its PD and fuzzy-PD rows use; we use
  Kp = 100, Kd = 20 by default, a critically damped loop at 10 rad/s (the sensible hand-tuned
  baseline; the paper's own DBO gains on eq. 4 are reported as a separate reading).
* **fuzzy-PD**: the same base gains, multiplied online by the fuzzy scheduler (rule table
  ``rules``, inputs scaled per joint from the PD run), low-pass filtered (eq. 29).
* **DBO-fuzzy-PD**: the same scheduler over base gains tuned by I-DBO in the paper's search box
  [0, 200]^2 with the paper's budget (population 30, 10 iterations), cost = the per-sample IAE sum
  of the authors' code (or any :class:`~armtune.tuning.problem.Cost`).

Then the same three controllers (no re-tuning) over ``[robustness] seeds`` disturbance realisations and
plants with a random +-``mass_spread`` mass mismatch each: mean and spread.

The default plant is the xArm6 with 0.05 kg m^2 of armature on every joint (known to the nominal
model too: the reflected rotor inertia of harmonic drives, which makes the light wrist controllable)
and xarm_description's joint friction (viscous 1.0 N m s/rad, Coulomb 1.0 N m), which the nominal
model omits. With that friction the wrist joints dominate the error, as joint 6 does in the paper.

Outputs in ``out_dir``: ``config.json``, ``table4.csv`` (controller x joint x metric), ``table4.md``
(ours beside the paper's), ``robustness.csv``, ``metrics.json``, ``series.npz``, ``tuning.json`` and the
checkpoint ``checkpoint/tuning.json`` (resume), and figures ``fig8_reference.png``,
``fig9_pd_tracking.png``, ``fig10_rules.png``, ``fig11_dbo_fuzzy_pd_tracking.png``, ``fig12_gains.png``,
``fig13_torque.png``, ``convergence.png``, ``iae_per_joint.png``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from armtune._io import atomic_write_json as _atomic_json
from armtune._io import atomic_write_text, fmt
from armtune.analysis.metrics import CARTESIAN_COLUMNS, cartesian_metrics
from armtune.control import CascadePD, ComputedTorquePD, Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.disturbances.draws import mismatch_draws
from armtune.experiments.paper import is_paper_scenario, scenario_words
from armtune.experiments.schema import ControlledExperimentConfig
from armtune.motion import Trajectory
from armtune.sections import NonNegativeInt, Section
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import TuningResult
from armtune.tuning.recipes import TABLE4_ROWS, pd_fuzzy_tuned, unit_fuzzy
from armtune.tuning.sections import (  # noqa: F401  (the sections the other experiments import from here)
    RULE_SUFFIXES,
    Bounds,
    ControllerSection,
    FuzzySection,
    OptimizerSection,
    check_bounds,
)

EXPERIMENT_ID = "table4-v1"
ROWS = TABLE4_ROWS
#: The paper's Table 4 (totals over six joints) and what it prints per joint.
PAPER_TABLE4: dict[str, dict[str, Any]] = {
    "DBO-fuzzy-PD": {
        "ISE": 0.0384,
        "IAE": 0.1843,
        "IAE_joints": [0.0007, 0.0003, 0.0014, 0.0064, 0.0085, 0.1670],
    },
    "fuzzy-PD": {"ISE": 0.0595, "IAE": 0.2332},
    "PD": {"ISE": 3.4140, "IAE": 1.9876, "ISE_joint6": 3.2525, "IAE_joint6": 1.4545},
}
PAPER_GAINS = (120.2798, 157.9241)
METRICS = ("ISE", "IAE", "ISE_sum", "IAE_sum", "ITAE", "max_abs_error")


class RobustnessSection(Section):
    """The same controllers over other disturbance draws and mass-mismatched plants."""

    seeds: NonNegativeInt = Field(20, description="realisations (0: skip)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.1, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(100, description="root seed of the realisations")


def table4_seeds(cfg: Any) -> dict[str, int]:
    """The seeds of a Table 4 config: the disturbance draw, the tuner, the robustness draws."""
    return {
        "disturbance": cfg.disturbance.seed,
        "tuning": cfg.optimizer.seed,
        "robustness": cfg.robustness.seed,
    }


class Table4Config(ControlledExperimentConfig):
    """``table4``: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle (the scenario's sections and
    the experiment's own: ``[controller]``, ``[fuzzy]``, ``[optimizer]``, ``[robustness]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 4: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance"
    OUTPUTS = "Table 4, Figs. 8-13"

    optimizer: OptimizerSection = Field(default_factory=OptimizerSection)
    robustness: RobustnessSection = Field(default_factory=RobustnessSection)

    def seeds(self) -> dict[str, int]:
        return table4_seeds(self)


@dataclass(frozen=True)
class Table4Progress:
    """What the ``progress`` callback sees: a stage name and, while tuning, the best cost so far."""

    stage: str
    iteration: int = 0
    iterations: int = 0
    best: float = float("nan")


class RowTotals:
    """``total`` and ``per_joint`` of a result whose ``runs`` map each row to its run."""

    runs: dict[str, SimulationResult]

    def total(self, row: str, metric: str) -> float:
        """``metric`` of ``row``'s run summed over the joints."""
        return float(self.runs[row].metric(metric)[0])

    def per_joint(self, row: str, metric: str) -> np.ndarray:
        """``metric`` of ``row``'s run per joint, shape (n,)."""
        return self.runs[row].metric(metric, total=False)[0]


@dataclass(frozen=True)
class Table4Result(RowTotals):
    """Everything the experiment computed (arrays per controller in ``ROWS`` order)."""

    config: Table4Config
    out_dir: Path
    controllers: dict[str, Controller]
    paper_run: dict[str, SimulationResult]
    tuning: TuningResult
    robustness: dict[str, dict[str, np.ndarray]]
    readings: dict[str, dict[str, float]]
    scenario: Scenario
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def runs(self) -> dict[str, SimulationResult]:
        return self.paper_run

    def timing(self) -> dict[str, Any]:
        """This process's wall times and simulation count (the manifest's ``timing``, never a table)."""
        return {"tuning": self.tuning.timing()}


def build_scenario(cfg: Table4Config) -> Scenario:
    """The paper scenario: plant and nominal model, the circle through IK, the fixed disturbance draw."""
    return cfg.build()


def _reading_controllers() -> tuple[tuple[str, Controller], ...]:
    return (
        ("paper gains, eq. 4 (parallel)", ComputedTorquePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])),
        ("paper gains, eq. 6-8 (cascade)", CascadePD(kp=PAPER_GAINS[0], kd=PAPER_GAINS[1])),
    )


def step_controllers(cfg: Any) -> tuple[Controller, FuzzyPD, FuzzyPD]:
    """What a preflight checks the step against: the ``[controller]`` PD row, the unit-scale scheduler
    over it (:func:`~armtune.tuning.recipes.unit_fuzzy`) and that scheduler at the upper corner of the
    ``[optimizer]`` box (the largest gains a tuner may try)."""
    pd = cfg.controller.build()
    fuzzy = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    o = cfg.optimizer
    return pd, fuzzy, fuzzy.with_gains(float(o.kp_bounds[1]), float(o.kd_bounds[1]))


def preflight(cfg: Table4Config) -> Scenario:
    """What the run checks before simulating: robot, motion (IK, limits), disturbance, and the step
    against every controller it will run (the PD row, the fuzzy scheduler's largest factors on the
    PD gains and on the corner of the tuner's box, the paper's gains under both readings).

    Raises
    ------
    ConfigError
        One line naming the field (``simulation.dt = ...: ...``, ``robot.name = ..., motion...``).
    """
    scenario = cfg.build()
    pd, fuzzy, corner = step_controllers(cfg)
    cfg.preflight(scenario, [pd])
    cfg.preflight(scenario, [fuzzy])
    cfg.check_step(scenario, [corner])
    cfg.preflight(scenario, [c for _, c in _reading_controllers()[:1]])
    cfg.preflight(scenario, [c for _, c in _reading_controllers()[1:]])
    return scenario


def outcome(run: SimulationResult, b: int = 0) -> str:
    """``"ok"`` or how candidate ``b`` stopped: ``"diverged at t = 3.21 s"``."""
    status = run.status[b]
    if status == "ok":
        return "ok"
    return f"{status.replace('_', ' ')} at t = {float(run.t[int(run.fail_step[b])]):.3g} s"


def step_note(runs: Sequence[SimulationResult]) -> str:
    """The step check's warning of the first flagged run (run under ``step_check = "warn"``), or ''."""
    for run in runs:
        flag = run.extra.get("step_check")
        if flag and not flag["ok"]:
            return f"Step check (run anyway, step_check = 'warn'): {flag['message']}."
    return ""


def robustness_runs(
    cfg: Table4Config, scenario: Scenario, controllers: dict[str, Controller]
) -> dict[str, dict[str, np.ndarray]]:
    N = int(cfg.robustness.seeds)
    if N == 0:
        return {}
    dist_seq, mass_seq = np.random.SeedSequence(cfg.robustness.seed).spawn(2)
    reference = scenario.reference
    plants, dist = mismatch_draws(
        scenario.nominal,
        mass_seq,
        dist_seq,
        spread=cfg.robustness.mass_spread,
        preset=cfg.disturbance.preset,
        T=len(reference.t),
        dt=reference.dt,
        count=N,
        finish=cfg.plant.apply,
    )
    draws = scenario.replace(plant=plants, disturbance=dist, seeds={"robustness": cfg.robustness.seed})
    out: dict[str, dict[str, np.ndarray]] = {}
    for row, ctrl in controllers.items():
        res = draws.simulate([ctrl] * N)  # the rows as they are, tuned ones included
        out[row] = {m: res.metric(m) for m in METRICS} | {"ok": res.ok.astype(float)}
    return out


def _readings(cfg: Table4Config, scenario: Scenario) -> dict[str, dict[str, float]]:
    """The paper's tuned gains under both readings of the PD law (eq. 4 parallel vs eq. 6-8 cascade)."""
    out = {}
    for name, ctrl in _reading_controllers():
        res = scenario.simulate([ctrl])
        out[name] = {m: float(res.metric(m)[0]) for m in METRICS} | {"status": outcome(res)}
    return out


def run_table4(
    out_dir: str | Path,
    config: Table4Config | None = None,
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[Table4Progress], None] | None = None,
    extra_formats: Sequence[str] = (),
) -> Table4Result:
    """Run (or resume) the Table 4 experiment and write its tables and figures.

    Parameters
    ----------
    out_dir : str or Path
        Results folder (created).
    config : Table4Config, optional
        Defaults: the paper's budget and our documented scenario.
    resume : bool
        Continue the tuning from ``out_dir/checkpoint/tuning.json`` (bit-identical end result).
    figures : bool
        Write the PNG figures.
    progress : callable, optional
        Called with :class:`Table4Progress` at every stage and tuning iteration.
    extra_formats : sequence of str
        Further figure formats written beside each PNG, e.g. ``("svg",)``.
    """
    cfg = config or Table4Config()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = progress or (lambda p: None)
    note(Table4Progress("reference motion (IK through the circle)"))
    scenario = preflight(cfg)
    reference = scenario.reference
    note(Table4Progress("PD run (scales the fuzzy inputs)"))
    o = cfg.optimizer
    trio = pd_fuzzy_tuned(
        scenario,
        cfg.controller.build(),
        **cfg.fuzzy.scheduler(),
        on_tuning=lambda: note(Table4Progress("tuning", 0, o.iterations)),
        **o.tuning(),
        checkpoint=out / "checkpoint" / "tuning.json",
        resume=resume,
        callback=lambda info: note(Table4Progress("tuning", info.iteration, o.iterations, float(info.f))),
        requirements=None,
    )
    pd_run, fuzzy, tuned = trio.pd_run, trio.fuzzy, trio.tuning
    controllers = trio.controllers()
    note(Table4Progress("final runs"))
    scheduled = scenario.simulate([fuzzy, tuned.controller], record=True)
    paper_run = {"PD": pd_run, "fuzzy-PD": scheduled.select(0), "DBO-fuzzy-PD": scheduled.select(1)}
    rb = cfg.robustness
    note(Table4Progress(f"robustness ({rb.seeds} seeds, +-{100 * rb.mass_spread:g} % mass)"))
    robustness = robustness_runs(cfg, scenario, controllers)
    note(Table4Progress("readings of the paper's gains"))
    readings = _readings(cfg, scenario)
    result = Table4Result(cfg, out, controllers, paper_run, tuned, robustness, readings, scenario)
    note(Table4Progress("writing tables and figures"))
    _write(result, reference, figures, tuple(extra_formats))
    return result


def _stopped(res: Table4Result, row: str) -> str:
    """`` (diverged at t = ... s)`` for a row that did not run to the end, else ''."""
    state = outcome(res.paper_run[row])
    return "" if state == "ok" else f" ({state})"


def table_rows(res: Table4Result) -> list[dict[str, Any]]:
    """One row per controller, joint (1..n and 'total') and metric."""
    rows = []
    cartesian = flange_errors(res)
    for row in ROWS:
        run = res.paper_run[row]
        for m in METRICS:
            per = run.metric(m, total=False)[0]
            for j, v in enumerate(per):
                rows.append({"controller": row, "joint": str(j + 1), "metric": m, "value": float(v)})
            rows.append({"controller": row, "joint": "total", "metric": m, "value": float(run.metric(m)[0])})
        for m, v in cartesian[row].items():
            rows.append(
                {"controller": row, "joint": "flange", "metric": f"{m}_{CARTESIAN_COLUMNS[m]}", "value": v}
            )
    return rows


def flange_errors(res: Table4Result) -> dict[str, dict[str, float]]:
    """Per controller, the flange position [mm] and orientation [deg] errors (RMS, max) through FK."""
    nominal = res.scenario.nominal
    return {
        row: cartesian_metrics(nominal, res.paper_run[row].q[0], res.paper_run[row].q_ref) for row in ROWS
    }


def markdown(res: Table4Result) -> str:
    """Table 4 (ours beside the paper's on the paper's scenario), per-joint IAE, robustness, readings,
    and the tuning. On another arm, motion or disturbance: the run's numbers only, with its joint count
    and motion."""
    cfg, n = res.config, len(res.per_joint("PD", "IAE"))
    paper = is_paper_scenario(cfg)
    t = res.tuning
    c, o, sim = cfg.controller, cfg.optimizer, cfg.simulation
    if paper:
        head = [f"# Table 4 ({cfg.experiment}): PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle", ""]
    else:
        head = [
            f"# Table 4 ({cfg.experiment}): PD, fuzzy-PD and DBO-fuzzy-PD, {scenario_words(cfg, n)}",
            "",
            f"Motion: {cfg.motion.describe()}.",
        ]
    lines = [
        *head,
        f"Plant: {cfg.robot.name} with armature {cfg.robot.armature:g} kg m^2 (in the nominal model too) "
        f"and unmodelled joint friction (viscous {cfg.plant.viscous:g} N m s/rad, Coulomb "
        f"{cfg.plant.coulomb:g} N m); '{cfg.disturbance.preset}' disturbance (seed "
        f"{cfg.disturbance.seed}); {sim.integrator} at {sim.dt * 1e3:g} ms; law: {c.law} "
        f"({'eq. 4' if c.law == 'parallel' else 'eq. 6-8'}), model on the {c.model_state} state.",
        f"PD and fuzzy-PD gains: Kp = {c.kp:g}, Kd = {c.kd:g} (our choice: the paper does not "
        f"say). Rule table '{cfg.fuzzy.rules}', alpha = {cfg.fuzzy.alpha:g}. DBO-fuzzy-PD base gains "
        f"tuned by {o.name} "
        f"(population {o.population}, {o.iterations} iterations, cost {o.cost}"
        + (f" + {o.effort_weight:g} x effort" if o.effort_weight else "")
        + f"): Kp = {t.x[0]:.4f}, Kd = {t.x[1]:.4f}"
        + (f" (paper: {PAPER_GAINS[0]}, {PAPER_GAINS[1]})." if paper else "."),
        "",
        "## Totals over the six joints, paper scenario" if paper else f"## Totals over the {n} joints",
        "",
        "ISE and IAE are trapezoid integrals over time [rad^2 s, rad s]; the *_sum columns are the "
        "per-sample sums of the authors' code at the 1 kHz control rate [rad^2, rad]"
        + (" (they scale with the logging rate, which the paper does not give)." if paper else "."),
        "",
    ]
    if paper:
        lines += [
            "| controller | ISE (ours) | IAE (ours) | ISE_sum (ours) | IAE_sum (ours) | ISE (paper) "
            "| IAE (paper) |",
            "|---|---|---|---|---|---|---|",
        ]
    else:
        lines += ["| controller | ISE | IAE | ISE_sum | IAE_sum |", "|---|---|---|---|---|"]
    for row in ROWS:
        cells = (
            f"| {row}{_stopped(res, row)} | {fmt(res.total(row, 'ISE'), nan='nan')} | "
            f"{fmt(res.total(row, 'IAE'), nan='nan')} | "
            f"{fmt(res.total(row, 'ISE_sum'), nan='nan')} | {fmt(res.total(row, 'IAE_sum'), nan='nan')} |"
        )
        if paper:
            cells += f" {PAPER_TABLE4[row]['ISE']} | {PAPER_TABLE4[row]['IAE']} |"
        lines.append(cells)
    lines += [
        "",
        "Flange (Cartesian) tracking, through forward kinematics of the recorded and desired joint angles:",
        "",
        "| controller | position RMS [mm] | position max [mm] | orientation RMS [deg] "
        "| orientation max [deg] |",
        "|---|---|---|---|---|",
    ]
    for row, e in flange_errors(res).items():
        lines.append(f"| {row} | " + " | ".join(fmt(e[k], nan="nan") for k in CARTESIAN_COLUMNS) + " |")
    ratio = res.total("PD", "IAE") / res.total("DBO-fuzzy-PD", "IAE")
    lines += [
        "",
        f"PD / DBO-fuzzy-PD total IAE: ours {ratio:.2f}, paper {1.9876 / 0.1843:.2f}."
        if paper
        else f"PD / DBO-fuzzy-PD total IAE: {ratio:.2f}.",
        "",
        "## Per joint (IAE, rad s)",
        "",
        "| controller | " + " | ".join(f"joint {j + 1}" for j in range(n)) + " |",
        "|---|" + "---|" * n,
    ]
    for row in ROWS:
        lines.append(
            f"| {row}{_stopped(res, row)} | "
            + " | ".join(fmt(v, nan="nan") for v in res.per_joint(row, "IAE"))
            + " |"
        )
    share = res.per_joint("PD", "IAE")[-1] / res.total("PD", "IAE")
    if paper:
        lines.append(
            "| DBO-fuzzy-PD (paper) | "
            + " | ".join(str(v) for v in PAPER_TABLE4["DBO-fuzzy-PD"]["IAE_joints"])
            + " |"
        )
        lines += [
            "",
            f"Joint {n}'s share of the PD row's IAE: ours {100 * share:.0f} %, paper "
            f"{100 * 1.4545 / 1.9876:.0f} %.",
            "",
        ]
    else:
        lines += ["", f"Joint {n}'s share of the PD row's IAE: {100 * share:.0f} %.", ""]
    if res.robustness:
        lines += [
            f"## Robustness: {cfg.robustness.seeds} disturbance seeds x "
            f"+-{100 * cfg.robustness.mass_spread:g} % "
            "mass mismatch (same gains, no re-tuning)",
            "",
            "| controller | IAE mean | IAE std | IAE min | IAE max | ISE mean | ISE std | runs ok |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for row in ROWS:
            r = res.robustness[row]
            iae, ise = r["IAE"], r["ISE"]
            lines.append(
                f"| {row} | {fmt(iae.mean(), nan='nan')} | {fmt(iae.std(), nan='nan')} | "
                f"{fmt(iae.min(), nan='nan')} | {fmt(iae.max(), nan='nan')} | "
                f""
                f"{fmt(ise.mean(), nan='nan')} | {fmt(ise.std(), nan='nan')} | "
                f"{int(r['ok'].sum())}/{len(iae)} |"
            )
        lines.append("")
    lines += ["## Orderings", ""]
    for name, check in ordering(res).items():
        lines.append(f"- {name}: {'holds' if check else 'does NOT hold'}")
    lines += [
        "",
        "## The paper's tuned gains under both readings of its PD law"
        if paper
        else f"## The gains Kp = {PAPER_GAINS[0]}, Kd = {PAPER_GAINS[1]} under both readings of the PD law",
        "",
        "| reading | IAE | ISE | max abs error | status |",
        "|---|---|---|---|---|",
    ]
    for name, r in res.readings.items():
        lines.append(
            f"| {name} | {fmt(r['IAE'], nan='nan')} | {fmt(r['ISE'], nan='nan')} | "
            f"{fmt(r['max_abs_error'], nan='nan')} | "
            f"{r['status']} |"
        )
    lines += [
        "",
        "## Tuning",
        "",
        f"{t.optimizer.n_evals} evaluations in {t.optimizer.n_iters} iterations, {t.simulations} simulations "
        f"({t.failures} candidates stopped as failed). Wall times are in manifest.json.",
        "",
    ]
    note = step_note(list(res.paper_run.values()))
    if note:
        lines[2:2] = [f"**{note}**", ""]
    return "\n".join(lines)


def ordering(res: Table4Result) -> dict[str, bool]:
    """Whether DBO-fuzzy-PD < fuzzy-PD < PD holds, for IAE and ISE, on the run's scenario (the paper's,
    or the user's arm and motion) and on the mean over realisations."""
    checks = {}
    where = "paper scenario" if is_paper_scenario(res.config) else "this scenario"
    for m in ("IAE", "ISE"):
        a, b, c = (res.total(r, m) for r in ("DBO-fuzzy-PD", "fuzzy-PD", "PD"))
        checks[f"{m}, {where}: DBO-fuzzy-PD < fuzzy-PD < PD"] = bool(a < b < c)
        if res.robustness:
            a, b, c = (float(res.robustness[r][m].mean()) for r in ("DBO-fuzzy-PD", "fuzzy-PD", "PD"))
            checks[f"{m}, mean over seeds: DBO-fuzzy-PD < fuzzy-PD < PD"] = bool(a < b < c)
    return checks


def _write(
    res: Table4Result, reference: Trajectory, figures: bool, extra_formats: tuple[str, ...] = ()
) -> None:
    out = res.out_dir
    files = res.files
    _atomic_json(out / "config.json", res.config.model_dump(mode="json"))
    import csv
    import io

    fh = io.StringIO()
    w = csv.DictWriter(fh, fieldnames=["controller", "joint", "metric", "value"])
    w.writeheader()
    w.writerows(table_rows(res))
    files["table4.csv"] = atomic_write_text(out / "table4.csv", fh.getvalue())
    if res.robustness:
        fh = io.StringIO()
        w = csv.writer(fh)
        w.writerow(["controller", "seed", *METRICS, "ok"])
        for row in ROWS:
            r = res.robustness[row]
            for s in range(len(r["IAE"])):
                w.writerow([row, s, *(repr(float(r[m][s])) for m in METRICS), int(r["ok"][s])])
        files["robustness.csv"] = atomic_write_text(out / "robustness.csv", fh.getvalue())
    atomic_write_text(out / "table4.md", markdown(res))
    files["table4.md"] = out / "table4.md"
    metrics = {
        row: {m: {"total": res.total(row, m), "joints": res.per_joint(row, m)} for m in METRICS}
        for row in ROWS
    }
    record: dict[str, Any] = {"experiment": res.config.experiment, "paper_scenario": metrics}
    if is_paper_scenario(res.config):
        record["paper"] = PAPER_TABLE4
    record |= {
        "readings": res.readings,
        "ordering": ordering(res),
        "controllers": {k: v.describe() for k, v in res.controllers.items()},
    }
    _atomic_json(out / "metrics.json", record)
    _atomic_json(
        out / "tuning.json",
        res.tuning.as_dict()
        | {"convergence": {"evals": res.tuning.convergence()[0], "best": res.tuning.convergence()[1]}},
    )
    series: dict[str, np.ndarray] = {
        "t": reference.t,
        "q_ref": reference.q,
        "qd_ref": reference.qd,
        "tau_ideal": res.paper_run["PD"].tau_ideal,
        "wrench": res.paper_run["PD"].disturbance.wrench[0],
    }
    for row in ROWS:
        run = res.paper_run[row]
        key = row.replace("-", "_")
        series[f"{key}_q"], series[f"{key}_tau"] = run.q[0], run.tau[0]
        if run.gains is not None:
            series[f"{key}_gains"] = run.gains[0]
    np.savez_compressed(out / "series.npz", **series)
    files["series.npz"] = out / "series.npz"
    if figures:
        _figures(res, reference, extra_formats)


def reference_title(cfg: Any, n: int) -> str:
    """Fig. 8's title: the paper's circle on the paper's scenario, else the joint count and motion run."""
    if is_paper_scenario(cfg):
        return "Fig. 8: reference q, qd, qdd and jerk (paper circle through IK)"
    return f"Fig. 8: reference q, qd, qdd and jerk ({scenario_words(cfg, n)})"


def _figures(res: Table4Result, reference: Trajectory, extra_formats: tuple[str, ...] = ()) -> None:
    from armtune.plotting.control import plot_bars, plot_gains, plot_torques
    from armtune.plotting.fuzzy import plot_rule_surfaces
    from armtune.plotting.optim import plot_best_cost
    from armtune.plotting.trajectories import plot_trajectory

    out, files = res.out_dir, res.files
    nominal = res.scenario.nominal
    files["fig8"] = plot_trajectory(
        reference,
        out / "fig8_reference.png",
        robot=nominal,
        title=reference_title(res.config, reference.n),
        extra_formats=extra_formats,
    )
    files["fig9"] = res.paper_run["PD"].plot(
        out / "fig9_pd_tracking.png",
        title="Fig. 9: tracking under disturbance, PD" + _stopped(res, "PD"),
        extra_formats=extra_formats,
    )
    fuzzy = res.controllers["fuzzy-PD"]
    assert isinstance(fuzzy, FuzzyPD)
    files["fig10"] = plot_rule_surfaces(fuzzy.rules, out / "fig10_rules.png", extra_formats=extra_formats)
    files["fig11"] = res.paper_run["DBO-fuzzy-PD"].plot(
        out / "fig11_dbo_fuzzy_pd_tracking.png",
        title="Fig. 11: tracking under disturbance, DBO-fuzzy-PD" + _stopped(res, "DBO-fuzzy-PD"),
        extra_formats=extra_formats,
    )
    tuned = res.controllers["DBO-fuzzy-PD"]
    n = reference.n
    kp, kd = tuned.gains(n)
    files["fig12"] = plot_gains(
        res.paper_run["DBO-fuzzy-PD"],
        out / "fig12_gains.png",
        kp=kp,
        kd=kd,
        title="Fig. 12: DBO-fuzzy-PD gains, raw (thin) and after the eq. (29) filter (thick)",
        extra_formats=extra_formats,
    )
    files["fig13"] = plot_torques(
        res.paper_run["DBO-fuzzy-PD"],
        out / "fig13_torque.png",
        title="Fig. 13: DBO-fuzzy-PD torque against the ideal computed torque",
        extra_formats=extra_formats,
    )
    evals, best = res.tuning.convergence()
    files["convergence"] = plot_best_cost(
        evals,
        best,
        out / "convergence.png",
        label=res.config.optimizer.name,
        ylabel=f"best {res.config.optimizer.cost}",
        title="DBO-fuzzy-PD tuning: best cost per iteration",
        extra_formats=extra_formats,
    )
    files["iae_per_joint"] = plot_bars(
        {
            row + _stopped(res, row): np.where(np.isfinite(v), v, np.nan)
            for row in ROWS
            for v in [res.per_joint(row, "IAE")]
        },
        out / "iae_per_joint.png",
        ylabel="IAE [rad s]",
        title="IAE per joint, paper scenario"
        if is_paper_scenario(res.config)
        else f"IAE per joint, {scenario_words(res.config, reference.n)}",
        extra_formats=extra_formats,
    )
    from armtune.plotting.animation import run_animation

    run = res.paper_run["DBO-fuzzy-PD"]
    files["animation"] = run_animation(
        res.config.robot.name,
        nominal,
        run.t,
        run.q[0],
        run.q_ref,
        out / "animation.gif",
        title="DBO-fuzzy-PD",
    )
