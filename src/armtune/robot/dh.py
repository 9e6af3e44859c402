"""Build a :class:`~armtune.robot.model.RobotModel` from a modified (Craig) Denavit-Hartenberg table.

Modified D-H (Craig 2005, section 3.4): the transform from link ``i - 1`` to link ``i`` is
``RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` with ``theta_i = q_i + offset_i``. Since
``RotZ`` and ``TransZ`` commute, this is the constant placement
``RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(offset_i) TransZ(d_i)`` followed by a rotation ``q_i`` about
the joint's z axis, which is how the model stores it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from armtune._checks import key_mismatch
from armtune.errors import InvalidDHTableError, ModelError
from armtune.robot.model import RobotModel, rot_x, rot_z, transform

DH_COLUMNS = ("a", "alpha", "d", "offset")


def dh_placement(a: float, alpha: float, d: float, offset: float) -> np.ndarray:
    """Constant 4x4 placement of a modified-D-H joint frame in the previous link's frame.

    Parameters
    ----------
    a : float
        Link length ``a_{i-1}`` along the previous x axis [m].
    alpha : float
        Link twist ``alpha_{i-1}`` about the previous x axis [rad].
    d : float
        Link offset ``d_i`` along the new z axis [m].
    offset : float
        Joint-angle offset: ``theta_i = q_i + offset`` [rad].
    """
    return (
        transform(rot_x(alpha))
        @ transform(p=[a, 0.0, 0.0])
        @ transform(rot_z(offset))
        @ transform(p=[0.0, 0.0, d])
    )


def _dh_array(table: Any) -> np.ndarray:
    if isinstance(table, Mapping):
        missing, extra = key_mismatch(DH_COLUMNS, table)
        if missing or extra:
            raise InvalidDHTableError(
                f"a D-H table given by columns needs exactly {DH_COLUMNS}; "
                f"missing {missing}, unexpected {extra}"
            )
        try:
            cols = [np.asarray(table[c], dtype=float).reshape(-1) for c in DH_COLUMNS]
        except (TypeError, ValueError) as exc:
            raise InvalidDHTableError(f"D-H columns must be numbers: {exc}") from None
        if len({len(c) for c in cols}) != 1:
            raise InvalidDHTableError("D-H columns a, alpha, d, offset must all have one entry per joint")
        arr = np.stack(cols, axis=1)
    else:
        try:
            arr = np.asarray(table, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidDHTableError(f"a D-H table must be numeric: {exc}") from None
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise InvalidDHTableError(
                f"a D-H table needs shape (n_joints, 4) with columns {DH_COLUMNS} "
                f"(a_(i-1) [m], alpha_(i-1) [rad], d_i [m], offset_i [rad]); got shape {arr.shape}"
            )
    if arr.shape[0] < 1:
        raise InvalidDHTableError("a D-H table needs at least one row")
    if not np.all(np.isfinite(arr)):
        raise InvalidDHTableError("a D-H table must hold finite numbers only")
    return arr


def from_dh(
    table: Any,
    masses: Sequence[float] | np.ndarray,
    coms: Any,
    inertias: Any,
    *,
    inertial_frames: Any = None,
    name: str = "robot",
    joint_names: Sequence[str] | None = None,
    lower: Any = None,
    upper: Any = None,
    velocity_limit: Any = None,
    effort_limit: Any = None,
    viscous: Any = 0.0,
    coulomb: Any = 0.0,
    armature: Any = 0.0,
    flange: Any = None,
    base: Any = None,
    gravity: Any = (0.0, 0.0, -9.81),
    configurations: Mapping[str, Any] | None = None,
    source: str = "",
) -> RobotModel:
    """Build a revolute chain from a modified (Craig) D-H table and link inertials.

    Parameters
    ----------
    table : array_like, shape (n, 4), or mapping with keys ``a, alpha, d, offset``
        Rows ``(a_{i-1} [m], alpha_{i-1} [rad], d_i [m], offset_i [rad])``.
    masses : array_like, shape (n,)
        Link masses [kg].
    coms : array_like, shape (n, 3)
        Centres of mass [m], in the D-H link frames, or in ``inertial_frames`` if given.
    inertias : array_like, shape (n, 3, 3) or (n, 6)
        Inertia about the centre of mass [kg m^2]; rows of six are ``ixx, ixy, ixz, iyy, iyz, izz``.
    inertial_frames : array_like, shape (n, 4, 4), optional
        Pose of the frame each link's ``coms`` and ``inertias`` are written in, relative to that
        link's D-H frame. Use it when the inertials come from a vendor file whose link frames
        differ from the D-H ones (for the xArm6, link 2 is turned by the joint-2 offset).
    lower, upper, velocity_limit, effort_limit : array_like, shape (n,), optional
        Limits [rad], [rad/s], [N m]; unlimited (``inf``) where omitted.
    viscous, coulomb, armature : float or array_like, shape (n,)
        Joint friction [N m s/rad], [N m] and reflected rotor inertia [kg m^2].
    flange : array_like, shape (4, 4), optional
        Flange frame in the last D-H frame (identity by default).
    base : array_like, shape (4, 4), optional
        Base frame in the world (identity by default).
    gravity : array_like, shape (3,)
        [m/s^2] in the world frame.
    configurations : mapping, optional
        Named configurations [rad].
    """
    dh = _dh_array(table)
    n = dh.shape[0]
    placements = np.stack([dh_placement(*row) for row in dh])
    masses = np.asarray(masses, dtype=float)
    coms = np.asarray(coms, dtype=float)
    inertias = _inertia_tensors(inertias, n)
    if coms.shape != (n, 3):
        raise ModelError(f"coms must have shape ({n}, 3) for a {n}-joint table, got {coms.shape}")
    if inertial_frames is not None:
        frames = np.asarray(inertial_frames, dtype=float)
        if frames.shape != (n, 4, 4):
            raise ModelError(f"inertial_frames must have shape ({n}, 4, 4), got {frames.shape}")
        coms = np.einsum("nij,nj->ni", frames[:, :3, :3], coms) + frames[:, :3, 3]
        inertias = np.einsum("nij,njk,nlk->nil", frames[:, :3, :3], inertias, frames[:, :3, :3])

    def per_joint(value: Any, default: float) -> np.ndarray:
        if value is None:
            return np.full(n, default)
        return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()

    return RobotModel(
        name=name,
        joint_names=tuple(joint_names)
        if joint_names is not None
        else tuple(f"joint{i + 1}" for i in range(n)),
        placements=placements,
        axes=np.tile([0.0, 0.0, 1.0], (n, 1)),
        masses=masses,
        coms=coms,
        inertias=inertias,
        lower=per_joint(lower, -np.inf),
        upper=per_joint(upper, np.inf),
        velocity_limit=per_joint(velocity_limit, np.inf),
        effort_limit=per_joint(effort_limit, np.inf),
        viscous=per_joint(viscous, 0.0),
        coulomb=per_joint(coulomb, 0.0),
        armature=per_joint(armature, 0.0),
        flange=np.eye(4) if flange is None else flange,
        base=np.eye(4) if base is None else base,
        gravity=gravity,
        configurations=dict(configurations or {}),
        source=source,
    )


def _inertia_tensors(inertias: Any, n: int) -> np.ndarray:
    arr = np.asarray(inertias, dtype=float)
    if arr.shape == (n, 6):
        ixx, ixy, ixz, iyy, iyz, izz = arr.T
        arr = np.stack(
            [np.stack([ixx, ixy, ixz], -1), np.stack([ixy, iyy, iyz], -1), np.stack([ixz, iyz, izz], -1)],
            axis=1,
        )
    if arr.shape != (n, 3, 3):
        raise ModelError(
            f"inertias must have shape ({n}, 3, 3) or ({n}, 6) [ixx, ixy, ixz, iyy, iyz, izz], "
            f"got {arr.shape}"
        )
    return arr
