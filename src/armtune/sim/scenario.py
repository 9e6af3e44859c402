"""The Scenario: everything a candidate is simulated on, built from one declared config, fingerprinted.

A :class:`Scenario` holds the plant (the "true" arm), the controller's nominal model, the reference
motion, the disturbance realisation (wrench and, today, the sensor noise), the integrator and its
substeps, the Coulomb smoothing speed, the error bound and the step-size check. Every experiment,
the tuner and the CLI's ``simulate`` and ``tune`` build theirs from a :class:`ScenarioConfig`: the
``[robot]``, ``[plant]``, ``[motion]``, ``[disturbance]`` and ``[simulation]`` sections of a config
file, declared once here (the motion kinds in :mod:`armtune.motion.kinds`). An option of the scenario is
one field of one section; :meth:`ScenarioConfig.build` and :meth:`Scenario.simulate` read it from
there, nothing else repeats it.

A scenario records the seeds its realisations were drawn with (:attr:`Scenario.seeds`) and has a
content fingerprint (:meth:`Scenario.identity`): a SHA-256 over what determines the simulated
numbers, part by part, so that a checkpoint can tell which part of a scenario changed:

* ``plant``, ``nominal``: every numeric array of the models (joint placements, axes, masses, centres
  of mass, inertias, joint, velocity and effort limits, viscous and Coulomb friction, armature,
  flange and base transforms, gravity); names, named configurations and source notes are left out;
* ``motion``: the sampled reference (t, q, qd, qdd) and its step;
* ``disturbance``: the wrench, the sensor noise, the quantisation steps and the step;
* ``simulation``: every simulator option of the ``[simulation]`` section (integrator, substeps,
  Coulomb smoothing speed, error bound, ...);
* ``solver``: the revision of the engine's numerical method (:data:`armtune.sim.engine.SOLVER_REVISION`),
  so that a checkpoint written by an armtune whose solver gave other last digits does not resume.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from armtune._forward import Forwarded
from armtune.control.base import Controller
from armtune.disturbances import Disturbance, make_disturbance
from armtune.errors import ConfigError, KinematicsError, ModelError, SimulationError, TrajectoryError
from armtune.motion import Trajectory
from armtune.motion.kinds import Motion, PaperCircleMotion
from armtune.robot.model import ARRAY_FIELDS, RobotModel
from armtune.sections import NonNegativeFloat, NonNegativeInt, Section, one_of
from armtune.sections import resolve_file as _resolve_file
from armtune.sim.engine import SOLVER_REVISION, run
from armtune.sim.options import SimulationSection
from armtune.sim.request import prepare
from armtune.sim.result import SimulationResult
from armtune.sim.sensing import Sensing


# --- fingerprints ---------------------------------------------------------------------------
def _feed(h: Any, obj: Any) -> None:
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"nd:{a.dtype.str}:{a.shape}:".encode())
        h.update(a.tobytes())
    elif isinstance(obj, (bool, int, float, str, type(None), np.generic)):
        h.update(f"{type(obj).__name__}:{obj!r};".encode())
    elif isinstance(obj, (list, tuple)):
        h.update(f"seq{len(obj)}(".encode())
        for item in obj:
            _feed(h, item)
        h.update(b")")
    elif isinstance(obj, Mapping):
        h.update(f"map{len(obj)}(".encode())
        for k in sorted(obj, key=str):
            _feed(h, str(k))
            _feed(h, obj[k])
        h.update(b")")
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"{type(obj).__name__}(".encode())
        for f in dataclasses.fields(obj):
            _feed(h, f.name)
            _feed(h, getattr(obj, f.name))
        h.update(b")")
    else:
        raise TypeError(f"cannot fingerprint a {type(obj).__name__}")


def digest(*objs: Any) -> str:
    """SHA-256 (hex) of arrays, numbers, strings, sequences, mappings and dataclasses, recursively.

    Arrays count by dtype, shape and bytes, so equal digests mean bit-identical inputs.
    """
    h = hashlib.sha256()
    for obj in objs:
        _feed(h, obj)
    return h.hexdigest()


def model_digest(model: RobotModel | Sequence[RobotModel]) -> str:
    """Fingerprint of the numbers of one model or a tuple of them (names and notes left out)."""
    models = (model,) if isinstance(model, RobotModel) else tuple(model)
    return digest([{k: np.asarray(getattr(m, k), dtype=float) for k in ARRAY_FIELDS} for m in models])


# --- the scenario ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Scenario:
    """What every candidate is simulated on: plant, nominal model, motion, disturbance, integrator.

    Attributes
    ----------
    plant : RobotModel or tuple of RobotModel
        The true arm (one for all, or one per candidate of a fixed batch size).
    nominal : RobotModel
        The controller's model.
    reference : Trajectory
        The motion to track; its step is the control period.
    disturbance : Disturbance or None
        The fixed realisation (shared by all candidates): flange wrench and sensor noise.
    simulation : SimulationSection, optional
        Integrator, substeps, Coulomb smoothing speed, error bound, ... (default: the section's
        defaults at the reference's step). Its ``dt`` must be the reference's.
    seeds : mapping of str to int
        The seeds the realisations were drawn with (``disturbance``: recorded in every result).
    """

    plant: RobotModel | tuple[RobotModel, ...]
    nominal: RobotModel
    reference: Trajectory
    disturbance: Disturbance | None = None
    simulation: SimulationSection | None = None
    seeds: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        dt = float(self.reference.dt)
        if self.simulation is None:
            object.__setattr__(self, "simulation", SimulationSection(dt=dt))
        elif not np.isclose(self.simulation.dt, dt, rtol=1e-12, atol=0.0):
            raise ConfigError(
                f"simulation.dt = {self.simulation.dt!r} but the reference is sampled every {dt!r} s; "
                "build the motion at the simulation step"
            )
        object.__setattr__(self, "seeds", dict(self.seeds))

    @classmethod
    def from_config(cls, config: ScenarioConfig) -> Scenario:
        """:meth:`ScenarioConfig.build`."""
        return config.build()

    @property
    def options(self) -> SimulationSection:
        """The simulation section (never None after construction)."""
        assert self.simulation is not None
        return self.simulation

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.reference.dt)

    integrator = Forwarded[str]("options")
    substeps = Forwarded[int]("options")
    friction_velocity = Forwarded[float]("options")
    error_bound = Forwarded[float]("options")

    @property
    def plants(self) -> tuple[RobotModel, ...]:
        return (self.plant,) if isinstance(self.plant, RobotModel) else tuple(self.plant)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def with_options(self, **changes: Any) -> Scenario:
        """A copy with some simulation options changed (``error_bound=0.1``), validated."""
        section = SimulationSection.model_validate({**self.options.model_dump(), **changes})
        return dataclasses.replace(self, simulation=section)

    def simulate_options(self) -> dict[str, Any]:
        """Every keyword of :func:`armtune.simulate` this scenario fixes besides plant, motion and batch."""
        return {
            "nominal": self.nominal,
            "disturbance": self.disturbance,
            "options": self.options,
            "seed": self.seeds.get("disturbance"),
        }

    @cached_property
    def path_inertia(self) -> tuple[np.ndarray, np.ndarray]:
        """Smallest diagonal inertia along the motion: (plants' minimum, nominal's), shape (n,) each."""
        from armtune.analysis.stepcheck import path_inertia

        m = np.min([path_inertia(p, self.reference) for p in self.plants], axis=0)
        return m, path_inertia(self.nominal, self.reference)

    def check_step(self, controllers: Sequence[Controller], mode: str | None = None) -> Any:
        """The step check of every simulation (:func:`armtune.analysis.stepcheck.check_step`) for
        ``controllers``, in ``mode`` (default: ``[simulation] step_check``): raises
        :class:`~armtune.errors.SimulationError` in mode ``"error"`` when the step does not resolve the
        fastest mode, returns the report otherwise (None if off)."""
        from armtune.analysis.stepcheck import check_step

        mode = self.options.step_check if mode is None else mode
        return check_step(self, controllers, mode, inertia=self.path_inertia)

    def preflight(self, controllers: Sequence[Controller], mode: str | None = None) -> Any:
        """:meth:`check_step` with the stability rule (:func:`armtune.analysis.stepcheck.preflight`):
        the explicit check of the controllers an experiment or a command is about to run."""
        from armtune.analysis.stepcheck import preflight

        mode = self.options.step_check if mode is None else mode
        return preflight(self, controllers, mode, inertia=self.path_inertia)

    def simulate(
        self,
        controllers: Sequence[Controller],
        *,
        record: bool = False,
        step_check: str | None = None,
        sensing: Sequence[Sensing] | None = None,
    ) -> SimulationResult:
        """Simulate a batch of controllers on this scenario (the disturbance seed goes into the result).

        The step check runs first (``step_check`` overrides ``[simulation] step_check``); a result
        simulated under ``"warn"`` with a too coarse step carries the check's report in
        ``extra["step_check"]`` (``"ok": False``, the message, the largest dt allowed). The stability
        rule is the :meth:`preflight`'s. ``sensing``: one per controller instead of
        ``[simulation.sensing]`` (each group of controllers sharing one is checked with it).
        """
        changes: dict[str, Any] = {} if step_check is None else {"step_check": step_check}
        if sensing is not None:
            changes["sensing"] = list(sensing)
        req = prepare(
            self.plant if isinstance(self.plant, RobotModel) else list(self.plant),
            self.reference,
            list(controllers),
            record=record,
            **self.simulate_options(),
            **changes,
        )
        return run(req, inertia=self.path_inertia)

    @cached_property
    def _parts(self) -> dict[str, str]:
        ref = self.reference
        dist = self.disturbance or Disturbance.none(len(ref.t), self.nominal.n, ref.dt)
        return {
            "plant": model_digest(self.plants),
            "nominal": model_digest(self.nominal),
            "motion": digest(ref.t, ref.q, ref.qd, ref.qdd, float(ref.dt)),
            "disturbance": digest(
                dist.wrench, dist.q_noise, dist.qd_noise, dist.q_quantum, dist.qd_quantum, float(dist.dt)
            ),
            "simulation": digest(self.options.simulate_options()),
            "solver": str(SOLVER_REVISION),
        }

    @property
    def fingerprint(self) -> str:
        """SHA-256 over every part of :meth:`identity` (see the module docstring for what it covers)."""
        return digest(self._parts)

    def identity(self) -> dict[str, Any]:
        """JSON-ready identity: the fingerprint, one digest per part, and the seeds."""
        return {"fingerprint": self.fingerprint, "parts": dict(self._parts), "seeds": dict(self.seeds)}


def identity_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """What differs between two :meth:`Scenario.identity` records, in a few words ('' if nothing).

    Seeds are named with their values (``disturbance seed 0 -> 3``); other parts by name.
    """
    if old.get("fingerprint") == new.get("fingerprint"):
        return ""
    a, b = old.get("parts", {}), new.get("parts", {})
    sa, sb = old.get("seeds", {}), new.get("seeds", {})
    out = []
    for part in dict.fromkeys([*a, *b]):
        if a.get(part) == b.get(part):
            continue
        if part == "solver":
            out.append(f"solver revision {a.get(part, '1')} -> {b.get(part, '1')}")
            continue
        if part in sa or part in sb:
            if sa.get(part) != sb.get(part):
                out.append(f"{part} seed {sa.get(part)} -> {sb.get(part)}")
                continue
        out.append(part)
    return ", ".join(out) or "fingerprint"


# --- the config sections --------------------------------------------------------------------
class RobotSection(Section):
    """The arm: a registered model, a URDF file or an MJCF file."""

    name: str = Field(
        "xarm6",
        description="a registered robot ('xarm6'), or a URDF (.urdf) or MJCF (.xml) file relative to "
        "this file",
    )
    armature: NonNegativeFloat = Field(
        0.05,
        description="reflected rotor inertia on every joint, in the plant and the nominal model [kg m^2] "
        "(MJCF: the file's own if not given)",
    )
    base_link: str | None = Field(
        None, description="URDF or MJCF: link (body) the chain starts from (default: the root)"
    )
    tip_link: str | None = Field(
        None, description="URDF or MJCF: flange link (body or site), the chain's end (any link)"
    )
    locked: dict[str, float] = Field(
        {},
        description="URDF or MJCF: joints locked at these positions [rad or m] (off-chain ones lock at 0)",
    )
    lenient_inertia: bool = Field(
        False, description="URDF only: repair inertias within 1 % of the triangle inequality (warns)"
    )
    ready: list[float] | None = Field(
        None, description="the start pose of motions [rad] (default: ready or mid-range)"
    )

    @field_validator("name")
    @classmethod
    def _robot(cls, value: str, info: ValidationInfo) -> str:
        from armtune.robot.library import ROBOTS
        from armtune.robot.mjcf_read import MJCF_SUFFIXES

        if value.lower() in ROBOTS:
            return value.lower()
        if value.lower().endswith(MJCF_SUFFIXES):
            return _resolve_file(value, info, "MJCF", MJCF_SUFFIXES)
        if not value.lower().endswith(".urdf") and "/" not in value:
            raise ValueError(
                f"not a registered robot ({', '.join(sorted(ROBOTS))}) nor the path of a .urdf or "
                "MJCF .xml file"
            )
        return _resolve_file(value, info, "URDF", (".urdf",))

    def build(self) -> RobotModel:
        """The controller's nominal model: the robot with armature and no joint friction."""
        from armtune.robot import load_robot
        from armtune.robot.library import ROBOTS

        urdf = {"base_link": self.base_link, "tip_link": self.tip_link, "locked": self.locked}
        urdf = {k: v for k, v in urdf.items() if v}
        if self.lenient_inertia:
            urdf["lenient_inertia"] = True
        if urdf and self.name in ROBOTS:
            raise ConfigError(
                f"robot.{next(iter(urdf))} applies to URDF and MJCF files only; robot.name = "
                f"{self.name!r} is a registered arm"
            )
        from armtune.robot.mjcf_read import MJCF_SUFFIXES

        mjcf = self.name.lower().endswith(MJCF_SUFFIXES)
        if mjcf and self.lenient_inertia:
            raise ConfigError(
                f"robot.lenient_inertia applies to URDF files only; {Path(self.name).name} is MJCF, "
                "whose compiler checks inertias itself (balanceinertia)"
            )
        armature = None if mjcf and "armature" not in self.model_fields_set else self.armature
        model = load_robot(self.name, armature=armature, **urdf)
        if self.ready is not None:
            if len(self.ready) != model.n:
                raise ConfigError(
                    f"robot.ready = {self.ready}: {len(self.ready)} angles; {model.name} needs {model.n}, "
                    "one per joint"
                )
            confs = {k: v for k, v in model.configurations.items() if k != "q_zero"}
            try:
                model = model.replace(configurations={**confs, "ready": np.asarray(self.ready, dtype=float)})
            except ModelError as exc:
                raise ConfigError(f"robot.ready = {self.ready}: {exc}") from None
        return model.replace(viscous=np.zeros(model.n), coulomb=np.zeros(model.n))


class PlantSection(Section):
    """Joint friction of the simulated plant, unknown to the controller's nominal model."""

    viscous: NonNegativeFloat = Field(1.0, description="viscous friction [N m s/rad]")
    coulomb: NonNegativeFloat = Field(1.0, description="Coulomb friction [N m]")

    def apply(self, model: RobotModel) -> RobotModel:
        """``model`` with this section's joint friction."""
        return model.replace(viscous=np.full(model.n, self.viscous), coulomb=np.full(model.n, self.coulomb))


class DisturbanceSection(Section):
    """Flange wrenches and sensor noise."""

    preset: str = Field("paper", description="'paper' or 'none'")
    seed: NonNegativeInt = Field(0, description="seed of the disturbance draw")
    tool_offset: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(
        [0.0, 0.0, 0.0],
        min_length=3,
        max_length=3,
        description="point the flange forces act at, in the flange frame [m] (0: the flange origin)",
    )

    @field_validator("preset")
    @classmethod
    def _preset(cls, value: str) -> str:
        from armtune.disturbances import PRESETS

        return one_of(value, tuple(PRESETS))

    def build(self, T: int, n: int, dt: float, rotations: np.ndarray | None = None) -> Disturbance:
        """The realisation of ``T`` samples for ``n`` joints, drawn from ``default_rng(seed)``;
        with a tool offset, its forces act there (``rotations``: the flange's along the motion,
        shape (T, 3, 3), :func:`armtune.disturbances.tool_offset_wrench`)."""
        dist = make_disturbance(self.preset, T=T, n=n, dt=dt, rng=np.random.default_rng(self.seed))
        if not any(self.tool_offset):
            return dist
        if rotations is None:
            raise ConfigError(f"disturbance.tool_offset = {self.tool_offset}: needs the flange rotations")
        from armtune.disturbances import tool_offset_wrench

        wrench = tool_offset_wrench(dist.wrench, rotations, self.tool_offset)
        return dataclasses.replace(dist, wrench=wrench, label=f"{dist.label}, forces at {self.tool_offset} m")


class ScenarioConfig(Section):
    """The sections that make a :class:`Scenario`: robot, plant, motion, disturbance, simulation.

    An experiment's config file derives from this model (its own sections beside these), so every
    experiment, the CLI and the Python API build their scenarios from the same declaration.
    """

    robot: RobotSection
    plant: PlantSection
    motion: Motion = Field(default_factory=PaperCircleMotion)
    disturbance: DisturbanceSection
    simulation: SimulationSection

    def scenario_config(self) -> ScenarioConfig:
        """Only the scenario's sections (of an experiment's config, which has more)."""
        return ScenarioConfig(**{k: getattr(self, k) for k in ScenarioConfig.model_fields})

    def seeds(self) -> dict[str, int]:
        """Every seed of the scenario, by name."""
        return {"disturbance": self.disturbance.seed}

    def build_models(self) -> tuple[RobotModel, RobotModel]:
        """(nominal, plant): the robot with armature; the plant adds the unmodelled joint friction."""
        nominal = self.robot.build()
        return nominal, self.plant.apply(nominal)

    def build_motion(self, robot: RobotModel) -> Trajectory:
        """The reference motion on ``robot`` at the simulation step.

        Raises
        ------
        ConfigError
            If the robot cannot do it (IK, joint or speed limits), naming the robot and the motion.
        """
        try:
            return self.motion.build(robot, dt=self.simulation.dt)
        except (KinematicsError, TrajectoryError) as exc:
            raise ConfigError(
                f'robot.name = "{self.robot.name}", {self.motion.fields_text()}: no reference motion: {exc}'
            ) from None

    def check_step(self, scenario: Scenario, controllers: Sequence[Controller]) -> Any:
        """:meth:`Scenario.check_step` in this config's ``step_check`` mode, a refusal as a
        :class:`ConfigError` naming the field (``simulation.dt = 0.1 s does not resolve ...``)."""
        try:
            return scenario.check_step(controllers)
        except SimulationError as exc:
            raise ConfigError(f"simulation.{exc}") from None

    def preflight(self, scenario: Scenario, controllers: Sequence[Controller]) -> Any:
        """:meth:`Scenario.preflight` (the step check and the stability rule) in this config's
        ``step_check`` mode, a refusal as a :class:`ConfigError` naming the field."""
        try:
            return scenario.preflight(controllers)
        except SimulationError as exc:
            raise ConfigError(f"simulation.{exc}") from None

    def build(self) -> Scenario:
        """The scenario: models, motion (IK and its limit checks), the disturbance draw, options."""
        nominal, plant = self.build_models()
        reference = self.build_motion(nominal)
        rotations = None
        if any(self.disturbance.tool_offset):
            from armtune.robot.kinematics import flange_poses

            rotations = flange_poses(nominal, reference.q)[:, :3, :3]
        dist = self.disturbance.build(len(reference.t), nominal.n, reference.dt, rotations)
        return Scenario(plant, nominal, reference, dist, self.simulation, self.seeds())


__all__ = [
    "DisturbanceSection",
    "PlantSection",
    "RobotSection",
    "Scenario",
    "ScenarioConfig",
    "digest",
    "identity_difference",
    "model_digest",
]
