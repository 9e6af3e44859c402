"""``armtune info`` and ``armtune demo``: the installation and a first simulation."""

from __future__ import annotations

import typer
from rich.table import Table

from armtune._io import DEPENDENCIES, REFERENCE_PACKAGES, atomic_write_json, runtime_versions
from armtune.cli.app import app, console, handle_errors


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
    for name, version in runtime_versions(DEPENDENCIES + REFERENCE_PACKAGES).items():
        versions.add_row(name, version)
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
    from pathlib import Path

    import numpy as np

    from armtune.control import ComputedTorquePD
    from armtune.disturbances import make_disturbance
    from armtune.motion import paper_circle
    from armtune.robot import xarm6
    from armtune.sim import simulate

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
    atomic_write_json(folder / "metrics.json", {"status": result.status[0], "joints": rows})
    console.print(f"status: {result.status[0]}; plot: {plot}")
