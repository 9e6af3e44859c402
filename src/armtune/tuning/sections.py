"""The tuning sections of a config file: the fixed-gain PD law, the fuzzy scheduler, the tuner and its box,
the margin requirements a tuned loop meets, the robust draws it is tuned on and the velocity filter
tuned with its gains.

Declared once here and used by every experiment that runs the Table 4 recipe
(:mod:`armtune.tuning.recipes`) and by the commands that build a controller from the same fields.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationInfo, field_validator

from armtune.analysis.requirements import REQUIREMENT_MODES, Requirements
from armtune.control import CascadePD, ComputedTorquePD, Controller
from armtune.errors import ConfigError, OptimizationError
from armtune.sections import (
    Fraction,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    Section,
    one_of,
    resolve_file,
)
from armtune.tuning.problem import Cost
from armtune.tuning.robust import Robustness
from armtune.tuning.velocity_filter import DEFAULT_NOISE_WEIGHT, FilterDesign
from armtune.uncertainty import RANGES


class ControllerSection(Section):
    """The fixed-gain PD law of the PD and fuzzy-PD rows."""

    law: Literal["parallel", "cascade"] = Field(
        "parallel", description="'parallel' (eq. 4, computed torque) or 'cascade' (eq. 6-8)"
    )
    model_state: Literal["desired", "measured"] = Field(
        "desired", description="state the model terms M, C, G are evaluated on"
    )
    kp: PositiveFloat = Field(100.0, description="Kp of the PD and fuzzy-PD rows [1/s^2]")
    kd: PositiveFloat = Field(20.0, description="Kd of the PD and fuzzy-PD rows [1/s]")

    def build(self, kp: float | None = None, kd: float | None = None) -> Controller:
        """The law with this section's gains (or ``kp``, ``kd``)."""
        kp = self.kp if kp is None else kp
        kd = self.kd if kd is None else kd
        if self.law == "cascade":
            return CascadePD(kp=kp, kd=kd, model_state=self.model_state)
        return ComputedTorquePD(kp=kp, kd=kd, model_state=self.model_state)


#: Suffixes of rule files: armtune's TOML and CSV, MATLAB's .fis, fuzzylite's .fll.
RULE_SUFFIXES = (".toml", ".csv", ".fis", ".fll")


class FuzzySection(Section):
    """The fuzzy gain scheduler."""

    rules: str = Field(
        "critical",
        description=(
            "rule table: 'critical', 'overdamped' or a .toml/.csv/.fis/.fll file (relative to this file)"
        ),
    )
    alpha: Fraction = Field(0.05, description="eq. 29 low-pass coefficient per step (1: no filter)")
    scaling_quantile: Fraction = Field(
        0.9, description="quantile of |e|, |de| of the PD run that scales the inputs"
    )

    @field_validator("rules")
    @classmethod
    def _rules(cls, value: str, info: ValidationInfo) -> str:
        from armtune.control.rules import available_rules

        if value in available_rules():
            return value
        if Path(value).suffix.lower() in RULE_SUFFIXES or "/" in value:
            path = resolve_file(value, info, "rule table", RULE_SUFFIXES)
            if Path(path).suffix.lower() in (".fis", ".fll"):
                from armtune.control.rules import SchedulerRules
                from armtune.errors import FuzzyError

                try:
                    SchedulerRules.load(path)
                except FuzzyError as exc:
                    raise ValueError(str(exc)) from None
            return path
        raise ValueError(
            f"must be one of {', '.join(repr(r) for r in available_rules())} or a .toml, .csv, .fis "
            "or .fll rule file"
        )

    def scheduler(self) -> dict[str, Any]:
        """The scheduler's keywords of :mod:`armtune.tuning.recipes` (``rules``, ``quantile``, ``alpha``)."""
        return {"rules": self.rules, "quantile": self.scaling_quantile, "alpha": self.alpha}


def check_bounds(value: list[float]) -> list[float]:
    """``value`` if it is a search interval ``[lower, upper]`` with ``0 <= lower < upper``, else a
    ValueError (for field validators)."""
    if len(value) != 2 or not (value[0] >= 0 and value[0] < value[1]):
        raise ValueError("must be [lower, upper] with 0 <= lower < upper")
    return value


def _algorithm(value: str) -> str:
    from armtune.optim import algorithm_names

    return one_of(value, algorithm_names())


def _cost_metric(value: str) -> str:
    from armtune.tuning.problem import COST_METRICS

    return one_of(value, COST_METRICS)


#: A search interval ``[lower, upper]`` [gain units].
Bounds = Annotated[list[Annotated[float, Field(allow_inf_nan=False)]], AfterValidator(check_bounds)]
#: A registered optimiser's name.
AlgorithmName = Annotated[str, AfterValidator(_algorithm)]
#: A tracking metric a cost can be built on.
CostMetric = Annotated[str, AfterValidator(_cost_metric)]


class OptimizerSection(Section):
    """The tuner of the DBO-fuzzy-PD row (the paper: I-DBO, population 30, 10 iterations, [0, 200]^2)."""

    name: AlgorithmName = Field(
        "idbo", description="registered optimiser (idbo, dbo, gwo, bka, pso, de, ...)"
    )
    population: Annotated[int, Field(ge=4)] = Field(30, description="population size")
    iterations: PositiveInt = Field(10, description="iterations after the initial population")
    seed: NonNegativeInt = Field(1, description="seed of the optimiser")
    cost: CostMetric = Field("IAE_sum", description="IAE_sum (the authors' per-sample sum), IAE, ISE, ...")
    effort_weight: NonNegativeFloat = Field(0.0, description="weight of the control effort")
    kp_bounds: Bounds = Field([0.0, 200.0], description="search interval of Kp [1/s^2]")
    kd_bounds: Bounds = Field([0.0, 200.0], description="search interval of Kd [1/s]")

    def build_cost(self) -> Cost:
        """The :class:`~armtune.tuning.Cost` of this section."""
        return Cost(self.cost, effort_weight=self.effort_weight)

    def tuning(self) -> dict[str, Any]:
        """The keywords of :func:`armtune.tuning.recipes.tune_base_gains`: box, optimiser, seed, cost."""
        return {
            "kp_bounds": self.kp_bounds,
            "kd_bounds": self.kd_bounds,
            "algorithm": self.name,
            "population": self.population,
            "iterations": self.iterations,
            "seed": self.seed,
            "cost": self.build_cost(),
        }


__all__ = [
    "RULE_SUFFIXES",
    "AlgorithmName",
    "Bounds",
    "ControllerSection",
    "CostMetric",
    "FilterSection",
    "FuzzySection",
    "LandscapeSection",
    "OptimizerSection",
    "OptimizerV2Section",
    "Range",
    "RangesSection",
    "RequirementsSection",
    "RobustSection",
    "RobustnessSection",
    "check_bounds",
]


class RequirementsSection(Section):
    """The margins every joint loop of a tuned controller meets, at the inertia cases along the path,
    the scheduler's corners and every robust draw (:class:`~armtune.analysis.requirements.Requirements`)."""

    phase_margin_min: Annotated[float, Field(ge=0, lt=180, allow_inf_nan=False)] = Field(
        45.0, description="smallest phase margin of every joint loop [deg]"
    )
    gain_margin_min: NonNegativeFloat = Field(
        6.0, description="smallest gain margin of every joint loop [dB]"
    )
    disk_margin_min: Annotated[float, Field(gt=0, lt=2, allow_inf_nan=False)] | None = Field(
        None, description="smallest disk margin alpha of every joint loop (none: not required)"
    )
    ms_max: Annotated[float, Field(gt=1, allow_inf_nan=False)] | None = Field(
        None, description="largest sensitivity peak Ms of every joint loop (none: not required)"
    )
    mode: str = Field("constraint", description="'constraint' (hard, Deb's rules) or 'penalty' (in the cost)")

    @field_validator("mode")
    @classmethod
    def _mode(cls, value: str) -> str:
        return one_of(value, REQUIREMENT_MODES)

    def build(self) -> Requirements:
        """The :class:`~armtune.analysis.requirements.Requirements` of this section."""
        return Requirements(
            self.phase_margin_min, self.gain_margin_min, self.disk_margin_min, self.ms_max, self.mode
        )


#: A range ``[low, high]`` of a robust draw's uncertainty (>= 0; units: the field's).
Range = Annotated[list[Annotated[float, Field(ge=0, allow_inf_nan=False)]], Field(min_length=2, max_length=2)]
#: A range of :class:`RangesSection` (its length checked by :class:`~armtune.tuning.robust.Robustness`).
OpenRange = list[Annotated[float, Field(ge=0, allow_inf_nan=False)]] | None


class RobustSection(Section):
    """The draws a deployable row is tuned on: its cost is their mean, its margins hold on each."""

    draws: PositiveInt = Field(4, description="draws K (link masses and disturbance realisations)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.1, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(0, description="seed of the draws (draw 0's disturbance: the scenario's)")
    payload_mass: Range | None = Field(None, description="range of a flange point-mass payload [kg]")
    payload_offset: Range | None = Field(
        None, description="range of the payload's distance from the flange along its z axis [m]"
    )
    delay: list[NonNegativeInt] | None = Field(
        None, min_length=2, max_length=2, description="range of the control delay [samples]"
    )
    actuator_tau: Range | None = Field(None, description="range of the actuator lag's time constant [s]")
    friction_scale: Range | None = Field(None, description="range of the factor on the plant's friction")

    def build(self, preset: str, risk: str = "mean", alpha: float = 0.9) -> Robustness:
        """The :class:`~armtune.tuning.robust.Robustness` of this section with the scenario's preset."""

        def pair(v: Any) -> Any:
            return None if v is None else tuple(v)

        return Robustness(
            self.draws,
            self.mass_spread,
            preset,
            self.seed,
            risk,
            alpha,
            payload_mass=pair(self.payload_mass),
            payload_offset=pair(self.payload_offset),
            delay=pair(self.delay),
            actuator_tau=pair(self.actuator_tau),
            friction_scale=pair(self.friction_scale),
        )


class FilterSection(Section):
    """The velocity filter's cutoff tuned jointly with the gains (the third deployable problem)."""

    enabled: bool = Field(True, description="also tune each row with the filter's cutoff as a variable")
    cutoff_bounds: Range = Field([5.0, 150.0], description="search interval of the cutoff [Hz]")
    noise_weight: NonNegativeFloat = Field(
        DEFAULT_NOISE_WEIGHT,
        description="weight of the velocity noise the filter passes, sum_j Kd_j^2 var_v_j, in the cost",
    )

    def build(self, order: int) -> FilterDesign:
        """The :class:`~armtune.tuning.velocity_filter.FilterDesign` at the scenario's filter order."""
        return FilterDesign(tuple(self.cutoff_bounds), order, self.noise_weight)  # type: ignore[arg-type]


class RangesSection(Section):
    """Draws besides masses and disturbance, each a range [low, high] sampled uniformly (none: off)."""

    payload_mass: OpenRange = Field([0.0, 1.0], description="point-mass payload at the flange [kg]")
    payload_offset: OpenRange = Field(
        [0.0, 0.1], description="its centre's distance from the flange along the flange z axis [m]"
    )
    delay: OpenRange = Field([1.0, 3.0], description="control delay [samples], whole, both bounds included")
    actuator_tau: OpenRange = Field([0.001, 0.004], description="actuator lag time constant [s]")
    friction_scale: OpenRange = Field(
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

    def describe(self) -> str:
        """The ranges in words: ``"uniform payload_mass 0-1 kg, ... (seed 2027)"``."""
        rob = self.robustness()
        units = {k: "" if u == "-" else f" {u}" for k, (u, _) in RANGES.items()}
        parts = [f"{k} {lo:g}-{hi:g}{units[k]}" for k, (lo, hi) in rob.ranges.items()]
        return "uniform " + ", ".join(parts) + f" (seed {rob.seed})" if parts else "no further ranges"


class OptimizerV2Section(OptimizerSection):
    """The tuner of the best-fixed-PD and DBO-fuzzy-PD rows: same optimiser, budget and cost for both."""

    name: AlgorithmName = Field(
        "idbo-classical-gps", description="registered optimiser (never pins a coordinate)"
    )
    cost: CostMetric = Field(
        "IAE", description="tracking metric of the cost: IAE (integral), IAE_sum, ISE, ..."
    )
    torque_rate_weight: NonNegativeFloat = Field(
        1e-7, description="weight of the torque-rate integral [rad s per N^2 m^2/s]"
    )
    feedback_weight: NonNegativeFloat = Field(
        0.0, description="weight of the feedback-effort integral [rad s per N^2 m^2 s]"
    )
    kp_bounds: Bounds = Field([0.0, 8000.0], description="search interval of Kp [1/s^2]")
    kd_bounds: Bounds = Field([0.0, 250.0], description="search interval of Kd [1/s]")

    def build_cost(self) -> Cost:
        """The :class:`~armtune.tuning.problem.Cost` of this section."""
        return Cost(
            self.cost,
            effort_weight=self.effort_weight,
            torque_rate_weight=self.torque_rate_weight,
            feedback_weight=self.feedback_weight,
        )

    @property
    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        return (tuple(self.kp_bounds), tuple(self.kd_bounds))  # type: ignore[return-value]


class LandscapeSection(Section):
    """The cost over a (Kp, Kd) grid spanning the box, and the stability region drawn over it."""

    kp_points: Annotated[int, Field(ge=2, le=101)] = Field(17, description="grid points along Kp")
    kd_points: Annotated[int, Field(ge=2, le=101)] = Field(11, description="grid points along Kd")
    region_points: Annotated[int, Field(ge=5, le=401)] = Field(
        81, description="points per axis of the (linear, cheap) stability region"
    )


class RobustnessSection(Section):
    """The same controllers over other disturbance draws and mass-mismatched plants."""

    seeds: NonNegativeInt = Field(20, description="realisations (0: skip)")
    mass_spread: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = Field(
        0.1, description="relative +- spread of every link mass"
    )
    seed: NonNegativeInt = Field(100, description="root seed of the realisations")
