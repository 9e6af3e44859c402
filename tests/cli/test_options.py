from dataclasses import dataclass

import typer
from typer.testing import CliRunner

from armtune.cli.options import OptionGroup, expand_groups, unset_option


@dataclass(frozen=True)
class _Pair:
    left: int = typer.Option(1, "--left", help="The left one.")
    right: str = typer.Option("r", "--right", help="The right one.")


def _app(seen: dict) -> typer.Typer:
    app = typer.Typer()

    @app.command()
    @expand_groups
    def cmd(first: str = typer.Option("a"), pair: _Pair = OptionGroup(_Pair), last: bool = False) -> None:
        seen.update(first=first, pair=pair, last=last)

    return app


def test_a_group_reaches_the_command_as_one_instance_of_its_dataclass():
    seen: dict = {}
    res = CliRunner().invoke(_app(seen), ["--left", "7", "--last"])
    assert res.exit_code == 0, res.output
    assert seen == {"first": "a", "pair": _Pair(left=7, right="r"), "last": True}


def test_the_help_lists_the_group_s_options_where_the_parameter_stands():
    res = CliRunner().invoke(_app({}), ["--help"], env={"COLUMNS": "200"})
    text = res.output
    assert text.index("--first") < text.index("--left") < text.index("--right") < text.index("--last")
    assert "The left one." in text and "--pair" not in text


def test_an_unset_option_is_none_unless_given_and_shows_no_default():
    seen: dict = {}
    app = typer.Typer()

    @app.command()
    def cmd(size: int = unset_option("The size in metres.", "--size", "-s"), other: int = 3) -> None:
        seen.update(size=size)

    assert CliRunner().invoke(app, []).exit_code == 0 and seen == {"size": None}
    assert CliRunner().invoke(app, ["-s", "4"]).exit_code == 0 and seen == {"size": 4}
    text = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "200"}).output
    assert "The size in metres." in text and "[default: 3]" in text and "default: None" not in text
