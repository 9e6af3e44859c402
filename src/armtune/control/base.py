"""The controller interface: a parameter set the simulator can pack into its compiled loop.

A controller object holds gains and settings only (immutable); the compiled step lives in
:mod:`armtune.control.laws` (and :mod:`armtune.control.fuzzy` for the scheduler) and is shared by the
kernel and the reference engine. A batch of controllers of the same structure (law, torque mode,
scheduler on or off) runs in one kernel call, one parameter row each.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from armtune.control.laws import LAWS, MODES, pack_row
from armtune.errors import ControllerError


def per_joint(value: Any, n: int, name: str) -> np.ndarray:
    """A scalar or a length-``n`` vector as a finite float vector (n,)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ControllerError(
            f"{name} must be a scalar or have one entry per joint ({n}), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ControllerError(f"{name} must be finite, got {arr}")
    return arr


@dataclass(frozen=True)
class ParameterSpec:
    """One tunable parameter: name, bounds and unit."""

    name: str
    low: float
    high: float
    unit: str = ""


@dataclass(frozen=True)
class Scheduling:
    """Compiled-loop data of a gain scheduler (see :class:`armtune.control.fuzzy_pd.FuzzyPD`).

    ``rules`` (2, m, m) are the Kp and Kd factor levels, ``centers`` and ``sigma`` (m,) the Gaussian
    sets on the normalised inputs, ``e_max``, ``de_max`` (n,) the normalisation [rad, rad/s], ``alpha``
    the low-pass coefficient per step and ``rate`` the bound on the factors' rate [1/s] (0: none).
    """

    rules: np.ndarray
    centers: np.ndarray
    sigma: np.ndarray
    e_max: np.ndarray
    de_max: np.ndarray
    alpha: float
    rate: float


class Controller:
    """Base class of the PD family and its extensions.

    Subclasses set ``law`` (``"parallel"`` or ``"cascade"``) and ``mode`` (``"ct_desired"``,
    ``"ct_measured"``, ``"pd_gravity"``, ``"pd_plain"``) and the gains ``kp``, ``kd``.
    """

    law: str = "parallel"
    mode: str = "ct_desired"
    kp: Any = 0.0
    kd: Any = 0.0

    def gains(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-joint ``(kp, kd)`` vectors, shape (n,) each."""
        kp = per_joint(self.kp, n, "kp")
        kd = per_joint(self.kd, n, "kd")
        if np.any(kp < 0) or np.any(kd < 0):
            raise ControllerError(f"gains must be non-negative, got kp={kp}, kd={kd}")
        return kp, kd

    def scheduling(self, n: int) -> Scheduling | None:
        """The gain scheduler's data, or None for a fixed-gain controller."""
        return None

    def structure(self) -> tuple[int, int, bool]:
        """``(law, mode, scheduled)`` codes; a batch must share them."""
        if self.law not in LAWS:
            raise ControllerError(f"unknown law {self.law!r}; use one of {sorted(LAWS)}")
        if self.mode not in MODES:
            raise ControllerError(f"unknown torque mode {self.mode!r}; use one of {sorted(MODES)}")
        return LAWS[self.law], MODES[self.mode], self.scheduling(1) is not None

    def param_row(self, n: int) -> np.ndarray:
        """The kernel's parameter row: ``kp (n), kd (n), e_max (n), de_max (n), alpha, rate``."""
        kp, kd = self.gains(n)
        sched = self.scheduling(n)
        if sched is None:
            return pack_row(kp, kd, np.ones(n), np.ones(n), 1.0, 0.0)
        return pack_row(kp, kd, sched.e_max, sched.de_max, sched.alpha, sched.rate)

    @classmethod
    def param_space(cls) -> tuple[ParameterSpec, ...]:
        """Parameters a tuner may vary, with bounds (the paper's search box for the PD gains)."""
        return (ParameterSpec("kp", 0.0, 200.0, "1/s^2"), ParameterSpec("kd", 0.0, 200.0, "1/s"))

    def with_gains(self, kp: Any, kd: Any) -> Controller:
        """A copy with new base gains ``kp, kd`` (scalars or per-joint vectors); the rest unchanged."""
        return dataclasses.replace(self, kp=kp, kd=kd)  # type: ignore[type-var]

    def describe(self) -> str:
        """One line naming the law and gains."""
        return f"{type(self).__name__}(law={self.law}, mode={self.mode}, kp={self.kp}, kd={self.kd})"


_MODEL_STATES = {"desired": "ct_desired", "measured": "ct_measured"}


class ComputedTorqueModel:
    """Mixin of the computed-torque laws: where the nominal model is evaluated.

    ``model_state = "desired"`` evaluates M0, C0 and G0 on the reference (the paper's eq. 4 and 9 as
    the authors' code does; computed once per trajectory), ``"measured"`` on the measured state (the
    textbook computed torque).
    """

    model_state: str = "desired"

    def __post_init__(self) -> None:
        if self.model_state not in _MODEL_STATES:
            raise ControllerError(f"model_state must be 'desired' or 'measured', got {self.model_state!r}")

    @property
    def mode(self) -> str:
        return _MODEL_STATES[self.model_state]
