"""The TOML schema of experiment configurations: the common part of every file and one-line messages.

A user's file is nested by topic (``[robot]``, ``[motion]``, ``[optimizer]``, ...), may leave sections
out (defaults are the paper's budget), holds paths relative to itself, and must fail with one line
that names the field, its value and what is allowed (``config my.toml: optimizer.population = 0:
must be an integer >= 4``). Each experiment declares its file as one pydantic model, the source of
truth for its fields and defaults: :class:`ExperimentConfigFile` (``experiment``, ``budget``,
``[output]``) plus, for the arm experiments, the scenario's sections
(:class:`~armtune.sim.scenario.ScenarioConfig`) and its own (``Table4Config`` in
:mod:`~armtune.experiments.table4`, ``ILCConfig`` in :mod:`~armtune.experiments.ilc`). The models
are strict (``30.0`` is not an integer, ``"30"`` not a number; an integer is a valid number) and
forbid unknown fields (:class:`armtune.sections.Section`).

A path given for a robot (a URDF file) or a rule table (a TOML or CSV file) is resolved against the
folder of the config file (``base_dir`` in the validation context) and stored absolute, so a
resolved config (``config.toml`` in a results folder) runs from anywhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import BaseModel, Field, ValidationError, field_validator

from armtune.errors import ConfigError
from armtune.experiments.table1 import Table1Config
from armtune.sections import NonNegativeInt, PositiveInt, Section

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

    def check(self) -> None:
        """Checks across fields beyond the schema's (raise :class:`ConfigError`); none by default."""

    def override(self: C, changes: Mapping[str, Any]) -> C:
        """A copy with nested ``changes`` (``{"optimizer": {"population": 6}}``), validated again."""
        return type(self).model_validate(_merge(self.model_dump(), changes))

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

    def check(self) -> None:
        self.to_config()

    def to_config(self) -> Table1Config:
        """Table 1's own config (its runner's arguments)."""
        b = self.benchmark
        return Table1Config(
            runs=b.runs,
            evals=b.evals,
            seed=b.seed,
            algorithms=tuple(b.algorithms),
            problems=tuple(b.problems),
            handling=tuple(b.handling),
            pop_size=b.pop_size,
            experiment=self.experiment,
        )

    def seeds(self) -> dict[str, int]:
        return {"seed": self.benchmark.seed}


# --- validation and messages ----------------------------------------------------------------
def validate(model: type[S], data: Mapping[str, Any], source: str, base_dir: Path | None) -> S:
    """Validate ``data`` against ``model``; the first problem becomes a one-line :class:`ConfigError`.

    Parameters
    ----------
    model : type
        An experiment's config model, or any :class:`~armtune.sections.Section` (a ``ScenarioConfig``).
    data : dict
        The parsed TOML.
    source : str
        How the message names the file (``"my.toml"``, ``"table4 (quick)"``).
    base_dir : Path, optional
        Folder that relative paths in the file are resolved against.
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


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
    return out


def _untag(parts: Sequence[Any]) -> list[Any]:
    """The location without the tags of tagged unions (``motion.paper_circle.n_via`` -> ``motion.n_via``)."""
    from armtune.motion.kinds import kinds

    return [p for i, p in enumerate(parts) if not (i > 0 and parts[i - 1] == "motion" and p in kinds())]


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
    from armtune.motion.kinds import kinds

    for i, p in enumerate(parts):
        if isinstance(p, int):
            return None
        if i > 0 and parts[i - 1] == "motion" and p in kinds():
            model = kinds()[p]
            continue
        field = model.model_fields.get(str(p))
        ann = getattr(field, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            if p == "motion" and i + 1 < len(parts) and parts[i + 1] in kinds():
                continue  # a union of kinds: the tag that follows picks the class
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
    raw = list(err["loc"])
    parts = _untag(raw)
    loc, kind, ctx = _loc(parts), err["type"], err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        return f"{loc}: missing"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        from armtune.motion.kinds import kinds

        allowed = ", ".join(repr(k) for k in kinds())
        if kind == "union_tag_not_found":
            return f"{loc} = {format_value(value)}: must be a table ([{loc}] with kind = one of {allowed})"
        return f"{loc}.kind = {format_value(ctx.get('tag'))}: must be one of {allowed}"
    if kind == "extra_forbidden":
        section = _section_at(model, raw[:-1])
        allowed = ", ".join(section.model_fields) if section is not None else ""
        return f"{loc} = {format_value(value)}: unknown field" + (f"; allowed: {allowed}" if allowed else "")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        section = _section_at(model, raw)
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
        what = f"must be {_field_type(model, raw)} {op} {ctx.get(key)}"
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
    "MOVED",
    "ExperimentConfigFile",
    "Table1ConfigFile",
    "describe_error",
    "format_value",
    "validate",
]
