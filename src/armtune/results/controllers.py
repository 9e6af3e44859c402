"""Controllers as JSON records: every number a tuned controller needs, with units, and back.

A record names the class and holds the per-joint gains (with their units), the law, the torque mode
and, for a fuzzy-PD, its base controller, rule tables (the fuzzy system's own dictionary), input
scaling and filter. :func:`controller_from_record` rebuilds the same controller, so a results folder's
``gains.json`` is enough to simulate, validate or export it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from armtune.control import (
    CascadePD,
    ComputedTorquePD,
    Controller,
    FuzzySystem,
    IndependentJointPD,
    SchedulerRules,
)
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ResultsError

#: Units of the base gains by torque mode: computed-torque laws shape the error dynamics, independent
#: joints are stiffness and damping.
GAIN_UNITS = {
    "ct_desired": ("1/s^2", "1/s"),
    "ct_measured": ("1/s^2", "1/s"),
    "pd_gravity": ("N m/rad", "N m s/rad"),
    "pd_plain": ("N m/rad", "N m s/rad"),
}
_FIXED = {
    "ComputedTorquePD": ComputedTorquePD,
    "CascadePD": CascadePD,
    "IndependentJointPD": IndependentJointPD,
}


def gain_units(controller: Controller) -> tuple[str, str]:
    """Units of ``(kp, kd)`` of ``controller``'s torque mode."""
    return GAIN_UNITS[controller.mode]


def controller_record(controller: Controller, n: int) -> dict[str, Any]:
    """The JSON-ready record of ``controller`` for an ``n``-joint arm.

    Returns
    -------
    dict
        ``type``, ``law``, ``mode``, ``kp`` and ``kd`` (lists of n), ``units``, and the class's own
        settings (``model_state``, ``gravity_compensation``; for a FuzzyPD ``base``, ``rules``,
        ``e_max`` [rad], ``de_max`` [rad/s], ``alpha`` [-], ``rate`` [1/s]).
    """
    kp, kd = controller.gains(n)
    units = gain_units(controller)
    rec: dict[str, Any] = {
        "type": type(controller).__name__,
        "law": controller.law,
        "mode": controller.mode,
        "kp": kp.tolist(),
        "kd": kd.tolist(),
        "units": {"kp": units[0], "kd": units[1]},
        "description": controller.describe(),
    }
    if isinstance(controller, FuzzyPD):
        sched = controller.scheduling(n)
        rec |= {
            "base": controller_record(controller.base, n),
            "rules": controller.rules.system.to_dict(),
            "e_max": sched.e_max.tolist(),
            "de_max": sched.de_max.tolist(),
            "alpha": controller.alpha,
            "rate": controller.rate,
            "scaling_units": {"e_max": "rad", "de_max": "rad/s", "alpha": "per step", "rate": "1/s"},
        }
    elif isinstance(controller, IndependentJointPD):
        rec["gravity_compensation"] = controller.gravity_compensation
    elif type(controller).__name__ in _FIXED:
        rec["model_state"] = controller.model_state  # type: ignore[attr-defined]
    else:
        raise ResultsError(f"cannot record a {type(controller).__name__}; record PD-family controllers only")
    return rec


def controller_from_record(rec: Mapping[str, Any], source: str = "gains.json") -> Controller:
    """The controller a :func:`controller_record` describes.

    Raises
    ------
    ResultsError
        If the record names an unknown class or misses a field (naming ``source``).
    """
    try:
        kind = rec["type"]
        if kind == "FuzzyPD":
            base = controller_from_record(rec["base"], source)
            rules = SchedulerRules.from_system(FuzzySystem.from_dict(rec["rules"], source), source)
            return FuzzyPD(
                base, rules, np.asarray(rec["e_max"]), np.asarray(rec["de_max"]), rec["alpha"], rec["rate"]
            )
        cls = _FIXED.get(kind)
        if cls is None:
            raise ResultsError(
                f"{source}: controller type {kind!r} is not one of {', '.join([*_FIXED, 'FuzzyPD'])}"
            )
        kp, kd = np.asarray(rec["kp"], dtype=float), np.asarray(rec["kd"], dtype=float)
        if cls is IndependentJointPD:
            return IndependentJointPD(kp=kp, kd=kd, gravity_compensation=bool(rec["gravity_compensation"]))
        return cls(kp=kp, kd=kd, model_state=rec.get("model_state", "desired"))
    except KeyError as exc:
        raise ResultsError(f"{source}: the controller record has no {exc.args[0]!r}") from None


__all__ = ["GAIN_UNITS", "controller_from_record", "controller_record", "gain_units"]
