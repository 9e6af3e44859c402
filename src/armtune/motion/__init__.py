"""Reference motions: minimum-jerk via-point splines, point-to-point moves and Cartesian paths.

The :class:`Trajectory` container (:mod:`~armtune.motion.trajectory`), the joint-space builders
(:mod:`~armtune.motion.splines`), the Cartesian ones (:mod:`~armtune.motion.cartesian`), CSV files
(:mod:`~armtune.motion.recorded`) and the ``[motion]`` kinds of a config file
(:mod:`~armtune.motion.kinds`).

A computed-torque controller feeds the reference acceleration forward, so a reference must be smooth
well beyond its position: the splines are the classical optimal interpolants of odd degree (see
:mod:`~armtune.motion.splines`), sampled on a fixed grid with the continuous curve kept, so that any
step size can be had later.

Motions of one's own: :meth:`Trajectory.from_arrays` and :meth:`Trajectory.from_function` (samples or
a closed form), :func:`sinusoid` (per joint, may start in motion), via points with boundary
velocities, :func:`cartesian_shape` (a circle, line or figure-eight of the flange relative to the start
pose, tool orientation held, by multi-start IK, with its worst flange error) and :func:`from_csv`.

Every builder returns a :class:`Trajectory` with time-major arrays ``t`` (T,), ``q``, ``qd``, ``qdd``,
``jerk`` (T, n). :func:`paper_circle` is the reference motion of the paper (and of the authors' MATLAB
code): a Cartesian loop over 10 s, tool pointing down, solved by inverse kinematics into via points.
"""

from armtune.motion.cartesian import (
    SHAPES,
    cartesian_path,
    cartesian_shape,
    ik_via_points,
    paper_circle,
    paper_circle_poses,
    shape_poses,
)
from armtune.motion.kinds import (
    DEFAULT_KIND,
    CartesianMotion,
    CsvMotion,
    JointViaMotion,
    Motion,
    MotionSpec,
    PaperCircleMotion,
    SinusoidMotion,
    kinds,
)
from armtune.motion.recorded import from_csv
from armtune.motion.splines import minimum_jerk_move, sinusoid, via_point_spline
from armtune.motion.trajectory import Trajectory

__all__ = [
    "DEFAULT_KIND",
    "SHAPES",
    "CartesianMotion",
    "CsvMotion",
    "JointViaMotion",
    "Motion",
    "MotionSpec",
    "PaperCircleMotion",
    "SinusoidMotion",
    "Trajectory",
    "cartesian_path",
    "cartesian_shape",
    "from_csv",
    "ik_via_points",
    "kinds",
    "minimum_jerk_move",
    "paper_circle",
    "paper_circle_poses",
    "shape_poses",
    "sinusoid",
    "via_point_spline",
]
