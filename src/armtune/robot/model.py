"""RobotModel: the one frozen representation of a serial revolute manipulator.

Every part of armtune (the Pinocchio reference, the MJCF export, the compiled simulation kernel)
reads the same :class:`RobotModel`, so the builds cannot disagree. The conventions are those of a URDF
(and of Pinocchio): joint ``i`` sits at ``placements[i]`` in the frame of link ``i - 1`` (the base for
``i = 0``) and turns about ``axes[i]`` expressed in its own frame; link ``i``'s frame is the joint
frame after the rotation; its inertial parameters (mass, centre of mass, inertia about the centre of
mass) are expressed in that link frame. All quantities are SI: metres, kilograms, radians, seconds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from armtune.errors import InvalidInertiaError, InvalidLimitsError, InvalidMassError, ModelError

#: The array fields of a :class:`RobotModel`, in a fixed order (what fingerprints of a model hash).
ARRAY_FIELDS = (
    "placements",
    "axes",
    "masses",
    "coms",
    "inertias",
    "lower",
    "upper",
    "velocity_limit",
    "effort_limit",
    "viscous",
    "coulomb",
    "armature",
    "flange",
    "base",
    "gravity",
)


def _frozen(a: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(a, dtype=float, copy=True)
    if arr.shape != shape:
        raise ModelError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)) and name not in ("lower", "upper", "velocity_limit", "effort_limit"):
        raise ModelError(f"{name} contains non-finite values; give finite numbers")
    arr.setflags(write=False)
    return arr


def check_inertia(inertia: np.ndarray, name: str = "inertia", rtol: float = 1e-9) -> None:
    """Raise :class:`InvalidInertiaError` unless ``inertia`` (3x3, about the CoM) is physical.

    Physical means symmetric, positive definite, and its principal moments satisfy the triangle
    inequality (I1 + I2 >= I3 for every permutation), which every real mass distribution obeys.
    """
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise InvalidInertiaError(f"{name} must be a finite 3x3 matrix, got shape {inertia.shape}")
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if np.max(np.abs(inertia - inertia.T)) > rtol * scale:
        raise InvalidInertiaError(f"{name} is not symmetric; give ixy, ixz, iyz once each")
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if moments[0] <= 0.0:
        raise InvalidInertiaError(
            f"{name} is not positive definite (principal moments {moments}); check signs and units "
            "(kg m^2 about the centre of mass)"
        )
    if moments[0] + moments[1] < moments[2] * (1.0 - rtol):
        raise InvalidInertiaError(
            f"{name} breaks the triangle inequality (principal moments {moments}: "
            f"{moments[0]:.3g} + {moments[1]:.3g} < {moments[2]:.3g}); no mass distribution has it"
        )


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Parameters of a serial chain of ``n`` revolute joints (immutable).

    Parameters
    ----------
    name : str
        Human-readable name, e.g. ``"xArm6"``.
    joint_names : tuple of str, length n
        Joint names, base to flange (a URDF's or MJCF's own names when read from one).
    placements : ndarray, shape (n, 4, 4)
        Homogeneous transform of joint ``i``'s frame in link ``i - 1``'s frame at q = 0 [m].
    axes : ndarray, shape (n, 3)
        Unit rotation axis of each joint in its own frame.
    masses : ndarray, shape (n,)
        Link masses [kg].
    coms : ndarray, shape (n, 3)
        Centres of mass in the link frames [m].
    inertias : ndarray, shape (n, 3, 3)
        Inertia tensors about the centres of mass, in the link frames [kg m^2].
    lower, upper : ndarray, shape (n,)
        Joint position limits [rad] (``-inf``/``inf`` for unlimited joints).
    velocity_limit : ndarray, shape (n,)
        Joint speed limits [rad/s].
    effort_limit : ndarray, shape (n,)
        Joint torque limits [N m]; torques saturate there in simulation.
    viscous : ndarray, shape (n,)
        Viscous joint friction coefficients [N m s/rad].
    coulomb : ndarray, shape (n,)
        Coulomb joint friction torques [N m].
    armature : ndarray, shape (n,)
        Rotor inertia reflected through each gear, added to M's diagonal [kg m^2].
    flange : ndarray, shape (4, 4)
        Flange (tool mounting) frame in the last link's frame.
    base : ndarray, shape (4, 4)
        Base (link 0) frame in the world frame.
    gravity : ndarray, shape (3,)
        Gravitational acceleration in the world frame [m/s^2].
    configurations : mapping of str to ndarray, shape (n,)
        Named joint configurations [rad]; always holds ``"q_zero"``, which (unlike every other
        configuration) may lie outside the joint limits, as on the Franka Panda's joint 4. The
        default start of a motion is :attr:`q_start`.
    source : str
        Where the numbers come from (paper tables, vendor files, scalings applied).
    locked : mapping of str to float
        Joints of the source file that are not part of the chain and were locked (URDF joint name to
        its position [rad] or [m]); their bodies are rigidly merged into the links that carry them.
        Empty for a chain built from its own parameters.
    """

    name: str
    joint_names: tuple[str, ...]
    placements: np.ndarray
    axes: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    armature: np.ndarray
    flange: np.ndarray = field(default_factory=lambda: np.eye(4))
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    configurations: Mapping[str, np.ndarray] = field(default_factory=dict)
    source: str = ""
    locked: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(str(s) for s in self.joint_names)
        n = len(names)
        if n < 1:
            raise ModelError("a robot needs at least one joint")
        if len(set(names)) != n:
            raise ModelError(f"joint names must be unique, got {names}")
        object.__setattr__(self, "joint_names", names)
        shapes = {
            "placements": (n, 4, 4),
            "axes": (n, 3),
            "masses": (n,),
            "coms": (n, 3),
            "inertias": (n, 3, 3),
            "lower": (n,),
            "upper": (n,),
            "velocity_limit": (n,),
            "effort_limit": (n,),
            "viscous": (n,),
            "coulomb": (n,),
            "armature": (n,),
            "flange": (4, 4),
            "base": (4, 4),
            "gravity": (3,),
        }
        for key in ARRAY_FIELDS:
            value = getattr(self, key)
            if key == "axes":
                value = np.asarray(value, dtype=float)
                norms = np.linalg.norm(value, axis=-1) if value.ndim == 2 else None
                if norms is None or np.any(norms < 1e-12):
                    raise ModelError("every joint axis must be a non-zero 3-vector")
                value = value / norms[:, None]
            object.__setattr__(self, key, _frozen(value, shapes[key], key))
        for key in ("placements",):
            for i, T in enumerate(getattr(self, key)):
                _check_transform(T, f"placements[{i}] (joint {names[i]})")
        _check_transform(self.flange, "flange")
        _check_transform(self.base, "base")
        for i, m in enumerate(self.masses):
            if not m > 0.0:
                raise InvalidMassError(
                    f"link {i + 1} ({names[i]}) has mass {m} kg; every moving link needs a positive mass"
                )
        for i, inertia in enumerate(self.inertias):
            check_inertia(inertia, f"inertia of link {i + 1} ({names[i]})")
        if np.any(np.isnan(self.lower)) or np.any(np.isnan(self.upper)):
            raise InvalidLimitsError("joint limits must not be NaN; use -inf/inf for unlimited joints")
        bad = np.nonzero(self.lower >= self.upper)[0]
        if bad.size:
            i = int(bad[0])
            raise InvalidLimitsError(
                f"joint {names[i]}: lower limit {self.lower[i]} >= upper limit {self.upper[i]} rad; "
                "swap them or widen the range"
            )
        for key in ("velocity_limit", "effort_limit"):
            arr = getattr(self, key)
            if np.any(np.isnan(arr)) or np.any(arr <= 0.0):
                raise InvalidLimitsError(f"{key} must be positive (inf for none), got {arr}")
        for key in ("viscous", "coulomb", "armature"):
            arr = getattr(self, key)
            if np.any(arr < 0.0):
                raise ModelError(f"{key} must be non-negative, got {arr}")
        confs: dict[str, np.ndarray] = {"q_zero": np.zeros(n)}
        for key, q in dict(self.configurations).items():
            confs[str(key)] = np.asarray(q, dtype=float)
        for key, q in confs.items():
            q = _frozen(q, (n,), f"configuration {key!r}")
            outside = np.nonzero((q < self.lower) | (q > self.upper))[0]
            if outside.size and key != "q_zero":
                i = int(outside[0])
                raise InvalidLimitsError(
                    f"configuration {key!r} puts joint {names[i]} at {q[i]:.6g} rad, outside its limits "
                    f"[{self.lower[i]:.6g}, {self.upper[i]:.6g}] rad; give a pose inside the limits"
                )
            confs[key] = q
        object.__setattr__(self, "configurations", MappingProxyType(confs))
        locked = {str(k): float(v) for k, v in dict(self.locked).items()}
        object.__setattr__(self, "locked", MappingProxyType(locked))

    # -- derived quantities ------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def q_zero(self) -> np.ndarray:
        """The zero configuration, shape (n,) [rad]."""
        return self.configurations["q_zero"]

    @property
    def q_start(self) -> np.ndarray:
        """The default start pose, shape (n,) [rad]: ``ready`` if the model has one, else the middle
        of each joint's range (0 for an unlimited joint, the finite limit's side of 0 for a one-sided one).
        """
        if "ready" in self.configurations:
            return self.configurations["ready"]
        finite = np.isfinite(self.lower) & np.isfinite(self.upper)
        lo, hi = np.where(finite, self.lower, 0.0), np.where(finite, self.upper, 0.0)
        mid = np.where(finite, 0.5 * (lo + hi), 0.0)
        mid = np.clip(mid, self.lower, self.upper)
        mid.setflags(write=False)
        return mid

    @property
    def total_mass(self) -> float:
        """Sum of the moving links' masses [kg]."""
        return float(np.sum(self.masses))

    def inertial_parameters(self) -> np.ndarray:
        """Barycentric parameters per link, shape (n, 10).

        Columns: ``m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz`` with the inertia taken about the
        link frame's origin (parallel-axis theorem), the linear form in which the dynamics depend on
        the parameters.
        """
        out = np.empty((self.n, 10))
        for i in range(self.n):
            m, c, Ic = self.masses[i], self.coms[i], self.inertias[i]
            Io = Ic + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
            out[i, 0] = m
            out[i, 1:4] = m * c
            out[i, 4:] = Io[0, 0], Io[0, 1], Io[0, 2], Io[1, 1], Io[1, 2], Io[2, 2]
        return out

    def replace(self, **changes: Any) -> RobotModel:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def without_friction(self) -> RobotModel:
        """The same arm with viscous and Coulomb friction set to zero."""
        z = np.zeros(self.n)
        return self.replace(viscous=z, coulomb=z)

    def rigid_body_only(self) -> RobotModel:
        """The same arm without friction and armature: the pure rigid-body chain."""
        z = np.zeros(self.n)
        return self.replace(viscous=z, coulomb=z, armature=z)

    def structure_key(self) -> bytes:
        """Bytes that identify the kinematic structure (placements, axes, flange, base).

        Two models with the same key share generated kinematic code; inertial parameters are inputs.
        """
        parts = [
            np.ascontiguousarray(getattr(self, k)).tobytes() for k in ("placements", "axes", "flange", "base")
        ]
        return b"".join(parts)

    def __repr__(self) -> str:
        return (
            f"RobotModel(name={self.name!r}, n={self.n}, total_mass={self.total_mass:.4g} kg, "
            f"configurations={list(self.configurations)})"
        )


def _check_transform(T: np.ndarray, name: str) -> None:
    R = T[:3, :3]
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-9 or abs(np.linalg.det(R) - 1.0) > 1e-9:
        raise ModelError(f"{name} does not hold a rotation matrix (R^T R != I or det R != 1)")
    if np.max(np.abs(T[3] - np.array([0.0, 0.0, 0.0, 1.0]))) > 0.0:
        raise ModelError(f"{name} is not homogeneous: its last row must be [0, 0, 0, 1]")


def transform(R: np.ndarray | None = None, p: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous 4x4 transform from a rotation ``R`` (3x3) and a translation ``p`` (3,) [m]."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF roll-pitch-yaw: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (fixed axes x, y, z)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)
