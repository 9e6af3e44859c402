"""Iterative learning control (the paper's eq. 17) over repeated trials of the reference circle.

A thin layer over :func:`armtune.sim.trials.run_trials` of an
:class:`armtune.control.ilc.IterativeLearningPD`: the Table 4 plant and motion,
the same disturbance realisation in every trial (a repeating disturbance), per-joint gains sized to
each joint's inertia along the motion, growing by beta(j) to a cap, a zero-phase Q-filter on the
learned torque. The paper's claim (its eq. 20-28) is that the error falls trial after trial; the
experiment records the trial-domain norms and the Lyapunov-like functional V^j, says whether each
falls monotonically and where it ends relative to trial 1, and runs the paper's style beside it:
one shared scalar gain pair for all joints (by default the paper's tuned Kp = 120.28, Kd = 157.92
read as N m/rad and N m s/rad), which the reference reports to diverge on the light wrist.

Outputs in ``out_dir``: ``config.json``, ``ilc.csv`` (one row per trial and variant), ``ilc.md``,
``metrics.json``, ``feedforward.npz`` (the learned torque), ``ilc_trials.png``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from armtune.analysis.stepcheck import StepReport, estimate
from armtune.analysis.tables import md_table
from armtune.campaign.runs import Note, declare_run
from armtune.control.ilc import GainSchedule, IterativeLearningPD, QFilter
from armtune.experiments.outputs import files_writer
from armtune.experiments.schema import ArmExperimentConfig
from armtune.robot.model import RobotModel
from armtune.sections import NonNegativeFloat, PositiveFloat, Section
from armtune.sim.scenario import Scenario
from armtune.sim.trials import ILCResult, run_trials

EXPERIMENT_ID = "ilc-v1"


class LearningSection(Section):
    """Eq. 17 over repeated trials: per-joint gains from M(q), growing by beta(j), a zero-phase Q-filter."""

    trials: Annotated[int, Field(ge=2)] = Field(10, description="trials of the motion")
    omega: PositiveFloat = Field(20.0, description="bandwidth the per-joint gains aim at [rad/s]")
    zeta: PositiveFloat = Field(1.0, description="damping the per-joint gains are sized for")
    growth: NonNegativeFloat = Field(0.25, description="beta(j) = 1 + growth (j - 1)")
    cap: Annotated[float, Field(ge=1, allow_inf_nan=False)] = Field(3.0, description="largest beta")
    q_cutoff: PositiveFloat = Field(20.0, description="Q-filter cut-off [Hz]")
    initial: Literal["zero", "nominal"] = Field("zero", description="tau^0: 'zero' or 'nominal'")


class SharedGainsSection(Section):
    """The paper's style: one gain pair for every joint (its tuned values, read as N m/rad, N m s/rad)."""

    kp: PositiveFloat = Field(120.2798, description="[N m/rad]")
    kd: PositiveFloat = Field(157.9241, description="[N m s/rad]")


class ILCConfig(ArmExperimentConfig):
    """``ilc``: iterative learning (eq. 17) over repeated trials of the motion (the scenario's sections,
    ``[learning]`` and ``[shared_gains]``)."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Iterative learning (eq. 17): the error over repeated trials of the circle"
    OUTPUTS = "the ILC trial curve (eq. 17, 20-28)"

    learning: LearningSection
    shared_gains: SharedGainsSection


@dataclass(frozen=True)
class ILCExperimentResult:
    """The learning run and the shared-scalar-gain run, with their verdicts."""

    config: ILCConfig
    out_dir: Path
    learned: ILCResult
    shared: ILCResult
    shared_step: StepReport | None = None
    files: dict[str, Path] = field(default_factory=dict)

    def variants(self) -> dict[str, ILCResult]:
        """The two runs by the name the tables give them."""
        return {"per-joint gains": self.learned, "shared scalar pair": self.shared}

    def verdicts(self) -> dict[str, Any]:
        """Per variant: trials that ran, whether IAE and V fall monotonically, the last trial's IAE
        relative to the first, and whether that is below 10 %."""
        out: dict[str, Any] = {}
        for name, res in self.variants().items():
            rel = res.relative("iae")
            out[name] = {
                "trials_ok": int(sum(s == "ok" for s in res.status)),
                "iae_monotone": res.is_monotone("iae"),
                "V_monotone": res.is_monotone("V"),
                "final_iae_relative": float(rel[-1]) if np.isfinite(rel[-1]) else float("inf"),
                "below_10_percent": bool(np.isfinite(rel[-1]) and rel[-1] < 0.1),
            }
        return out


def preflight(
    cfg: ILCConfig,
) -> tuple[Scenario, IterativeLearningPD, IterativeLearningPD, StepReport | None]:
    """What the run checks before simulating: robot, motion, disturbance, and the step against the
    per-joint learner's gains of every trial (refused in ``step_check = "error"`` mode). The shared
    pair is the paper's style that the experiment shows failing: its step check is reported beside
    its trials (``ilc.md``), not refused.

    Returns
    -------
    scenario, learner, shared learner, the shared pair's step report (None when the check is off)
    """
    scenario, ln, gains = cfg.build(), cfg.learning, cfg.shared_gains
    schedule, q_filter = GainSchedule(growth=ln.growth, cap=ln.cap), QFilter(cutoff=ln.q_cutoff)
    sized = ln.model_dump(include={"omega", "zeta", "initial"})
    learner = IterativeLearningPD.from_inertia(
        scenario.nominal, scenario.reference, schedule=schedule, q_filter=q_filter, **sized
    )
    shared = IterativeLearningPD(gains.kp, gains.kd, schedule, q_filter, ln.initial)
    n, trials = scenario.nominal.n, range(1, ln.trials + 1)
    cfg.preflight(scenario, [learner.controller(j, n) for j in trials])
    if cfg.simulation.step_check == "off":
        return scenario, learner, shared, None
    shared_step = estimate(
        scenario.plants,
        scenario.nominal,
        scenario.reference,
        [shared.controller(j, n) for j in trials],
        friction_velocity=scenario.friction_velocity,
        substeps=scenario.substeps,
        inertia=scenario.path_inertia,
        sensing=scenario.options.sensing,
    )
    return scenario, learner, shared, shared_step


def _run(cfg: ILCConfig, out: Path, resume: bool, note: Note) -> ILCExperimentResult:
    note("reference motion")
    scenario, learner, shared_learner, shared_step = preflight(cfg)
    plant, trials, options = scenario.plant, cfg.learning.trials, scenario.simulate_options()
    assert isinstance(plant, RobotModel)
    note(f"learning, {trials} trials (per-joint gains)")
    learned = run_trials(learner, plant, scenario.reference, trials=trials, **options)
    note(f"learning, {trials} trials (one shared gain pair, the paper's style)")
    # its step check is the preflight's report, shown beside its trials
    shared = run_trials(shared_learner, plant, scenario.reference, trials=trials, **options, step_check="off")
    return ILCExperimentResult(cfg, out, learned, shared, shared_step)


def markdown(res: ILCExperimentResult) -> str:
    """The trial-by-trial table and the verdicts."""
    cfg, ln = res.config, res.config.learning
    lines = [
        f"# Iterative learning control ({cfg.experiment}): eq. (17) over {ln.trials} trials of the circle",
        "",
        f"Plant: {cfg.robot.name} with armature {cfg.robot.armature:g} kg m^2 and joint friction (viscous "
        f"{cfg.plant.viscous:g}, Coulomb {cfg.plant.coulomb:g}); the same '{cfg.disturbance.preset}' "
        f"disturbance (seed {cfg.disturbance.seed}) in every trial; tau^0 = {ln.initial}; gains beta(j) = "
        f"1 + {ln.growth:g} (j - 1) up to {ln.cap:g}; Q-filter {ln.q_cutoff:g} Hz zero-phase.",
        "",
    ]
    learned, shared, ran = res.learned, res.shared, res.shared.trials
    head = ["trial", "IAE, per-joint gains [rad s]", "relative", "V [J s]", "IAE, shared pair [rad s]"]
    lines += md_table(
        [*head, "status (shared)"],
        (
            (j + 1, f"{learned.iae[j]:.4g}", f"{learned.relative('iae')[j]:.3g}", f"{learned.V[j]:.4g}")
            + ((f"{shared.iae[j]:.4g}", shared.status[j]) if j < ran else ("-", "not run"))
            for j in range(learned.trials)
        ),
    )
    step = res.shared_step
    if step is not None and not step.ok:
        lines += [
            "",
            f"Step check of the shared pair: {step.reason()}; its trials at this step "
            f"are not resolved (dt <= {step.dt_max:.3g} s would be), so their numbers say only that the "
            "loop is unstable as sampled.",
        ]
    lines += ["", "## Verdicts", ""]
    for name, v in res.verdicts().items():
        lines.append(
            f"- {name}: {v['trials_ok']} trials ran; IAE falls monotonically: {v['iae_monotone']}; "
            f"V falls monotonically: {v['V_monotone']}; trial {ln.trials} IAE is "
            f"{100 * v['final_iae_relative']:.3g} % of trial 1 (below 10 %: {v['below_10_percent']})."
        )
    lines.append("")
    return "\n".join(lines)


def tables(res: ILCExperimentResult) -> dict[str, Any]:
    """The files of the run by name: ilc.csv (one row per trial and variant), ilc.md, metrics.json and
    feedforward.npz (the learned torque)."""
    import pandas as pd

    learned = res.learned
    frames = pd.concat({name: r.to_frame() for name, r in res.variants().items()}, names=["variant"])
    metrics = {
        "experiment": res.config.experiment,
        "verdicts": res.verdicts(),
        "iae": learned.iae.tolist(),
        "V": learned.V.tolist(),
        "iae_shared": [float(x) for x in res.shared.iae],
    }
    return {
        "ilc.csv": frames.reset_index(level=0).to_csv(index=False, float_format="%.10g"),
        "ilc.md": markdown(res),
        "metrics.json": metrics,
        "feedforward.npz": {"t": learned.last.t, "feedforward": learned.feedforward},
    }


def figures(res: ILCExperimentResult, extra_formats: tuple[str, ...]) -> dict[str, Path]:
    """The learning run's trial-domain norms (ilc_trials.png)."""
    return {"ilc_trials": res.learned.plot(res.out_dir / "ilc_trials.png", extra_formats=extra_formats)}


run_ilc = declare_run(
    "run_ilc",
    ILCConfig,
    _run,
    files_writer(tables, figures),
    summary="Run the ILC experiment and write its tables and figure (see the module docstring).",
    defaults="Table 4's plant and circle, 10 trials",
    resume=None,
    progress="Called with a line naming each stage.",
    writing="writing tables and figures",
)
