"""The building blocks of configuration sections: a strict, frozen pydantic model and its field types.

Every table of a config file (``[robot]``, ``[motion]``, ``[optimizer]``, ...) is a :class:`Section`:
strict types (``30.0`` is not an integer, ``"30"`` not a number; an integer is a valid number),
unknown keys forbidden, immutable. Sections are declared where what they configure lives (the motion
kinds in :mod:`armtune.motion.kinds`, the scenario in :mod:`armtune.sim.scenario`, each experiment's own in
its module); :mod:`armtune.config_files` reads them from TOML with one-line messages. A field typed as a
section and given no default takes that section's defaults (``optimizer: OptimizerSection``).

A path given in a section (a URDF file, a rule table) is resolved against the folder of the config
file (``base_dir`` in the validation context) and stored absolute.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo

PositiveInt = Annotated[int, Field(ge=1)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Fraction = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]


def _default_sections(model: type[Section]) -> None:
    """Give each field of ``model`` typed as a section and without a default that section's defaults,
    once its annotations are resolved (at its definition, or when a forward reference is)."""
    if not getattr(model, "__pydantic_fields_complete__", True):
        return
    bare = [f for f in model.model_fields.values() if f.is_required() and _is_section(f.annotation)]
    for f in bare:
        f.default_factory = f.annotation
    if bare:
        model.model_rebuild(force=True)


def _is_section(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, Section)


class Section(BaseModel):
    """A table of a config file: strict types, no unknown keys, immutable; a field typed as a section
    and given no default defaults to that section's defaults."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    @classmethod
    def __pydantic_on_complete__(cls) -> None:
        _default_sections(cls)

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        _default_sections(cls)

    def check(self) -> None:
        """Checks across fields beyond the schema's (raise :class:`~armtune.errors.ConfigError`); none
        by default."""


def one_of(value: str, allowed: Sequence[str], what: str = "") -> str:
    """``value`` if it is in ``allowed``, else a ValueError listing them (for field validators)."""
    if value not in allowed:
        raise ValueError(f"must be one of {', '.join(repr(a) for a in allowed)}{what}")
    return value


def members(values: list[Any], allowed: Sequence[Any] | None = None) -> list[Any]:
    """``values`` if each is in ``allowed`` (None: anything) and none repeats, else a ValueError naming
    the unknown ones and what is allowed, or the repetition (for field validators of list fields)."""
    unknown = [v for v in values if allowed is not None and v not in allowed]
    if unknown:
        allowed_text = ", ".join(map(str, allowed or ()))
        raise ValueError(f"unknown {', '.join(repr(v) for v in unknown)}; allowed: {allowed_text}")
    if len(set(values)) != len(values):
        raise ValueError("has duplicates")
    return values


def resolve_file(value: str, info: ValidationInfo, kind: str, suffixes: tuple[str, ...]) -> str:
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


#: The tagged unions of the config models, by field name: ``{"motion": kinds}``, a function that
#: returns ``{tag: model}`` (registered by :mod:`armtune.motion.kinds`), so that an error inside
#: ``[motion]`` names the motion's own fields.
TAGGED: dict[str, Callable[[], Mapping[str, type[BaseModel]]]] = {}


def _kinds(field: Any) -> Mapping[str, type[BaseModel]]:
    found = TAGGED.get(str(field))
    return found() if found is not None else {}


def _untag(parts: Sequence[Any]) -> list[Any]:
    """The location without the tags of tagged unions (``motion.paper_circle.n_via`` -> ``motion.n_via``)."""
    return [p for i, p in enumerate(parts) if not (i > 0 and p in _kinds(parts[i - 1]))]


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
    for i, p in enumerate(parts):
        if isinstance(p, int):
            return None
        if i > 0 and p in _kinds(parts[i - 1]):
            model = _kinds(parts[i - 1])[p]
            continue
        field = model.model_fields.get(str(p))
        ann = getattr(field, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            if i + 1 < len(parts) and parts[i + 1] in _kinds(p):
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
        allowed = ", ".join(repr(k) for k in _kinds(raw[-1]))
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
    "Fraction",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PositiveFloat",
    "PositiveInt",
    "Section",
    "describe_error",
    "format_value",
    "members",
    "one_of",
    "resolve_file",
]
