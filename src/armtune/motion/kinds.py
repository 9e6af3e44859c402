"""The ``[motion]`` section of a scenario: which reference motion, declared as data, built on a robot.

Each kind of motion is one :class:`MotionSpec` subclass: its fields are the keys of ``[motion]``, its
``kind`` literal the value that selects it, its :meth:`~MotionSpec.build` the trajectory. Adding a
kind is adding one class here: :data:`Motion` (the pydantic type of the section) and :func:`kinds`
collect the subclasses when the module loads. A ``[motion]`` table without ``kind`` is the paper's
circle, so the config files written before kinds existed keep loading.

Kinds today:

* ``paper_circle``: the paper's Cartesian loop through inverse kinematics into ``n_via`` via points,
  joined by a minimum-jerk spline (:func:`armtune.motion.cartesian.paper_circle`).
* ``joint_via``: joint-space via points with times, optional boundary velocities
  (:func:`armtune.motion.splines.via_point_spline`).
* ``sinusoid``: a sinusoid per joint about the start pose, may start in motion
  (:func:`armtune.motion.splines.sinusoid`); with no other key a small swing of every joint (0.1 rad
  at 0.5 Hz for 2 s), a first motion for any arm.
* ``cartesian``: a circle, line or figure-eight of the flange relative to the start pose, tool
  orientation held, by multi-start IK (:func:`armtune.motion.cartesian.cartesian_shape`).
* ``csv``: a CSV file of samples or via points (:func:`armtune.motion.recorded.from_csv`).

"The start pose" is the robot's ``ready`` configuration (``[robot] ready`` or the registered arm's),
else the middle of its joint ranges (:attr:`armtune.robot.RobotModel.q_start`).
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, ValidationInfo, field_validator

from armtune.motion.cartesian import cartesian_shape, paper_circle
from armtune.motion.recorded import from_csv
from armtune.motion.splines import sinusoid, via_point_spline
from armtune.motion.trajectory import Trajectory
from armtune.robot.model import RobotModel
from armtune.sections import TAGGED, PositiveFloat, PositiveInt, Section, resolve_file

FloatList = list[Annotated[float, Field(allow_inf_nan=False)]]
NumberOrList = Annotated[float, Field(allow_inf_nan=False)] | FloatList

#: The kind a ``[motion]`` table without a ``kind`` key is.
DEFAULT_KIND = "paper_circle"


class MotionSpec(Section):
    """Base of the motion kinds: a ``kind`` tag and a :meth:`build` onto a robot."""

    kind: str
    #: One line for tables and reports.
    title: ClassVar[str] = ""

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        """The reference motion on ``robot``, sampled every ``dt`` seconds.

        Raises
        ------
        KinematicsError, TrajectoryError
            If the robot cannot do the motion (IK, joint or speed limits).
        """
        raise NotImplementedError

    def fields_text(self) -> str:
        """``motion.key = value, ...`` for every field but ``kind`` (for one-line messages)."""
        return ", ".join(f"motion.{k} = {_toml(v)}" for k, v in self.model_dump().items() if k != "kind")

    def describe(self) -> str:
        """One line: the kind and its fields."""
        fields = ", ".join(f"{k} = {_toml(v)}" for k, v in self.model_dump().items() if k != "kind")
        return f"{self.kind} ({fields})"


def _toml(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


class PaperCircleMotion(MotionSpec):
    """The paper's reference loop through inverse kinematics, joined by a minimum-jerk spline."""

    title: ClassVar[str] = "the paper's circle through IK"
    kind: Literal["paper_circle"] = Field("paper_circle", description="motion kind: 'paper_circle'")
    duration: PositiveFloat = Field(10.0, description="length of the motion, one lap [s]")
    n_via: Annotated[int, Field(ge=3, le=1000)] = Field(
        11, description="via points, first and last at q = 0 (the paper: about 11)"
    )

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        return paper_circle(robot, duration=self.duration, n_via=self.n_via, dt=dt)


class JointViaMotion(MotionSpec):
    """Joint-space via points at given times, joined by the minimum-jerk (or minimum-snap) spline."""

    title: ClassVar[str] = "joint-space via points"
    kind: Literal["joint_via"] = Field("joint_via", description="motion kind: 'joint_via'")
    times: FloatList = Field(description="via-point times, strictly increasing, first usually 0 [s]")
    points: list[FloatList] = Field(description="one row of joint angles per time [rad]")
    relative: bool = Field(False, description="points are offsets from the start pose (ready), not angles")
    start_velocity: FloatList | None = Field(None, description="joint speeds at the first point [rad/s]")
    end_velocity: FloatList | None = Field(None, description="joint speeds at the last point [rad/s]")
    order: Literal[5, 7] = Field(5, description="5: minimum jerk, 7: minimum snap")

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        points = np.asarray(self.points, dtype=float) if self.points else np.zeros((0, robot.n))
        if points.ndim != 2 or points.shape[1] != robot.n:
            raise _shape_error("points", f"rows of {robot.n} joint angles", robot, np.shape(self.points))
        for name in ("start_velocity", "end_velocity"):
            v = getattr(self, name)
            if v is not None and len(v) != robot.n:
                raise _shape_error(name, f"{robot.n} joint speeds", robot, (len(v),))
        if self.relative:
            points = points + robot.q_start
        traj = via_point_spline(
            np.asarray(self.times, dtype=float),
            points,
            order=self.order,
            dt=dt,
            start_velocity=self.start_velocity,
            end_velocity=self.end_velocity,
        )
        traj.check_limits(robot)
        return traj


class SinusoidMotion(MotionSpec):
    """A sinusoid per joint about the start pose: ``q = offset + amplitude sin(2 pi f t + phase)``."""

    title: ClassVar[str] = "a sinusoid per joint"
    kind: Literal["sinusoid"] = Field("sinusoid", description="motion kind: 'sinusoid'")
    duration: PositiveFloat = Field(2.0, description="length of the motion [s]")
    amplitude: NumberOrList = Field(
        0.1, description="swing of each joint (one number or one per joint) [rad]"
    )
    frequency: NumberOrList = Field(0.5, description="frequency of each joint [Hz]")
    phase: NumberOrList = Field(0.0, description="phase of each joint at t = 0 [rad]")
    offset: FloatList | None = Field(
        None, description="centre of each joint's swing [rad]; default the start pose"
    )

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        for name in ("amplitude", "frequency", "phase", "offset"):
            v = getattr(self, name)
            if isinstance(v, list) and len(v) != robot.n:
                raise _shape_error(name, f"one number or {robot.n}", robot, (len(v),))
        offset = robot.q_start if self.offset is None else self.offset
        traj = sinusoid(
            self.amplitude, self.frequency, phase=self.phase, offset=offset, duration=self.duration, dt=dt
        )
        traj.check_limits(robot)
        return traj


class CartesianMotion(MotionSpec):
    """A flange shape relative to the start pose, tool orientation held, solved by multi-start IK.

    Its fields are the arguments of the same names of :func:`~armtune.motion.cartesian.cartesian_shape`,
    which :meth:`build` passes on as they are (``seed`` as an array).
    """

    title: ClassVar[str] = "a Cartesian shape through IK"
    kind: Literal["cartesian"] = Field("cartesian", description="motion kind: 'cartesian'")
    shape: Literal["circle", "line", "figure_eight"] = Field(
        "circle", description="'circle', 'line' (back and forth) or 'figure_eight'"
    )
    size: PositiveFloat = Field(0.1, description="radius, half-length or half-width [m]")
    duration: PositiveFloat = Field(5.0, description="length of the motion [s]")
    centre: Annotated[FloatList, Field(min_length=3, max_length=3)] = Field(
        [0.0, 0.0, 0.0], description="centre relative to the flange at the start pose, world axes [m]"
    )
    plane: Literal["xy", "xz", "yz", "yx", "zx", "zy"] = Field("xy", description="world plane of the shape")
    laps: PositiveFloat = Field(1.0, description="times round the shape")
    timing: Literal["constant", "smooth"] = Field(
        "constant", description="'constant' rate (in motion at the ends) or 'smooth' (at rest)"
    )
    seed: FloatList | None = Field(None, description="start pose and first IK seed [rad]; default ready")
    starts: PositiveInt = Field(8, description="IK starts for the first pose")
    ik_step: PositiveFloat = Field(0.02, description="time between IK solves; a C4 spline joins them [s]")

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        if self.seed is not None and len(self.seed) != robot.n:
            raise _shape_error("seed", f"{robot.n} joint angles", robot, (len(self.seed),))
        seed = None if self.seed is None else np.asarray(self.seed, dtype=float)
        options = self.model_dump(exclude={"kind", "shape", "seed"})
        return cartesian_shape(robot, self.shape, seed=seed, dt=dt, **options)


class CsvMotion(MotionSpec):
    """Joint samples on a uniform grid or via points, from a CSV file with a ``t, q1..qn`` header."""

    title: ClassVar[str] = "a CSV file of samples or via points"
    kind: Literal["csv"] = Field("csv", description="motion kind: 'csv'")
    file: str = Field(description="CSV file, relative to this file: header t, q1..qn (qd.., qdd.. optional)")
    content: Literal["samples", "via"] = Field(
        "samples", description="'samples' (uniform grid, resampled to dt) or 'via' (via points, spline)"
    )
    order: Literal[5, 7] = Field(5, description="spline degree for via points")

    @field_validator("file")
    @classmethod
    def _file(cls, value: str, info: ValidationInfo) -> str:
        return resolve_file(value, info, "CSV", (".csv",))

    def build(self, robot: RobotModel, *, dt: float) -> Trajectory:
        from pathlib import Path

        from armtune.errors import TrajectoryError

        traj = from_csv(self.file, kind=self.content, n=robot.n, dt=dt, order=self.order)
        try:
            if abs(traj.dt - dt) > 1e-12 * dt:
                traj = traj.resample(dt)
            traj.check_limits(robot)
        except TrajectoryError as exc:
            raise type(exc)(f"{Path(self.file).name}: {exc}") from None
        return traj


def _shape_error(name: str, allowed: str, robot: RobotModel, shape: tuple) -> Exception:
    from armtune.errors import TrajectoryError

    return TrajectoryError(f"motion.{name} has shape {shape}; {robot.name} needs {allowed}")


def kinds() -> dict[str, type[MotionSpec]]:
    """Every motion kind, by its ``kind`` tag."""
    out = {}
    for cls in MotionSpec.__subclasses__():
        out[cls.model_fields["kind"].default] = cls
    return out


TAGGED["motion"] = kinds


def _tag(value: Any) -> Any:
    if isinstance(value, dict):
        return value.get("kind", DEFAULT_KIND)
    return getattr(value, "kind", None)


#: The pydantic type of a ``[motion]`` section: one of :func:`kinds`, picked by ``kind``.
Motion = Annotated[
    Union[tuple(Annotated[cls, Tag(tag)] for tag, cls in kinds().items())],  # noqa: UP007
    Discriminator(_tag),
]
