"""Command-line options declared once and shared by several commands, as one parameter each.

A group is a dataclass whose fields are the options: each field's type is the option's and its
default the ``typer.Option``. A command takes the group as one parameter whose default is
:class:`OptionGroup` of the dataclass; :func:`expand_groups` puts the fields in its place in the
signature Typer reads (so the help lists them there) and calls the command with an instance built
from their values.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import typing
from collections.abc import Callable
from typing import Any, TypeVar

import typer

F = TypeVar("F", bound=Callable[..., Any])


def unset_option(help: str, *flags: str) -> Any:
    """A ``typer.Option`` that is None unless given (the command then takes its default from a
    schema or a file), listed without a default; ``flags`` are its names when not the parameter's."""
    return typer.Option(None, *flags, help=help, show_default=False)


@dataclasses.dataclass(frozen=True)
class OptionGroup:
    """The options of the dataclass ``of``, as one command parameter (see the module notes)."""

    of: type

    def options(self) -> list[tuple[str, Any, Any]]:
        """``(name, type, typer.Option)`` of every field, in order."""
        hints = typing.get_type_hints(self.of)
        return [(f.name, hints[f.name], f.default) for f in dataclasses.fields(self.of)]


def expand_groups(func: F) -> F:
    """``func`` with each parameter whose default is an :class:`OptionGroup` replaced by its options."""
    sig = inspect.signature(func)
    params: list[inspect.Parameter] = []
    annotations = dict(func.__annotations__)
    groups: dict[str, tuple[type, list[str]]] = {}
    for p in sig.parameters.values():
        if not isinstance(p.default, OptionGroup):
            params.append(p)
            continue
        options = p.default.options()
        groups[p.name] = (p.default.of, [name for name, _, _ in options])
        del annotations[p.name]
        for name, kind, option in options:
            params.append(inspect.Parameter(name, p.kind, default=option, annotation=kind))
            annotations[name] = kind

    @functools.wraps(func)
    def wrapper(**kwargs: Any) -> Any:
        for name, (of, keys) in groups.items():
            kwargs[name] = of(**{key: kwargs.pop(key) for key in keys})
        return func(**kwargs)

    wrapper.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    wrapper.__annotations__ = annotations
    return wrapper  # type: ignore[return-value]
