"""``armtune report`` and ``armtune animate``: views of a results folder."""

from __future__ import annotations

import typer

from armtune.cli.app import app, console, handle_errors


@app.command()
@handle_errors
def report(
    results_dir: str = typer.Argument(..., help="A results folder: one experiment's, or a reproduce run's."),
    out: str = typer.Option("", "--out", help="Where to write the page (default RESULTS_DIR/report.html)."),
) -> None:
    """Build one HTML page (tables, paper-vs-ours, config, 3D view; figures linked) that opens offline."""
    from armtune.results.report import build_report

    page = build_report(results_dir, out=out or None)
    console.print(str(page), highlight=False, soft_wrap=True)


@app.command()
@handle_errors
def animate(
    results_dir: str = typer.Argument(..., help="A table4 results folder (series.npz, config.toml)."),
    run: str = typer.Option("DBO-fuzzy-PD", "--run", help="Which run: PD, fuzzy-PD or DBO-fuzzy-PD."),
    out: str = typer.Option("", "--out", help="A .gif or .mp4 file (default RESULTS_DIR/animation.gif)."),
    fps: float = typer.Option(15.0, "--fps", help="Frames per second."),
    stride: int = typer.Option(0, "--stride", help="Samples per frame (0: real-time playback at --fps)."),
    size: int = typer.Option(480, "--size", help="Frame width and height [px]."),
) -> None:
    """Animate the arm of a recorded run (links, desired pose as a ghost, flange path); writes view3d.json."""
    from armtune.results.animate import animate_results

    path = animate_results(results_dir, run=run, out=out or None, fps=fps, stride=stride or None, size=size)
    console.print(str(path), highlight=False, soft_wrap=True)
