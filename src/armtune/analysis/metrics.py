"""Tracking metrics from time series: error indices, RMS and peak errors, flange errors, control effort.

The paper tunes on per-sample *sums* (its IAE is ``sum_k (|e1| + ... + |e6|)`` over the logged samples,
so its values scale with the logging rate), while control texts define the indices as *integrals*
over time. Both are here, under one definition each, so that the compiled simulator, which accumulates
the same quantities on the fly, can be checked against them to 1e-9.

Definitions (per joint ``j``; samples ``k = 0 .. T-1`` including both ends; ``s_k = t_k - t_0`` is the
time since the first sample, the weight of the time-weighted indices)

===========  ==========================================  ==========================================
index        ``kind="integral"`` (trapezoid rule)        ``kind="sum"`` (per sample, the paper's)
===========  ==========================================  ==========================================
ISE          ``Trap(e^2)``            [rad^2 s]          ``sum_k e_k^2``            [rad^2]
IAE          ``Trap(|e|)``            [rad s]            ``sum_k |e_k|``            [rad]
ITSE         ``Trap(s e^2)``          [rad^2 s^2]        ``sum_k s_k e_k^2``        [rad^2 s]
ITAE         ``Trap(s |e|)``          [rad s^2]          ``sum_k s_k |e_k|``        [rad s]
effort_sq    ``sum_k tau_k^2 dt_k``   [N^2 m^2 s]        ``sum_k tau_k^2``          [N^2 m^2]
effort_abs   ``sum_k |tau_k| dt_k``   [N m s]            ``sum_k |tau_k|``          [N m]
===========  ==========================================  ==========================================

with ``Trap(g) = sum_{k=0}^{T-2} (t_{k+1} - t_k) (g_k + g_{k+1}) / 2`` and ``dt_k = t_{k+1} - t_k``.
The torque is a zero-order hold: ``tau_k`` acts over ``[t_k, t_{k+1})`` for ``k = 0 .. T-2``, so the
integral effort is exact for the applied torque (a torque logged at the last sample is never applied
and is ignored). Independent of ``kind``: ``RMS = sqrt(mean_k e_k^2)`` and ``max_abs = max_k |e_k|``
over all ``T`` samples, and at the flange, with ``d_k = |p_ref,k - p_k|`` (Euclidean, [m]),
``flange_rms = sqrt(mean_k d_k^2)`` and ``flange_max = max_k d_k``. :func:`cartesian_metrics` gives the
same position error in mm beside the orientation error, the angle of ``R_ref,k R_k^T`` in degrees
(RMS and maximum over the samples), from joint angles through forward kinematics.

Totals are sums over joints for the indices and the effort (the paper's Table 4 "total"); for RMS the
total is ``sqrt(sum_j RMS_j^2)``, the RMS of the joint-error vector's Euclidean norm, and for
``max_abs`` the maximum over joints, because a sum of RMS or peak values measures nothing.

On a uniform grid the two kinds are tied exactly: ``ISE = dt (ISE_sum - (e_0^2 + e_{T-1}^2) / 2)``
and ``ITSE = dt (ITSE_sum - s_{T-1} e_{T-1}^2 / 2)`` (the first weight is 0); likewise for IAE, ITAE.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from armtune.errors import MetricsError
from armtune.robot.model import RobotModel

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CARTESIAN_COLUMNS",
    "INDEX_NAMES",
    "TrackingMetrics",
    "cartesian_metrics",
    "error_indices",
    "flange_poses",
    "flange_positions",
    "pose_errors",
    "tracking_metrics",
    "trapezoid",
]

Kind = Literal["integral", "sum"]
_KINDS = ("integral", "sum")
#: The four error indices, in the order of :func:`error_indices`.
INDEX_NAMES = ("ISE", "IAE", "ITSE", "ITAE")
_UNITS = {
    "integral": {
        "ISE": "rad^2 s",
        "IAE": "rad s",
        "ITSE": "rad^2 s^2",
        "ITAE": "rad s^2",
        "effort_sq": "N^2 m^2 s",
        "effort_abs": "N m s",
    },
    "sum": {
        "ISE": "rad^2",
        "IAE": "rad",
        "ITSE": "rad^2 s",
        "ITAE": "rad s",
        "effort_sq": "N^2 m^2",
        "effort_abs": "N m",
    },
}
_COMMON_UNITS = {"RMS": "rad", "max_abs": "rad", "flange_rms": "m", "flange_max": "m"}


# --- validation -------------------------------------------------------------------------------
def _check_kind(kind: object) -> str:
    if kind not in _KINDS:
        raise MetricsError(f"kind must be 'integral' (trapezoid over t) or 'sum' (per sample), got {kind!r}")
    return str(kind)


def _finite(arr: np.ndarray, name: str, rows: np.ndarray | None = None) -> None:
    """Raise unless ``arr`` is finite (only the rows of the batch axis selected by ``rows``)."""
    view = arr if rows is None else arr[rows]
    bad = ~np.isfinite(view)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        if rows is not None:
            idx = (int(np.flatnonzero(rows)[idx[0]]), *idx[1:])
        hint = " (mark diverged candidates with diverged= to give them +inf metrics)" if arr.ndim == 3 else ""
        raise MetricsError(f"{name} holds a non-finite value ({arr[idx]}) at index {idx}{hint}")


def _check_time(t: object, min_samples: int = 2) -> np.ndarray:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise MetricsError(f"t must be a numeric array of times [s], got {type(t).__name__}") from None
    if arr.ndim != 1 or arr.size < min_samples:
        raise MetricsError(f"t must be 1-D with at least {min_samples} samples [s], got shape {arr.shape}")
    _finite(arr, "t")
    if np.any(np.diff(arr) <= 0.0):
        k = int(np.flatnonzero(np.diff(arr) <= 0.0)[0])
        raise MetricsError(f"t must increase strictly; t[{k}] = {arr[k]} >= t[{k + 1}] = {arr[k + 1]}")
    return arr


def _check_series(x: object, name: str, T: int) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise MetricsError(f"{name} must be a numeric array, got {type(x).__name__}") from None
    if arr.ndim not in (2, 3) or arr.shape[-2] != T:
        raise MetricsError(f"{name} must have shape ({T}, n) or (B, {T}, n), got {arr.shape}")
    if arr.shape[-1] < 1 or (arr.ndim == 3 and arr.shape[0] < 1):
        raise MetricsError(f"{name} is empty: shape {arr.shape}")
    return arr


# --- building blocks --------------------------------------------------------------------------
def trapezoid(t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Trapezoid rule over the time axis: ``sum_k (t_{k+1} - t_k) (g_k + g_{k+1}) / 2``.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Strictly increasing times [s].
    g : ndarray, shape (..., T, n)
        Samples; time is the second-to-last axis.

    Returns
    -------
    ndarray, shape (..., n)
    """
    t = _check_time(t)
    g = np.asarray(g, dtype=float)
    if g.ndim < 2 or g.shape[-2] != t.size:
        raise MetricsError(f"g must have shape (..., {t.size}, n), got {g.shape}")
    h = np.diff(t)[:, None]
    return np.sum(h * (g[..., :-1, :] + g[..., 1:, :]) / 2.0, axis=-2)


def error_indices(t: np.ndarray, e: np.ndarray, kind: Kind = "integral") -> dict[str, np.ndarray]:
    """ISE, IAE, ITSE and ITAE per joint (see the module docstring for the exact definitions).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing; the time weight is ``t - t[0]``.
    e : ndarray, shape (T, n) or (B, T, n)
        Joint errors ``q_ref - q`` [rad], finite.
    kind : {"integral", "sum"}
        Trapezoid integrals over ``t`` or plain sums over the samples.

    Returns
    -------
    dict
        ``{"ISE", "IAE", "ITSE", "ITAE"}`` to arrays of shape (n,) or (B, n).
    """
    kind = _check_kind(kind)
    t = _check_time(t, 2 if kind == "integral" else 1)
    e = _check_series(e, "e", t.size)
    _finite(e, "e")
    return _indices(t, e, kind)


def _indices(t: np.ndarray, e: np.ndarray, kind: str) -> dict[str, np.ndarray]:
    s = (t - t[0])[:, None]
    sq, ab = e * e, np.abs(e)
    series = {"ISE": sq, "IAE": ab, "ITSE": s * sq, "ITAE": s * ab}
    if kind == "sum":
        return {k: np.sum(g, axis=-2) for k, g in series.items()}
    h = np.diff(t)[:, None]
    return {k: np.sum(h * (g[..., :-1, :] + g[..., 1:, :]) / 2.0, axis=-2) for k, g in series.items()}


def flange_positions(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Flange origins in the world frame for a time series of joint angles (Pinocchio).

    Parameters
    ----------
    robot : RobotModel
    q : ndarray, shape (T, n) or (B, T, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (T, 3) or (B, T, 3)
        Flange positions [m], the translation of :func:`armtune.robot.fk`.
    """
    import pinocchio as pin

    from armtune.robot.pinocchio import FLANGE_FRAME, pinocchio_model

    if not isinstance(robot, RobotModel):
        raise MetricsError(f"robot must be a RobotModel, got {type(robot).__name__}")
    arr = np.asarray(q, dtype=float)
    if arr.ndim not in (2, 3) or arr.shape[-1] != robot.n:
        raise MetricsError(f"q must have shape (T, {robot.n}) or (B, T, {robot.n}) [rad], got {arr.shape}")
    _finite(arr, "q")
    model, data = pinocchio_model(robot)
    fid = model.getFrameId(FLANGE_FRAME)
    flat = arr.reshape(-1, robot.n)
    out = np.empty((flat.shape[0], 3))
    for k, qk in enumerate(flat):
        pin.framesForwardKinematics(model, data, qk)
        out[k] = data.oMf[fid].translation
    return out.reshape((*arr.shape[:-1], 3))


# --- the result -------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TrackingMetrics:
    """Tracking metrics of one run or of a batch (immutable); build with :func:`tracking_metrics`.

    Per-joint arrays have shape (n,) for one run and (B, n) for a batch; flange values are floats or
    (B,). Definitions and units are in the module docstring; :attr:`kind` says whether the four
    indices and the effort are trapezoid integrals (``"integral"``) or per-sample sums (``"sum"``).
    A candidate marked diverged has every value ``+inf``.

    Attributes
    ----------
    kind : {"integral", "sum"}
    ISE, IAE, ITSE, ITAE : ndarray, shape (n,) or (B, n)
    RMS : ndarray, shape (n,) or (B, n)
        Root mean square of the joint error over the samples [rad].
    max_abs : ndarray, shape (n,) or (B, n)
        Largest absolute joint error [rad].
    effort_sq, effort_abs : ndarray, shape (n,) or (B, n), or None
        Control effort, when a torque series was given.
    flange_rms, flange_max : float or ndarray, shape (B,), or None
        Flange position error [m], when flange data was given.
    joint_names : tuple of str
    diverged : ndarray of bool, shape (B,), or None
        Which candidates were marked diverged (batched input only).
    """

    kind: str
    ISE: np.ndarray
    IAE: np.ndarray
    ITSE: np.ndarray
    ITAE: np.ndarray
    RMS: np.ndarray
    max_abs: np.ndarray
    effort_sq: np.ndarray | None = None
    effort_abs: np.ndarray | None = None
    flange_rms: float | np.ndarray | None = None
    flange_max: float | np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    diverged: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.ISE.shape[-1])

    @property
    def batched(self) -> bool:
        """True for batched input (arrays with a leading candidate axis)."""
        return self.ISE.ndim == 2

    @property
    def batch_size(self) -> int:
        """Number of candidates (1 for unbatched input)."""
        return int(self.ISE.shape[0]) if self.batched else 1

    def label(self, name: str) -> str:
        """The name under which a quantity is reported: ``"IAE"`` for integrals, ``"IAE_sum"`` for sums.

        Quantities that do not depend on the kind (RMS, max_abs, flange) keep their names.
        """
        if name in (*INDEX_NAMES, "effort_sq", "effort_abs") and self.kind == "sum":
            return f"{name}_sum"
        return name

    def unit(self, name: str) -> str:
        """Unit of a quantity under this kind, e.g. ``"rad^2 s"`` for the integral ISE."""
        return _UNITS[self.kind].get(name) or _COMMON_UNITS[name]

    def total(self, name: str) -> float | np.ndarray:
        """Total over joints: the sum for the indices and the effort, ``sqrt(sum RMS^2)`` for RMS,
        the maximum for max_abs; a float, or shape (B,) for a batch."""
        if name in ("flange_rms", "flange_max"):
            value = getattr(self, name)
            if value is None:
                raise MetricsError(f"{name} was not computed: pass flange positions or a robot with q")
            return value
        per = getattr(self, name, None) if name in self._joint_fields() else None
        if per is None:
            raise MetricsError(f"no per-joint quantity {name!r} here; available: {self._joint_fields()}")
        if name == "RMS":
            out = np.sqrt(np.sum(per * per, axis=-1))
        elif name == "max_abs":
            out = np.max(per, axis=-1)
        else:
            out = np.sum(per, axis=-1)
        return out if self.batched else float(out)

    @property
    def totals(self) -> dict[str, float | np.ndarray]:
        """:meth:`total` of every quantity present, keyed by :meth:`label`."""
        names = [*self._joint_fields()]
        names += [k for k in ("flange_rms", "flange_max") if getattr(self, k) is not None]
        return {self.label(k): self.total(k) for k in names}

    def _joint_fields(self) -> tuple[str, ...]:
        names = [*INDEX_NAMES, "RMS", "max_abs"]
        names += [k for k in ("effort_sq", "effort_abs") if getattr(self, k) is not None]
        return tuple(names)

    def as_dict(self) -> dict[str, object]:
        """Flat mapping: ``kind``, totals under :meth:`label` (``"ISE"`` / ``"ISE_sum"``) and per joint
        under ``label + "_j" + joint number`` (``"IAE_sum_j6"``); floats for one run, (B,) arrays for a
        batch."""
        out: dict[str, object] = {"kind": self.kind}
        out.update(self.totals)
        for name in self._joint_fields():
            per = getattr(self, name)
            for j in range(self.n):
                value = per[..., j]
                out[f"{self.label(name)}_j{j + 1}"] = value.copy() if self.batched else float(value)
        return out

    def to_frame(self) -> pd.DataFrame:
        """A pandas DataFrame with one row per joint plus a ``"total"`` row (per candidate for a batch).

        Columns are the :meth:`label` names; the flange columns are filled on the total rows only.
        The index is ``joint`` (names, then ``"total"``), or ``(candidate, joint)`` for a batch. Units
        are in ``frame.attrs["units"]``, the kind in ``frame.attrs["kind"]``.
        """
        import pandas as pd

        names = self.joint_names or tuple(f"joint{j + 1}" for j in range(self.n))
        rows = [*names, "total"]
        flange = [k for k in ("flange_rms", "flange_max") if getattr(self, k) is not None]
        frames = []
        for b in range(self.batch_size):
            data: dict[str, np.ndarray] = {}
            for name in self._joint_fields():
                per = np.atleast_2d(getattr(self, name))[b]
                tot = np.atleast_1d(self.total(name))[b]
                data[self.label(name)] = np.append(per, tot)
            for name in flange:
                col = np.full(self.n + 1, np.nan)
                col[-1] = np.atleast_1d(getattr(self, name))[b]
                data[name] = col
            frames.append(pd.DataFrame(data, index=pd.Index(rows, name="joint")))
        if self.batched:
            frame = pd.concat(frames, keys=range(self.batch_size), names=["candidate", "joint"])
        else:
            frame = frames[0]
        frame.attrs["kind"] = self.kind
        frame.attrs["units"] = {self.label(k): self.unit(k) for k in (*self._joint_fields(), *flange)}
        return frame

    def __repr__(self) -> str:
        what = f"B={self.batch_size}, " if self.batched else ""
        iae = self.total("IAE")
        shown = f"{iae:.4g}" if not self.batched else f"{np.min(iae):.4g}..{np.max(iae):.4g}"
        return f"TrackingMetrics(kind={self.kind!r}, {what}n={self.n}, {self.label('IAE')} total={shown})"


def tracking_metrics(
    t: np.ndarray,
    e: np.ndarray,
    *,
    kind: Kind = "integral",
    tau: np.ndarray | None = None,
    flange: np.ndarray | None = None,
    flange_ref: np.ndarray | None = None,
    robot: RobotModel | None = None,
    q: np.ndarray | None = None,
    q_ref: np.ndarray | None = None,
    diverged: np.ndarray | None = None,
    joint_names: Sequence[str] | None = None,
) -> TrackingMetrics:
    """Tracking metrics of joint errors, torques and flange positions (definitions in the module doc).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing (any grid; the time weight is ``t - t[0]``).
    e : ndarray, shape (T, n) or (B, T, n)
        Joint errors ``q_ref - q`` [rad].
    kind : {"integral", "sum"}
        Trapezoid integrals over ``t`` or the paper's per-sample sums, for the indices and the effort.
    tau : ndarray, shape (T - 1, n), (T, n), (B, T - 1, n) or (B, T, n), optional
        Joint torques [N m], ``tau[k]`` held over ``[t_k, t_{k+1})`` (a last sample is ignored). An
        unbatched series with a batched ``e`` is shared.
    flange, flange_ref : ndarray, shape (T, 3) or (B, T, 3), optional
        Actual and reference flange positions [m], world frame. Give both, or neither.
    robot : RobotModel, optional
        With ``q`` and ``q_ref``, the flange positions are computed by forward kinematics
        (:func:`flange_positions`) instead.
    q, q_ref : ndarray, shape (T, n) or (B, T, n), optional
        Actual and reference joint angles [rad] for the flange error.
    diverged : ndarray of bool, shape (B,), optional
        Candidates whose run stopped early (batched ``e`` only): their metrics are ``+inf`` and their
        series may hold anything (NaN, inf, stale values); the others are computed as usual.
    joint_names : sequence of str, optional
        Row labels for :meth:`TrackingMetrics.to_frame` (e.g. ``robot.joint_names``).

    Returns
    -------
    TrackingMetrics
    """
    kind = _check_kind(kind)
    t = _check_time(t, 2 if kind == "integral" else 1)
    e = _check_series(e, "e", t.size)
    T, n = t.size, e.shape[-1]
    rows = None
    if diverged is not None:
        if e.ndim != 3:
            raise MetricsError("diverged= applies to batched errors of shape (B, T, n)")
        rows = np.asarray(diverged)
        if rows.shape != (e.shape[0],) or rows.dtype != bool:
            raise MetricsError(f"diverged must be a boolean array of shape ({e.shape[0]},), got {rows.shape}")
        ok = ~rows
        e = np.where(rows[:, None, None], 0.0, e)
    else:
        ok = None
    _finite(e, "e", ok)

    idx = _indices(t, e, kind)
    fields: dict[str, object] = dict(idx)
    fields["RMS"] = np.sqrt(np.mean(e * e, axis=-2))
    fields["max_abs"] = np.max(np.abs(e), axis=-2)

    if tau is not None:
        tq = _torque(tau, e, T, n)
        if rows is not None and tq.ndim == 3:
            tq = np.where(rows[:, None, None], 0.0, tq)
        _finite(tq, "tau", ok if tq.ndim == 3 else None)
        sq, ab = tq * tq, np.abs(tq)
        if kind == "integral":
            h = np.diff(t)[:, None]
            sq, ab = sq * h, ab * h
        fields["effort_sq"] = np.broadcast_to(np.sum(sq, axis=-2), idx["ISE"].shape).copy()
        fields["effort_abs"] = np.broadcast_to(np.sum(ab, axis=-2), idx["ISE"].shape).copy()

    pos = _flange_inputs(e, T, flange, flange_ref, robot, q, q_ref, rows)
    if pos is not None:
        p, p_ref = pos
        _finite(p, "flange", ok if p.ndim == 3 else None)
        _finite(p_ref, "flange_ref", ok if p_ref.ndim == 3 else None)
        d2 = np.sum((p_ref - p) ** 2, axis=-1)
        if e.ndim == 3:
            d2 = np.broadcast_to(d2, (e.shape[0], T))
        rms, peak = np.sqrt(np.mean(d2, axis=-1)), np.sqrt(np.max(d2, axis=-1))
        fields["flange_rms"] = rms if e.ndim == 3 else float(rms)
        fields["flange_max"] = peak if e.ndim == 3 else float(peak)

    if rows is not None and rows.any():
        for key, value in fields.items():
            if isinstance(value, np.ndarray):
                value = value.copy()
                value[rows] = np.inf
                fields[key] = value
    names = tuple(str(s) for s in joint_names) if joint_names is not None else ()
    if names and len(names) != n:
        raise MetricsError(f"joint_names has {len(names)} names for {n} joints")
    for value in fields.values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return TrackingMetrics(
        kind=kind,
        joint_names=names,
        diverged=None if rows is None else rows.copy(),
        **fields,  # type: ignore[arg-type]
    )


def _torque(tau: object, e: np.ndarray, T: int, n: int) -> np.ndarray:
    try:
        tq = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise MetricsError(f"tau must be a numeric array [N m], got {type(tau).__name__}") from None
    ok_len = tq.ndim >= 2 and tq.shape[-2] in (T - 1, T) and tq.shape[-1] == n
    ok_batch = tq.ndim == 2 or (tq.ndim == 3 and e.ndim == 3 and tq.shape[0] == e.shape[0])
    if not (ok_len and ok_batch):
        raise MetricsError(
            f"tau must have shape ({T - 1}, {n}) or ({T}, {n}) (batched: a leading axis of "
            f"{e.shape[0] if e.ndim == 3 else 'B'}) [N m], got {tq.shape}"
        )
    return tq[..., : T - 1, :]


def _flange_inputs(
    e: np.ndarray,
    T: int,
    flange: object,
    flange_ref: object,
    robot: RobotModel | None,
    q: object,
    q_ref: object,
    rows: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray] | None:
    given_pos = flange is not None or flange_ref is not None
    given_q = robot is not None or q is not None or q_ref is not None
    if given_pos and given_q:
        raise MetricsError("give flange positions (flange, flange_ref) or a robot with q and q_ref, not both")
    if not (given_pos or given_q):
        return None
    if given_pos:
        if flange is None or flange_ref is None:
            raise MetricsError("give both flange and flange_ref positions [m]")
        arrays = [np.asarray(flange, dtype=float), np.asarray(flange_ref, dtype=float)]
        shapes_ok = all(a.ndim in (2, 3) and a.shape[-2:] == (T, 3) for a in arrays)
        if not shapes_ok:
            raise MetricsError(
                f"flange positions must have shape ({T}, 3) or (B, {T}, 3) [m], "
                f"got {arrays[0].shape} and {arrays[1].shape}"
            )
    else:
        if robot is None or q is None or q_ref is None:
            raise MetricsError("the flange error by forward kinematics needs robot, q and q_ref together")
        qs = [np.asarray(q, dtype=float), np.asarray(q_ref, dtype=float)]
        for name, a in zip(("q", "q_ref"), qs, strict=True):
            if a.ndim not in (2, 3) or a.shape[-2] != T:
                raise MetricsError(f"{name} must have shape ({T}, n) or (B, {T}, n) [rad], got {a.shape}")
        if rows is not None:
            qs = [np.where(rows[:, None, None], 0.0, a) if a.ndim == 3 else a for a in qs]
        arrays = [flange_positions(robot, a) for a in qs]
    for a, name in zip(arrays, ("flange", "flange_ref"), strict=True):
        if a.ndim == 3 and (e.ndim != 3 or a.shape[0] != e.shape[0]):
            raise MetricsError(f"{name} has a batch axis of {a.shape[0]} but e has shape {e.shape}")
    p, p_ref = arrays
    if rows is not None:
        p = np.where(rows[:, None, None], 0.0, p) if p.ndim == 3 else p
        p_ref = np.where(rows[:, None, None], 0.0, p_ref) if p_ref.ndim == 3 else p_ref
    return p, p_ref


def torque_rate_sq(t: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Integral of the squared torque rate, ``sum_{k>=1} ((tau_k - tau_{k-1}) / dt_k)^2 dt_k``.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing.
    tau : ndarray, shape (T - 1, n)
        Applied (held) torques [N m], ``tau[k]`` over ``[t_k, t_{k+1})``.

    Returns
    -------
    ndarray, shape (n,)
        Per joint [N^2 m^2 / s] (a chatter measure: the held torque's jumps over the step).
    """
    t = _check_time(t, 2)
    tau = np.asarray(tau, dtype=float)
    if tau.ndim != 2 or tau.shape[0] != t.size - 1:
        raise MetricsError(f"tau must have shape ({t.size - 1}, n), got {tau.shape}")
    h = np.diff(t)[1:, None]
    return np.sum(((tau[1:] - tau[:-1]) / h) ** 2 * h, axis=0)


def feedback_effort_sq(t: np.ndarray, tau: np.ndarray, tau_ff: np.ndarray) -> np.ndarray:
    """Integral of the squared torque beyond the model's feed-forward, ``sum_k (tau_k - tau_ff,k)^2 dt_k``.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing.
    tau : ndarray, shape (T - 1, n)
        Applied (held) torques [N m].
    tau_ff : ndarray, shape (T, n) or (T - 1, n)
        The model's torque on the reference ``M0(q_d) qdd_d + C0 qd_d + G0`` [N m] (a last sample
        is ignored).

    Returns
    -------
    ndarray, shape (n,)
        Per joint [N^2 m^2 s]: the feedback's effort, without the gravity and inertia it must carry.
    """
    t = _check_time(t, 2)
    tau = np.asarray(tau, dtype=float)
    tau_ff = np.asarray(tau_ff, dtype=float)
    if tau.ndim != 2 or tau.shape[0] != t.size - 1 or tau_ff.shape[0] not in (t.size - 1, t.size):
        raise MetricsError(
            f"tau must have shape ({t.size - 1}, n) and tau_ff ({t.size}, n), got {tau.shape}, {tau_ff.shape}"
        )
    if tau_ff.shape[1:] != tau.shape[1:]:
        raise MetricsError(f"tau_ff must have shape ({t.size}, {tau.shape[1]}), got {tau_ff.shape}")
    d = tau - tau_ff[: t.size - 1]
    return np.sum(d * d * np.diff(t)[:, None], axis=0)


# --- Cartesian (flange pose) errors -----------------------------------------------------------
#: Columns of :func:`cartesian_metrics`, with their units.
CARTESIAN_COLUMNS = {
    "flange_pos_rms": "mm",
    "flange_pos_max": "mm",
    "flange_rot_rms": "deg",
    "flange_rot_max": "deg",
}


def flange_poses(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Flange poses in the world frame for a time series of joint angles (Pinocchio).

    Parameters
    ----------
    robot : RobotModel
    q : ndarray, shape (T, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (T, 4, 4)
        Homogeneous flange poses [m], those of :func:`armtune.robot.fk`.
    """
    import pinocchio as pin

    from armtune.robot.pinocchio import FLANGE_FRAME, pinocchio_model

    if not isinstance(robot, RobotModel):
        raise MetricsError(f"robot must be a RobotModel, got {type(robot).__name__}")
    arr = np.asarray(q, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != robot.n:
        raise MetricsError(f"q must have shape (T, {robot.n}) [rad], got {arr.shape}")
    _finite(arr, "q")
    model, data = pinocchio_model(robot)
    fid = model.getFrameId(FLANGE_FRAME)
    out = np.empty((arr.shape[0], 4, 4))
    for k, qk in enumerate(arr):
        pin.framesForwardKinematics(model, data, qk)
        out[k] = data.oMf[fid].homogeneous
    return out


def pose_errors(poses: np.ndarray, poses_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample flange position and orientation errors between two pose series.

    Parameters
    ----------
    poses, poses_ref : ndarray, shape (T, 4, 4)
        Actual and reference flange poses [m].

    Returns
    -------
    position : ndarray, shape (T,)
        ``|p_ref,k - p_k|`` [m].
    rotation : ndarray, shape (T,)
        The angle of ``R_ref,k R_k^T``, ``arccos((tr - 1) / 2)`` computed as
        ``atan2(|vee(R - R^T)| / 2, (tr - 1) / 2)`` (accurate near 0 and pi) [rad], in [0, pi].
    """
    P, Pr = np.asarray(poses, dtype=float), np.asarray(poses_ref, dtype=float)
    if P.ndim != 3 or P.shape[1:] != (4, 4) or Pr.shape != P.shape:
        raise MetricsError(
            f"poses and poses_ref must both have shape (T, 4, 4) [m], got {P.shape} and {Pr.shape}"
        )
    _finite(P, "poses")
    _finite(Pr, "poses_ref")
    position = np.linalg.norm(Pr[:, :3, 3] - P[:, :3, 3], axis=1)
    D = Pr[:, :3, :3] @ np.swapaxes(P[:, :3, :3], 1, 2)
    cos = (np.trace(D, axis1=1, axis2=2) - 1.0) / 2.0
    w = np.stack([D[:, 2, 1] - D[:, 1, 2], D[:, 0, 2] - D[:, 2, 0], D[:, 1, 0] - D[:, 0, 1]], axis=1)
    sin = np.linalg.norm(w, axis=1) / 2.0
    return position, np.arctan2(sin, cos)


def cartesian_metrics(robot: RobotModel, q: np.ndarray, q_ref: np.ndarray) -> dict[str, float]:
    """Flange tracking errors of one run through forward kinematics, in table units.

    Parameters
    ----------
    robot : RobotModel
        The kinematics of the arm (the nominal model; friction and inertia do not matter).
    q, q_ref : ndarray, shape (T, n)
        Recorded and desired joint angles [rad], on the same samples.

    Returns
    -------
    dict
        ``flange_pos_rms``, ``flange_pos_max`` [mm]: RMS and maximum over the samples of the flange
        origin's distance from its desired position; ``flange_rot_rms``, ``flange_rot_max`` [deg]:
        the same for the angle of the orientation error (see :func:`pose_errors`). Keys and units are
        :data:`CARTESIAN_COLUMNS`.
    """
    q, q_ref = np.asarray(q, dtype=float), np.asarray(q_ref, dtype=float)
    if q.shape != q_ref.shape:
        raise MetricsError(f"q and q_ref must have the same shape (T, n), got {q.shape} and {q_ref.shape}")
    d, a = pose_errors(flange_poses(robot, q), flange_poses(robot, q_ref))
    return {
        "flange_pos_rms": float(1e3 * np.sqrt(np.mean(d**2))),
        "flange_pos_max": float(1e3 * np.max(d)),
        "flange_rot_rms": float(np.degrees(np.sqrt(np.mean(a**2)))),
        "flange_rot_max": float(np.degrees(np.max(a))),
    }
