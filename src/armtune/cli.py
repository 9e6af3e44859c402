"""The ``armtune`` command line: thin commands over the library and the experiments.

Every :class:`~armtune.errors.ArmtuneError` becomes one line on stderr and exit status 2; ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from importlib import metadata
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table

from armtune._version import __version__
from armtune.errors import ArmtuneError

app = typer.Typer(
    name="armtune",
    help="Robot-arm trajectory tracking: model, simulate, control and tune (the I-DBO fuzzy-PD paper).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)
_STATE: dict[str, bool] = {"debug": False}

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn library errors into one line and exit status 2 (a traceback only with ``--debug``)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ArmtuneError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            err_console.print("interrupted", highlight=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"armtune {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks instead of one-line errors."),
) -> None:
    """armtune command line."""
    _STATE["debug"] = debug


BACKENDS = (
    "numpy",
    "scipy",
    "pin",
    "numba",
    "matplotlib",
    "pandas",
    "typer",
    "rich",
    "pydantic",
    "cma",
    "mujoco",
    "simpful",
)


@app.command()
@handle_errors
def info() -> None:
    """Print the robot, the installed back-ends and their versions."""
    import numpy as np

    from armtune.robot import fk, xarm6

    robot = xarm6()
    table = Table(title=f"{robot.name}: {robot.n} revolute joints, {robot.total_mass:.3f} kg moving")
    for col in ("joint", "mass [kg]", "limits [deg]", "effort [N m]", "speed [rad/s]"):
        table.add_column(col)
    for i in range(robot.n):
        table.add_row(
            robot.joint_names[i],
            f"{robot.masses[i]:.3f}",
            f"[{np.degrees(robot.lower[i]):.0f}, {np.degrees(robot.upper[i]):.0f}]",
            f"{robot.effort_limit[i]:g}",
            f"{robot.velocity_limit[i]:g}",
        )
    console.print(table)
    p = fk(robot, robot.q_zero)[:3, 3]
    console.print(f"flange at q = 0: ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m")
    console.print(f"source: {robot.source}", soft_wrap=True)
    versions = Table(title="back-ends")
    versions.add_column("package")
    versions.add_column("version")
    versions.add_row("python", sys.version.split()[0])
    versions.add_row("armtune", __version__)
    for name in BACKENDS:
        try:
            versions.add_row(name, metadata.version(name))
        except metadata.PackageNotFoundError:
            versions.add_row(name, "not installed")
    console.print(versions)


if __name__ == "__main__":  # pragma: no cover
    app()
