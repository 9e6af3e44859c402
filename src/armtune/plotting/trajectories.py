"""Plot a joint reference motion: positions, velocities, accelerations and jerks (the paper's Fig. 8).

Uses matplotlib's object-oriented API on the Agg canvas (no pyplot, no global state), so it runs
headless and is safe to call from worker processes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from armtune.errors import TrajectoryError
from armtune.motion import Trajectory
from armtune.plotting.sim import new_figure, save_figure
from armtune.robot.model import RobotModel

__all__ = ["plot_trajectory"]

_ROWS = (
    ("q", "position [rad]"),
    ("qd", "velocity [rad/s]"),
    ("qdd", "acceleration [rad/s²]"),
    ("jerk", "jerk [rad/s³]"),
)


def plot_trajectory(
    trajectory: Trajectory,
    path: str | Path,
    *,
    robot: RobotModel | None = None,
    joint_labels: Sequence[str] | None = None,
    title: str | None = None,
    dpi: int = 120,
    extra_formats: Sequence[str] = (),
) -> Path:
    """Write a four-panel plot of q, qd, qdd and jerk of every joint against time.

    Parameters
    ----------
    trajectory : Trajectory
        The motion, n joints.
    path : str or Path
        Output file; the format follows the suffix (``.png``, ``.pdf``, ``.svg``). Parent folders are
        created.
    robot : RobotModel, optional
        If given, its joint names label the curves and its velocity limits are drawn as dashed lines.
    joint_labels : sequence of str, length n, optional
        Curve labels; default ``robot.joint_names`` or ``q1..qn``.
    title : str, optional
        Figure title.
    dpi : int
        Resolution of raster formats.
    extra_formats : sequence of str
        Further formats written beside ``path`` (e.g. ``("svg",)``), as
        :func:`armtune.plotting.sim.save_figure` does.

    Returns
    -------
    Path
        The written file.
    """
    n = trajectory.n
    if joint_labels is None:
        joint_labels = robot.joint_names if robot is not None else [f"joint {j + 1}" for j in range(n)]
    if len(joint_labels) != n:
        raise TrajectoryError(f"joint_labels needs {n} names (one per joint), got {len(joint_labels)}")
    if robot is not None and robot.n != n:
        raise TrajectoryError(f"the trajectory has {n} joints but {robot.name} has {robot.n}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = new_figure((8.0, 9.0), len(_ROWS), 1, sharex=True)
    t = trajectory.t
    for ax, (name, ylabel) in zip(axes, _ROWS, strict=True):
        data = getattr(trajectory, name)
        for j in range(n):
            ax.plot(t, data[:, j], lw=1.2, label=str(joint_labels[j]))
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].plot(trajectory.via_times, trajectory.via_points, "k.", ms=4)
    if robot is not None and np.all(np.isfinite(robot.velocity_limit)):
        vmax = float(np.min(robot.velocity_limit))
        for sign in (-1.0, 1.0):
            axes[1].axhline(sign * vmax, color="0.4", ls="--", lw=0.8)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(ncol=min(n, 6), fontsize="small", loc="upper center", bbox_to_anchor=(0.5, 1.35))
    if title:
        fig.suptitle(title)
    return save_figure(fig, out, dpi, extra_formats)
