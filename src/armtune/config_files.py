"""Config files: TOML read into a section model with one-line errors, and a model written back as TOML.

A file is nested by topic (``[robot]``, ``[motion]``, ``[optimizer]``, ...), may leave sections and
keys out (their defaults apply) and fails with one line naming the file, the field, its value and what
is allowed (``config my.toml: optimizer.population = 0: must be an integer >= 4``):
:func:`read_toml` reads a file, :func:`validate` checks its data against a :class:`~armtune.sections.
Section` model, :func:`merge` lays overrides over it, and :func:`to_toml` writes a validated model back
as TOML with each key's description as its comment, which :func:`validate` accepts again.

A file shipped with a budget holds the full budget's keys and tables of overrides for the smaller
:data:`BUDGETS`, ``[quick]`` and ``[standard]`` (:func:`at_budget`); a user's file holds one budget.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from armtune.errors import ConfigError
from armtune.sections import Section, describe_error, format_value

S = TypeVar("S", bound=Section)

#: Keys that moved, with where they live now (an old file names the new place in its error).
MOVED = {("motion", "dt"): "[simulation] dt"}
#: The budgets of a shipped file, smallest first: ``full`` is its keys, the others its override tables.
BUDGETS = ("quick", "standard", "full")


def read_toml(path: Path, source: str) -> dict[str, Any]:
    """The parsed TOML file at ``path`` (``source`` names it in messages).

    Raises
    ------
    ConfigError
        One line: no such file, a folder, unreadable, or not valid TOML (with the parser's position).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config {source}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"config {source}: is a folder, not a TOML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config {source}: cannot read it ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config {source}: not valid TOML: {exc}") from None


def validate(model: type[S], data: Mapping[str, Any], source: str, base_dir: Path | None) -> S:
    """Validate ``data`` against ``model`` and run its :meth:`~armtune.sections.Section.check`; the
    first problem becomes a one-line :class:`ConfigError`.

    ``data`` is the parsed TOML; ``source`` how the message names the file (``"my.toml"``);
    ``base_dir`` the folder relative paths in it are resolved against (None: the working directory).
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


def check_budget(budget: str) -> None:
    """Raise :class:`ConfigError` unless ``budget`` is one of :data:`BUDGETS`."""
    if budget not in BUDGETS:
        raise ConfigError(f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}")


def at_budget(data: Mapping[str, Any], budget: str) -> dict[str, Any]:
    """A shipped file's keys at ``budget``: its ``[quick]`` or ``[standard]`` table merged over them
    (a file without a ``[standard]`` table runs its quick budget at ``standard``), ``budget`` set."""
    check_budget(budget)
    data = dict(data)
    quick, standard = data.pop("quick", {}), data.pop("standard", None)
    if budget != "full":
        data = merge(data, quick if budget == "quick" or standard is None else standard)
    return {**data, "budget": budget}


def one_budget(data: Mapping[str, Any], source: str) -> None:
    """Raise :class:`ConfigError` if a user's file ``data`` holds a shipped file's override tables."""
    for key in BUDGETS[:-1]:
        if isinstance(data.get(key), dict):
            raise ConfigError(
                f"config {source}: {key} = a table: the [{key}] overrides belong to the shipped files only; "
                "resolve them with 'armtune config show NAME'"
            )


def _comment(model: type[BaseModel], key: str) -> str:
    field = model.model_fields.get(key)
    return f"  # {field.description}" if field is not None and field.description else ""


def to_toml(cfg: Section, header: Sequence[str] = (), last: Sequence[str] = ()) -> str:
    """``cfg`` as TOML that :func:`validate` accepts again: ``header`` as comment lines, the top-level
    keys, then a table per section (the sections named in ``last`` at the end), each under the first
    line of its docstring and each key with its field's description as a comment; an unset optional
    key is shown commented out, an options bundle (a dataclass) as its own sub-table."""
    lines = [f"# {h}" if h else "#" for h in header] + [""]
    model = type(cfg)
    sections: list[tuple[str, BaseModel]] = []
    for key in model.model_fields:
        value = getattr(cfg, key)
        if isinstance(value, BaseModel):
            sections.append((key, value))
        else:
            lines.append(f"{key} = {format_value(value)}{_comment(model, key)}")
    sections.sort(key=lambda item: item[0] in last)
    for key, section in sections:
        doc = (type(section).__doc__ or "").strip().splitlines()
        lines += ["", *(f"# {doc[0]}" for _ in doc[:1]), f"[{key}]"]
        tables = []
        for name in type(section).model_fields:
            value, comment = getattr(section, name), _comment(type(section), name)
            if dataclasses.is_dataclass(value):
                tables.append((name, value))
            elif value is None:
                lines.append(f"# {name} ={comment}")
            elif isinstance(value, dict):
                inline = ", ".join(f"{json.dumps(str(k))} = {format_value(v)}" for k, v in value.items())
                lines.append(f"{name} = {{{inline}}}{comment}")
            else:
                lines.append(f"{name} = {format_value(value)}{comment}")
        for name, value in tables:
            lines += ["", f"[{key}.{name}]{_comment(type(section), name)}"]
            lines += [f"{f.name} = {format_value(getattr(value, f.name))}" for f in dataclasses.fields(value)]
    return "\n".join(lines) + "\n"


__all__ = ["BUDGETS", "MOVED", "at_budget", "check_budget", "merge", "one_budget", "read_toml", "to_toml"]
__all__ += ["validate"]
