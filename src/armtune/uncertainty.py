"""The uncertainty ranges a robust tuning may draw besides masses: names, units and meaning.

Declared here once, for :class:`armtune.tuning.robust.Robustness` and the ``armtune tune`` flags
(this module imports nothing heavy, so the command line can read it at start-up).
"""

from __future__ import annotations

from typing import Any

from armtune.errors import OptimizationError

__all__ = ["RANGES", "RANGE_FLAGS", "parse_range"]

#: The optional ranges of a :class:`Robustness`, in the order their uniforms are drawn: name to
#: (unit, what the range draws). Each is ``(low, high)`` or None (off).
RANGES: dict[str, tuple[str, str]] = {
    "payload_mass": ("kg", "point-mass payload at the flange"),
    "payload_offset": ("m", "distance of the payload's centre from the flange along its z axis"),
    "delay": ("samples", "control delay, whole samples, both bounds included"),
    "actuator_tau": ("s", "actuator lag time constant tau_a"),
    "friction_scale": ("-", "factor on the plant's viscous and Coulomb friction"),
}


def parse_range(name: str, value: Any) -> tuple[float, float] | None:
    """A range of :data:`RANGES` from ``"low,high"``, a pair, or None/"" (off)."""
    if value is None or value == "":
        return None
    if isinstance(value, str):
        parts = value.split(",")
        try:
            pair = tuple(float(p) for p in parts)
        except ValueError:
            pair = ()
        if len(pair) != 2:
            raise OptimizationError(f"robust {name} = {value!r}: give two numbers 'low,high'")
        return pair  # type: ignore[return-value]
    return tuple(value)  # type: ignore[return-value]


#: The ``armtune tune`` flag of each range.
RANGE_FLAGS: dict[str, str] = {
    "payload_mass": "payload-mass",
    "payload_offset": "payload-offset",
    "delay": "delay-range",
    "actuator_tau": "lag-range",
    "friction_scale": "friction-scale",
}
