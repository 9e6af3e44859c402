"""The sampled disturbance of a run: :class:`Disturbance`, one seeded realisation (wrench and sensor
noise arrays, quantisation steps), and :func:`combine`.

All arrays are time-major at the control period ``dt``: sample ``k`` belongs to time ``k dt`` from
the start of the motion, ``T`` samples in all; an optional leading batch axis ``B`` gives each
candidate of a batch its own realisation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from armtune._checks import first_nonfinite
from armtune.disturbances._checks import _check_dt, _check_int, _check_vector, _vector
from armtune.disturbances.wrenches import WRENCH_LABELS
from armtune.errors import DisturbanceError

if TYPE_CHECKING:
    import pandas as pd


def _as_array(value: object, name: str, ndim: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float, copy=True, order="C")
    except (TypeError, ValueError):
        raise DisturbanceError(f"{name} must be a numeric array, got {type(value).__name__}") from None
    if arr.ndim == ndim - 1:
        arr = arr[None]
    if arr.ndim != ndim:
        raise DisturbanceError(f"{name} must have {ndim - 1} or {ndim} dimensions, got shape {arr.shape}")
    first = first_nonfinite(arr)
    if first is not None:
        raise DisturbanceError(
            f"{name} holds a non-finite value ({arr[first]}) at index {first}; disturbances must be finite"
        )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False, kw_only=True)
class Disturbance:
    """A sampled disturbance realisation, the arrays the simulator reads (immutable).

    Build one with :meth:`none`, :meth:`from_parts`, :func:`make_disturbance`, or directly. A
    leading axis of length 1 is shared by every candidate of a batch; of length ``B``, row ``b``
    belongs to candidate ``b``. 2-D arrays given to the constructor get a leading axis of 1.

    Attributes
    ----------
    wrench : ndarray, shape (Bw, T, 6)
        Wrench applied *to* the flange at sample ``k`` and held over control step ``k``: force [N]
        then moment [N m], world-aligned axes, the moment about the flange origin. The simulator
        applies ``J(q)^T wrench[b, k]`` with the flange Jacobian of the actual state.
    q_noise : ndarray, shape (Bn, T, n)
        Noise added to the measured joint positions [rad] at sample ``k``.
    qd_noise : ndarray, shape (Bn, T, n)
        Noise added to the measured joint velocities [rad/s].
    q_quantum : ndarray, shape (n,)
        Position quantisation steps [rad] (0: none).
    qd_quantum : ndarray, shape (n,)
        Velocity quantisation steps [rad/s] (0: none). The controller sees
        ``quantize(q + q_noise[b, k], q_quantum)`` (:func:`measure`), likewise for ``qd``.
    dt : float
        The control period the arrays were sampled at [s].
    label : str
        What the realisation is (a preset name, a sum of components).

    Notes
    -----
    ``Bw`` and ``Bn`` are each 1 or the batch size ``B``; :attr:`batch_size` is their maximum.
    """

    wrench: np.ndarray
    q_noise: np.ndarray
    qd_noise: np.ndarray
    q_quantum: np.ndarray
    qd_quantum: np.ndarray
    dt: float
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _check_dt(self.dt))
        wrench = _as_array(self.wrench, "wrench", 3)
        if wrench.shape[2] != 6:
            raise DisturbanceError(f"wrench must have shape (B, T, 6) [N, N m], got {wrench.shape}")
        q_noise = _as_array(self.q_noise, "q_noise", 3)
        qd_noise = _as_array(self.qd_noise, "qd_noise", 3)
        if q_noise.shape != qd_noise.shape:
            raise DisturbanceError(
                f"q_noise {q_noise.shape} and qd_noise {qd_noise.shape} must have the same shape (B, T, n)"
            )
        T, n = wrench.shape[1], q_noise.shape[2]
        if T < 1 or n < 1:
            raise DisturbanceError(f"a disturbance needs T >= 1 samples and n >= 1 joints, got T={T}, n={n}")
        if q_noise.shape[1] != T:
            raise DisturbanceError(f"wrench has T = {T} samples but the noise has {q_noise.shape[1]}")
        bw, bn = wrench.shape[0], q_noise.shape[0]
        if bw < 1 or bn < 1 or (bw != bn and min(bw, bn) != 1):
            raise DisturbanceError(
                f"batch axes must be 1 (shared) or one common B, got {bw} for wrench and {bn} for noise"
            )
        for name in ("q_quantum", "qd_quantum"):
            arr = _check_vector(getattr(self, name), name, n, "rad" if name == "q_quantum" else "rad/s")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "wrench", wrench)
        object.__setattr__(self, "q_noise", q_noise)
        object.__setattr__(self, "qd_noise", qd_noise)
        object.__setattr__(self, "label", str(self.label))

    # -- constructors ------------------------------------------------------------------------
    @classmethod
    def none(cls, T: int, n: int, dt: float = 1e-3) -> Disturbance:
        """No wrench, no noise, no quantisation: shared zeros of ``T`` samples for ``n`` joints."""
        return cls.from_parts(T=T, n=n, dt=dt, label="none")

    @classmethod
    def from_parts(
        cls,
        *,
        T: int,
        n: int,
        dt: float,
        wrench: np.ndarray | None = None,
        q_noise: np.ndarray | None = None,
        qd_noise: np.ndarray | None = None,
        q_quantum: float | np.ndarray = 0.0,
        qd_quantum: float | np.ndarray = 0.0,
        label: str = "",
    ) -> Disturbance:
        """Assemble a disturbance, filling the parts not given with shared zeros.

        Parameters
        ----------
        T, n : int
            Samples and joints.
        dt : float
            Control period [s].
        wrench : ndarray, shape (T, 6) or (Bw, T, 6), optional
            Flange wrench [N, N m], e.g. from :func:`poisson_bump_wrench`.
        q_noise, qd_noise : ndarray, shape (T, n) or (Bn, T, n), optional
            Measurement noise [rad, rad/s], e.g. from :func:`measurement_noise`; a missing one is
            zero with the other's batch size.
        q_quantum, qd_quantum : float or ndarray, shape (n,)
            Quantisation steps [rad, rad/s].
        label : str
        """
        T = _check_int(T, "T (number of samples)", 1)
        n = _check_int(n, "n (number of joints)", 1)
        w = np.zeros((1, T, 6)) if wrench is None else wrench
        if q_noise is None and qd_noise is None:
            q_noise = qd_noise = np.zeros((1, T, n))
        elif q_noise is None:
            q_noise = np.zeros(np.shape(qd_noise))
        elif qd_noise is None:
            qd_noise = np.zeros(np.shape(q_noise))
        d = cls(
            wrench=w,
            q_noise=q_noise,
            qd_noise=qd_noise,
            q_quantum=q_quantum,
            qd_quantum=qd_quantum,
            dt=dt,
            label=label,
        )
        d.check(T=T, n=n)
        return d

    # -- shape ---------------------------------------------------------------------------------
    @property
    def T(self) -> int:
        """Number of samples."""
        return int(self.wrench.shape[1])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_noise.shape[2])

    @property
    def batch_size(self) -> int:
        """Number of distinct realisations, ``max(Bw, Bn)``; 1 when shared by the whole batch."""
        return int(max(self.wrench.shape[0], self.q_noise.shape[0]))

    @property
    def shared(self) -> bool:
        """True when every candidate of a batch sees the same realisation."""
        return self.batch_size == 1

    @property
    def t(self) -> np.ndarray:
        """Sample times from the start of the motion, ``dt * arange(T)``, shape (T,) [s]."""
        return self.dt * np.arange(self.T)

    @property
    def has_wrench(self) -> bool:
        """True if any wrench sample is non-zero (the simulator may skip ``J^T F`` otherwise)."""
        return bool(np.any(self.wrench))

    @property
    def has_noise(self) -> bool:
        """True if any noise sample is non-zero."""
        return bool(np.any(self.q_noise) or np.any(self.qd_noise))

    @property
    def has_quantization(self) -> bool:
        """True if any quantisation step is non-zero."""
        return bool(np.any(self.q_quantum) or np.any(self.qd_quantum))

    def check(self, *, T: int | None = None, n: int | None = None, dt: float | None = None) -> None:
        """Raise :class:`DisturbanceError` unless the realisation fits a simulation of this size.

        Parameters
        ----------
        T : int, optional
            Samples the simulation logs.
        n : int, optional
            Joints of the robot.
        dt : float, optional
            Control period of the simulation [s]; must equal :attr:`dt` to 1e-12 relative.
        """
        if T is not None and self.T != T:
            raise DisturbanceError(f"the disturbance has {self.T} samples, the simulation {T}; resample it")
        if n is not None and self.n != n:
            raise DisturbanceError(f"the disturbance is for {self.n} joints, the robot has {n}")
        if dt is not None and abs(self.dt - dt) > 1e-12 * max(abs(dt), self.dt):
            raise DisturbanceError(
                f"the disturbance was sampled at dt = {self.dt} s, the simulation runs at {dt} s; "
                "sample it at the simulation's control period"
            )

    def check_batch(self, B: int) -> None:
        """Raise :class:`DisturbanceError` unless the realisation serves a batch of ``B`` candidates."""
        if self.batch_size not in (1, B):
            raise DisturbanceError(
                f"the disturbance has {self.batch_size} realisations but the batch has {B} candidates; "
                "use a shared one (batch=1) or one per candidate"
            )

    def select(self, b: int) -> Disturbance:
        """The realisation candidate ``b`` sees, as a shared disturbance (batch axis 1)."""
        b = _check_int(b, "b", 0)
        if b >= self.batch_size:
            raise DisturbanceError(f"candidate {b} out of range for {self.batch_size} realisations")
        w = self.wrench[b if self.wrench.shape[0] > 1 else 0]
        kn = b if self.q_noise.shape[0] > 1 else 0
        return replace(
            self,
            wrench=w,
            q_noise=self.q_noise[kn],
            qd_noise=self.qd_noise[kn],
            label=f"{self.label}[{b}]" if self.batch_size > 1 else self.label,
        )

    # -- combination ---------------------------------------------------------------------------
    def __add__(self, other: object) -> Disturbance:
        if not isinstance(other, Disturbance):
            return NotImplemented
        return combine(self, other)

    # -- output --------------------------------------------------------------------------------
    def to_frame(self) -> pd.DataFrame:
        """The samples as a long pandas DataFrame, one row per (candidate, sample).

        Columns ``candidate``, ``k``, ``t`` [s], ``Fx, Fy, Fz`` [N], ``Mx, My, Mz`` [N m],
        ``q_noise1..n`` [rad], ``qd_noise1..n`` [rad/s]; a shared part is repeated for every
        candidate. The quantisation steps, ``dt`` and the label are in ``frame.attrs``.
        """
        import pandas as pd

        B, T, n = self.batch_size, self.T, self.n
        w = np.broadcast_to(self.wrench, (B, T, 6)).reshape(B * T, 6)
        qn = np.broadcast_to(self.q_noise, (B, T, n)).reshape(B * T, n)
        qdn = np.broadcast_to(self.qd_noise, (B, T, n)).reshape(B * T, n)
        data: dict[str, np.ndarray] = {
            "candidate": np.repeat(np.arange(B), T),
            "k": np.tile(np.arange(T), B),
            "t": np.tile(self.t, B),
        }
        for i, name in enumerate(WRENCH_LABELS):
            data[name] = w[:, i]
        for j in range(n):
            data[f"q_noise{j + 1}"] = qn[:, j]
        for j in range(n):
            data[f"qd_noise{j + 1}"] = qdn[:, j]
        frame = pd.DataFrame(data)
        frame.attrs.update(
            dt=self.dt,
            label=self.label,
            q_quantum=self.q_quantum.tolist(),
            qd_quantum=self.qd_quantum.tolist(),
        )
        return frame

    def describe(self) -> str:
        """A few lines of summary statistics (over all realisations) with units."""
        f = np.linalg.norm(self.wrench[..., :3], axis=-1)
        mo = np.linalg.norm(self.wrench[..., 3:], axis=-1)
        impulse = np.sum(f, axis=1) * self.dt
        share = "shared by the batch" if self.shared else f"{self.batch_size} per-candidate realisations"
        lines = [
            f"Disturbance {self.label or '(unlabelled)'}: T = {self.T} samples at dt = {self.dt:g} s "
            f"({(self.T - 1) * self.dt:g} s), n = {self.n} joints, {share}",
            f"  flange force |F|: peak {f.max():.4g} N, RMS {np.sqrt(np.mean(f * f)):.4g} N, "
            f"integral of |F| dt up to {impulse.max():.4g} N s",
            f"  flange moment |M|: peak {mo.max():.4g} N m, RMS {np.sqrt(np.mean(mo * mo)):.4g} N m",
            "  q noise std [rad]: " + _vector(np.std(self.q_noise, axis=(0, 1))),
            "  qd noise std [rad/s]: " + _vector(np.std(self.qd_noise, axis=(0, 1))),
            "  quantisation q [rad]: "
            + _vector(self.q_quantum)
            + "; qd [rad/s]: "
            + _vector(self.qd_quantum),
        ]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"Disturbance(label={self.label!r}, T={self.T}, n={self.n}, dt={self.dt:g}, "
            f"wrench={self.wrench.shape}, noise={self.q_noise.shape})"
        )


def _merge_batch(a: np.ndarray, b: np.ndarray, name: str) -> np.ndarray:
    if a.shape[0] != b.shape[0] and min(a.shape[0], b.shape[0]) != 1:
        raise DisturbanceError(f"cannot add {name} with {a.shape[0]} and {b.shape[0]} realisations")
    return a + b


def _merge_quantum(a: np.ndarray, b: np.ndarray, name: str) -> np.ndarray:
    clash = (a > 0.0) & (b > 0.0) & (a != b)
    if np.any(clash):
        raise DisturbanceError(
            f"two different {name} steps ({a[clash]} and {b[clash]}) on the same joint; a sensor has one"
        )
    return np.maximum(a, b)


def combine(*parts: Disturbance) -> Disturbance:
    """Superpose disturbances: wrenches and noises add, quantisation steps merge.

    Batch axes broadcast (1 with B gives B). A joint may be quantised by at most one distinct step
    (the parts' non-zero steps must agree). ``a + b`` is ``combine(a, b)``.

    Parameters
    ----------
    *parts : Disturbance
        At least one, all with the same ``T``, ``n`` and ``dt``.
    """
    if not parts or not all(isinstance(p, Disturbance) for p in parts):
        raise DisturbanceError("combine() takes one or more Disturbance objects")
    first = parts[0]
    w, qn, qdn = first.wrench, first.q_noise, first.qd_noise
    qq, qdq = first.q_quantum, first.qd_quantum
    for p in parts[1:]:
        p.check(T=first.T, n=first.n, dt=first.dt)
        w = _merge_batch(w, p.wrench, "wrenches")
        qn = _merge_batch(qn, p.q_noise, "q noises")
        qdn = _merge_batch(qdn, p.qd_noise, "qd noises")
        qq = _merge_quantum(qq, p.q_quantum, "q quantisation")
        qdq = _merge_quantum(qdq, p.qd_quantum, "qd quantisation")
    return replace(
        first,
        wrench=w,
        q_noise=qn,
        qd_noise=qdn,
        q_quantum=qq,
        qd_quantum=qdq,
        label=" + ".join(p.label for p in parts if p.label),
    )
