"""``armtune validate`` and ``armtune export``: a results folder's tuned controllers on MuJoCo, and out."""

from __future__ import annotations

import typer
from rich.table import Table

from armtune.cli.app import app, console, handle_errors


@app.command()
@handle_errors
def validate(
    results_dir: str = typer.Argument(..., help="An 'armtune tune' folder or a table4 / table4-v2 folder."),
    friction: str = typer.Option(
        "viscous",
        "--friction",
        help="viscous: Coulomb friction 0 in both engines (one friction model); coulomb: kept, as "
        "armtune's smoothed law and MuJoCo's friction loss.",
    ),
) -> None:
    """Run the folder's tuned controllers on MuJoCo (a plant from the arm's URDF) beside armtune's own
    run, disturbance-free; print the per-joint IAE of both and add the table to the report."""
    from armtune.results.validate import AGREEMENT, validate_results

    with console.status("rebuilding the tuned controllers and running them on MuJoCo..."):
        res = validate_results(results_dir, friction=friction)  # type: ignore[arg-type]
    table = Table(title=f"IAE on armtune and on MuJoCo ({res.friction} friction, no disturbance)")
    for col in ("controller", "joint", "armtune [rad s]", "MuJoCo [rad s]", "difference [%]"):
        table.add_column(col, justify="left" if col in ("controller", "joint") else "right")
    for r in res.rows():
        table.add_row(
            r["controller"],
            r["joint"],
            f"{r['IAE_armtune']:.6g}",
            f"{r['IAE_mujoco']:.6g}",
            f"{100 * r['relative_difference']:+.3f}",
        )
    console.print(table)
    verdict = "agree" if res.agree else "do NOT agree"
    console.print(
        f"largest difference {100 * res.worst:.3g} %: the engines {verdict} within {100 * AGREEMENT:g} %; "
        f"written: {', '.join(str(p) for p in res.files.values())}",
        highlight=False,
        soft_wrap=True,
    )
    if res.friction == "viscous" and not res.agree:
        raise typer.Exit(1)


@app.command("export")
@handle_errors
def export_cmd(
    results_dir: str = typer.Argument(..., help="An 'armtune tune' folder or a table4 / table4-v2 folder."),
    fmt: str = typer.Option(..., "--format", help="ros2-control, mujoco or json."),
    out: str = typer.Option("", "--out", help="Target folder (default RESULTS_DIR/export)."),
    stride: int = typer.Option(
        10, "--stride", help="ros2-control: every STRIDE-th sample as a trajectory point."
    ),
) -> None:
    """Write the folder's tuned controllers as a ros2_control joint_trajectory_controller parameter file
    and trajectory, an MJCF with actuators, or JSON (the mapping of each law is in the files)."""
    from armtune.results.export import export_results

    with console.status(f"rebuilding the tuned controllers and writing {fmt}..."):
        files = export_results(results_dir, fmt, out=out or None, stride=stride)
    for f in files:
        console.print(str(f), highlight=False, soft_wrap=True)
