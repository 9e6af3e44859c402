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


@app.command()
@handle_errors
def demo(
    out: str = typer.Option("results/demo", "--out", help="Folder for the tracking plot and metrics."),
    kp: float = typer.Option(100.0, help="Proportional gain of computed-torque PD [1/s^2]."),
    kd: float = typer.Option(20.0, help="Derivative gain [1/s]."),
    disturbance: str = typer.Option("paper", help="Disturbance preset: paper or none."),
    seed: int = typer.Option(0, help="Seed of the disturbance draw."),
) -> None:
    """Simulate the xArm6 following the paper's circle under computed-torque PD; write a tracking plot."""
    import json
    from pathlib import Path

    import numpy as np

    from armtune.controllers import ComputedTorquePD
    from armtune.disturbances import make_disturbance
    from armtune.robot import xarm6
    from armtune.sim import simulate
    from armtune.trajectories import paper_circle

    robot = xarm6()
    with console.status("building the reference (IK through the circle) and compiling the kernel..."):
        motion = paper_circle(robot)
        dist = make_disturbance(
            disturbance, T=len(motion.t), n=robot.n, dt=motion.dt, rng=np.random.default_rng(seed)
        )
        result = simulate(robot, motion, ComputedTorquePD(kp=kp, kd=kd), disturbance=dist, seed=seed)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    plot = result.plot(folder / "tracking.png")
    table = Table(
        title=f"xArm6, paper circle, computed-torque PD (Kp={kp:g}, Kd={kd:g}), {disturbance} disturbance"
    )
    table.add_column("joint")
    for name in ("IAE [rad s]", "ISE [rad^2 s]", "IAE_sum [rad]", "max |e| [rad]"):
        table.add_column(name, justify="right")
    rows = {}
    for j in range(robot.n):
        values = [result.metrics[m][0, j] for m in ("IAE", "ISE", "IAE_sum", "max_abs_error")]
        rows[robot.joint_names[j]] = dict(
            zip(("IAE", "ISE", "IAE_sum", "max_abs_error"), values, strict=True)
        )
        table.add_row(robot.joint_names[j], *(f"{v:.4g}" for v in values))
    totals = [result.metric(m)[0] for m in ("IAE", "ISE", "IAE_sum", "max_abs_error")]
    table.add_row("total", *(f"{v:.4g}" for v in totals))
    console.print(table)
    (folder / "metrics.json").write_text(json.dumps({"status": result.status[0], "joints": rows}, indent=2))
    console.print(f"status: {result.status[0]}; plot: {plot}")


if __name__ == "__main__":  # pragma: no cover
    app()
