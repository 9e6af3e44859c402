"""``armtune validate RESULTS``: a results folder's tuned controllers on MuJoCo beside armtune's own run.

:func:`tuned_controllers` rebuilds the tuned controllers of a results folder: an ``armtune tune FILE``
folder (``config.toml`` and ``gains.json``), a Table 4 folder (``config.toml`` and ``tuning.json``:
the DBO-fuzzy-PD row) or a table4-v2 folder (``tuning_pd.json``, ``tuning_fuzzy.json``: the best
fixed PD and the DBO-fuzzy-PD rows). A fuzzy template is scaled from its base's run on the
experiment's scenario exactly as the experiment did, and each rebuilt controller is checked to
reproduce the IAE the folder recorded. :func:`validate_results` then runs each on the disturbance-free
version of the folder's scenario (no flange wrench, no sensor noise) twice: in armtune's kernel and
on the MuJoCo plant compiled from the arm's URDF (:mod:`armtune.results.mujoco_loop`), and writes
the per-joint IAE of both and their relative difference to ``validation.csv`` and ``validation.md``
(the report page shows them). With ``friction="viscous"`` (the default) the Coulomb friction is set to
zero in both engines, so both model the same friction (viscous damping); with ``"coulomb"`` MuJoCo's
friction loss stands for armtune's smoothed Coulomb friction and the engines differ by that model.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from armtune._io import atomic_write_csv, atomic_write_text
from armtune.control.base import Controller
from armtune.errors import ResultsError
from armtune.sim.scenario import Scenario, ScenarioConfig

#: The relative IAE difference within which the two engines are said to agree.
AGREEMENT = 0.02
#: A rebuilt controller must reproduce the folder's recorded IAE to this relative tolerance.
REBUILD_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class TunedFolder:
    """The tuned controllers of a results folder and the scenario config they were tuned on.

    Attributes
    ----------
    folder : Path
        The results folder read.
    kind : str
        ``"tune"``, ``"table4-v1"`` or ``"table4-v2"``.
    config : ScenarioConfig
        The folder's scenario sections.
    scenario : Scenario
        The scenario built from them (disturbance included).
    controllers : dict of str to Controller
        By row name.
    recorded_iae : dict of str to ndarray, shape (n,)
        The per-joint IAE the folder recorded for each row [rad s].
    """

    folder: Path
    kind: str
    config: ScenarioConfig
    scenario: Scenario
    controllers: dict[str, Controller]
    recorded_iae: dict[str, np.ndarray]


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(f"{path}: missing; the results folder is incomplete") from None
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: cannot be read as JSON ({exc})") from None


def _decode(template: Controller, box: Any, tuning: dict[str, Any], n: int, source: Path) -> Controller:
    from armtune.tuning import GainSpace

    x = tuning.get("x")
    if not isinstance(x, dict) or set(x) != {"kp", "kd"}:
        raise ResultsError(f"{source}: 'x' must hold the tuned kp and kd, got {x!r}")
    space = GainSpace(template, kp_bounds=tuple(box[0]), kd_bounds=tuple(box[1]))
    return space.decode(np.array([x["kp"], x["kd"]], dtype=float), n)


def tuned_controllers(folder: str | Path) -> TunedFolder:
    """The tuned controllers of a results folder (see the module docstring for the folders read).

    Raises
    ------
    ResultsError
        If the folder is missing, of another kind, incomplete, or its controllers do not reproduce
        the IAE it recorded.
    """
    from armtune.experiments.registry import load_config

    root = Path(folder)
    if not root.is_dir():
        raise ResultsError(f"results folder {str(root)!r} does not exist or is not a folder")
    if not (root / "config.toml").is_file():
        raise ResultsError(
            f"{root}: no config.toml; give a folder written by 'armtune tune' or 'armtune run'"
        )
    if (root / "gains.json").is_file():
        from armtune.results.controllers import controller_from_record
        from armtune.results.tunefile import read_tune_file

        cfg, _ = read_tune_file(root / "config.toml")
        gains = _json(root / "gains.json")
        ctrl = controller_from_record(gains["controller"], str(root / "gains.json"))
        recorded = np.array([r["IAE"] for r in gains["tracking"]["joints"]])
        scenario = cfg.build()
        return TunedFolder(root, "tune", cfg, scenario, {"tuned": ctrl}, {"tuned": recorded})
    cfg = load_config(root / "config.toml")
    if cfg.experiment not in ("table4-v1", "table4-v2"):
        raise ResultsError(
            f"{root}: a {cfg.experiment} folder has no tuned arm controllers; give an 'armtune tune' "
            "folder or a table4 / table4-v2 one"
        )
    from armtune.control.fuzzy_pd import FuzzyPD

    scenario = cfg.build()  # type: ignore[attr-defined]
    n = scenario.nominal.n
    pd = cfg.controller.build()  # type: ignore[attr-defined]
    fz = cfg.fuzzy  # type: ignore[attr-defined]
    pd_run = scenario.simulate([pd], record=True)
    fuzzy = FuzzyPD.from_errors(
        pd, *pd_run.tracking_errors(), rules=fz.rules, quantile=fz.scaling_quantile, alpha=fz.alpha
    )
    o = cfg.optimizer  # type: ignore[attr-defined]
    box = (o.kp_bounds, o.kd_bounds)
    metrics = _json(root / "metrics.json")
    if cfg.experiment == "table4-v1":
        files = {"DBO-fuzzy-PD": ("tuning.json", fuzzy)}
        table = metrics.get("paper_scenario", {})
    else:
        files = {"best fixed PD": ("tuning_pd.json", pd), "DBO-fuzzy-PD": ("tuning_fuzzy.json", fuzzy)}
        table = metrics.get("rows", {})
    controllers, recorded = {}, {}
    for row, (name, template) in files.items():
        controllers[row] = _decode(template, box, _json(root / name), n, root / name)
        try:
            recorded[row] = np.asarray(table[row]["IAE"]["joints"], dtype=float)
        except (KeyError, TypeError):
            raise ResultsError(f"{root / 'metrics.json'}: no per-joint IAE of the {row!r} row") from None
    return TunedFolder(root, cfg.experiment, cfg.scenario_config(), scenario, controllers, recorded)


def validation_config(config: ScenarioConfig, friction: str = "viscous") -> ScenarioConfig:
    """``config`` without disturbance (no wrench, no noise, no tool offset) and, with
    ``friction="viscous"``, without Coulomb friction."""
    data = config.scenario_config().model_dump()
    data["disturbance"] = {"preset": "none", "seed": data["disturbance"]["seed"]}
    if friction == "viscous":
        data["plant"]["coulomb"] = 0.0
    return ScenarioConfig.model_validate(data, strict=False)


def urdf_of(config: ScenarioConfig) -> Path:
    """The URDF file of the scenario's arm (the xArm6's shipped one for the registered arm)."""
    from armtune.robot.library import ROBOTS, xarm6_urdf_path

    name = config.robot.name
    if name in ROBOTS:
        if name != "xarm6":
            raise ResultsError(f"robot {name!r} has no URDF file for MuJoCo")
        return xarm6_urdf_path()
    return Path(name)


@dataclass(frozen=True)
class ValidationResult:
    """armtune's and MuJoCo's per-joint IAE of each tuned controller, disturbance-free.

    Attributes
    ----------
    folder : Path
        The tuned results folder validated (the files are written into it).
    kind : str
        The folder's kind, as :attr:`TunedFolder.kind`.
    joints : tuple of str
        Joint names, in the order of the per-joint arrays.
    armtune, mujoco : dict of str to ndarray, shape (n,)
        Per-joint IAE [rad s] by row.
    friction : str
        ``"viscous"`` (Coulomb friction set to zero in both engines) or ``"coulomb"`` (kept).
    urdf : str
        Path of the URDF file MuJoCo compiled the arm from.
    wall_time : dict of str to float
        MuJoCo run time per row [s].
    files : dict of str to Path
        The files written (``validation.csv``, ``validation.md``, and ``report.html`` when rebuilt), by name.
    """

    folder: Path
    kind: str
    joints: tuple[str, ...]
    armtune: dict[str, np.ndarray]
    mujoco: dict[str, np.ndarray]
    friction: str
    urdf: str
    wall_time: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    def relative_difference(self, row: str) -> np.ndarray:
        """``IAE_mujoco / IAE_armtune - 1`` per joint."""
        return self.mujoco[row] / self.armtune[row] - 1.0

    @property
    def worst(self) -> float:
        """The largest absolute relative difference over rows and joints."""
        return max(float(np.max(np.abs(self.relative_difference(r)))) for r in self.armtune)

    @property
    def agree(self) -> bool:
        """Whether every joint of every row agrees within :data:`AGREEMENT`."""
        return self.worst <= AGREEMENT

    def rows(self) -> list[dict[str, Any]]:
        """One row per controller and joint (and its total)."""
        out = []
        for row in self.armtune:
            a, m = self.armtune[row], self.mujoco[row]
            for j, name in enumerate(self.joints):
                out.append(
                    {
                        "controller": row,
                        "joint": name,
                        "IAE_armtune": float(a[j]),
                        "IAE_mujoco": float(m[j]),
                        "relative_difference": float(m[j] / a[j] - 1.0),
                    }
                )
            out.append(
                {
                    "controller": row,
                    "joint": "total",
                    "IAE_armtune": float(a.sum()),
                    "IAE_mujoco": float(m.sum()),
                    "relative_difference": float(m.sum() / a.sum() - 1.0),
                }
            )
        return out

    def markdown(self) -> str:
        """The comparison as a Markdown section."""
        same = (
            "viscous friction only (Coulomb set to 0 in both)"
            if self.friction == "viscous"
            else ("the plant's Coulomb friction as MuJoCo's friction loss (not armtune's smoothed law)")
        )
        lines = [
            "# Second simulator: the tuned controllers on MuJoCo",
            "",
            f"The arm compiled by MuJoCo's URDF compiler from {Path(self.urdf).name}, armature, damping and "
            f"friction loss from the plant; {same}; RK4 at the control period, the torque held over each "
            "step; armtune's control law (sensing, scheduling, torque mode, saturation) each period. "
            "Disturbance-free: no flange wrench, no sensor noise.",
            "",
            f"Largest relative IAE difference: {100 * self.worst:.3g} % "
            f"({'within' if self.agree else 'NOT within'} {100 * AGREEMENT:g} %).",
            "",
            "| controller | joint | IAE armtune [rad s] | IAE MuJoCo [rad s] | difference [%] |",
            "|---|---|---|---|---|",
        ]
        for r in self.rows():
            lines.append(
                f"| {r['controller']} | {r['joint']} | {r['IAE_armtune']:.6g} | {r['IAE_mujoco']:.6g} | "
                f"{100 * r['relative_difference']:+.3f} |"
            )
        return "\n".join(lines) + "\n"


def validate_results(
    folder: str | Path, *, friction: Literal["viscous", "coulomb"] = "viscous", report: bool = True
) -> ValidationResult:
    """Run a results folder's tuned controllers on MuJoCo and in armtune, disturbance-free.

    Parameters
    ----------
    folder : str or Path
        An ``armtune tune`` folder, or a table4 / table4-v2 experiment folder.
    friction : {"viscous", "coulomb"}
        ``"viscous"``: the Coulomb friction set to zero in both engines (the same friction model).
        ``"coulomb"``: kept, as armtune's smoothed law and MuJoCo's friction loss.
    report : bool
        Rebuild the folder's ``report.html`` with the table.

    Returns
    -------
    ValidationResult
        Also written to ``validation.csv`` and ``validation.md`` in the folder.
    """
    import time

    from armtune.results.mujoco_loop import mujoco_plant, run_mujoco

    if friction not in ("viscous", "coulomb"):
        raise ResultsError(f"friction = {friction!r}: must be 'viscous' or 'coulomb'")
    tuned = tuned_controllers(folder)
    n = tuned.scenario.nominal.n
    for row, ctrl in tuned.controllers.items():
        here = tuned.scenario.simulate([ctrl]).metric("IAE", total=False)[0]
        rec = tuned.recorded_iae[row]
        if rec.shape != (n,) or not np.allclose(here, rec, rtol=REBUILD_RTOL, atol=0.0):
            raise ResultsError(
                f"{tuned.folder}: the rebuilt {row!r} controller gives IAE {here.tolist()}, the folder "
                f"recorded {rec.tolist()}; it was written by another armtune or edited"
            )
    cfg = validation_config(tuned.config, friction)
    scenario = cfg.build()
    urdf = urdf_of(cfg)
    plant = mujoco_plant(
        urdf,
        scenario.plants[0],
        dt=scenario.dt,
        substeps=scenario.substeps,
        frictionloss=friction == "coulomb",
    )
    armtune_iae, mujoco_iae, times = {}, {}, {}
    for row, ctrl in tuned.controllers.items():
        ours = scenario.simulate([ctrl]).metric("IAE", total=False)[0]
        t0 = time.perf_counter()
        run = run_mujoco(scenario, ctrl, plant)
        times[row] = time.perf_counter() - t0
        if run.status != "ok":
            raise ResultsError(f"{tuned.folder}: the {row!r} controller stopped on MuJoCo ({run.status})")
        armtune_iae[row], mujoco_iae[row] = ours, run.metric("IAE")
    res = ValidationResult(
        tuned.folder,
        tuned.kind,
        tuple(scenario.nominal.joint_names),
        armtune_iae,
        mujoco_iae,
        friction,
        str(urdf),
        times,
    )
    res.files["validation.csv"] = atomic_write_csv(tuned.folder / "validation.csv", res.rows())
    res.files["validation.md"] = atomic_write_text(tuned.folder / "validation.md", res.markdown())
    if report:
        from armtune.results.report import build_report

        res.files["report.html"] = build_report(tuned.folder)
    return res


__all__ = [
    "AGREEMENT",
    "TunedFolder",
    "ValidationResult",
    "tuned_controllers",
    "urdf_of",
    "validate_results",
    "validation_config",
]
