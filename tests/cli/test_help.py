"""Every bracket a command's help text holds (a unit, a config section) shows in its ``--help``."""

import inspect
import re

import pytest
import typer
from typer.testing import CliRunner

from armtune.cli import app

BRACKET = re.compile(r"\[[a-z][^\[\]]*\]")


def _commands(typer_app: typer.Typer, prefix: tuple[str, ...] = ()):
    for cmd in typer_app.registered_commands:
        yield (*prefix, cmd.name or cmd.callback.__name__.replace("_", "-")), cmd
    for group in typer_app.registered_groups:
        yield from _commands(group.typer_instance, (*prefix, group.name))


def _bracketed(cmd) -> set[str]:
    texts = [inspect.getdoc(cmd.callback) or ""]
    for param in inspect.signature(cmd.callback).parameters.values():
        for info in (param.default, *getattr(param.annotation, "__metadata__", ())):
            if isinstance(info, typer.models.ParameterInfo) and info.help:
                texts.append(info.help)
    return {m for t in texts for m in BRACKET.findall(t.replace("\\[", "["))}


CASES = [(words, sorted(_bracketed(cmd))) for words, cmd in _commands(app) if _bracketed(cmd)]


def test_the_commands_write_units_in_brackets():
    names = {" ".join(words) for words, _ in CASES}
    assert {"simulate", "tune", "stability"} <= names


@pytest.mark.parametrize(("words", "brackets"), CASES, ids=[" ".join(w) for w, _ in CASES])
def test_help_shows_every_bracket(words, brackets):
    out = CliRunner().invoke(app, [*words, "--help"], env={"COLUMNS": "400"}, terminal_width=400)
    assert out.exit_code == 0, out.output
    text = " ".join(out.output.split())
    for bracket in brackets:
        assert " ".join(bracket.split()) in text, (words, bracket)
    assert "\\[" not in text
