"""``armtune fuzzy-file``: a fuzzy system from one file format to another (.fis, .fll, .toml, .csv)."""

from __future__ import annotations

import typer

from armtune.cli.app import app, console, handle_errors


@app.command("fuzzy-file")
@handle_errors
def fuzzy_file(
    source: str = typer.Argument(
        ..., help="A shipped rule table (critical, overdamped) or a .toml/.csv/.fis/.fll file."
    ),
    out: str = typer.Argument(..., help="The file to write: .fis (MATLAB), .fll (fuzzylite), .toml or .csv."),
) -> None:
    """Write a fuzzy system in another format: MATLAB .fis, fuzzylite .fll, armtune's TOML or CSV."""
    from armtune.control.fuzzy_files import convert

    path = convert(source, out)
    console.print(f"wrote {path}", highlight=False, soft_wrap=True)
