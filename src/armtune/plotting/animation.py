"""See the arm move: an animation of a recorded run, and the data of the report's 3D view.

The arm is drawn as its links: from the URDF's visual meshes where it has them (each link's mesh
as its outline, the convex hull of the mesh projected into the view, filled and shaded by depth: see
:func:`urdf_link_meshes`), otherwise as capsules (cylinders with round ends) between consecutive joint
frames, from the base through every joint to the flange; the desired pose of the same instant is a
grey ghost behind it, and the flange's path (desired: dashed, actual: traced so far)
is drawn in the same view. The camera is orthographic (a fixed azimuth and elevation), so the
projection of every drawn point is known exactly: :meth:`ArmScene.pixels` gives where a world point
lands in a frame, which the tests use to find the arm in the pixels.

GIF is written by Pillow (matplotlib's ``PillowWriter``); MP4 needs the ``imageio-ffmpeg`` package
(an ffmpeg binary from the package index), used by matplotlib's ``FFMpegWriter``. Object-oriented
matplotlib on the Agg canvas, no pyplot state.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from armtune._io import atomic_write_text
from armtune.errors import ConfigError, URDFError
from armtune.robot.model import RobotModel

__all__ = [
    "ArmScene",
    "LinkMesh",
    "animate_run",
    "arm_points",
    "arm_scene",
    "body_poses",
    "link_meshes",
    "render_frame",
    "run_animation",
    "urdf_link_meshes",
    "view_data",
    "write_animation",
    "write_view",
]

ARM_COLOUR = (0.12, 0.37, 0.66)
GHOST_COLOUR = (0.62, 0.64, 0.68)
PATH_COLOUR = (0.85, 0.33, 0.10)
_BACKGROUND = (1.0, 1.0, 1.0)


@dataclass(frozen=True, eq=False)
class LinkMesh:
    """A link's visual mesh, reduced to the vertices of its convex hull (what its outline needs).

    Attributes
    ----------
    body : int
        The body that carries it: 0 the base (fixed), ``i`` in ``1..n`` the link moved by joint ``i``.
    vertices : ndarray, shape (V, 3)
        Hull vertices in that body's frame [m] (the URDF ``<visual>`` origin and mesh scale applied).
    name : str
        The URDF visual's name.
    """

    body: int
    vertices: np.ndarray
    name: str = ""


def _package_dirs(path: Path, text: str) -> list[str]:
    """Folders that resolve the URDF's ``package://NAME/...`` URIs: ancestors holding a NAME folder."""
    import re

    names = set(re.findall(r"package://([^/\"']+)/", text))
    dirs = []
    for parent in path.resolve().parents:
        if any((parent / name).is_dir() for name in names) and str(parent) not in dirs:
            dirs.append(str(parent))
    return dirs


def _primitive_points(geom: object) -> np.ndarray | None:
    """Surface points of a coal primitive (box, sphere, cylinder, capsule) in its own frame [m]."""
    kind = type(geom).__name__
    ring = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    circle = np.stack([np.cos(ring), np.sin(ring), np.zeros_like(ring)], axis=1)
    if kind == "Box":
        h = np.asarray(geom.halfSide)
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    if kind == "Sphere":
        r = float(geom.radius)
        return np.concatenate([circle[:, [0, 1, 2]], circle[:, [0, 2, 1]], circle[:, [2, 0, 1]]]) * r
    if kind in ("Cylinder", "Capsule"):
        r, h = float(geom.radius), float(geom.halfLength)
        caps = [circle * r + [0, 0, z] for z in (-h, h)]
        if kind == "Capsule":
            caps += [circle[:, [0, 2, 1]] * r + [0, 0, z] for z in (-h, h)]
            caps += [circle[:, [2, 0, 1]] * r + [0, 0, z] for z in (-h, h)]
        return np.concatenate(caps)
    return None


def urdf_link_meshes(
    urdf: str | Path, robot: RobotModel, *, package_dirs: Sequence[str | Path] = (), max_vertices: int = 300
) -> tuple[LinkMesh, ...]:
    """The URDF's visual geometry per link of ``robot``, for drawing (Pinocchio's URDF geometry reader).

    Parameters
    ----------
    urdf : str or Path
        The URDF file ``robot`` was read from.
    robot : RobotModel
        Its joints name the bodies the visuals hang on (a visual on a joint ``robot`` does not have,
        e.g. a locked finger, is left out).
    package_dirs : sequence of path, optional
        Where ``package://`` mesh URIs resolve; default: every ancestor folder of the URDF that holds
        the package's folder.
    max_vertices : int
        Hull vertices kept per visual (evenly thinned beyond that).

    Returns
    -------
    tuple of LinkMesh
        Empty when the URDF has no ``<visual>`` elements.

    Raises
    ------
    URDFError
        If the file or a mesh it names cannot be read.
    """
    import pinocchio as pin
    from scipy.spatial import ConvexHull, QhullError

    from armtune.errors import URDFError

    path = Path(urdf)
    try:
        text = path.read_text(encoding="utf-8")
        dirs = [str(d) for d in package_dirs] or _package_dirs(path, text)
        pmodel = pin.buildModelFromUrdf(str(path))
        geoms = pin.buildGeomFromUrdf(pmodel, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except (OSError, RuntimeError, ValueError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise URDFError(f"URDF file {str(path)!r}: its visual meshes cannot be read: {msg}") from None
    index = {name: i + 1 for i, name in enumerate(robot.joint_names)}
    out = []
    for obj in geoms.geometryObjects:
        joint = pmodel.names[obj.parentJoint]
        body = 0 if obj.parentJoint == 0 else index.get(joint)
        if body is None:
            continue
        geom = obj.geometry
        if hasattr(geom, "vertices"):
            pts = np.asarray(geom.vertices(), dtype=float) * np.asarray(obj.meshScale, dtype=float)
        else:
            pts = _primitive_points(geom)
            if pts is None:
                continue
        M = obj.placement.homogeneous
        pts = pts @ M[:3, :3].T + M[:3, 3]
        try:
            pts = pts[ConvexHull(pts).vertices]
        except (QhullError, ValueError):
            pass
        if len(pts) > max_vertices:
            pts = pts[np.linspace(0, len(pts) - 1, max_vertices).astype(int)]
        out.append(LinkMesh(body=int(body), vertices=pts, name=str(obj.name)))
    return tuple(out)


def body_poses(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """World poses of the base (index 0) and of every link frame (``1..n``), shape (T, n + 1, 4, 4) [m]."""
    import pinocchio as pin

    from armtune.robot.pinocchio import pinocchio_model

    model, data = pinocchio_model(robot)
    out = np.empty((len(q), robot.n + 1, 4, 4))
    out[:, 0] = robot.base
    for k, qk in enumerate(np.asarray(q, dtype=float)):
        pin.forwardKinematics(model, data, qk)
        for i in range(robot.n):
            out[k, i + 1] = data.oMi[i + 1].homogeneous
    return out


def arm_points(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """The points the arm is drawn through: base, every joint frame's origin, the flange.

    Parameters
    ----------
    robot : RobotModel
        The arm drawn (its kinematic chain and base pose).
    q : ndarray, shape (T, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (T, n + 2, 3)
        World positions [m]: row 0 the base frame, rows ``1..n`` the joint frames (Pinocchio's
        forward kinematics, :func:`armtune.robot.kinematics.frame_series`), row ``n + 1`` the flange
        (the translation of :func:`armtune.robot.kinematics.fk`).

    Raises
    ------
    KinematicsError
        If ``q`` is not a finite array of shape (T, n).
    """
    from armtune.robot.kinematics import frame_series

    origins, flange = frame_series(robot, q)
    out = np.empty((origins.shape[0], robot.n + 2, 3))
    out[:, 0] = robot.base[:3, 3]
    out[:, 1:-1] = origins
    out[:, -1] = flange[:, :3, 3]
    return out


@dataclass(frozen=True, eq=False)
class ArmScene:
    """What an animation draws, frame by frame (build with :func:`arm_scene`).

    Attributes
    ----------
    t : ndarray, shape (F,)
        Time of each frame [s].
    points : ndarray, shape (F, m, 3)
        The arm's polyline (base, joints, flange) per frame [m], world frame.
    ghost : ndarray, shape (F, m, 3) or None
        The desired pose's polyline per frame [m].
    path, path_ref : ndarray, shape (F, 3)
        Actual and desired flange positions per frame [m] (``path_ref`` equals ``path`` without a
        reference).
    radius : float
        Capsule radius [m].
    azimuth, elevation : float
        Camera direction [deg]: azimuth about the world z axis from x, elevation above the xy plane.
    size : tuple of int
        Frame width and height [px].
    title : str
        Caption above every frame (none when empty).
    """

    t: np.ndarray
    points: np.ndarray
    ghost: np.ndarray | None
    path: np.ndarray
    path_ref: np.ndarray
    radius: float
    azimuth: float
    elevation: float
    size: tuple[int, int]
    title: str = ""
    meshes: tuple[LinkMesh, ...] = ()
    poses: np.ndarray | None = None
    ghost_poses: np.ndarray | None = None

    def mesh_points(self, i: int, ghost: bool = False) -> list[np.ndarray]:
        """World vertices (V, 3) of every mesh in frame ``i`` [m] (of the ghost with ``ghost``)."""
        poses = self.ghost_poses if ghost else self.poses
        if poses is None:
            return []
        return [m.vertices @ poses[i, m.body, :3, :3].T + poses[i, m.body, :3, 3] for m in self.meshes]

    @property
    def frames(self) -> int:
        """Number of frames ``F``."""
        return len(self.t)

    def _basis(self) -> np.ndarray:
        a, e = np.radians(self.azimuth), np.radians(self.elevation)
        right = np.array([-np.sin(a), np.cos(a), 0.0])
        up = np.array([-np.cos(a) * np.sin(e), -np.sin(a) * np.sin(e), np.cos(e)])
        towards = np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
        return np.stack([right, up, towards])

    def project(self, p: np.ndarray) -> np.ndarray:
        """Screen coordinates ``(u, v, depth)`` [m] of world points ``p`` (..., 3); larger depth is nearer."""
        return np.asarray(p, dtype=float) @ self._basis().T

    def limits(self) -> tuple[float, float, float, float]:
        """The ``(u0, u1, v0, v1)`` screen window every frame shows [m] (fixed over the animation)."""
        every = [self.points.reshape(-1, 3), self.path_ref]
        if self.ghost is not None:
            every.append(self.ghost.reshape(-1, 3))
        if self.meshes:
            step = max(self.frames // 20, 1)
            every += [v for i in range(0, self.frames, step) for v in self.mesh_points(i)]
        uv = self.project(np.concatenate(every))[:, :2]
        lo, hi = uv.min(axis=0) - 2 * self.radius, uv.max(axis=0) + 2 * self.radius
        centre, half = (lo + hi) / 2, (hi - lo) / 2 * 1.08
        w, h = self.size
        half = np.maximum(half, [half[1] * w / h, half[0] * h / w])
        return centre[0] - half[0], centre[0] + half[0], centre[1] - half[1], centre[1] + half[1]

    def pixels(self, p: np.ndarray) -> np.ndarray:
        """Pixel coordinates ``(column, row)`` of world points ``p`` (..., 3) in a frame, row 0 at the top."""
        u0, u1, v0, v1 = self.limits()
        uv = self.project(p)[..., :2]
        w, h = self.size
        col = (uv[..., 0] - u0) / (u1 - u0) * w
        row = (v1 - uv[..., 1]) / (v1 - v0) * h
        return np.stack([col, row], axis=-1)


def arm_scene(
    robot: RobotModel,
    t: np.ndarray,
    q: np.ndarray,
    q_ref: np.ndarray | None = None,
    *,
    stride: int = 1,
    radius: float | None = None,
    azimuth: float = 35.0,
    elevation: float = 25.0,
    size: int | tuple[int, int] = 480,
    title: str = "",
    meshes: Sequence[LinkMesh] = (),
) -> ArmScene:
    """The frames of an animation of a recorded run.

    Parameters
    ----------
    robot : RobotModel
        The arm's kinematics.
    t : ndarray, shape (T,)
        Sample times [s].
    q : ndarray, shape (T, n)
        Recorded joint angles [rad].
    q_ref : ndarray, shape (T, n), optional
        Desired joint angles [rad]: drawn as a ghost, their flange path dashed.
    stride : int
        Every ``stride``-th sample is a frame (the first sample always is): ``ceil(T / stride)`` frames.
    radius : float, optional
        Capsule radius [m]; default 2.5 % of the largest extent of the motion's points (at least 5 mm).
    azimuth, elevation : float
        Camera direction [deg].
    size : int or (int, int)
        Frame width and height [px] (one number: square).
    title : str
        Shown above the time in every frame.
    meshes : sequence of LinkMesh
        The links' visual meshes (:func:`urdf_link_meshes`); empty: capsules.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 1:
        raise ConfigError(f"t must be 1-D with at least one sample [s], got shape {t.shape}")
    q = np.asarray(q, dtype=float)
    if q.shape != (len(t), robot.n):
        raise ConfigError(f"q must have shape ({len(t)}, {robot.n}) to match t [rad], got {q.shape}")
    if q_ref is not None and np.shape(q_ref) != q.shape:
        raise ConfigError(f"q_ref must have the shape of q, {q.shape}, got {np.shape(q_ref)}")
    if isinstance(stride, bool) or int(stride) != stride or stride < 1:
        raise ConfigError(f"animation stride must be a positive integer (samples per frame), got {stride!r}")
    w, h = (size, size) if np.isscalar(size) else tuple(size)
    for v in (w, h):
        if isinstance(v, bool) or int(v) != v or not 16 <= v <= 4096:
            raise ConfigError(f"animation size must be whole pixels between 16 and 4096, got {size!r}")
    keep = np.arange(0, len(t), int(stride))
    points = arm_points(robot, q[keep])
    ghost = arm_points(robot, np.asarray(q_ref, dtype=float)[keep]) if q_ref is not None else None
    extent = float(np.ptp(points.reshape(-1, 3), axis=0).max())
    r = max(0.025 * extent, 0.005) if radius is None else float(radius)
    if not (np.isfinite(r) and r > 0):
        raise ConfigError(f"capsule radius must be a positive length [m], got {radius!r}")
    return ArmScene(
        t=t[keep],
        points=points,
        ghost=ghost,
        path=points[:, -1],
        path_ref=ghost[:, -1] if ghost is not None else points[:, -1],
        radius=r,
        azimuth=float(azimuth),
        elevation=float(elevation),
        size=(int(w), int(h)),
        title=title,
        meshes=tuple(meshes),
        poses=body_poses(robot, q[keep]) if meshes else None,
        ghost_poses=body_poses(robot, np.asarray(q_ref, dtype=float)[keep])
        if meshes and ghost is not None
        else None,
    )


class _Painter:
    """One figure reused for every frame: background, paths and capsules redrawn per frame."""

    def __init__(self, scene: ArmScene, dpi: int = 100) -> None:
        self.scene = scene
        w, h = scene.size
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=_BACKGROUND)
        FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        u0, u1, v0, v1 = scene.limits()
        ax.set_xlim(u0, u1)
        ax.set_ylim(v0, v1)
        self.ax = ax
        self.points_per_m = w / (u1 - u0) * 72.0 / dpi
        self._ground()
        ref = scene.project(scene.path_ref)
        if scene.ghost is not None:
            ax.plot(ref[:, 0], ref[:, 1], "--", color=GHOST_COLOUR, lw=1.0, zorder=1)
        base = scene.project(scene.points[0, 0])
        ax.plot([base[0]], [base[1]], "s", color=(0.3, 0.3, 0.3), ms=0.6 * self._lw(), zorder=2)
        (self.trace,) = ax.plot([], [], "-", color=PATH_COLOUR, lw=1.6, zorder=3)
        self.text = ax.text(
            0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=9, color="#1d2430"
        )
        self.dynamic: list = []

    def _ground(self, step: float = 0.1) -> None:
        """A faint grid on the z = 0 plane under the motion (a depth cue)."""
        pts = self.scene.points.reshape(-1, 3)
        lo = np.floor(pts[:, :2].min(axis=0) / step) * step - step
        hi = np.ceil(pts[:, :2].max(axis=0) / step) * step + step
        for k in (0, 1):
            for v in np.arange(lo[k], hi[k] + step / 2, step):
                ends = np.zeros((2, 3))
                ends[:, k] = v
                ends[:, 1 - k] = lo[1 - k], hi[1 - k]
                s = self.scene.project(ends)
                self.ax.plot(s[:, 0], s[:, 1], "-", color=(0.89, 0.91, 0.94), lw=0.6, zorder=0)

    def _lw(self) -> float:
        return 2.0 * self.scene.radius * self.points_per_m

    def _capsules(self, poly: np.ndarray, colour: tuple[float, ...], alpha: float, z0: float) -> None:
        s = self.scene.project(poly)
        depth = (s[:-1, 2] + s[1:, 2]) / 2
        span = max(float(np.ptp(self.scene.project(self.scene.points.reshape(-1, 3))[:, 2])), 1e-9)
        for i in np.argsort(depth):
            if np.allclose(s[i, :2], s[i + 1, :2], atol=1e-12) and np.allclose(poly[i], poly[i + 1]):
                continue
            shade = 0.75 + 0.25 * np.clip((depth[i] - depth.min()) / span, 0, 1)
            (line,) = self.ax.plot(
                s[i : i + 2, 0],
                s[i : i + 2, 1],
                "-",
                color=tuple(min(c * shade + (1 - shade) * 0.1, 1.0) for c in colour),
                lw=self._lw(),
                alpha=alpha,
                solid_capstyle="round",
                zorder=z0 + float(i) / 100,
            )
            self.dynamic.append(line)
        if alpha == 1.0:
            dots = self.ax.scatter(
                s[1:-1, 0],
                s[1:-1, 1],
                s=(0.55 * self._lw()) ** 2,
                color=tuple(0.55 * c for c in colour),
                zorder=z0 + 0.5,
                linewidths=0,
            )
            self.dynamic.append(dots)

    def _outlines(self, meshes: list[np.ndarray], colour: tuple[float, ...], alpha: float, z0: float) -> None:
        """Each mesh as the filled convex hull of its projected vertices, far to near."""
        from matplotlib.patches import Polygon
        from scipy.spatial import ConvexHull, QhullError

        shots = [self.scene.project(v) for v in meshes]
        depth = np.array([s[:, 2].mean() for s in shots])
        span = max(float(np.ptp(depth)), 1e-9)
        for rank, j in enumerate(np.argsort(depth)):
            uv = shots[j][:, :2]
            try:
                uv = uv[ConvexHull(uv).vertices]
            except (QhullError, ValueError):
                continue
            shade = 0.75 + 0.25 * (depth[j] - depth.min()) / span
            face = tuple(min(c * shade + (1 - shade) * 0.1, 1.0) for c in colour)
            patch = Polygon(uv, closed=True, facecolor=face, edgecolor=tuple(0.6 * c for c in face), lw=0.6)
            patch.set_alpha(alpha)
            patch.set_zorder(z0 + rank / 100)
            self.ax.add_patch(patch)
            self.dynamic.append(patch)

    def draw(self, i: int) -> None:
        for artist in self.dynamic:
            artist.remove()
        self.dynamic = []
        sc = self.scene
        if sc.meshes and sc.ghost_poses is not None:
            self._outlines(sc.mesh_points(i, ghost=True), GHOST_COLOUR, 0.45, 4.0)
        elif sc.ghost is not None:
            self._capsules(sc.ghost[i], GHOST_COLOUR, 0.45, 4.0)
        trace = sc.project(sc.path[: i + 1])
        self.trace.set_data(trace[:, 0], trace[:, 1])
        if sc.meshes:
            self._outlines(sc.mesh_points(i), ARM_COLOUR, 1.0, 10.0)
        else:
            self._capsules(sc.points[i], ARM_COLOUR, 1.0, 10.0)
        head = f"{sc.title}\n" if sc.title else ""
        self.text.set_text(f"{head}t = {sc.t[i]:.2f} s")

    def rgb(self) -> np.ndarray:
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()


def render_frame(scene: ArmScene, i: int) -> np.ndarray:
    """Frame ``i`` of the animation as pixels, shape (height, width, 3), uint8 RGB."""
    if not 0 <= i < scene.frames:
        raise ConfigError(f"frame index must be in [0, {scene.frames}), got {i}")
    painter = _Painter(scene)
    painter.draw(i)
    return painter.rgb()


def write_animation(scene: ArmScene, path: str | Path, *, fps: float = 15.0) -> Path:
    """Write every frame of ``scene`` as a GIF or MP4 (format from the suffix of ``path``).

    Parameters
    ----------
    scene : ArmScene
        What to draw (:func:`arm_scene`).
    path : str or Path
        ``.gif`` (Pillow) or ``.mp4`` (needs ``imageio-ffmpeg``). Parent folders are created.
    fps : float
        Frames per second of playback.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib import animation

    path = Path(path)
    if not (np.isfinite(fps) and 0 < fps <= 100):
        raise ConfigError(f"animation fps must be a number in (0, 100], got {fps!r}")
    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif suffix == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError(
                f"{path.name}: MP4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                "or write a .gif"
            ) from None
        import matplotlib

        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    else:
        raise ConfigError(f"animation file {path.name!r} must end in .gif or .mp4")
    path.parent.mkdir(parents=True, exist_ok=True)
    painter = _Painter(scene)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    with writer.saving(painter.fig, str(tmp), dpi=painter.fig.dpi):
        for i in range(scene.frames):
            painter.draw(i)
            writer.grab_frame()
    tmp.replace(path)
    return path


def view_data(scene: ArmScene, *, decimals: int = 4) -> dict:
    """The report's interactive 3D view of ``scene`` as plain JSON-able data (lengths in m)."""

    def r(a: np.ndarray) -> list:
        return np.round(a, decimals).tolist()

    return {
        "format": "armtune-view3d-1",
        "title": scene.title,
        "t": r(scene.t),
        "radius": round(scene.radius, decimals),
        "points": r(scene.points),
        "ghost": r(scene.ghost) if scene.ghost is not None else None,
        "path_ref": r(scene.path_ref),
        "azimuth": scene.azimuth,
        "elevation": scene.elevation,
        "meshes": [{"body": m.body, "v": r(m.vertices)} for m in scene.meshes],
        "poses": r(scene.poses[:, :, :3, :]) if scene.meshes else None,
        "ghost_poses": r(scene.ghost_poses[:, :, :3, :]) if scene.ghost_poses is not None else None,
    }


def write_view(scene: ArmScene, path: str | Path) -> Path:
    """Write :func:`view_data` to ``path`` (``view3d.json`` beside the animation; the report shows it)."""
    return atomic_write_text(path, json.dumps(view_data(scene), separators=(",", ":")))


def animate_run(
    robot: RobotModel,
    t: np.ndarray,
    q: np.ndarray,
    q_ref: np.ndarray | None,
    path: str | Path,
    *,
    fps: float = 15.0,
    stride: int | None = None,
    size: int | Sequence[int] = 480,
    title: str = "",
    view: bool = True,
    meshes: Sequence[LinkMesh] = (),
) -> Path:
    """Animate a recorded run into ``path`` and, with ``view``, its 3D view into ``view3d.json`` beside it.

    ``stride`` defaults to the samples per frame that play the motion in real time at ``fps``
    (e.g. 67 at 1 ms and 15 fps). The 3D view keeps every ``stride``-th sample too.
    """
    t = np.asarray(t, dtype=float)
    if stride is None:
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        stride = max(round(1.0 / (fps * dt)), 1) if fps > 0 and dt > 0 else 1
    scene = arm_scene(robot, t, q, q_ref, stride=stride, size=size, title=title, meshes=meshes)
    out = write_animation(scene, path, fps=fps)
    if view:
        write_view(scene, out.with_name("view3d.json"))
    return out


def link_meshes(source: str | Path, robot: RobotModel) -> tuple[Any, ...]:
    """The visual meshes of ``robot`` when it was read from a URDF file (``source``), else none.

    A URDF whose meshes cannot be read gives none, with a warning naming the file: the arm is then
    drawn as capsules.
    """
    if not str(source).lower().endswith(".urdf"):
        return ()
    try:
        return urdf_link_meshes(source, robot)
    except URDFError as exc:
        warnings.warn(f"{exc}; the arm is drawn as capsules", stacklevel=2)
        return ()


def run_animation(
    source: str | Path,
    robot: RobotModel,
    t: np.ndarray,
    q: np.ndarray,
    q_ref: np.ndarray,
    path: str | Path,
    **options: Any,
) -> Path:
    """Animate a recorded run of ``robot`` (read from ``source``: a registered name or a URDF path).

    The links are the URDF's meshes where it has them (:func:`link_meshes`), capsules otherwise;
    ``options`` go to :func:`armtune.plotting.animation.animate_run` (fps, stride, size, title).
    """
    return animate_run(robot, t, q, q_ref, path, meshes=link_meshes(source, robot), **options)
