"""The simulator's options, declared once: the ``[simulation]`` section of a config file.

:class:`SimulationSection` is the one declaration of every option of the closed loop (its default, its
bounds, its description). A config file's ``[simulation]`` table validates into it, a
:class:`~armtune.sim.scenario.Scenario` holds one, and :func:`armtune.simulate` builds one from its
keywords (:meth:`SimulationSection.resolve`); the validated request (:mod:`armtune.sim.request`)
carries it to both engines. Adding an option is adding one field here (and reading it where it acts).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator

from armtune.errors import SimulationError
from armtune.sections import PositiveFloat, Section, describe_error, one_of
from armtune.sim.sensing import Sensing

#: The plant integrators and their codes in the compiled kernel.
INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1, "rk4_sdirk2": 2}


class SimulationSection(Section):
    """The fixed-step closed loop."""

    dt: PositiveFloat = Field(1e-3, description="control period and integration step [s]")
    integrator: str = Field("rk4", description="'rk4', 'rk4_sdirk2' or 'semi_implicit_euler'")
    substeps: Annotated[int, Field(ge=1, le=1000)] = Field(
        1, description="integration steps per control period"
    )
    friction_velocity: PositiveFloat = Field(
        0.01, description="velocity scale of the smoothed Coulomb friction [rad/s]"
    )
    error_bound: PositiveFloat = Field(
        3.141592653589793, description="a candidate whose tracking error exceeds this is stopped [rad]"
    )
    limit_margin: PositiveFloat = Field(
        0.1, description="a candidate beyond its joint limits by more than this is stopped [rad]"
    )
    sensing: Sensing = Field(
        default_factory=Sensing,
        description="the realistic loop ([simulation.sensing]: velocity estimate, delay, actuator lag, "
        "torque-rate limit; all off by default)",
    )
    step_check: Literal["error", "warn", "off"] = Field(
        "error",
        description="dt too coarse for the fastest closed-loop mode: 'error', 'warn' (run, mark) or 'off'",
    )

    #: Fields that do not change the simulated numbers (left out of a scenario's fingerprint).
    SCENARIO_ONLY: ClassVar[tuple[str, ...]] = ("dt", "step_check")

    @field_validator("integrator")
    @classmethod
    def _integrator(cls, value: str) -> str:
        return one_of(value, tuple(INTEGRATORS))

    @field_validator("sensing", mode="before")
    @classmethod
    def _sensing(cls, value: Any) -> Sensing:
        if isinstance(value, Sensing):
            return value
        allowed = [f.name for f in dataclasses.fields(Sensing)]
        if not isinstance(value, Mapping):
            raise ValueError(f"must be a table ([simulation.sensing] with keys {', '.join(allowed)})")
        unknown = [k for k in value if k not in allowed]
        if unknown:
            raise ValueError(f"unknown field {unknown[0]!r}; allowed: {', '.join(allowed)}")
        try:
            return Sensing(**value)
        except SimulationError as exc:
            raise ValueError(str(exc)) from None

    def simulate_options(self) -> dict[str, Any]:
        """The options that determine the simulated numbers (all fields but :attr:`SCENARIO_ONLY`)."""
        return {k: getattr(self, k) for k in type(self).model_fields if k not in self.SCENARIO_ONLY}

    @classmethod
    def resolve(
        cls, dt: float, options: SimulationSection | None = None, changes: Mapping[str, Any] | None = None
    ) -> SimulationSection:
        """The options of a run at step ``dt`` [s]: ``options`` (default: the defaults) with ``changes``.

        Raises
        ------
        SimulationError
            One line naming the option, its value and what is allowed (``substeps = 0: must be an
            integer >= 1``), or an unknown option.
        """
        changes = dict(changes or {})
        if options is not None and not changes:
            return options
        if "sensing" in changes and changes["sensing"] is None:
            changes["sensing"] = Sensing()
        if "sensing" in changes and not isinstance(changes["sensing"], Sensing):
            raise SimulationError(f"sensing must be a Sensing, got {type(changes['sensing']).__name__}")
        unknown = [k for k in changes if k not in cls.model_fields or k == "dt"]
        if unknown:
            allowed = ", ".join(k for k in cls.model_fields if k != "dt")
            raise SimulationError(f"unknown simulation option {unknown[0]!r}; allowed: {allowed}")
        base = {"dt": float(dt)} if options is None else dict(options)
        changes = {k: v.item() if isinstance(v, np.generic) else v for k, v in changes.items()}
        try:
            return cls.model_validate({**base, **changes})
        except ValidationError as exc:
            raise SimulationError(describe_error(cls, exc.errors()[0])) from None


__all__ = ["INTEGRATORS", "SimulationSection"]
