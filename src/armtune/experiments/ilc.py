"""Iterative learning control (the paper's eq. 17) over repeated trials of the reference circle.

A thin layer over :class:`armtune.controllers.ilc.IterativeLearningPD`: the Table 4 plant and motion,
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

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armtune.controllers.ilc import GainSchedule, ILCResult, IterativeLearningPD, QFilter
from armtune.disturbances import make_disturbance
from armtune.errors import ConfigError
from armtune.experiments.table4 import Table4Config, build_models
from armtune.trajectories import paper_circle

EXPERIMENT_ID = "ilc-v1"


@dataclass(frozen=True)
class ILCConfig:
    """Resolved parameters of the ILC experiment."""

    robot: str = "xarm6"
    armature: float = 0.05
    plant_viscous: float = 1.0
    plant_coulomb: float = 1.0
    disturbance: str = "paper"
    disturbance_seed: int = 0
    trials: int = 10
    omega: float = 20.0
    zeta: float = 1.0
    growth: float = 0.25
    cap: float = 3.0
    q_cutoff: float = 20.0
    initial: str = "zero"
    shared_kp: float = 120.2798
    shared_kd: float = 157.9241
    duration: float = 10.0
    n_via: int = 11
    dt: float = 1e-3
    experiment: str = EXPERIMENT_ID

    def __post_init__(self) -> None:
        if isinstance(self.trials, bool) or int(self.trials) != self.trials or self.trials < 2:
            raise ConfigError(f"ilc: trials must be an integer >= 2, got {self.trials!r}")
        if self.initial not in ("zero", "nominal"):
            raise ConfigError(f"ilc: initial must be 'zero' or 'nominal', got {self.initial!r}")
        for name in ("omega", "zeta", "cap", "q_cutoff", "duration", "dt"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"ilc: {name} must be a positive number, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ILCExperimentResult:
    """The learning run and the shared-scalar-gain run, with their verdicts."""

    config: ILCConfig
    out_dir: Path
    learned: ILCResult
    shared: ILCResult
    files: dict[str, Path] = field(default_factory=dict)

    def verdicts(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name, res in (("per-joint gains", self.learned), ("shared scalar pair", self.shared)):
            rel = res.relative("iae")
            out[name] = {
                "trials_ok": int(sum(s == "ok" for s in res.status)),
                "iae_monotone": res.is_monotone("iae"),
                "V_monotone": res.is_monotone("V"),
                "final_iae_relative": float(rel[-1]) if np.isfinite(rel[-1]) else float("inf"),
                "below_10_percent": bool(np.isfinite(rel[-1]) and rel[-1] < 0.1),
            }
        return out


def run_ilc(
    out_dir: str | Path,
    config: ILCConfig | None = None,
    *,
    figures: bool = True,
    progress: Callable[[str], None] | None = None,
    extra_formats: Sequence[str] = (),
) -> ILCExperimentResult:
    """Run the ILC experiment and write its table and figure (see the module docstring).

    ``extra_formats`` (e.g. ``("svg",)``) adds figure formats beside the PNG.
    """
    cfg = config or ILCConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = progress or (lambda s: None)
    t4 = Table4Config(
        robot=cfg.robot,
        armature=cfg.armature,
        plant_viscous=cfg.plant_viscous,
        plant_coulomb=cfg.plant_coulomb,
    )
    nominal, plant = build_models(t4)
    note("reference motion")
    reference = paper_circle(nominal, duration=cfg.duration, n_via=cfg.n_via, dt=cfg.dt)
    dist = make_disturbance(
        cfg.disturbance,
        T=len(reference.t),
        n=nominal.n,
        dt=reference.dt,
        rng=np.random.default_rng(cfg.disturbance_seed),
    )
    schedule = GainSchedule(growth=cfg.growth, cap=cfg.cap)
    learner = IterativeLearningPD.from_inertia(
        nominal,
        reference,
        omega=cfg.omega,
        zeta=cfg.zeta,
        schedule=schedule,
        q_filter=QFilter(cutoff=cfg.q_cutoff),
        initial=cfg.initial,
    )
    note(f"learning, {cfg.trials} trials (per-joint gains)")
    learned = learner.run(plant, reference, trials=cfg.trials, nominal=nominal, disturbance=dist)
    shared_learner = IterativeLearningPD(
        cfg.shared_kp, cfg.shared_kd, schedule, QFilter(cutoff=cfg.q_cutoff), cfg.initial
    )
    note(f"learning, {cfg.trials} trials (one shared gain pair, the paper's style)")
    shared = shared_learner.run(plant, reference, trials=cfg.trials, nominal=nominal, disturbance=dist)
    res = ILCExperimentResult(cfg, out, learned, shared)
    note("writing tables and figures")
    _write(res, figures, tuple(extra_formats))
    return res


def markdown(res: ILCExperimentResult) -> str:
    """The trial-by-trial table and the verdicts."""
    cfg = res.config
    lines = [
        f"# Iterative learning control ({cfg.experiment}): eq. (17) over {cfg.trials} trials of the circle",
        "",
        f"Plant: {cfg.robot} with armature {cfg.armature:g} kg m^2 and joint friction (viscous "
        f"{cfg.plant_viscous:g}, Coulomb {cfg.plant_coulomb:g}); the same '{cfg.disturbance}' disturbance "
        f"(seed {cfg.disturbance_seed}) in every trial; tau^0 = {cfg.initial}; gains beta(j) = 1 + "
        f"{cfg.growth:g} (j - 1) up to {cfg.cap:g}; Q-filter {cfg.q_cutoff:g} Hz zero-phase.",
        "",
        "| trial | IAE, per-joint gains [rad s] | relative | V [J s] | IAE, shared pair [rad s] "
        "| status (shared) |",
        "|---|---|---|---|---|---|",
    ]
    for j in range(res.learned.trials):
        shared = f"{res.shared.iae[j]:.4g}" if j < res.shared.trials else "-"
        status = res.shared.status[j] if j < res.shared.trials else "not run"
        lines.append(
            f"| {j + 1} | {res.learned.iae[j]:.4g} | {res.learned.relative('iae')[j]:.3g} | "
            f"{res.learned.V[j]:.4g} | {shared} | {status} |"
        )
    lines += ["", "## Verdicts", ""]
    for name, v in res.verdicts().items():
        lines.append(
            f"- {name}: {v['trials_ok']} trials ran; IAE falls monotonically: {v['iae_monotone']}; "
            f"V falls monotonically: {v['V_monotone']}; trial {cfg.trials} IAE is "
            f"{100 * v['final_iae_relative']:.3g} % of trial 1 (below 10 %: {v['below_10_percent']})."
        )
    lines.append("")
    return "\n".join(lines)


def _write(res: ILCExperimentResult, figures: bool, extra_formats: tuple[str, ...] = ()) -> None:
    out, files = res.out_dir, res.files
    (out / "config.json").write_text(json.dumps(res.config.to_dict(), indent=2))
    frames = []
    for name, r in (("per-joint gains", res.learned), ("shared scalar pair", res.shared)):
        f = r.to_frame()
        f.insert(0, "variant", name)
        frames.append(f)
    import pandas as pd

    pd.concat(frames).to_csv(out / "ilc.csv", index=False, float_format="%.10g")
    files["ilc.csv"] = out / "ilc.csv"
    (out / "ilc.md").write_text(markdown(res), encoding="utf-8")
    files["ilc.md"] = out / "ilc.md"
    metrics = {
        "experiment": res.config.experiment,
        "verdicts": res.verdicts(),
        "iae": res.learned.iae.tolist(),
        "V": res.learned.V.tolist(),
        "iae_shared": [float(x) for x in res.shared.iae],
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    np.savez_compressed(out / "feedforward.npz", t=res.learned.last.t, feedforward=res.learned.feedforward)
    if figures:
        files["ilc_trials"] = res.learned.plot(out / "ilc_trials.png", extra_formats=extra_formats)
