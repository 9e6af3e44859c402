"""Fuzzy-PD: a PD-family controller whose gains a fuzzy scheduler multiplies, per joint, every step.

The paper's method adapts the PD gains online with a fuzzy inference system of the error and its
rate (eq. 10), smoothed by a low-pass filter (eq. 29). We read the scheduler's outputs as
*multiplicative factors* on the base gains, per joint:

``Kp_eff,j = Kp_j * F_p,j``, ``Kd_eff,j = Kd_j * F_d,j``,

where ``F`` is the first-order low-pass filter of the raw factors ``f = FIS(e_j / e_max_j,
de_j / de_max_j)``: ``F(0) = f(0)``, ``F(k) = F(k-1) + alpha (f(k) - F(k-1))`` per control step,
optionally with ``|F(k) - F(k-1)| <= rate * dt``. Any PD-family base works: the parallel computed
torque of eq. 4 (:class:`~armtune.control.pd.ComputedTorquePD`), the cascade of eq. 6-8
(:class:`~armtune.control.cascade.CascadePD`) and independent-joint PD; the base sets the law,
the torque mode and the gains. :meth:`FuzzyPD.scheduling` hands the rule tables, sets, scaling and
filter to the compiled simulation kernel, which evaluates the scheduler in the loop.

Which table suits depends on the base loop (see ``armtune/data/rules/*.toml`` for the shipped pair
and their rationale): ``"critical"`` for a near-critically-damped base (eq. 4 with Kp = 100,
Kd = 20), ``"overdamped"`` for the paper's gains on eq. 4 (poles near -157 and -0.77 rad/s).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtune._forward import Forwarded
from armtune.control.base import Controller, ParameterSpec, Scheduling, per_joint
from armtune.control.rules import SchedulerRules
from armtune.errors import ControllerError

#: Default low-pass coefficient per 1 ms step (time constant about 20 ms).
DEFAULT_ALPHA = 0.05


@dataclass(frozen=True)
class FuzzyPD(Controller):
    """A PD-family base controller with fuzzy-scheduled, low-pass-filtered gain factors.

    Parameters
    ----------
    base : Controller
        The fixed-gain PD-family controller whose ``kp`` and ``kd`` the factors multiply (its
        ``law``, ``mode`` and gains are used as they are).
    rules : SchedulerRules, str or Path
        The rule tables, or the name of a shipped table (``"critical"``, ``"overdamped"``) or the
        path of a TOML/CSV rule file.
    e_max : float or array_like, shape (n,)
        Position-error scale per joint [rad]: the scheduler sees ``clip(e / e_max, -1, 1)``.
    de_max : float or array_like, shape (n,)
        Error-rate scale per joint [rad/s].
    alpha : float
        Low-pass coefficient per control step, 0 < alpha <= 1 (1: no filtering). The reference
        recommends about 0.1 or less at 1 ms.
    rate : float
        Bound on the filtered factors' rate of change [1/s]; 0 for none.

    Notes
    -----
    Eq. (10) (product inference, centre average) gives the raw factors; eq. (29) is the low-pass
    filter on them. With all factors 1 (``SchedulerRules.ones()``) this is the base controller, to
    rounding: the compiled centre average of a constant table is 1 within 4 ulp, not exactly. A
    level of 1 at (ZO, ZO) is not an output of exactly 1 at ``e = de = 0`` either, since the
    neighbouring sets still fire there at ``0.5^4``: the shipped tables give a Kp factor of 1.021
    on track. Use :meth:`from_errors` to derive ``e_max``, ``de_max`` from a run of the base controller.
    """

    base: Controller
    rules: Any = "critical"
    e_max: Any = 0.01
    de_max: Any = 0.1
    alpha: float = DEFAULT_ALPHA
    rate: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.base, Controller):
            raise ControllerError(f"base must be a PD-family Controller, got {type(self.base).__name__}")
        if isinstance(self.base, FuzzyPD) or self.base.scheduling(1) is not None:
            raise ControllerError(
                "the base of a FuzzyPD must be a fixed-gain controller, not a scheduled one"
            )
        rules = self.rules
        if isinstance(rules, str | Path):
            rules = SchedulerRules.load(rules)
        if not isinstance(rules, SchedulerRules):
            raise ControllerError(
                "rules must be SchedulerRules, a shipped table name or a rule file path, "
                f"got {type(rules).__name__}"
            )
        object.__setattr__(self, "rules", rules)
        for key in ("e_max", "de_max"):
            arr = np.asarray(getattr(self, key), dtype=float)
            if arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(arr > 0.0):
                raise ControllerError(
                    f"{key} must be a positive finite scalar or one value per joint, "
                    f"got {getattr(self, key)!r}"
                )
        alpha = float(self.alpha)
        if not (np.isfinite(alpha) and 0.0 < alpha <= 1.0):
            raise ControllerError(f"alpha must lie in (0, 1] (1: no filter), got {self.alpha!r}")
        rate = float(self.rate)
        if not (np.isfinite(rate) and rate >= 0.0):
            raise ControllerError(
                f"rate must be a non-negative finite bound in 1/s (0: none), got {self.rate!r}"
            )
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "rate", rate)

    # -- what the engine reads ---------------------------------------------------------------
    law = Forwarded[str]("base")  # type: ignore[assignment]
    mode = Forwarded[str]("base")  # type: ignore[assignment]
    kp = Forwarded[Any]("base")
    kd = Forwarded[Any]("base")

    def gains(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The base gains ``(kp, kd)``, shape (n,) each (the factors act on top of them)."""
        return self.base.gains(n)

    def structure(self) -> tuple[int, int, bool]:
        law, mode, _ = self.base.structure()
        return law, mode, True

    def scheduling(self, n: int) -> Scheduling:
        """The scheduler's data for ``n`` joints (rule levels, sets, scaling, filter)."""
        sets = self.rules.sets
        e_max = _scale(self.e_max, n, "e_max")
        de_max = _scale(self.de_max, n, "de_max")
        return Scheduling(
            rules=self.rules.levels,
            centers=np.array(sets.centers, dtype=float),
            sigma=np.array(sets.sigma, dtype=float),
            e_max=e_max,
            de_max=de_max,
            alpha=self.alpha,
            rate=self.rate,
        )

    def param_space(self) -> tuple[ParameterSpec, ...]:  # type: ignore[override]
        """The base controller's gains and box (the paper's for a computed-torque or cascade base)."""
        return self.base.param_space()

    def with_gains(self, kp: Any, kd: Any) -> FuzzyPD:
        """A copy with new base gains; rules, scaling and filter unchanged."""
        return dataclasses.replace(self, base=dataclasses.replace(self.base, kp=kp, kd=kd))  # type: ignore[type-var]

    def with_rules(self, rules: SchedulerRules | str | Path) -> FuzzyPD:
        """A copy with other rule tables."""
        return dataclasses.replace(self, rules=rules)

    def describe(self) -> str:
        return (
            f"FuzzyPD({self.base.describe()}, rules={self.rules.name or 'custom'}, "
            f"alpha={self.alpha:g}, rate={self.rate:g})"
        )

    # -- scaling from a run ------------------------------------------------------------------
    @classmethod
    def from_errors(
        cls,
        base: Controller,
        e: np.ndarray,
        de: np.ndarray,
        rules: SchedulerRules | str | Path = "critical",
        *,
        quantile: float = 1.0,
        e_floor: float = 1e-4,
        de_floor: float = 1e-3,
        alpha: float = DEFAULT_ALPHA,
        rate: float = 0.0,
    ) -> FuzzyPD:
        """A FuzzyPD whose ``e_max``, ``de_max`` come from a run's errors (:func:`scaling_from_errors`).

        ``e, de = result.tracking_errors()`` of a recorded run of ``base``
        (:meth:`armtune.sim.SimulationResult.tracking_errors`).
        """
        e_max, de_max = scaling_from_errors(e, de, quantile=quantile, e_floor=e_floor, de_floor=de_floor)
        return cls(base, rules, e_max, de_max, alpha, rate)


def scaling_from_errors(
    e: np.ndarray,
    de: np.ndarray,
    *,
    quantile: float = 1.0,
    e_floor: float = 1e-4,
    de_floor: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint input scales from a run's errors: a quantile of ``|e_j|`` and ``|de_j|``, floored.

    Parameters
    ----------
    e, de : ndarray, shape (T, n)
        Tracking error ``q_ref - q`` [rad] and its rate ``qd_ref - qd`` [rad/s] along a run of the
        plain base controller (:meth:`armtune.sim.SimulationResult.tracking_errors`).
    quantile : float
        1.0 takes the maximum over the run; e.g. 0.95 a high quantile, which puts the largest
        errors at the clipped edge of the sets.
    e_floor, de_floor : float
        Lower bounds [rad, rad/s], so a joint that barely moves does not get a vanishing scale.

    Returns
    -------
    e_max, de_max : ndarray, shape (n,)
        [rad] and [rad/s].
    """
    e, de = np.asarray(e, dtype=float), np.asarray(de, dtype=float)
    if e.ndim != 2 or e.shape != de.shape or not (np.all(np.isfinite(e)) and np.all(np.isfinite(de))):
        raise ControllerError(
            f"e and de must be finite (T, n) arrays of one shape, got {e.shape} and {de.shape}"
        )
    if not 0.0 < quantile <= 1.0:
        raise ControllerError(f"quantile must lie in (0, 1], got {quantile!r}")
    for name, val in (("e_floor", e_floor), ("de_floor", de_floor)):
        if not (np.isfinite(val) and val > 0.0):
            raise ControllerError(f"{name} must be positive and finite, got {val!r}")
    e_max = np.maximum(np.quantile(np.abs(e), quantile, axis=0), e_floor)
    de_max = np.maximum(np.quantile(np.abs(de), quantile, axis=0), de_floor)
    return e_max, de_max


def _scale(value: Any, n: int, name: str) -> np.ndarray:
    try:
        return per_joint(value, n, name)
    except ControllerError as exc:
        raise ControllerError(f"{exc}; give {name} as a scalar or one value per joint") from None


__all__ = ["DEFAULT_ALPHA", "FuzzyPD", "scaling_from_errors"]
