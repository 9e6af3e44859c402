"""The TOML schema of experiment configurations: pydantic models that validate a file and map it onto
the experiments' dataclass configs.

Why a second layer over :class:`~armtune.experiments.table4.Table4Config` and friends: a user's file is
nested by topic (``[robot]``, ``[motion]``, ``[optimizer]``, ...), may leave sections out (defaults are
the paper's budget), holds paths relative to itself, and must fail with one line that names the field,
its value and what is allowed (``config my.toml: optimizer.population = 0: must be an integer >= 4``).
The models are strict (``30.0`` is not an integer, ``"30"`` not a number; an integer is a valid
number) and forbid unknown fields. Their defaults are read off the dataclasses, so the two cannot
drift apart; :meth:`ExperimentConfigFile.to_config` builds the dataclass, whose own checks stay the
last word.

A path given for a robot (a URDF file) or a rule table (a TOML or CSV file) is resolved against the
folder of the config file (``base_dir`` in the validation context) and stored absolute, so a
resolved config (``config.toml`` in a results folder) runs from anywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from armtune.errors import ConfigError
from armtune.experiments.ilc import ILCConfig
from armtune.experiments.table1 import Table1Config
from armtune.experiments.table4 import Table4Config

_T1, _T4, _ILC = Table1Config(), Table4Config(), ILCConfig()

PositiveInt = Annotated[int, Field(ge=1)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Fraction = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]


class Section(BaseModel):
    """A table of a config file: strict types, no unknown keys, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


def _one_of(value: str, allowed: Sequence[str], what: str = "") -> str:
    if value not in allowed:
        raise ValueError(f"must be one of {', '.join(repr(a) for a in allowed)}{what}")
    return value


def _resolve_file(value: str, info: ValidationInfo, kind: str, suffixes: tuple[str, ...]) -> str:
    """An existing file, resolved against the config file's folder, as an absolute path."""
    path = Path(value).expanduser()
    if not path.is_absolute():
        base = (info.context or {}).get("base_dir")
        path = (Path(base) if base is not None else Path.cwd()) / path
    if not path.is_file():
        raise ValueError(f"no such {kind} file ({path})")
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"a {kind} file must end in {' or '.join(suffixes)}")
    return str(path.resolve())


# --- sections -------------------------------------------------------------------------------
class RobotSection(Section):
    """The arm: a registered model or a URDF file."""

    name: str = Field(
        _T4.robot,
        description="a registered robot ('xarm6') or the path of a URDF file (relative to this file)",
    )
    armature: NonNegativeFloat = Field(
        _T4.armature,
        description="reflected rotor inertia on every joint, in the plant and the nominal model [kg m^2]",
    )

    @field_validator("name")
    @classmethod
    def _robot(cls, value: str, info: ValidationInfo) -> str:
        from armtune.robot.library import ROBOTS

        if value.lower() in ROBOTS:
            return value.lower()
        if not value.lower().endswith(".urdf") and "/" not in value:
            raise ValueError(
                f"not a registered robot ({', '.join(sorted(ROBOTS))}) nor the path of a .urdf file"
            )
        return _resolve_file(value, info, "URDF", (".urdf",))


class PlantSection(Section):
    """Joint friction of the simulated plant, unknown to the controller's nominal model."""

    viscous: NonNegativeFloat = Field(_T4.plant_viscous, description="viscous friction [N m s/rad]")
    coulomb: NonNegativeFloat = Field(_T4.plant_coulomb, description="Coulomb friction [N m]")


class MotionSection(Section):
    """The paper's reference loop through inverse kinematics, joined by a minimum-jerk spline."""

    duration: PositiveFloat = Field(_T4.duration, description="length of the motion, one lap [s]")
    n_via: Annotated[int, Field(ge=3)] = Field(
        _T4.n_via, description="via points, first and last at q = 0 (the paper: about 11)"
    )


class DisturbanceSection(Section):
    """Flange wrenches and sensor noise."""

    preset: str = Field(_T4.disturbance, description="'paper' or 'none'")
    seed: NonNegativeInt = Field(_T4.disturbance_seed, description="seed of the disturbance draw")

    @field_validator("preset")
    @classmethod
    def _preset(cls, value: str) -> str:
        from armtune.disturbances import PRESETS

        return _one_of(value, tuple(PRESETS))


class SimulationSection(Section):
    """The fixed-step closed loop."""

    dt: PositiveFloat = Field(_T4.dt, description="control period and integration step [s]")
    integrator: str = Field(_T4.integrator, description="'rk4', 'rk4_sdirk2' or 'semi_implicit_euler'")
    substeps: PositiveInt = Field(_T4.substeps, description="integration steps per control period")
    friction_velocity: PositiveFloat = Field(
        _T4.friction_velocity, description="velocity scale of the smoothed Coulomb friction [rad/s]"
    )

    @field_validator("integrator")
    @classmethod
    def _integrator(cls, value: str) -> str:
        from armtune.sim.engine import INTEGRATORS

        return _one_of(value, tuple(INTEGRATORS))


class OutputSection(Section):
    """What the run writes besides tables and metrics (no effect on the numbers)."""

    figures: bool = Field(True, description="write the figures")
    svg: bool = Field(True, description="write each figure as SVG beside the PNG")


class ControllerSection(Section):
    """The fixed-gain PD law of the PD and fuzzy-PD rows."""

    law: Literal["parallel", "cascade"] = Field(
        _T4.law, description="'parallel' (eq. 4, computed torque) or 'cascade' (eq. 6-8)"
    )
    model_state: Literal["desired", "measured"] = Field(
        _T4.model_state, description="state the model terms M, C, G are evaluated on"
    )
    kp: PositiveFloat = Field(_T4.pd_kp, description="Kp of the PD and fuzzy-PD rows [1/s^2]")
    kd: PositiveFloat = Field(_T4.pd_kd, description="Kd of the PD and fuzzy-PD rows [1/s]")


class FuzzySection(Section):
    """The fuzzy gain scheduler."""

    rules: str = Field(
        _T4.rules,
        description="rule table: 'critical', 'overdamped' or a .toml/.csv file (relative to this file)",
    )
    alpha: Fraction = Field(_T4.alpha, description="eq. 29 low-pass coefficient per step (1: no filter)")
    scaling_quantile: Fraction = Field(
        _T4.scaling_quantile, description="quantile of |e|, |de| of the PD run that scales the inputs"
    )

    @field_validator("rules")
    @classmethod
    def _rules(cls, value: str, info: ValidationInfo) -> str:
        from armtune.fuzzy import available_rules

        if value in available_rules():
            return value
        if Path(value).suffix.lower() in (".toml", ".csv") or "/" in value:
            return _resolve_file(value, info, "rule table", (".toml", ".csv"))
        raise ValueError(
            f"must be one of {', '.join(repr(r) for r in available_rules())} or a .toml/.csv rule file"
        )


def _bounds(value: list[float]) -> list[float]:
    if len(value) != 2 or not (value[0] >= 0 and value[0] < value[1]):
        raise ValueError("must be [lower, upper] with 0 <= lower < upper")
    return value


Bounds = list[Annotated[float, Field(allow_inf_nan=False)]]


class OptimizerSection(Section):
    """The tuner of the DBO-fuzzy-PD row (the paper: I-DBO, population 30, 10 iterations, [0, 200]^2)."""

    name: str = Field(_T4.optimizer, description="registered optimiser (idbo, dbo, gwo, bka, pso, de, ...)")
    population: Annotated[int, Field(ge=4)] = Field(_T4.population, description="population size")
    iterations: PositiveInt = Field(_T4.iterations, description="iterations after the initial population")
    seed: NonNegativeInt = Field(_T4.tuning_seed, description="seed of the optimiser")
    cost: str = Field(_T4.cost, description="IAE_sum (the authors' per-sample sum), IAE, ISE, ...")
    effort_weight: NonNegativeFloat = Field(_T4.effort_weight, description="weight of the control effort")
    kp_bounds: Bounds = Field(list(_T4.kp_bounds), description="search interval of Kp [1/s^2]")
    kd_bounds: Bounds = Field(list(_T4.kd_bounds), description="search interval of Kd [1/s]")

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        from armtune.optim import algorithm_names

        return _one_of(value, algorithm_names())

    @field_validator("cost")
    @classmethod
    def _cost(cls, value: str) -> str:
        from armtune.tuning import COST_METRICS

        return _one_of(value, COST_METRICS)

    @field_validator("kp_bounds", "kd_bounds")
    @classmethod
    def _check_bounds(cls, value: list[float]) -> list[float]:
        return _bounds(value)


class RobustnessSection(Section):
    """The same controllers over other disturbance draws and mass-mismatched plants."""

    seeds: NonNegativeInt = Field(_T4.robustness_seeds, description="realisations (0: skip)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        _T4.mass_spread, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(_T4.robustness_seed, description="root seed of the realisations")


class LearningSection(Section):
    """Eq. 17 over repeated trials: per-joint gains from M(q), growing by beta(j), a zero-phase Q-filter."""

    trials: Annotated[int, Field(ge=2)] = Field(_ILC.trials, description="trials of the motion")
    omega: PositiveFloat = Field(_ILC.omega, description="bandwidth the per-joint gains aim at [rad/s]")
    zeta: PositiveFloat = Field(_ILC.zeta, description="damping the per-joint gains are sized for")
    growth: NonNegativeFloat = Field(_ILC.growth, description="beta(j) = 1 + growth (j - 1)")
    cap: Annotated[float, Field(ge=1, allow_inf_nan=False)] = Field(_ILC.cap, description="largest beta")
    q_cutoff: PositiveFloat = Field(_ILC.q_cutoff, description="Q-filter cut-off [Hz]")
    initial: Literal["zero", "nominal"] = Field(_ILC.initial, description="tau^0: 'zero' or 'nominal'")


class SharedGainsSection(Section):
    """The paper's style: one gain pair for every joint (its tuned values, read as N m/rad, N m s/rad)."""

    kp: PositiveFloat = Field(_ILC.shared_kp, description="[N m/rad]")
    kd: PositiveFloat = Field(_ILC.shared_kd, description="[N m s/rad]")


class BenchmarkSection(Section):
    """Table 1: every optimiser on the engineering problems, equal evaluations, runs paired by seed."""

    runs: PositiveInt = Field(_T1.runs, description="independent runs per algorithm, problem and handling")
    evals: Annotated[int, Field(ge=10)] = Field(_T1.evals, description="objective evaluations per run")
    seed: NonNegativeInt = Field(_T1.seed, description="run i uses SeedSequence(seed).spawn(runs)[i]")
    pop_size: Annotated[int, Field(ge=4)] = Field(_T1.pop_size, description="population (DE, CMA-ES: own)")
    algorithms: list[str] = Field(list(_T1.algorithms), min_length=1, description="registered algorithms")
    problems: list[str] = Field(list(_T1.problems), min_length=1, description="engineering problems")
    handling: list[str] = Field(
        list(_T1.handling),
        min_length=1,
        description="constraint handling: deb, paper-penalty, penalty, death",
    )

    @field_validator("algorithms")
    @classmethod
    def _algorithms(cls, value: list[str]) -> list[str]:
        from armtune.optim import algorithm_names

        return _unique_members(value, algorithm_names())

    @field_validator("problems")
    @classmethod
    def _problems(cls, value: list[str]) -> list[str]:
        from armtune.problems import engineering_names

        return _unique_members(value, engineering_names())

    @field_validator("handling")
    @classmethod
    def _handling(cls, value: list[str]) -> list[str]:
        from armtune.optim.problem import HANDLING_NAMES

        return _unique_members(value, HANDLING_NAMES)


def _unique_members(values: list[str], allowed: Sequence[str]) -> list[str]:
    bad = [v for v in values if v not in allowed]
    if bad:
        raise ValueError(f"unknown {', '.join(repr(b) for b in bad)}; allowed: {', '.join(allowed)}")
    if len(set(values)) != len(values):
        raise ValueError("has duplicates")
    return values


class ExecutionSection(Section):
    """How the work is spread (no effect on the numbers)."""

    workers: Annotated[int, Field(ge=1, le=64)] = Field(2, description="worker processes for the runs")


# --- whole files ----------------------------------------------------------------------------
class ExperimentConfigFile(Section):
    """Common part of every experiment file: which experiment (versioned id) and a budget label."""

    experiment: str = Field(description="versioned experiment id")
    budget: str = Field("custom", description="budget label: 'quick', 'full' or your own")
    output: OutputSection = Field(default_factory=OutputSection)

    #: Sections that do not change the reported numbers (left out of a run's identity).
    NEUTRAL: ClassVar[tuple[str, ...]] = ("budget", "output", "execution")

    def to_config(self) -> Any:
        """The experiment's dataclass config."""
        raise NotImplementedError

    def identity(self) -> dict[str, Any]:
        """The fields that determine the numbers (a resumed run must match them)."""
        return self.model_dump(exclude=set(self.NEUTRAL))

    @property
    def extra_formats(self) -> tuple[str, ...]:
        return ("svg",) if self.output.svg else ()

    def seeds(self) -> dict[str, int]:
        """Every seed of the run, by name."""
        raise NotImplementedError


class Table1ConfigFile(ExperimentConfigFile):
    """``table1``: the optimiser benchmark."""

    benchmark: BenchmarkSection = Field(default_factory=BenchmarkSection)
    execution: ExecutionSection = Field(default_factory=ExecutionSection)

    def to_config(self) -> Table1Config:
        b = self.benchmark
        return Table1Config(
            runs=b.runs,
            evals=b.evals,
            seed=b.seed,
            algorithms=tuple(b.algorithms),
            problems=tuple(b.problems),
            handling=tuple(b.handling),
            pop_size=b.pop_size,
        )

    def seeds(self) -> dict[str, int]:
        return {"seed": self.benchmark.seed}


class Table4ConfigFile(ExperimentConfigFile):
    """``table4``: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle."""

    robot: RobotSection = Field(default_factory=RobotSection)
    plant: PlantSection = Field(default_factory=PlantSection)
    motion: MotionSection = Field(default_factory=MotionSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    fuzzy: FuzzySection = Field(default_factory=FuzzySection)
    optimizer: OptimizerSection = Field(default_factory=OptimizerSection)
    robustness: RobustnessSection = Field(default_factory=RobustnessSection)
    simulation: SimulationSection = Field(default_factory=SimulationSection)

    def to_config(self) -> Table4Config:
        o = self.optimizer
        return Table4Config(
            robot=self.robot.name,
            armature=self.robot.armature,
            plant_viscous=self.plant.viscous,
            plant_coulomb=self.plant.coulomb,
            friction_velocity=self.simulation.friction_velocity,
            law=self.controller.law,
            model_state=self.controller.model_state,
            pd_kp=self.controller.kp,
            pd_kd=self.controller.kd,
            rules=self.fuzzy.rules,
            alpha=self.fuzzy.alpha,
            scaling_quantile=self.fuzzy.scaling_quantile,
            disturbance=self.disturbance.preset,
            disturbance_seed=self.disturbance.seed,
            optimizer=o.name,
            population=o.population,
            iterations=o.iterations,
            tuning_seed=o.seed,
            cost=o.cost,
            effort_weight=o.effort_weight,
            kp_bounds=(float(o.kp_bounds[0]), float(o.kp_bounds[1])),
            kd_bounds=(float(o.kd_bounds[0]), float(o.kd_bounds[1])),
            robustness_seeds=self.robustness.seeds,
            mass_spread=self.robustness.mass_spread,
            robustness_seed=self.robustness.seed,
            duration=self.motion.duration,
            n_via=self.motion.n_via,
            dt=self.simulation.dt,
            integrator=self.simulation.integrator,
            substeps=self.simulation.substeps,
        )

    def seeds(self) -> dict[str, int]:
        return {
            "disturbance": self.disturbance.seed,
            "tuning": self.optimizer.seed,
            "robustness": self.robustness.seed,
        }


class ILCMotionSection(Section):
    """The reference loop (as for Table 4) and the control period."""

    duration: PositiveFloat = Field(_ILC.duration, description="length of one trial [s]")
    n_via: Annotated[int, Field(ge=3)] = Field(_ILC.n_via, description="via points, first and last at q = 0")
    dt: PositiveFloat = Field(_ILC.dt, description="control period [s]")


class ILCConfigFile(ExperimentConfigFile):
    """``ilc``: iterative learning (eq. 17) over repeated trials of the circle."""

    robot: RobotSection = Field(default_factory=RobotSection)
    plant: PlantSection = Field(default_factory=PlantSection)
    motion: ILCMotionSection = Field(default_factory=ILCMotionSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    learning: LearningSection = Field(default_factory=LearningSection)
    shared_gains: SharedGainsSection = Field(default_factory=SharedGainsSection)

    def to_config(self) -> ILCConfig:
        ln = self.learning
        return ILCConfig(
            robot=self.robot.name,
            armature=self.robot.armature,
            plant_viscous=self.plant.viscous,
            plant_coulomb=self.plant.coulomb,
            disturbance=self.disturbance.preset,
            disturbance_seed=self.disturbance.seed,
            trials=ln.trials,
            omega=ln.omega,
            zeta=ln.zeta,
            growth=ln.growth,
            cap=ln.cap,
            q_cutoff=ln.q_cutoff,
            initial=ln.initial,
            shared_kp=self.shared_gains.kp,
            shared_kd=self.shared_gains.kd,
            duration=self.motion.duration,
            n_via=self.motion.n_via,
            dt=self.motion.dt,
        )

    def seeds(self) -> dict[str, int]:
        return {"disturbance": self.disturbance.seed}


# --- validation and messages ----------------------------------------------------------------
def validate(
    model: type[ExperimentConfigFile], data: dict[str, Any], source: str, base_dir: Path | None
) -> ExperimentConfigFile:
    """Validate ``data`` against ``model``; the first problem becomes a one-line :class:`ConfigError`.

    Parameters
    ----------
    model : type
        One of the ``*ConfigFile`` models.
    data : dict
        The parsed TOML.
    source : str
        How the message names the file (``"my.toml"``, ``"table4 (quick)"``).
    base_dir : Path, optional
        Folder that relative paths in the file are resolved against.
    """
    try:
        cfg = model.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        more = ""
        if len(errors) > 1:
            more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise ConfigError(f"config {source}: {describe_error(model, errors[0])}{more}") from None
    try:
        cfg.to_config()
    except ConfigError as exc:
        raise ConfigError(f"config {source}: {exc}") from None
    return cfg


def _loc(parts: Sequence[Any]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def format_value(value: Any) -> str:
    """A value as TOML would spell it (tables as ``a table``)."""
    import tomli_w

    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    try:
        return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()
    except (TypeError, ValueError):
        return repr(value)


def _section_at(model: type[BaseModel], parts: Sequence[Any]) -> type[BaseModel] | None:
    for p in parts:
        if isinstance(p, int):
            return None
        field = model.model_fields.get(str(p))
        ann = getattr(field, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return None
        model = ann
    return model


def _field_type(model: type[BaseModel], parts: Sequence[Any]) -> str:
    section = _section_at(model, parts[:-1])
    if section is None or not parts:
        return "a number"
    field = section.model_fields.get(str(parts[-1]))
    return "an integer" if field is not None and field.annotation is int else "a number"


def describe_error(model: type[BaseModel], err: Any) -> str:
    """``field = value: what is allowed`` for one pydantic error."""
    parts = list(err["loc"])
    loc, kind, ctx = _loc(parts), err["type"], err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        return f"{loc}: missing"
    if kind == "extra_forbidden":
        section = _section_at(model, parts[:-1])
        allowed = ", ".join(section.model_fields) if section is not None else ""
        return f"{loc} = {format_value(value)}: unknown field" + (f"; allowed: {allowed}" if allowed else "")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        section = _section_at(model, parts)
        keys = f" with keys {', '.join(section.model_fields)}" if section is not None else ""
        return f"{loc} = {format_value(value)}: must be a table ([{loc}]{keys})"
    bounds = {
        "greater_than_equal": (">=", "ge"),
        "greater_than": (">", "gt"),
        "less_than_equal": ("<=", "le"),
        "less_than": ("<", "lt"),
    }
    if kind in bounds:
        op, key = bounds[kind]
        what = f"must be {_field_type(model, parts)} {op} {ctx.get(key)}"
    elif kind in ("int_type", "int_parsing", "int_from_float"):
        what = "must be an integer"
    elif kind in ("float_type", "float_parsing"):
        what = "must be a number"
    elif kind == "finite_number":
        what = "must be a finite number"
    elif kind in ("bool_type", "bool_parsing"):
        what = "must be true or false"
    elif kind in ("string_type",):
        what = "must be a string (in quotes)"
    elif kind in ("list_type", "tuple_type"):
        what = "must be a list [...]"
    elif kind == "too_short":
        lo = ctx.get("min_length")
        what = f"must have at least {lo} item{'s' if lo != 1 else ''}"
    elif kind == "too_long":
        what = f"must have at most {ctx.get('max_length')} items"
    elif kind == "literal_error":
        what = f"must be {ctx.get('expected')}"
    elif kind in ("value_error", "assertion_error"):
        what = str(ctx.get("error", err.get("msg", "")))
    else:
        what = str(err.get("msg", kind))
    return f"{loc} = {format_value(value)}: {what}"


__all__ = [
    "ExperimentConfigFile",
    "ILCConfigFile",
    "Table1ConfigFile",
    "Table4ConfigFile",
    "describe_error",
    "format_value",
    "validate",
]
