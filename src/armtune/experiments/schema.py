"""The TOML schema of experiment configurations: the common part of every file and one-line messages.

A user's file is nested by topic (``[robot]``, ``[motion]``, ``[optimizer]``, ...), may leave sections
out (defaults are the paper's budget), holds paths relative to itself, and fails with one line naming
the field, its value and what is allowed (``config my.toml: optimizer.population = 0: must be an
integer >= 4``, :func:`armtune.config_files.validate`). Each experiment declares its file as one
pydantic model derived from :class:`ExperimentConfigFile` (``experiment``, ``budget``, ``[output]``;
its id in ``EXPERIMENT``), for an arm experiment :class:`ArmExperimentConfig` (the scenario's sections)
or :class:`ControlledExperimentConfig` (and ``[controller]``, ``[fuzzy]``). The models are strict and
forbid unknown fields (:class:`armtune.sections.Section`). A path given for a robot or a rule table is
resolved against the config file's folder (``base_dir`` in the validation context) and stored absolute,
so a resolved config (``config.toml`` in a results folder) runs from anywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from operator import attrgetter
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import Field, field_validator, model_validator

from armtune.config_files import merge
from armtune.experiments.table1 import EARLIER, EXPERIMENT_ID, BenchmarkSection, Table1Config
from armtune.sections import Section
from armtune.sim.scenario import ScenarioConfig, SimulationSection
from armtune.sim.sensing import REALISTIC
from armtune.tuning.sections import ControllerSection, FuzzySection

C = TypeVar("C", bound="ExperimentConfigFile")


# --- sections -------------------------------------------------------------------------------
class OutputSection(Section):
    """What the run writes besides tables and metrics (no effect on the numbers)."""

    figures: bool = Field(True, description="write the figures")
    svg: bool = Field(True, description="write each figure as SVG beside the PNG")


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
    #: Every seed of the run: per name, the dotted path of the field that holds it (``"optimizer.seed"``).
    SEEDS: ClassVar[Mapping[str, str]] = {}

    experiment: str = Field(description="versioned experiment id")
    budget: str = Field("custom", description="budget label: 'quick', 'full' or your own")
    output: OutputSection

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
        """Every seed of the run, by name (:attr:`SEEDS`)."""
        return {name: attrgetter(path)(self) for name, path in self.SEEDS.items()}


class ArmExperimentConfig(ScenarioConfig, ExperimentConfigFile):
    """An arm experiment's file: the common part and the scenario's sections, before its own."""

    SEEDS: ClassVar[Mapping[str, str]] = {"disturbance": "disturbance.seed"}
    seeds = ExperimentConfigFile.seeds  # the file's seeds, not ScenarioConfig's (first in the MRO)


class ControlledExperimentConfig(ArmExperimentConfig):
    """An arm experiment of Table 4's controllers: ``[controller]`` (the PD law) and ``[fuzzy]``."""

    controller: ControllerSection
    fuzzy: FuzzySection


class RealisticLoopConfig(ControlledExperimentConfig):
    """An experiment of Table 4's controllers on the realistic loop
    (:data:`~armtune.sim.sensing.REALISTIC` by default)."""

    simulation: SimulationSection = Field(default_factory=lambda: SimulationSection(sensing=REALISTIC))


class Table1ConfigFile(ExperimentConfigFile):
    """``table1``: the optimiser benchmark."""

    EXPERIMENT = EXPERIMENT_ID
    TITLE = "Table 1: I-DBO against DBO, GWO, BKA and baselines on four engineering problems"
    OUTPUTS = "Table 1, Figs. 3-5"
    EARLIER = tuple(EARLIER)
    SEEDS: ClassVar[Mapping[str, str]] = {"seed": "benchmark.seed"}

    benchmark: BenchmarkSection
    execution: ExecutionSection

    def check(self) -> None:
        self.to_config()

    def to_config(self) -> Table1Config:
        """Table 1's own config (its runner's arguments)."""
        return Table1Config(**self.benchmark.model_dump(), experiment=self.experiment)


__all__ = ["ArmExperimentConfig", "ControlledExperimentConfig", "ExperimentConfigFile", "Table1ConfigFile"]
__all__ += ["in_process"]
