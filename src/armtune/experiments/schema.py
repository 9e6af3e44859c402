"""The TOML schema of experiment configurations: the common part of every file and one-line messages.

A user's file is nested by topic (``[robot]``, ``[motion]``, ``[optimizer]``, ...), may leave sections
out (defaults are the paper's budget), holds paths relative to itself, and fails with one line naming
the field, its value and what is allowed (``config my.toml: optimizer.population = 0: must be an
integer >= 4``). Each experiment declares its file as one pydantic model derived from
:class:`ExperimentConfigFile` (``experiment``, ``budget``, ``[output]``; its id in ``EXPERIMENT``),
for an arm experiment :class:`ArmExperimentConfig` (the scenario's sections) or
:class:`ControlledExperimentConfig` (and ``[controller]``, ``[fuzzy]``). The models are strict and
forbid unknown fields (:class:`armtune.sections.Section`). A path given for a robot or a rule table is
resolved against the config file's folder (``base_dir`` in the validation context) and stored absolute,
so a resolved config (``config.toml`` in a results folder) runs from anywhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator

from armtune.errors import ConfigError
from armtune.experiments.table1 import EARLIER, Table1Config
from armtune.sections import NonNegativeInt, PositiveInt, Section, describe_error, format_value
from armtune.sim.scenario import ScenarioConfig, SimulationSection
from armtune.sim.sensing import REALISTIC
from armtune.tuning.sections import ControllerSection, FuzzySection

C = TypeVar("C", bound="ExperimentConfigFile")
S = TypeVar("S", bound=Section)

_T1 = Table1Config()

#: Keys that moved, with where they live now (an old file names the new place in its error).
MOVED = {("motion", "dt"): "[simulation] dt"}


# --- sections -------------------------------------------------------------------------------
class OutputSection(Section):
    """What the run writes besides tables and metrics (no effect on the numbers)."""

    figures: bool = Field(True, description="write the figures")
    svg: bool = Field(True, description="write each figure as SVG beside the PNG")


def _allowed(field: str) -> Sequence[str]:
    from armtune.optim import algorithm_names
    from armtune.optim.problem import HANDLING_NAMES
    from armtune.problems import engineering_names

    return {"algorithms": algorithm_names, "problems": engineering_names}.get(field, lambda: HANDLING_NAMES)()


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

    @field_validator("algorithms", "problems", "handling")
    @classmethod
    def _members(cls, value: list[str], info: ValidationInfo) -> list[str]:
        return _unique_members(value, _allowed(str(info.field_name)))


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


def in_process() -> Any:
    """The ``execution`` field of an experiment whose tasks run in this process by default."""
    return Field(
        default_factory=lambda: ExecutionSection(workers=1),
        description="1: tasks run in this process, the kernel's threads use the cores",
    )


# --- whole files ----------------------------------------------------------------------------
class ExperimentConfigFile(Section):
    """Common part of every experiment file: which experiment (versioned id) and a budget label."""

    #: The versioned id this model is the file of (the default of ``experiment``, and the only value
    #: it takes besides :attr:`EARLIER`); empty in the common part.
    EXPERIMENT: ClassVar[str] = ""
    #: Earlier ids of the same experiment the model still accepts.
    EARLIER: ClassVar[tuple[str, ...]] = ()
    #: One line for tables and reports, and what the experiment reproduces (of the paper).
    TITLE: ClassVar[str] = ""
    OUTPUTS: ClassVar[str] = ""
    #: Sections that do not change the reported numbers (left out of a run's identity).
    NEUTRAL: ClassVar[tuple[str, ...]] = ("budget", "output", "execution")

    experiment: str = Field(description="versioned experiment id")
    budget: str = Field("custom", description="budget label: 'quick', 'full' or your own")
    output: OutputSection = Field(default_factory=OutputSection)

    @model_validator(mode="before")
    @classmethod
    def _default_id(cls, data: Any) -> Any:
        if cls.EXPERIMENT and isinstance(data, Mapping) and "experiment" not in data:
            return {"experiment": cls.EXPERIMENT, **data}
        return data

    @field_validator("experiment")
    @classmethod
    def _id(cls, value: str) -> str:
        if cls.EXPERIMENT and value not in (cls.EXPERIMENT, *cls.EARLIER):
            raise ValueError(f"must be {cls.EXPERIMENT!r} for this schema")
        return value

    def check(self) -> None:
        """Checks across fields beyond the schema's (raise :class:`ConfigError`); none by default."""

    def override(self: C, changes: Mapping[str, Any]) -> C:
        """A copy with nested ``changes`` (``{"optimizer": {"population": 6}}``), validated again."""
        return type(self).model_validate(merge(self.model_dump(), changes))

    def identity(self) -> dict[str, Any]:
        """The fields that determine the numbers (a resumed run must match them)."""
        return self.model_dump(exclude=set(self.NEUTRAL))

    @property
    def extra_formats(self) -> tuple[str, ...]:
        return ("svg",) if self.output.svg else ()

    def seeds(self) -> dict[str, int]:
        """Every seed of the run, by name."""
        raise NotImplementedError


class ArmExperimentConfig(ScenarioConfig, ExperimentConfigFile):
    """An arm experiment's file: the common part and the scenario's sections, before its own."""


class ControlledExperimentConfig(ArmExperimentConfig):
    """An arm experiment of Table 4's controllers: ``[controller]`` (the PD law) and ``[fuzzy]``."""

    controller: ControllerSection = Field(default_factory=ControllerSection)
    fuzzy: FuzzySection = Field(default_factory=FuzzySection)


class RealisticLoopConfig(ControlledExperimentConfig):
    """An experiment of Table 4's controllers on the realistic loop
    (:data:`~armtune.sim.sensing.REALISTIC` by default)."""

    simulation: SimulationSection = Field(default_factory=lambda: SimulationSection(sensing=REALISTIC))


class Table1ConfigFile(ExperimentConfigFile):
    """``table1``: the optimiser benchmark."""

    EXPERIMENT = _T1.experiment
    TITLE = "Table 1: I-DBO against DBO, GWO, BKA and baselines on four engineering problems"
    OUTPUTS = "Table 1, Figs. 3-5"
    EARLIER = tuple(EARLIER)

    benchmark: BenchmarkSection = Field(default_factory=BenchmarkSection)
    execution: ExecutionSection = Field(default_factory=ExecutionSection)

    def check(self) -> None:
        self.to_config()

    def to_config(self) -> Table1Config:
        """Table 1's own config (its runner's arguments)."""
        b = {k: tuple(v) if isinstance(v, list) else v for k, v in self.benchmark.model_dump().items()}
        return Table1Config(**b, experiment=self.experiment)

    def seeds(self) -> dict[str, int]:
        return {"seed": self.benchmark.seed}


# --- validation and messages ----------------------------------------------------------------
def validate(model: type[S], data: Mapping[str, Any], source: str, base_dir: Path | None) -> S:
    """Validate ``data`` against ``model``; the first problem becomes a one-line :class:`ConfigError`.

    ``model`` is an experiment's config model or any :class:`~armtune.sections.Section`; ``data`` the
    parsed TOML; ``source`` how the message names the file (``"my.toml"``); ``base_dir`` the folder
    relative paths in it are resolved against.
    """
    for (section, key), where in MOVED.items():
        table = data.get(section)
        if isinstance(table, Mapping) and key in table:
            raise ConfigError(
                f"config {source}: {section}.{key} = {format_value(table[key])}: moved to {where}"
            )
    try:
        cfg = model.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        more = ""
        if len(errors) > 1:
            more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise ConfigError(f"config {source}: {describe_error(model, errors[0])}{more}") from None
    try:
        if isinstance(cfg, ExperimentConfigFile):
            cfg.check()
    except ConfigError as exc:
        raise ConfigError(f"config {source}: {exc}") from None
    return cfg


def merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over``'s keys, tables merged key by key; a table of another ``kind`` (another
    motion) replaces the base's whole."""
    out = dict(base)
    for k, v in over.items():
        old = out.get(k)
        deep = isinstance(v, Mapping) and isinstance(old, Mapping)
        out[k] = merge(old, v) if deep and old.get("kind") == v.get("kind", old.get("kind")) else v
    return out


__all__ = ["MOVED", "ArmExperimentConfig", "ControlledExperimentConfig", "ExperimentConfigFile", "merge"]
__all__ += ["Table1ConfigFile", "describe_error", "format_value", "in_process", "validate"]
